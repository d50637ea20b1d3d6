"""Smoke trainings through ``train.main`` (tiny: a few hundred timesteps on 8 x 8 tissues):
several seeds in one command on the native vector env with VecNormalize and the validation
callback, the evaluation loading the statistics, resuming, the multi-agent route and SAC."""
import json
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), os.pardir))

import train  # noqa: E402  (train.py at the repository root)

V1_TINY = ["--nx", "8", "--ny", "8", "--max-episode-steps", "4",
           "--env-kwargs", json.dumps({"warmup": 5.0, "bank_size": 4, "control_interval": 0.5}),
           "--eval-episodes", "2", "--checkpoint-freq", "128", "--eval-freq", "128",
           "--val-episodes", "2"]
POLICIES = {"constant", "random", "feedback"}


@pytest.fixture(autouse=True)
def _banks(tmp_path, monkeypatch):
    monkeypatch.setenv("VERTEX_ENV_BANK_DIR", str(tmp_path / "banks"))


def _check_seed(out, result, algo, steps):
    assert result["timesteps"] >= steps
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip", "best_vecnormalize.pkl",
                 "evaluations.npz", "run_config.json", "episodes.csv", "evaluation.md",
                 "evaluation.csv", "evaluation.json", "learning_curve.png"):
        assert (out / name).exists(), name
    assert any((out / "checkpoints").glob(f"{algo}_*_steps.zip"))
    assert any((out / "checkpoints").glob(f"{algo}_vecnormalize_*_steps.pkl"))
    assert any((out / "tb").iterdir())
    assert result["tested"].name == "best_model.zip"
    names = {r.policy for r in result["results"]}
    assert POLICIES < names and len(names) == 4
    assert np.load(out / "evaluations.npz")["results"].shape[1] == 2  # 2 validation episodes


def _check_png(path, inches, dpi):
    """``path`` is a PNG that matplotlib reads back, of the figure's size in pixels (one panel:
    one reference, one policy), and not blank: it has ink (dark pixels) on a light background."""
    import matplotlib.image

    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert abs(img.shape[1] - inches[0] * dpi) <= 2 and abs(img.shape[0] - inches[1] * dpi) <= 2
    grey = img[..., :3].mean(axis=2)
    assert np.median(grey) > 0.9  # mostly white background
    assert 0.001 < np.mean(grey < 0.5) < 0.5  # text, markers and the line at 0


