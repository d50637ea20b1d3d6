"""The result tables of the documentation, generated from committed data.

A generated table in ``README.md``, ``docs/**/*.md``, a task folder's ``models/*/README.md`` or a
model card ``models/*/*/README.md``
sits between two marker comments::

    <!-- table:NAME -->
    | ... the generated table ... |
    <!-- /table:NAME -->

and ``NAME`` is one of ``TABLES`` below, each a function of the repository's committed data:
the models' ``evaluation/bank<k>/evaluation.json``, ``docs/bench/sizes.csv``, the
reproduction's claims tables ``docs/figures/paper/claims.md`` and ``docs/figures/claims.md``,
and the runs of the measurement scripts under ``docs/data/`` (tables the scripts build).
Nothing is simulated or trained here: the data are read with ``json`` and ``csv``, and the
intervals are computed with ``vertex_env.stats``, as the evaluation harness computed them.

    python -m vertex_env.doctables            # rewrite every table in place
    python -m vertex_env.doctables --check    # exit 1 and name every table that differs

``tests/test_doctables.py`` runs the check, so a table edited by hand, or data changed without
regenerating its tables, fails the suite.
"""
from __future__ import annotations

import argparse
import csv
import functools
import json
import posixpath
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MARKER = re.compile(r"(<!-- table:(?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- /table:(?P=name) -->)",
                    re.S)
OPEN = re.compile(r"<!-- table:([\w.-]+) -->")

OPEN_LOOP = "best open-loop switch(+0.50->+0.00@15)"
FEEDBACK = "feedback"
SEEDS = (0, 1, 2)

# The kept model of each task and route (models/<task>/<route>/): the env id, how its
# evaluation records name its training seeds (the name it was trained under), the banks it
# was tested on (the first is its test bank), and any other policy those records hold.
ROUTES = {
    ("disturbance", "ppo"): dict(
        env="vertex_env/Disturbance-v1", label="ppo_bc_xl/seed{k}", banks=(2, 3), extra={}),
    ("disturbance", "ppo_marl"): dict(
        env="vertex_env/Disturbance-v1", label="seed{k}/model", banks=(2, 3), extra={}),
    ("two_disturbances", "ppo"): dict(
        env="vertex_env/TwoDisturbances-v1", label="ppo_ft/seed{k}", banks=(2, 9, 4, 5, 7),
        extra={"ppo_bc_xl/seed{k}": "`disturbance/ppo` seed {k}, not trained on this task"}),
    ("two_disturbances", "ppo_marl"): dict(
        env="vertex_env/TwoDisturbances-v1", label="ppo_marl_dst/seed{k}", banks=(9,), extra={}),
}


# ---------------------------------------------------------------- reading the evaluations

def evaluation(task, route, bank, root=ROOT) -> dict:
    """``{policy label: {seed: episode}}`` of one evaluation record, with its meta."""
    path = Path(root) / "models" / task / route / "evaluation" / f"bank{bank}" / "evaluation.json"
    data = json.loads(path.read_text())
    if data["meta"]["env_kwargs"].get("bank_seed") != bank:
        raise ValueError(f"{path}: bank_seed {data['meta']['env_kwargs'].get('bank_seed')} "
                         f"is not {bank}")
    known = {OPEN_LOOP, FEEDBACK} | {ROUTES[task, route]["label"].format(k=k) for k in SEEDS}
    known |= {lab.format(k=k) for lab in ROUTES[task, route]["extra"] for k in SEEDS}
    out = {}
    for r in data["results"]:
        if r["policy"] not in known:
            raise ValueError(f"{path}: unknown policy {r['policy']!r}: name it in ROUTES")
        out[r["policy"]] = {e["seed"]: e for e in r["episodes"]}
    return dict(path=path, meta=data["meta"], policies=out)


def _returns(episodes):
    return [episodes[s]["return"] for s in sorted(episodes)]


def mean_ci(episodes):
    from vertex_env.stats import mean_ci as _mean_ci
    return _mean_ci(_returns(episodes))


def intact(episodes):
    """Wilson interval of the share of episodes that end intact (the ``success`` measure)."""
    from vertex_env.stats import wilson_interval
    k = sum(1 for e in episodes.values() if float(e["success"]) > 0.5)
    return wilson_interval(k, len(episodes))


