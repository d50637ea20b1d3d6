"""Smoke trainings through ``train.main`` (in process, DummyVecEnv): single-agent PPO and SAC,
the multi-agent route, resuming from a checkpoint, and the evaluation written next to the model."""
import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), os.pardir))

import train  # noqa: E402  (train.py at the repository root)

TINY = ["--nx", "8", "--ny", "8", "--episode-steps", "4", "--dummy", "--n-envs", "2",
        "--eval-episodes", "2", "--checkpoint-freq", "128"]
POLICIES = {"constant", "random", "feedback"}


def _check_run(out, result, algo, steps):
    assert result["timesteps"] >= steps
    for name in ("model.zip", "run_config.json", "episodes.csv", "evaluation.md",
                 "evaluation.csv", "evaluation.png", "evaluation.json", "learning_curve.png"):
        assert (out / name).exists(), name
    assert any((out / "checkpoints").glob(f"{algo}_*_steps.zip"))
    assert any((out / "tb").iterdir())  # TensorBoard event files
    assert any((out / "monitor").iterdir())
    names = {r.policy for r in result["results"]}
    assert POLICIES < names and len(names) == 4
    table = (out / "evaluation.md").read_text()
    assert "| constant | 2 |" in table and "| feedback | 2 |" in table


def test_ppo_single_agent_then_resume(tmp_path):
    out = tmp_path / "ppo"
    result = train.main(["--env", "vertex_env/Nematic-v0", "--algo", "ppo", "--timesteps", "256",
                         "--n-steps", "32", "--seed", "1", "--out", str(out), *TINY])
    _check_run(out, result, "ppo", 256)
    config = json.loads((out / "run_config.json").read_text())
    assert config["env_kwargs"]["flat"] is True and config["marl"] is False
    ckpt = out / "checkpoints" / "ppo_128_steps.zip"
    assert ckpt.exists()
    again = train.main(["--env", "vertex_env/Nematic-v0", "--algo", "ppo", "--timesteps", "384",
                        "--n-steps", "32", "--out", str(out), "--resume", str(ckpt), *TINY[:-4],
                        "--eval-episodes", "0", "--checkpoint-freq", "128"])
    assert again["timesteps"] == 384  # 128 from the checkpoint + 256 more (whole rollouts)
    assert (out / "checkpoints" / "ppo_384_steps.zip").exists()


def test_ppo_multi_agent(tmp_path):
    out = tmp_path / "marl"
    result = train.main(["--env", "vertex_env/Nematic-v0", "--marl", "--timesteps", "256",
                         "--n-steps", "4", "--out", str(out), *TINY])
    _check_run(out, result, "ppo", 256)
    assert "ppo (marl)" in {r.policy for r in result["results"]}
    config = json.loads((out / "run_config.json").read_text())
    assert config["marl"] is True and config["marl_kwargs"]["reward_mode"] == "shared"


@pytest.mark.parametrize("marl", [False, True])
def test_sac(tmp_path, marl):
    out = tmp_path / "sac"
    hyper = json.dumps({"learning_starts": 16, "batch_size": 16, "gradient_steps": 1})
    result = train.main(["--env", "vertex_env/DefectPlacement-v0", "--algo", "sac",
                         "--timesteps", "128", "--hyperparams", hyper,
                         "--out", str(out), *TINY, *(["--marl"] if marl else [])])
    _check_run(out, result, "sac", 128)
    assert "final_distance" in (out / "evaluation.md").read_text()
