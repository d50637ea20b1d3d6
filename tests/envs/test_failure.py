"""A numerical failure ends the episode cleanly: no NaN, a reason, a savable state."""
import json

import numpy as np
import pytest
from conftest import make

from vertex_env import NumericalInstabilityError, Simulation

# dt = 0.5 is far above the stable step: the core raises NumericalInstabilityError within a few
# control steps (an inverted cell at t = 4.5 for this tissue)
UNSTABLE = dict(dt=0.5, episode_steps=50)


def run_to_failure(env):
    env.reset(seed=0)
    for k in range(50):
        obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
        if term:
            return k + 1, obs, r, info
        assert not trunc
    raise AssertionError("the unstable scene did not fail")


@pytest.mark.parametrize("env_id", ["vertex_env/Nematic-v0", "vertex_env/DefectPlacement-v0"])
def test_failure_terminates_with_finite_observation(env_id):
    env = make(env_id, **UNSTABLE)
    steps, obs, r, info = run_to_failure(env)
    assert info["failure"] and ("cell" in info["failure"] or "edge" in info["failure"])
    assert "dt" in info["failure_message"]
    assert r == -1.0 and info["reward_terms"] == {"failure": -1.0}
    assert env.observation_space.contains(obs)
    assert all(np.all(np.isfinite(v)) for v in obs.values())
    with pytest.raises(RuntimeError, match="numerical failure"):
        env.step(np.zeros(env.action_space.shape, np.float32))
    env.reset(seed=1)  # the env is usable again
    assert env.unwrapped.failure is None


def test_failed_state_saved_and_reproducible(tmp_path):
    env = make(**UNSTABLE)
    with pytest.raises(RuntimeError, match="no numerical failure"):
        env.reset(seed=0) and env.unwrapped.save_failure(tmp_path / "none.npz")
    run_to_failure(env)
    path = env.unwrapped.save_failure(tmp_path / "fail.npz")
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["failure"]["reason"] == env.unwrapped.failure["reason"]
    sim = Simulation.load(path)
    assert np.array_equal(sim.tissue.pos, env.unwrapped.sim.tissue.pos)
    with pytest.raises(NumericalInstabilityError):
        sim.step(1)


def test_failure_dir_saves_automatically(tmp_path):
    env = make(failure_dir=tmp_path / "failures", **UNSTABLE)
    *_, info = run_to_failure(env)
    saved = info["failure_checkpoint"]
    assert saved.endswith(".npz") and Simulation.load(saved).t == env.unwrapped.sim.t


def test_failure_penalty_option():
    env = make(failure_penalty=5.0, **UNSTABLE)
    _, _, r, _ = run_to_failure(env)
    assert r == -5.0
