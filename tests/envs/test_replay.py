"""One instance plays a seed again exactly: seed s, then another seed, then s again, equal bit
for bit to each other and to a fresh instance's s (observations, rewards, flags and infos), for
every registered id, single-agent and multi-agent.

The tissue here is small but active (p0 = 3.6, zeta = -0.3, a short warm-up), so T1s happen in
the first steps: an episode that kept anything of the one before (the T1 stamps of the step
loop's work space were left behind by ``Simulation.restore``) differs then."""
import numpy as np
import pytest
from conftest import same

import vertex_env.envs  # noqa: F401  (registers the ids)
from vertex_env.envs import ENV_IDS, factory

ACTIVE = dict(nx=8, ny=8, regions=(4, 4), p0=3.6, zeta=-0.3, warmup=2.0, bank_size=2,
              control_interval=1.0, max_episode_steps=6)


def _play(env, seed, marl):
    """Every return value of one episode of seeded random actions."""
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)]
    for _ in range(6):
        if marl:
            acts = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32)
                    for a in env.agents}
        else:
            acts = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        step = env.step(acts)
        out.append(step)
        if (not env.agents) if marl else (step[2] or step[3]):
            break
    return out


@pytest.mark.parametrize("marl", [False, True], ids=["single", "marl"])
@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_a_seed_replays_exactly_on_the_same_instance(env_id, marl):
    route = "marl" if marl else "single"
    env = factory.make(env_id, route, **ACTIVE)
    first = _play(env, 11, marl)
    _play(env, 12, marl)
    again = _play(env, 11, marl)
    fresh = _play(factory.make(env_id, route, **ACTIVE), 11, marl)
    same(first, again, "again")
    same(first, fresh, "fresh")
