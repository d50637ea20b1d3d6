"""The SB3 adapter: one VecEnv slot per agent, with SB3's VecEnv semantics (auto-reset, dones,
terminal_observation, TimeLimit.truncated, seeding), and PPO running on it."""
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import vertex_env
from vertex_env.marl.sb3 import AgentVecEnv, JointEnv, from_parallel_env, make_agent_vec_env

STEPS = 3
SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4,
             control_interval=0.5, max_episode_steps=STEPS)
N_AGENTS = 16


def test_slots_shapes_and_auto_reset():
    venv = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, seed=10, **SMALL)
    assert isinstance(venv, AgentVecEnv)
    assert venv.num_envs == 2 * N_AGENTS
    obs = venv.reset()
    assert obs.shape == (venv.num_envs,) + venv.observation_space.shape
    assert venv.observation_space.contains(obs[0])
    penv = venv.get_attr("parallel_env", [0])[0]
    acts = np.zeros((venv.num_envs, 1), np.float32)
    for k in range(STEPS):
        obs, rew, dones, infos = venv.step(acts)
        assert rew.shape == (venv.num_envs,) and rew.dtype == np.float32
        assert dones.shape == (venv.num_envs,) and dones.dtype == bool
        assert len(infos) == venv.num_envs
        last = k == STEPS - 1
        assert dones.all() == last and dones.any() == last
    first = penv.observations_array()  # the next episode's first observations (auto-reset)
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        term = info["terminal_observation"]
        assert term.shape == venv.observation_space.shape
        assert info["step"] == STEPS  # the last observation of the episode...
        if i < N_AGENTS:  # ...and the returned one is the next episode's first
            np.testing.assert_array_equal(obs[i], first[i])
            assert not np.array_equal(term, obs[i])
    # shared reward: every agent of a copy gets the same
    assert np.all(rew[:N_AGENTS] == rew[0]) and np.all(rew[N_AGENTS:] == rew[N_AGENTS])
    venv.close()


def test_slots_match_the_parallel_env():
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (STEPS, N_AGENTS, 1)).astype(np.float32)
    penv = vertex_env.parallel_env("vertex_env/NematicDirected-v1", reward_mode="local", **SMALL)
    ref, _ = penv.reset(seed=3)
    ref_rewards = []
    for k in range(STEPS - 1):
        _, r, *_ = penv.step({a: acts[k, i] for i, a in enumerate(penv.possible_agents)})
        ref_rewards.append([r[a] for a in penv.possible_agents])
    other = vertex_env.parallel_env("vertex_env/NematicDirected-v1", reward_mode="local", **SMALL)
    venv = from_parallel_env(other)
    venv.seed(3)
    obs = venv.reset()
    assert np.array_equal(obs, np.stack([ref[a] for a in penv.possible_agents]))
    for k in range(STEPS - 1):
        _, rew, _, infos = venv.step(acts[k])
        assert np.allclose(rew, ref_rewards[k], atol=1e-6)
        assert infos[5]["region"] == (1, 1)
    assert venv.reset_infos[0]["step"] == 0


def test_seeding_reproduces_and_copies_differ():
    a = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, **SMALL)
    b = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, **SMALL)
    assert a.seed(0) == [0] * N_AGENTS + [1] * N_AGENTS  # seeds 0 and 1: bank states 3 and 1
    b.seed(0)
    oa, ob = a.reset(), b.reset()
    assert np.array_equal(oa, ob)
    assert not np.array_equal(oa[:N_AGENTS], oa[N_AGENTS:])  # copies start from other tissues


def test_attributes_and_methods_per_slot():
    venv = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, **SMALL)
    venv.reset()
    names = venv.get_attr("agents")
    assert len(names) == venv.num_envs and names[0] == names[-1]
    out = venv.env_method("reset", seed=0, indices=[0, N_AGENTS])
    assert len(out) == 2 and np.array_equal(out[0][0], out[1][0])  # (obs, info) per slot
    assert venv.env_is_wrapped(JointEnv) == [False] * venv.num_envs


def test_ppo_learns_on_the_adapter():
    venv = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=1, seed=0, **SMALL)
    model = PPO("MlpPolicy", venv, n_steps=6, batch_size=48, n_epochs=1, seed=0, device="cpu")
    model.learn(N_AGENTS * 12)
    assert model.num_timesteps >= N_AGENTS * 12
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (N_AGENTS, 1)


def test_dict_observations_are_refused():
    with pytest.raises(TypeError, match="flat"):
        JointEnv(vertex_env.parallel_env(flat=False, **SMALL))


def test_subprocesses():
    venv = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, seed=1,
                              vec_env_cls=SubprocVecEnv, **SMALL)
    ref = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, seed=1, vec_env_cls=DummyVecEnv,
                             **SMALL)
    try:
        assert np.array_equal(venv.reset(), ref.reset())
        acts = np.full((venv.num_envs, 1), -0.5, np.float32)
        for _ in range(STEPS):
            o1, r1, d1, i1 = venv.step(acts)
            o2, r2, d2, i2 = ref.step(acts)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert np.array_equal(i1[3]["terminal_observation"], i2[3]["terminal_observation"])
    finally:
        venv.close()
        ref.close()
