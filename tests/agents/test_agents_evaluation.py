"""The evaluation harness: intervals, measures, tables, files; the command; the split modules
(``agents.rollouts``, ``stats``, ``loading``, ``reports``, ``plots``) behind the names of
``agents.evaluation``."""
import csv
import json
import math

import numpy as np
import pytest

from agents import Policy, evaluate
from agents import evaluation as ev

SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4,
             control_interval=0.5, max_episode_steps=3)


def test_mean_ci_is_the_student_t_interval():
    x = [1.0, 2.0, 4.0, 7.0]
    m, lo, hi = ev.mean_ci(x)
    half = 3.182446 * np.std(x, ddof=1) / 2.0  # t_{0.975, 3}; the table holds 4 decimals
    assert m == 3.5 and np.isclose(hi - m, half, rtol=2e-5) and np.isclose(m - lo, half, rtol=2e-5)
    assert abs(ev.t_quantile_975(9) - 2.262157) < 1e-4
    assert abs(ev.t_quantile_975(40) - 2.021075) < 1e-4  # beyond the table
    assert abs(ev.t_quantile_975(31) - 2.039513) < 1e-4
    assert all(math.isnan(v) for v in ev.mean_ci([]))
    assert ev.mean_ci([2.0])[0] == 2.0 and math.isnan(ev.mean_ci([2.0])[1])


def test_evaluate_measures_and_seeds():
    r = evaluate("constant", "vertex_env/DefectPlacement-v1", SMALL, seeds=(3, 4, 5))
    assert [e["seed"] for e in r.episodes] == [3, 4, 5]
    for e in r.episodes:
        assert e["steps"] == 3 and e["failed"] == 0.0
        assert np.isfinite(e["final_distance"])  # no +1 defect: half the box diagonal
    again = evaluate("constant", "vertex_env/DefectPlacement-v1", SMALL, seeds=(3, 4, 5))
    assert again.episodes == r.episodes
    assert set(r.summary) == set(ev.MEASURES)


def test_custom_policy_object():
    class Passive(Policy):
        name = "passive"

        def act(self, observation):
            return np.ones(self.spec.action_shape, np.float32)

    from agents import EnvSpec

    r = evaluate(lambda env: Passive(EnvSpec.of(env)), "vertex_env/Nematic-v1", SMALL,
                 seeds=(0,))
    assert r.policy == "passive" and len(r.episodes) == 1


def test_reports(tmp_path):
    results = ev.compare({"constant": "constant", "random": "random"},
                         "vertex_env/NematicDirected-v1", SMALL, seeds=(0, 1, 2))
    table = ev.markdown_table(results)
    assert table.count("\n") == 4 and "final_S_direction" in table and "[" in table
    assert "final_distance" not in table  # no target in this task
    paths = ev.write_report(results, tmp_path, title="t", meta={"k": 1})
    for p in paths.values():
        assert p.exists() and p.stat().st_size > 0
    rows = list(csv.DictReader(open(paths["csv"])))
    assert {r["policy"] for r in rows} == {"constant", "random"}
    episodes = list(csv.DictReader(open(tmp_path / "evaluation_episodes.csv")))
    assert len(episodes) == 6
    record = json.loads(paths["json"].read_text())
    assert record["meta"] == {"k": 1} and len(record["results"]) == 2


def test_command_line(tmp_path, capsys):
    ev.main(["--env", "vertex_env/Nematic-v1", "--nx", "8", "--ny", "8", "--max-episode-steps",
             "2", "--env-kwargs", '{"warmup": 5.0, "bank_size": 4}', "--episodes", "2",
             "--baselines", "constant", "feedback", "--out", str(tmp_path)])
    assert "| constant | 2 |" in capsys.readouterr().out
    assert (tmp_path / "evaluation.png").exists()


def test_load_sb3_refuses_other_files(tmp_path):
    bad = tmp_path / "x.zip"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a PPO or SAC"):
        ev.load_sb3(bad)


def test_the_command_module_keeps_the_names_of_the_split_modules():
    """``agents.evaluation`` was the whole harness: its names stay importable from it."""
    from agents import loading, plots, reports, rollouts, stats

    former = {rollouts: ["make_env", "policy_step", "run_episode", "Result", "evaluate",
                         "compare", "parse_seeds", "DEFAULT_SEEDS", "MEASURES"],
              stats: ["t_quantile_975", "mean_ci", "success_interval", "paired_differences",
                      "paired_rows"],
              loading: ["load_sb3", "sb3_policy", "load_run", "stats_beside", "run_config_of"],
              reports: ["paired_table", "fmt_ci", "markdown_table", "write_csv", "write_report"],
              plots: ["plot", "plot_paired"]}
    for module, names in former.items():
        for name in names:
            assert getattr(ev, name) is getattr(module, name), name
    assert ev.DEFAULT_ID == "vertex_env/Nematic-v1"
