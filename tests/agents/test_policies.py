"""RegionConvPolicy has the tissue's symmetry: shifting the observation grids by one region
shifts the actor's mean actions by one region."""
import numpy as np
import pytest
import torch

from agents.policies import RegionConvPolicy, grid_layout


@pytest.fixture(scope="module")
def policy():
    import gymnasium as gym

    import vertex_env.envs  # noqa: F401  (registers the ids)

    env = gym.make("vertex_env/Disturbance-v1", flat=True)
    torch.manual_seed(0)
    pol = RegionConvPolicy(env.observation_space, env.action_space, lambda _: 3e-4)
    for p in pol.action_net.parameters():  # the head starts near 0 (gain 0.01): make it count
        torch.nn.init.normal_(p, 0.0, 1.0)
    return pol, env


def _mean(pol, obs):
    with torch.no_grad():
        return pol.get_distribution(torch.as_tensor(obs[None])).distribution.mean[0].numpy()


def test_shifting_the_grids_shifts_the_actions(policy):
    pol, env = policy
    chans, (gy, gx), (ry, rx) = grid_layout("vertex_env/Disturbance-v1")
    rng = np.random.default_rng(1)
    obs = rng.normal(size=env.observation_space.shape).astype(np.float32)
    shifted = obs.copy()
    by, bx = gy // ry, gx // rx
    for start, n in chans:
        block = obs[start:start + n].reshape(-1, gy, gx)
        shifted[start:start + n] = np.roll(np.roll(block, by, 1), bx, 2).reshape(-1)
    a = _mean(pol, obs).reshape(ry, rx)
    b = _mean(pol, shifted).reshape(ry, rx)
    np.testing.assert_allclose(b, np.roll(np.roll(a, 1, 0), 1, 1), rtol=1e-5, atol=1e-6)
    assert np.ptp(a) > 1e-3  # not trivially constant


def test_actions_are_local(policy):
    pol, env = policy
    chans, (gy, gx), (ry, rx) = grid_layout("vertex_env/Disturbance-v1")
    obs = np.zeros(env.observation_space.shape, np.float32)
    base = _mean(pol, obs).reshape(ry, rx)
    start, _ = chans[0]
    obs[start + 0 * gx + 0] = 5.0  # one bin of the first grid, in region (0, 0)
    diff = np.abs(_mean(pol, obs).reshape(ry, rx) - base)
    assert diff[0, 0] > 0
    assert diff[2, 2] == 0  # two 3 x 3 convolutions reach 2 bins: region (2, 2) is 4 away


def test_window_policy_gives_each_agent_its_region_action(policy):
    """The multi-agent route's actor with the single-agent actor's weights: on the windows of
    one tissue state, every agent's mean action equals its region's (no normalisation)."""
    from agents.policies import WindowConvPolicy
    from agents.rollouts import make_env

    pol, env = policy
    marl = make_env("vertex_env/Disturbance-v1", {}, marl=True, marl_kwargs={"flat": True})
    try:
        marl.reset(seed=3)
        for _ in range(3):  # a state with some structure in every grid
            marl.step({a: np.array([0.3], np.float32) for a in marl.agents})
        windows = marl.observations_array()
        state = marl.state()
        agent = marl.possible_agents[0]
        wpol = WindowConvPolicy(marl.observation_space(agent), marl.action_space(agent),
                                lambda _: 3e-4)
    finally:
        marl.close()
    wpol.features_extractor.net.load_state_dict(pol.features_extractor.net.state_dict())
    wpol.action_net.conv.load_state_dict(pol.action_net.conv.state_dict())
    with torch.no_grad():
        per_agent = wpol.get_distribution(torch.as_tensor(windows)).distribution.mean[:, 0]
    region = _mean(pol, state)
    np.testing.assert_allclose(per_agent.numpy(), region, rtol=1e-5, atol=1e-6)
    assert np.ptp(region) > 1e-3


def test_window_policy_refuses_a_small_window():
    from agents.policies import WindowExtractor

    with pytest.raises(ValueError, match="window >= 2"):
        WindowExtractor(None, window=1)