def paired(a, b):
    """Paired-by-seed difference of return, ``a - b``, over the seeds both played."""
    from vertex_env.stats import paired_difference_ci
    seeds = sorted(set(a) & set(b))
    return paired_difference_ci([a[s]["return"] for s in seeds], [b[s]["return"] for s in seeds])


def _iv(iv, sign=False, digits=2):
    f = f"{{:{'+' if sign else ''}.{digits}f}}"
    text = f"{f.format(iv.estimate)} [{iv.low:.{digits}f}, {iv.high:.{digits}f}]"
    return f"**{text}**" if sign and iv.low > 0 else text


def _link(target, here):
    """``target`` (relative to the repository) as a link from a document in folder ``here``."""
    return posixpath.relpath(target, here)


def _seeds_range(meta):
    lo, hi = meta["seeds"]
    return f"{lo}-{hi}"


# ---------------------------------------------------------------- the tables

def card_table(task, route, bank, root=ROOT) -> str:
    """One bank of a model card: the two references and the route's training seeds (and any
    other policy its record holds), return, intact share, paired differences."""
    ev = evaluation(task, route, bank, root)
    pol = ev["policies"]
    spec = ROUTES[task, route]
    rows = [("best open-loop schedule (chosen on bank 1)", OPEN_LOOP),
            ("hand-written feedback (chosen on bank 1)", FEEDBACK)]
    rows += [(f"`{task}/{route}` seed {k}", spec["label"].format(k=k)) for k in SEEDS]
    for lab, text in spec["extra"].items():
        rows += [(text.format(k=k), lab.format(k=k)) for k in SEEDS if lab.format(k=k) in pol]
    head = (f"| policy (bank {bank}, seeds {_seeds_range(ev['meta'])}) | return [95% CI] | "
            "intact [Wilson 95%] | minus best open-loop, paired [95% CI] | "
            "minus feedback, paired [95% CI] |")
    lines = [head, "|---|---|---|---|---|"]
    for text, label in rows:
        eps = pol[label]
        d_ol = "" if label == OPEN_LOOP else _iv(paired(eps, pol[OPEN_LOOP]), sign=True)
        d_fb = "" if label in (OPEN_LOOP, FEEDBACK) else _iv(paired(eps, pol[FEEDBACK]), sign=True)
        lines.append(f"| {text} | {_iv(mean_ci(eps))} | {_iv(intact(eps))} | {d_ol} | {d_fb} |")
    return "\n".join(lines)


def leaderboard(task, root=ROOT, here=".") -> str:
    """Per task: for every bank a kept route was tested on first (its test bank) and the
    banks beside it, the references and every route tested there: mean return over the
    training seeds, per seed, and how many seeds beat each reference (paired 95% CI above 0)."""
    routes = [r for (t, r) in ROUTES if t == task]
    banks = []
    for r in routes:
        for b in ROUTES[task, r]["banks"][:1]:
            if b not in banks:
                banks.append(b)
    lines = ["| bank (seeds) | policy | return, mean of seeds (seed 0 / 1 / 2) | "
             "seeds above best open-loop | seeds above feedback | model card |",
             "|---|---|---|---|---|---|"]
    for b in banks:
        tested = [r for r in routes if b in ROUTES[task, r]["banks"]]
        ev = evaluation(task, tested[0], b, root)
        pol = ev["policies"]
        where = f"{b} ({_seeds_range(ev['meta'])})"
        for text, label in (("best open-loop schedule", OPEN_LOOP),
                            ("hand-written feedback", FEEDBACK)):
            m = mean_ci(pol[label])
            above = "" if label == OPEN_LOOP else \
                f"{'yes' if paired(pol[label], pol[OPEN_LOOP]).low > 0 else 'no'}"
            lines.append(f"| {where} | {text} | {m.estimate:.2f} | {above} | | |")
        for r in tested:
            pr = evaluation(task, r, b, root)["policies"]
            seeds = [pr[ROUTES[task, r]["label"].format(k=k)] for k in SEEDS]
            means = [mean_ci(e).estimate for e in seeds]
            n_ol = sum(paired(e, pr[OPEN_LOOP]).low > 0 for e in seeds)
            n_fb = sum(paired(e, pr[FEEDBACK]).low > 0 for e in seeds)
            first = " (test bank)" if ROUTES[task, r]["banks"][0] == b else ""
            lines.append(
                f"| {where} | **`{r}`**{first} | {sum(means) / len(means):.2f} "
                f"({' / '.join(f'{x:.2f}' for x in means)}) | {n_ol} of {len(seeds)} | "
                f"{n_fb} of {len(seeds)} | [card]({_link(f'models/{task}/{r}/README.md', here)}) |")
    return "\n".join(lines)


