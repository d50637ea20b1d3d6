"""The test of a control task: does state feedback beat every open-loop schedule?

    python -m agents.suite --task vertex_env/Disturbance-v1 --out models/disturbance
    python -m agents.suite --task vertex_env/GlobalOrder-v1 --out models/global_order \
        --select 0-11 --check 0-49

1. Selection (bank 1, seeds ``--select`` = 2000-2015): the best open-loop schedule of the
   task's basis (``controllers.open_loop_basis()``: uniform levels and switches to stronger
   contraction; GlobalOrder-v1: ``search.global_order_basis``, uniform levels, anneals and
   passive islands, and then a CMA-ES search over 5-knot schedules started at the best uniform
   level, ``search.cma_search``) and the feedback controller's parameters from a small grid,
   each by mean return.
2. Test of the task (bank 1, seeds ``--check`` = 2100-2149, never used for a choice; for a task
   in ``PROTOCOLS``, seeds are bank states and the check has a bank of its own, bank 3 for
   GlobalOrder-v1, ``--select 0-11 --check 0-49``): the paired 95% interval of
   (feedback - best open-loop) per-seed return. The task passes if it lies above
   0. Writes ``references.json`` (the two chosen references, the figures) and ``task_test.csv``
   (per seed) into ``--out``.

The trained controllers are tested later on bank 2 (``python -m agents.evaluation``), where
neither the references nor the models were chosen.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
from pathlib import Path

from vertex_env.registry import max_episode_steps

from .baselines import EnvSpec
from .controllers import FEEDBACK, OpenLoop, best_open_loop, open_loop_basis
from .rollouts import evaluate, make_env, parse_seeds
from .search import Piecewise, cma_search, global_order_basis, schedule_from_json
from .stats import paired_differences

VALIDATION_BANK = 1
FEEDBACK_GRIDS = {
    "vertex_env/Disturbance-v1": ("DisturbanceFeedback",
                                  {"delta": (0.04, 0.05), "free": (1.0, 0.5), "reach": (1,)}),
}
# two patches: the same grid, and whether the rise is looked for in unguarded bins only (added
# after the first test of the task failed with the grid above: docs/control.md)
FEEDBACK_GRIDS["vertex_env/TwoDisturbances-v1"] = (
    "DisturbanceFeedback", {**FEEDBACK_GRIDS["vertex_env/Disturbance-v1"][1],
                            "unguarded_only": (False, True)})
# with a drifting patch (env option patch_speed > 0) the guard may also expire
DRIFT_GRID = {"hold": (4, 8, None)}
# noise 1.0: the background drawn in [-1, 1] per region and step (added after the first check)
FEEDBACK_GRIDS["vertex_env/GlobalOrder-v1"] = ("PlusCoreFeedback",
                                               {"radius": (2.0, 3.0, 4.0), "core": (1.0, 0.5),
                                                "noise": (0.0, 1.0)})
# the open-loop candidates of a task (spec, horizon -> {name: schedule}); default
# open_loop_basis(); and the CMA-ES search that follows them, where a task has one
BASES = {"vertex_env/GlobalOrder-v1": global_order_basis}
SEARCH = {"vertex_env/GlobalOrder-v1": dict(knots=5, popsize=6, generations=6)}
# how seeds become episodes: a task whose only draw at reset is the start state is run with
# seed = bank state (``rollouts.run_episode``: distinct seeds, distinct tissues) and checked
# on a bank of its own, so that no check episode repeats a selection episode
PROTOCOLS = {"vertex_env/GlobalOrder-v1": dict(by_index=True, check_bank=3)}


def _prior(out, select):
    """The selection of an earlier run in ``out`` on the same seeds, to reuse (``--reuse``):
    {"open_loop_means", "feedback_means", "search", "search_best", "check", "open_loop",
    "feedback"} or {}."""
    path = Path(out) / "references.json"
    if not path.exists():
        return {}
    ref = json.loads(path.read_text())
    if ref["selection"]["seeds"] != [select.start, select.stop - 1]:
        return {}
    best = ref.get("search_best")
    if best is None and ref["open_loop"].startswith("cma("):  # runs that kept only the best
        best = ref["open_loop_schedule"]
    return {**ref["selection"], "search": ref.get("search"), "search_best": best,
            "check": ref["check"], "open_loop": ref["open_loop"], "feedback": ref["feedback"]}


def open_loop_selection(task, kw, select, progress=print, by_index=False, prior=None):
    """(best name, its schedule, {name: mean return}, CMA-ES history or None, CMA-ES best or
    None) on the selection seeds: the task's basis, then its search (if any) from the best
    uniform level. ``prior`` (``_prior``): what an earlier run measured, not run again."""
    prior = prior or {}
    horizon = max_episode_steps(task)
    env = make_env(task, kw)
    spec = EnvSpec.of(env)
    env.close()
    candidates = BASES[task](spec, horizon) if task in BASES else open_loop_basis()
    progress(f"{task}: open-loop search over {len(candidates)} schedules on seeds "
             f"{select.start}-{select.stop - 1}")
    best, sched, means = best_open_loop(task, kw, select, candidates, by_index=by_index,
                                        known=prior.get("open_loop_means"))
    history = found = None
    if task in SEARCH:
        uniform = {k: v for k, v in candidates.items()
                   if isinstance(v, Piecewise) and len(v.actions) == 1}
        x0 = uniform[max(uniform, key=means.get)].actions[0]
        if prior.get("search_best") is not None:  # the search is deterministic: reuse it
            found, history = schedule_from_json(prior["search_best"]), prior["search"]
            value = prior["open_loop_means"][_cma_name(found)]
        else:
            found, value, history = cma_search(task, kw, select, horizon, x0=x0,
                                               progress=progress, by_index=by_index,
                                               **SEARCH[task])
        means[_cma_name(found)] = value
        if value > means[best]:
            best, sched = _cma_name(found), found
    return best, sched, means, history, found


def _cma_name(schedule):
    return "cma(" + ",".join(f"{a:+.2f}" for a in schedule.actions) + ")"


def _filled(known, grid):
    """``known`` feedback means keyed as the grid's entries: a parameter the grid gained since
    they were measured is filled in at its first value (what they ran with)."""
    out = {}
    for key, value in known.items():
        params = json.loads(key)
        out[json.dumps({k: params.get(k, grid[k][0]) for k in grid})] = value
    return out


def run(task, out, select, check, progress=print, env_kwargs=None, check_bank=None,
        reuse=False) -> dict:
    proto = PROTOCOLS.get(task, {})
    by_index = proto.get("by_index", False)
    if check_bank is None:
        check_bank = proto.get("check_bank", VALIDATION_BANK)
    kw = {**(env_kwargs or {}), "bank_seed": VALIDATION_BANK}
    kw_check = {**kw, "bank_seed": check_bank}
    prior = _prior(out, select) if reuse else {}
    best, sched, means, history, found = open_loop_selection(task, kw, select, progress,
                                                             by_index, prior)
    cls_name, grid = FEEDBACK_GRIDS[task]
    if kw.get("patch_speed", 0) > 0:
        grid = {**grid, **DRIFT_GRID}
    cls = FEEDBACK[cls_name]
    fb_means = {}
    known = _filled(prior.get("feedback_means", {}), grid)
    for values in itertools.product(*grid.values()):
        params = dict(zip(grid, values))
        if json.dumps(params) in known:
            fb_means[json.dumps(params)] = known[json.dumps(params)]
            continue
        res = evaluate(lambda env: cls(EnvSpec.of(env), **params), task, kw, select,
                       by_index=by_index)
        fb_means[json.dumps(params)] = res.summary["return"][0]
        progress(f"  feedback {params}: {fb_means[json.dumps(params)]:.2f}")
    fb_params = json.loads(max(fb_means, key=fb_means.get))
    progress(f"  best open-loop {best}: {means[best]:.2f}; feedback {fb_params}")
    chk = prior.get("check", {})
    if (chk.get("bank_seed") == check_bank and chk.get("seeds") == [check.start, check.stop - 1]
            and prior["open_loop"] == best
            and _filled({json.dumps(prior["feedback"]["params"]): 0}, grid)
            == {json.dumps(fb_params): 0}):
        progress("  the same choices as the earlier run, checked on the same episodes: kept")
        record = json.loads((Path(out) / "references.json").read_text())
        record["selection"].update(open_loop_means=means, feedback_means=fb_means)
        record["feedback"]["params"] = fb_params
        if found is not None:
            record["search_best"] = found.to_json()
        (Path(out) / "references.json").write_text(json.dumps(record, indent=1))
        return record
    res = [evaluate(lambda env: OpenLoop(EnvSpec.of(env), sched, best), task, kw_check, check,
                    name=f"best open-loop {best}", by_index=by_index),
           evaluate(lambda env: cls(EnvSpec.of(env), **fb_params), task, kw_check, check,
                    name="feedback", by_index=by_index)]
    iv = paired_differences(res, res[0].policy)["feedback"]
    verdict = {"feedback - best open-loop": [iv.estimate, iv.low, iv.high], "n": iv.n,
               "passes": bool(iv.low > 0)}
    progress(f"  check bank {check_bank} seeds {check.start}-{check.stop - 1}: feedback - "
             f"open-loop = {iv.estimate:.2f} [{iv.low:.2f}, {iv.high:.2f}] -> "
             f"{'passes' if iv.low > 0 else 'FAILS'}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    record = {"task": task, "env_kwargs": env_kwargs or {}, "open_loop": best,
              "feedback": {"class": cls_name, "params": fb_params},
              **({"open_loop_schedule": sched.to_json()} if hasattr(sched, "to_json") else {}),
              **({"search": history} if history is not None else {}),
              **({"search_best": found.to_json()} if found is not None else {}),
              "seeds_are_start_states": by_index,
              "selection": {"bank_seed": VALIDATION_BANK, "seeds": [select.start, select.stop - 1],
                            "open_loop_means": means, "feedback_means": fb_means},
              "check": {"bank_seed": check_bank, "seeds": [check.start, check.stop - 1],
                        **verdict,
                        "means": {r.policy: r.summary["return"][0] for r in res}}}
    if prior:  # keep the earlier check beside the new one: what was chosen, and its episodes
        earlier = json.loads((out / "references.json").read_text())
        record["earlier_checks"] = earlier.get("earlier_checks", []) + [
            {"open_loop": earlier["open_loop"], "feedback": earlier["feedback"],
             "check": earlier["check"],
             "episodes": f"task_test_bank{earlier['check']['bank_seed']}.csv"}]
        (out / "task_test.csv").replace(out / record["earlier_checks"][-1]["episodes"])
    (out / "references.json").write_text(json.dumps(record, indent=1))
    with open(out / "task_test.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "seed", "return", "failed", "success", "steps", "final_order",
                    "final_plus"])
        for r in res:
            for e in r.episodes:
                w.writerow([r.policy, e["seed"], e["return"], e["failed"], e["success"],
                            e["steps"], e["final_order"], e["final_plus"]])
    return record


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m agents.suite", description=__doc__.split("\n")[0])
    p.add_argument("--task", default="vertex_env/Disturbance-v1", choices=sorted(FEEDBACK_GRIDS))
    p.add_argument("--out", required=True)
    p.add_argument("--select", default="2000-2015", help="selection seeds A-B (bank 1)")
    p.add_argument("--check", default="2100-2149", help="seeds of the task test A-B (bank 1)")
    p.add_argument("--reuse", action="store_true",
                   help="reuse what --out's references.json measured on the same selection "
                        "seeds (the episodes are deterministic): only new candidates run")
    p.add_argument("--check-bank", type=int, default=None,
                   help="bank of the task test (default: the task's, PROTOCOLS, else 1)")
    p.add_argument("--env-kwargs", default="{}", help="JSON options of the task, e.g. "
                   '\'{"patch_speed": 0.5}\' (a drifting patch: fails the test)')
    a = p.parse_args(argv)
    run(a.task, a.out, parse_seeds(a.select), parse_seeds(a.check),
        env_kwargs=json.loads(a.env_kwargs), check_bank=a.check_bank, reuse=a.reuse)


if __name__ == "__main__":
    main()
