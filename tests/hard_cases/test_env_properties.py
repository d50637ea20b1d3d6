"""Property test: random action sequences in the environments never give NaN or infinite
observations or rewards; a numerical failure ends the episode with a reason, and the tissue the
env holds keeps every invariant."""
import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vertex_env  # noqa: F401  (registers the ids)


def all_finite(obs):
    values = obs.values() if isinstance(obs, dict) else [obs]
    return all(np.all(np.isfinite(v)) for v in values)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(env_id=st.sampled_from(["vertex_env/Nematic-v0", "vertex_env/DefectPlacement-v0"]),
       seed=st.integers(0, 2**16), p0=st.floats(3.0, 4.0), data=st.data(),
       low=st.floats(-1.0, -0.1), high=st.floats(0.0, 0.5))
def test_random_actions_keep_everything_finite(env_id, seed, p0, data, low, high):
    env = gym.make(env_id, scene={"nx": 6, "ny": 6, "p0": p0}, episode_steps=6,
                   zeta_range=(low, high), regions=(2, 2), grid=(4, 4))
    obs, info = env.reset(seed=seed)
    assert all_finite(obs)
    for _ in range(6):
        action = np.array(data.draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)),
                          np.float32).reshape(2, 2)
        obs, reward, terminated, truncated, info = env.step(action)
        assert all_finite(obs) and np.isfinite(reward)
        # a failed episode keeps the state the failure left, whose cells may cross
        env.unwrapped.sim.check(simple=info.get("failure") is None)
        if info.get("failure") is not None:
            assert terminated and isinstance(info["failure"], str) and info["failure"]
        if terminated or truncated:
            break
    env.close()