def fresh_banks(task, route, root=ROOT) -> str:
    """Paired differences of the route's seeds against the references on every bank it was
    tested on, one row per bank."""
    spec = ROUTES[task, route]
    lines = ["| bank (seeds) | open-loop / feedback return | seed 0 / 1 / 2 return | "
             "minus best open-loop, paired [95% CI], seed 0 / 1 / 2 | "
             "minus feedback, paired [95% CI], seed 0 / 1 / 2 |", "|---|---|---|---|---|"]
    for b in spec["banks"]:
        ev = evaluation(task, route, b, root)
        pol = ev["policies"]
        seeds = [pol[spec["label"].format(k=k)] for k in SEEDS]
        refs = " / ".join(f"{mean_ci(pol[x]).estimate:.2f}" for x in (OPEN_LOOP, FEEDBACK))
        rets = " / ".join(f"{mean_ci(e).estimate:.2f}" for e in seeds)
        d_ol = " / ".join(_iv(paired(e, pol[OPEN_LOOP]), sign=True) for e in seeds)
        d_fb = " / ".join(_iv(paired(e, pol[FEEDBACK]), sign=True) for e in seeds)
        lines.append(f"| {b} ({_seeds_range(ev['meta'])}) | {refs} | {rets} | {d_ol} | {d_fb} |")
    return "\n".join(lines)


def bench_sizes(root=ROOT) -> str:
    """``docs/bench/sizes.csv`` (``vertex-env bench --csv``): steps per second by scene and size."""
    with open(Path(root) / "docs" / "bench" / "sizes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    lines = ["| scene | size | cells | steps/s (wall) | steps/s (cpu) | ns/cell/step (cpu) | "
             "per-cell cost vs 16x16 | T1s timed |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['nx']}x{r['ny']} | {r['cells']} | "
                     f"{float(r['wall_steps_per_s']):,.0f} | {float(r['cpu_steps_per_s']):,.0f} | "
                     f"{float(r['ns_per_cell_step']):.1f} | {float(r['ratio_to_ref']):.2f} | "
                     f"{r['t1_events']} |")
    return "\n".join(lines)