def test_ppo_several_seeds_native_vec_env_then_evaluate_and_resume(tmp_path):
    out = tmp_path / "ppo"
    hyper = json.dumps({"n_steps": 16, "batch_size": 64})
    runs = train.main(["--env", "vertex_env/Nematic-v1", "--seeds", "0,1", "--timesteps", "256",
                       "--n-envs", "4", "--hyperparams", hyper, "--out", str(out), *V1_TINY])
    assert [r["seed"] for r in runs] == [0, 1]
    for r in runs:
        _check_seed(out / f"seed{r['seed']}", r, "ppo", 256)
    assert "| 0 |" in (out / "seeds.md").read_text() and "| 1 |" in (out / "seeds.md").read_text()
    config = json.loads((out / "seed0" / "run_config.json").read_text())
    assert config["vec"] == "auto" and config["banks"] == {"train": 0, "validation": 1, "test": 2}
    assert config["hyperparams"]["source"].endswith("ppo.yml")
    # the two seeds trained different policies
    w0 = runs[0]["results"][0].episodes[0]["return"]
    w1 = runs[1]["results"][0].episodes[0]["return"]
    assert (w0, runs[0]["timesteps"]) != (w1, -1)

    from agents import evaluation as ev

    model, norm, path = ev.load_run(out / "seed0")
    assert path.name == "best_model.zip" and norm is not None and norm.obs_rms.count > 100
    results = ev.main(["--model", str(out / "seed0"), "--episodes", "2", "--bank-seed", "2",
                       "--baselines", "constant", "--out", str(tmp_path / "eval")])
    assert [r.policy for r in results] == ["constant", "ppo/seed0"]  # run folder / seed
    assert "| ppo/seed0 - constant |" in (tmp_path / "eval" / "paired.md").read_text()
    _check_png(tmp_path / "eval" / "paired.png", inches=(2.4 + 3.0, 0.9 + 0.32), dpi=90)
    other = tmp_path / "refs.json"  # references of another task are refused, not mixed in
    other.write_text(json.dumps({"task": "vertex_env/Disturbance-v1",
                                 "open_loop": "uniform(+0.00)"}))
    with pytest.raises(SystemExit, match="references of vertex_env/Disturbance-v1"):
        ev.main(["--model", str(out / "seed0"), "--episodes", "1", "--references", str(other)])

    ckpt = out / "seed0" / "checkpoints" / "ppo_128_steps.zip"
    again = train.main(["--env", "vertex_env/Nematic-v1", "--seed", "0", "--timesteps", "384",
                        "--n-envs", "4", "--hyperparams", hyper, "--out", str(tmp_path / "r"),
                        "--resume", str(ckpt), *V1_TINY[:-8], "--eval-episodes", "0",
                        "--eval-freq", "0"])
    assert again["timesteps"] == 384
    twice = train.main(["--env", "vertex_env/Nematic-v1", "--seed", "0", "--timesteps", "384",
                        "--n-envs", "4", "--hyperparams", hyper, "--out", str(tmp_path / "r2"),
                        "--resume", str(ckpt), *V1_TINY[:-8], "--eval-episodes", "0",
                        "--eval-freq", "0"])
    import torch

    first, second = (ev.load_sb3(r["model"]).policy.state_dict() for r in (again, twice))
    assert all(torch.equal(first[k], second[k]) for k in first)  # a resumed run reproduces

    # a kept model continues with the statistics saved beside it; without them it refuses
    start = model.num_timesteps
    cont = train.main(["--env", "vertex_env/Nematic-v1", "--seed", "0", "--timesteps",
                       str(start + 128), "--n-envs", "4", "--hyperparams", hyper,
                       "--out", str(tmp_path / "c"), "--resume", str(path), *V1_TINY[:-8],
                       "--eval-episodes", "0", "--eval-freq", "0"])
    assert cont["timesteps"] == start + 128
    # settings given on the command line replace the saved model's, the others stay
    longer = train.main(["--env", "vertex_env/Nematic-v1", "--seed", "0", "--timesteps",
                         str(start + 128), "--n-envs", "4", "--n-steps", "32", "--hyperparams",
                         json.dumps({"n_epochs": 2}), "--out", str(tmp_path / "o"), "--resume",
                         str(path), *V1_TINY[:-8], "--eval-episodes", "0", "--eval-freq", "0"])
    resumed = ev.load_sb3(longer["model"])
    assert (resumed.n_steps, resumed.n_epochs, resumed.batch_size) == (32, 2, model.batch_size)
    used = json.loads((tmp_path / "o" / "seed0" / "run_config.json").read_text())["trained_with"]
    assert (used["n_steps"], used["n_epochs"], used["learning_rate"]) == (32, 2,
                                                                         model.learning_rate)
    lone = tmp_path / "lone" / "best_model.zip"
    lone.parent.mkdir()
    lone.write_bytes(path.read_bytes())
    with pytest.raises(SystemExit, match="normalisation statistics"):
        train.main(["--env", "vertex_env/Nematic-v1", "--seed", "0", "--timesteps",
                    str(start + 128), "--n-envs", "4", "--hyperparams", hyper,
                    "--out", str(tmp_path / "d"), "--resume", str(lone), *V1_TINY[:-8],
                    "--eval-episodes", "0", "--eval-freq", "0"])


