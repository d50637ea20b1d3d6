"""Options of the v1 multi-agent env: the agents' positions and a reward mixing the shared and
the local terms."""
import numpy as np
import pytest

from vertex_env.envs import ConfigError, factory

KW = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5, flat=False)


def rollout(n=3, **kw):
    env = factory.make("vertex_env/Disturbance-v1", "marl", **{**KW, **kw})
    obs, _ = env.reset(seed=2)
    out = []
    rng = np.random.default_rng(0)
    for _ in range(n):
        acts = {a: rng.uniform(-1, 1, 1).astype(np.float32) for a in env.agents}
        obs, rew, _, _, infos = env.step(acts)
        out.append((obs, rew, infos))
    return env, out


def test_position_is_the_region_centre():
    env, out = rollout(1, observe_position=True)
    obs = out[0][0]
    np.testing.assert_allclose(obs["region_0_0"]["position"], [0.125, 0.125])
    np.testing.assert_allclose(obs["region_2_3"]["position"], [0.875, 0.625])  # (x, y)
    _, plain = rollout(1)
    assert "position" not in plain[0][0]["region_0_0"]


def test_mixed_reward_is_the_weighted_sum_of_shared_and_local():
    _, local = rollout(reward_mode="local")
    _, mixed = rollout(reward_mode="mixed", local_weight=0.25)
    for (_, r_loc, inf), (_, r_mix, _) in zip(local, mixed):
        for agent, v in r_loc.items():
            shared = inf[agent]["task_reward"]
            assert r_mix[agent] == pytest.approx(0.75 * shared + 0.25 * v, abs=1e-12)
    assert len({round(v, 9) for v in mixed[-1][1].values()}) > 1  # the agents differ


def test_bad_local_weight_raises():
    with pytest.raises(ConfigError):
        factory.make("vertex_env/Disturbance-v1", "marl", local_weight=1.5, **KW)
