"""Property test: random action sequences in every registered environment, single-agent and
multi-agent, never give NaN or infinite observations or rewards; a numerical failure ends the
episode with a reason, and the tissue the env holds keeps every invariant."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vertex_env.envs import ENV_IDS, factory


def all_finite(obs):
    values = obs.values() if isinstance(obs, dict) else [obs]
    return all(np.all(np.isfinite(v)) if not isinstance(v, dict) else all_finite(v)
               for v in values)


@pytest.mark.parametrize("marl", [False, True], ids=["single", "marl"])
@pytest.mark.parametrize("env_id", list(ENV_IDS))
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**16), p0=st.floats(3.0, 4.0), data=st.data(),
       low=st.floats(-1.0, -0.1), high=st.floats(0.0, 0.5))
def test_random_actions_keep_everything_finite(env_id, marl, seed, p0, data, low, high):
    # fresh lattices (no bank per drawn p0), 2 x 2 regions of a 4 x 4 grid
    env = factory.make(env_id, "marl" if marl else "single", scene={"nx": 6, "ny": 6, "p0": p0},
                       start="lattice", warmup=0.0, max_episode_steps=6,
                       zeta_range=(low, high), regions=(2, 2), grid=(4, 4))
    task = env.task if marl else env.unwrapped
    obs, info = env.reset(seed=seed)
    assert all_finite(obs)
    for _ in range(6):
        values = data.draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
        action = np.array(values, np.float32).reshape(2, 2)
        if marl:
            acts = {a: action.reshape(-1)[k:k + 1] for k, a in enumerate(env.possible_agents)}
            obs, rewards, term, trunc, infos = env.step(acts)
            reward, info = list(rewards.values())[0], infos[env.possible_agents[0]]
            terminated, truncated = any(term.values()), any(trunc.values())
            assert all(np.isfinite(r) for r in rewards.values())
        else:
            obs, reward, terminated, truncated, info = env.step(action)
        assert all_finite(obs) and np.isfinite(reward)
        # a failed episode keeps the state the failure left, whose cells may cross
        task.sim.check(simple=info.get("failure") is None)
        if info.get("failure") is not None:
            assert terminated and isinstance(info["failure"], str) and info["failure"]
        if terminated or truncated:
            break
    env.close()