def test_ppo_multi_agent_v1(tmp_path):
    out = tmp_path / "marl"
    result = train.main(["--env", "vertex_env/Nematic-v1", "--marl", "--timesteps", "256",
                         "--n-envs", "2", "--hyperparams", json.dumps({"n_steps": 4}),
                         "--out", str(out), *V1_TINY])
    assert "ppo (marl)" in {r.policy for r in result["results"]}
    assert (out / "seed0" / "vecnormalize.pkl").exists()

    # validation through the harness: the start model, then every --eval-freq; the best kept
    from agents import evaluation as ev

    log = np.load(out / "seed0" / "evaluations.npz")
    assert log["timesteps"][0] == 0 and len(log["timesteps"]) >= 2
    assert log["results"].shape == (len(log["timesteps"]), 2)  # --val-episodes 2
    best, norm, _ = ev.load_run(out / "seed0" / "best_model.zip")
    again = ev.evaluate(ev.sb3_policy(best, normalizer=norm), "vertex_env/Nematic-v1",
                        {"warmup": 5.0, "bank_size": 4, "control_interval": 0.5, "nx": 8,
                         "ny": 8, "bank_seed": 1}, range(2000, 2002), True,
                        json.loads((out / "seed0" / "run_config.json").read_text())["marl_kwargs"])
    assert np.mean([e["return"] for e in again.episodes]) == log["results"].mean(axis=1).max()

    # the task's references (whole-tissue policies) run beside it on the single-agent env
    from agents.baselines import EnvSpec
    from agents.controllers import OpenLoop, uniform

    refs = tmp_path / "references.json"
    refs.write_text(json.dumps({"task": "vertex_env/Nematic-v1", "open_loop": "uniform(+0.50)"}))
    results = ev.main(["--model", str(out / "seed0"), "--seeds", "5-6", "--references",
                       str(refs)])
    kw = {"warmup": 5.0, "bank_size": 4, "control_interval": 0.5, "nx": 8, "ny": 8,
          "max_episode_steps": 4}
    assert [r.policy for r in results] == ["best open-loop uniform(+0.50)", "marl/seed0"]
    alone = ev.evaluate(lambda env: OpenLoop(EnvSpec.of(env), uniform(0.5)),
                        "vertex_env/Nematic-v1", {**kw, "flat": True}, range(5, 7))
    assert [e["return"] for e in results[0].episodes] == [e["return"] for e in alone.episodes]

    # a single-agent and a multi-agent model in one command: each runs on its own route
    train.main(["--env", "vertex_env/Nematic-v1", "--timesteps", "64", "--n-envs", "2",
                "--hyperparams", json.dumps({"n_steps": 4}), "--out", str(tmp_path / "single"),
                *V1_TINY, "--eval-episodes", "0"])
    single = ev.main(["--model", str(tmp_path / "single" / "seed0"), "--seeds", "5-6",
                      "--references", str(refs)])
    both = ev.main(["--model", str(out / "seed0"), "--model", str(tmp_path / "single" / "seed0"),
                    "--seeds", "5-6", "--references", str(refs)])
    assert [r.policy for r in both] == [results[0].policy, "marl/seed0", single[1].policy]
    for mixed, alone in ((both[1], results[1]), (both[2], single[1])):
        assert [e["return"] for e in mixed.episodes] == [e["return"] for e in alone.episodes]


def test_sac_defect_placement_v1(tmp_path):
    hyper = json.dumps({"learning_starts": 16, "batch_size": 16, "gradient_steps": 1,
                        "train_freq": 1})
    result = train.main(["--env", "vertex_env/DefectPlacement-v1", "--algo", "sac",
                         "--timesteps", "128", "--n-envs", "2", "--hyperparams", hyper,
                         "--out", str(tmp_path / "sac"), *V1_TINY])
    assert "final_distance" in (tmp_path / "sac" / "seed0" / "evaluation.md").read_text()
    assert result["timesteps"] >= 128


def test_training_keeps_the_torch_thread_count(tmp_path):
    """Numba's OpenMP pool, started by the env's parallel kernels, would reset torch's thread
    count (agents.training.set_threads); a fresh process is needed to see it."""
    import subprocess
    from pathlib import Path

    code = ("import json, sys, torch, train; train.main(sys.argv[1:]); "
            "print('threads', torch.get_num_threads())")
    args = ["--env", "vertex_env/Nematic-v1", "--timesteps", "64", "--n-envs", "2",
            "--hyperparams", json.dumps({"n_steps": 4}), "--out", str(tmp_path / "t"), *V1_TINY,
            "--eval-episodes", "0", "--eval-freq", "0", "--numba-threads", "2"]
    run = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1], timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "threads 1"  # --torch-threads' default