def _claim_rows(root, rel):
    text = (Path(root) / rel).read_text()
    rows = []
    for line in text.splitlines():
        if not line.startswith("| ") or line.startswith("| claim") or line.startswith("| ---"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        rows.append(dict(claim=cells[0], kind=cells[1], agrees=cells[4]))
    if not rows:
        raise ValueError(f"{rel}: no claim rows found")
    return rows


def claims_summary(root=ROOT, rel="docs/figures/paper/claims.md") -> str:
    """The verdicts of a claims table (``claims.md`` as ``vertex-env reproduce`` writes it:
    ``docs/figures/paper/`` for ``--paper``, ``docs/figures/`` for ``--quick``), counted by
    kind, and the claims that fail. A verdict per time ("t = 300: yes; t = 1000: no") counts
    as a disagreement if any of its parts does."""
    rows = _claim_rows(root, rel)
    kinds = []
    for r in rows:
        if r["kind"] not in kinds:
            kinds.append(r["kind"])
    lines = ["| kind | claims | agree | disagree |", "|---|---:|---:|---:|"]
    for k in kinds:
        of = [r for r in rows if r["kind"] == k]
        no = [r for r in of if re.search(r"\bno\b", r["agrees"])]
        lines.append(f"| {k} | {len(of)} | {len(of) - len(no)} | "
                     f"{len(no)}{': ' + '; '.join(r['claim'] for r in no) if no else ''} |")
    return "\n".join(lines)


def _jsonl(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines() if x.strip()]


REPAIR_JOBS = {  # scripts/crossing_repair.py's jobs, as the docs name them
    "welch1k": "32x32 to t = 1e3", "setA": "32x32 to t = 4e4", "p64": "64x64 to t = 1e3",
    "z36": "24x24, zeta -0.36 after a warm-up, 1e3 more",
}


def repair_runs(root=ROOT) -> str:
    """The runs of ``scripts/crossing_repair.py`` (``docs/data/crossing_repair/*.jsonl``, and the
    runs of the repair before its contact in ``no_contact/``): per job and policy, how many
    reached their end, the repairs among the T1s, the contacts, and where the others stopped."""
    lines = ["| scene | policy | runs | reached the end | repairs / T1s | contacts | stops (t) |",
             "|---|---|---:|---:|---|---:|---|"]
    folder = Path(root) / "docs" / "data" / "crossing_repair"
    for job, label in REPAIR_JOBS.items():
        for sub, version in (("", ""), ("no_contact", ", no contact")):
            path = folder / sub / f"{job}.jsonl"
            if not path.exists():
                continue
            rows = _jsonl(path)
            for policy in sorted({r["policy"] for r in rows}, reverse=True):
                if version and policy != "repair":
                    continue  # the other policies have no contact: their runs are the same
                of = [r for r in rows if r["policy"] == policy]
                stops = sorted(r["reached"] for r in of if r["reason"] != "ok")
                contacts = (f"{sum(r['contacts'] for r in of):,}" if policy == "repair" and
                            not version else "-")
                lines.append(
                    f"| {label} | `{policy}`{version if policy == 'repair' else ''} | {len(of)} | "
                    f"{sum(r['reason'] == 'ok' for r in of)} | "
                    f"{sum(r['repairs'] for r in of):,} / {sum(r['t1'] for r in of):,} | "
                    f"{contacts} | {', '.join(f'{t:.0f}' for t in stops) or '-'} |")
    return "\n".join(lines)


def extensile_limits(root=ROOT) -> str:
    """``docs/data/extensile_limit/limits.csv`` (``scripts/extensile_limit.py``) with, from its
    runs, how many seeds stopped at the first level that failed."""
    folder = Path(root) / "docs" / "data" / "extensile_limit"
    with open(folder / "limits.csv", newline="") as f:
        limits = list(csv.DictReader(f))
    runs = _jsonl(folder / "runs.jsonl")
    lines = ["| size | k_p | p0 | estimate 4 k_p (p_hex - p0) | largest stable zeta | "
             "first level that failed |", "|---|---:|---:|---:|---|---|"]
    for r in limits:
        key = (int(r["nx"]), float(r["k_p"]), float(r["p0"]))
        est, best = float(r["estimate"]), float(r["zeta_max"])
        above = sorted({x["zeta"] for x in runs
                        if (x["nx"], x["k_p"], x["p0"]) == key and x["zeta"] > best + 1e-12})
        nxt = "-"
        if above:
            lv = [x for x in runs if (x["nx"], x["k_p"], x["p0"], x["zeta"]) == (*key, above[0])]
            bad = sorted(x["reached"] for x in lv if not x["ok"])
            if len(bad) >= 2:
                nxt = (f"{above[0]:.3g}: {len(bad)} of {len(lv)} seeds stopped (t = "
                       f"{', '.join(f'{t:.0f}' for t in bad)})")
        kind = "at least " if r["censored"] == "True" else ""
        lines.append(f"| {r['nx']}x{r['nx']} | {float(r['k_p']):g} | {float(r['p0']):g} | "
                     f"{est:.3g} | {kind}{best:.3g} ({best / est:.2g}x) | {nxt} |")
    return "\n".join(lines)


@functools.lru_cache(maxsize=None)
def task_test(folder, root=ROOT) -> str:
    """The test of a task (``python -m agents.suite``) from ``models/<folder>/references.json``
    and ``task_test.csv``: the selection's best schedules and feedback parameters, then the check
    (mean return, final global order and +1 count where the task has them, success; with the
    other baselines of ``evaluation/bank<check bank>/evaluation.json`` on the same episodes) and
    the paired difference feedback - best open-loop."""
    from vertex_env.stats import mean_ci as ci
    from vertex_env.stats import paired_difference_ci, wilson_interval

    base = Path(root) / "models" / folder
    ref = json.loads((base / "references.json").read_text())
    sel, chk = ref["selection"], ref["check"]
    ol = sel["open_loop_means"]
    shown = sorted(ol, key=ol.get, reverse=True)[:5]
    lines = ["| step (bank, seeds) | policy | mean return |", "|---|---|---|"]
    where = f"selection (bank {sel['bank_seed']}, {sel['seeds'][0]}-{sel['seeds'][1]})"
    for name in shown:
        lines.append(f"| {where} | open-loop `{name}` (best 5 of {len(ol)}) | {ol[name]:.4f} |")
    fb = sel["feedback_means"]
    for params in sorted(fb, key=fb.get, reverse=True):
        lines.append(f"| {where} | feedback {params} | {fb[params]:.4f} |")
    rows = {}
    extra = base / "evaluation" / f"bank{chk['bank_seed']}" / "evaluation.json"
    if extra.exists():  # the other baselines on the check's episodes (agents.evaluation)
        for res in json.loads(extra.read_text())["results"]:
            rows[res["policy"]] = {int(e["seed"]): e for e in res["episodes"]}
    with open(base / "task_test.csv", newline="") as f:
        for r in csv.DictReader(f):
            rows.setdefault(r["policy"], {})[int(r["seed"])] = r
    out = ["\n".join(lines), ""]
    cols = ["return"] + [c for c in ("final_order", "final_plus")
                         if all(str(r[c]) not in ("", "nan") for e in rows.values()
                                for r in e.values())]
    head = "| check (bank, seeds) | policy | " + " | ".join(f"{c} [95% CI]" for c in cols)
    out += [head + " | success [Wilson 95%] |", "|---|---|" + "---|" * (len(cols) + 1)]
    where = f"bank {chk['bank_seed']}, {chk['seeds'][0]}-{chk['seeds'][1]}"
    for policy, eps in rows.items():
        seeds = sorted(eps)
        cells = [_iv(ci([float(eps[k][c]) for k in seeds]), digits=3) for c in cols]
        w = wilson_interval(sum(float(eps[k]["success"]) > 0.5 for k in seeds), len(seeds))
        out.append(f"| {where} | {policy} | " + " | ".join(cells)
                   + f" | {w.estimate:.2f} [{w.low:.2f}, {w.high:.2f}] |")
    a = rows["feedback"]
    refs = [k for k in rows if k.startswith("best open-loop")] + [k for k in ("random",)
                                                                 if k in rows]
    for ref_name in refs:
        b = rows[ref_name]
        seeds = sorted(set(a) & set(b))
        label = "best open-loop" if ref_name.startswith("best") else ref_name
        for c in cols:
            iv = paired_difference_ci([float(a[k][c]) for k in seeds],
                                      [float(b[k][c]) for k in seeds])
            out.append(f"| {where} | feedback - {label}, {c} (paired, n = {iv.n}) | "
                       + " | ".join(_iv(iv, sign=True, digits=3) if c2 == c else ""
                                    for c2 in cols) + " | |")
    for e in ref.get("earlier_checks", []):
        c = e["check"]
        est, lo, hi = c["feedback - best open-loop"]
        out.append(f"| earlier check: bank {c['bank_seed']}, {c['seeds'][0]}-{c['seeds'][1]} "
                   f"(`{e['episodes']}`) | feedback {json.dumps(e['feedback']['params'])} - "
                   f"`{e['open_loop']}`, return (paired, n = {c['n']}) | "
                   f"{est:+.3f} [{lo:.3f}, {hi:.3f}] |" + " |" * len(cols))
    return "\n".join(out) + "\n"


def _script(root, name):
    """``scripts/<name>.py`` of the repository as a module, loaded once per root: the
    measurement scripts own the tables of their runs (``authority``, ``zeta_c_order``)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"_doctables_{name}",
                                                  Path(root) / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _script_table(script, function, data, *args):
    """A table that ``scripts/<script>.py``'s ``function`` builds from ``docs/data/<data>``."""
    return lambda root, here: getattr(_script(str(root), script), function)(
        Path(root) / "docs" / "data" / data, *args).strip()


def _card_tables():
    """A model card shows its test bank and the next bank in full; a route read on more banks
    also gets one row per bank (``banks.<task>.<route>``)."""
    out = {}
    for (task, route), spec in ROUTES.items():
        for b in spec["banks"][:2]:
            out[f"card.{task}.{route}.bank{b}"] = (
                lambda root, here, t=task, r=route, b=b: card_table(t, r, b, root))
        if len(spec["banks"]) > 2:
            out[f"banks.{task}.{route}"] = (
                lambda root, here, t=task, r=route: fresh_banks(t, r, root))
    return out


TABLES = {
    "leaderboard.disturbance": lambda root, here: leaderboard("disturbance", root, here),
    "leaderboard.two_disturbances": lambda root, here: leaderboard("two_disturbances", root, here),
    "bench.sizes": lambda root, here: bench_sizes(root),
    "task_test.global_order": lambda root, here: task_test("global_order", root),
    "claims.summary": lambda root, here: claims_summary(root),
    "claims.quick": lambda root, here: claims_summary(root, "docs/figures/claims.md"),
    "repair.runs": lambda root, here: repair_runs(root),
    "extensile.limits": lambda root, here: extensile_limits(root),
    "authority.coarsening": _script_table("authority", "coarsening_table", "authority"),
    "authority.order": _script_table("authority", "order_table", "authority"),
    "authority.placement": _script_table("authority", "placement_table", "authority"),
    "authority.carry": _script_table("authority", "carry_table", "authority"),
    "authority.events": _script_table("authority", "events_table", "authority"),
    "zetac.order": _script_table("zeta_c_order", "onset_table", "zeta_c"),
    "zetac.claims": _script_table("zeta_c_order", "claims_rows", "zeta_c"),
    **_card_tables(),
}


# ---------------------------------------------------------------- the files

def documents(root=ROOT) -> list:
    """Every file whose tables are generated: README.md, docs/*.md (any depth), the task
    folders' pages and the model cards."""
    root = Path(root)
    files = [root / "README.md", *sorted((root / "docs").rglob("*.md")),
             *sorted((root / "models").glob("*/README.md")),
             *sorted((root / "models").glob("*/*/README.md"))]
    return [f for f in files if f.exists()]


def render(text: str, root=ROOT, cache=None, here=".") -> str:
    """``text`` (a document in the folder ``here``, relative to ``root``) with every marked
    table regenerated; links in a table are relative to ``here``. An unknown name, or an
    opening marker without its closing one, raises ``ValueError``."""
    cache = {} if cache is None else cache
    names = OPEN.findall(text)
    for n in names:
        if n not in TABLES:
            raise ValueError(f"unknown table {n!r} (known: {', '.join(sorted(TABLES))})")
    closed = [m.group("name") for m in MARKER.finditer(text)]
    if sorted(closed) != sorted(names):
        raise ValueError(f"a table marker is not closed: {sorted(set(names) - set(closed))}")

    def fill(m):
        n = m.group("name")
        if (n, here) not in cache:
            cache[n, here] = TABLES[n](root, here)
        return f"{m.group(1)}{cache[n, here]}\n{m.group(4)}"

    return MARKER.sub(fill, text)


def run(check: bool, root=ROOT, out=sys.stdout) -> list:
    """Regenerate (or, with ``check``, compare) every document's tables; returns the
    ``(file, table)`` pairs that differ(ed)."""
    root = Path(root)
    cache, differ = {}, []
    for path in documents(root):
        text = path.read_text()
        new = render(text, root, cache, path.parent.relative_to(root).as_posix())
        if new == text:
            continue
        old_tables = {m.group("name"): m.group("body") for m in MARKER.finditer(text)}
        new_tables = {m.group("name"): m.group("body") for m in MARKER.finditer(new)}
        for n in new_tables:
            if old_tables.get(n) != new_tables[n]:
                differ.append((path.relative_to(root).as_posix(), n))
        if not check:
            path.write_text(new)
    for f, n in differ:
        print(f"{f}: table {n} {'differs from its data' if check else 'rewritten'}", file=out)
    return differ


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m vertex_env.doctables", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 if any table differs from its data")
    p.add_argument("--root", default=str(ROOT), help="the repository (default: this checkout)")
    p.add_argument("--list", action="store_true", help="print the table names and exit")
    a = p.parse_args(argv)
    if a.list:
        print("\n".join(sorted(TABLES)))
        return 0
    differ = run(a.check, Path(a.root))
    return 1 if (a.check and differ) else 0


if __name__ == "__main__":
    sys.exit(main())
