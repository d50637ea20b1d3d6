"""The multi-agent env: PettingZoo's API and seed tests for every id, the one-gather
observations against windows cut from the task's own observation, the local rewards against a
reference computed from the tissue, the horizon, errors, failures, and parameter sharing with
SB3."""
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import vertex_env
from vertex_env.envs import ConfigError
from vertex_env.marl import (
    MARL_IDS,
    VertexParallelEnv,
    defect_placement,
    disturbance,
    global_order,
    local,
    nematic,
    nematic_directed,
    two_disturbances,
)
from vertex_env.periodic import minimum_image

TASKS = ("vertex_env/Nematic-v1", "vertex_env/NematicDirected-v1",
         "vertex_env/DefectPlacement-v1")
SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4,
             control_interval=0.5, max_episode_steps=4)


def make(task="vertex_env/Nematic-v1", **kw):
    return vertex_env.parallel_env(task, **{**SMALL, **kw})


def quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the test's {"options": 1} reset option is ignored
        return fn(*args, **kw)


@pytest.mark.parametrize("reward_mode", ["shared", "local"])
@pytest.mark.parametrize("task", MARL_IDS)
def test_parallel_api(task, reward_mode):
    quiet(parallel_api_test, make(task, reward_mode=reward_mode), num_cycles=10)


@pytest.mark.parametrize("task", MARL_IDS)
def test_aec_api(task):
    quiet(api_test, vertex_env.env(task, **SMALL), num_cycles=12)


@pytest.mark.parametrize("task", MARL_IDS)
def test_parallel_seed_test(task):
    quiet(parallel_seed_test, lambda: make(task), num_cycles=10)


def test_every_id_has_a_multi_agent_version():
    from vertex_env.envs import ENV_IDS

    assert MARL_IDS == tuple(ENV_IDS)


def test_task_modules_and_reexports():
    assert vertex_env.parallel_env is vertex_env.marl.parallel_env
    assert vertex_env.env is vertex_env.marl.env
    modules = {nematic: "vertex_env/Nematic-v1", nematic_directed: "vertex_env/NematicDirected-v1",
               defect_placement: "vertex_env/DefectPlacement-v1",
               global_order: "vertex_env/GlobalOrder-v1",
               disturbance: "vertex_env/Disturbance-v1",
               two_disturbances: "vertex_env/TwoDisturbances-v1"}
    assert sorted(modules.values()) == sorted(MARL_IDS)
    for module, task in modules.items():
        p = module.parallel_env(**SMALL)
        assert isinstance(p, VertexParallelEnv) and p.task_name == task
    p = nematic.parallel_env(**SMALL)
    assert p.metadata["name"] == "nematic_v1"
    assert p.possible_agents[:2] == ["region_0_0", "region_0_1"] and len(p.possible_agents) == 16


@pytest.mark.parametrize("task", TASKS)
def test_observations_are_windows_of_the_task_observation(task):
    env = make(task, flat=False, window=1, regions=(2, 2), grid=(4, 4))
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(2):
        obs, *_ = env.step({a: rng.uniform(-1, 1, 1).astype(np.float32) for a in env.agents})
    u = env.task
    full = u.observation_buffer()
    task_obs = {k: full[w].reshape(s) for k, (w, s) in u.flat_layout.items()}
    rows, cols = local.window_indices((4, 4), (2, 2), 1)
    for key in ("nematic", "elongation", "zeta", "charge"):
        expected = local.take_windows(task_obs[key], rows, cols)
        for k, agent in enumerate(env.possible_agents):
            np.testing.assert_array_equal(obs[agent][key], expected[k])
    z = u.zeta_map.normalised(u.sim.zeta)
    region = u.region_of_cell
    for k, agent in enumerate(env.possible_agents):
        assert obs[agent]["own_zeta"][0] == pytest.approx(z[region == k][0], abs=1e-6)
    if "target" in task_obs:
        box = u.scene.box
        centres = local.region_centres(box, (2, 2))
        d = minimum_image(u.episode_parameters["target"] - centres, box) / (box / 2)
        for k, agent in enumerate(env.possible_agents):
            np.testing.assert_allclose(obs[agent]["target_offset"], d[k], atol=1e-6)


@pytest.mark.parametrize("task", TASKS[:2])
def test_local_order_rewards_match_the_tissue(task):
    env = make(task, reward_mode="local", regions=(2, 2), grid=(4, 4))
    env.reset(seed=1)
    prev = None
    for step in range(3):
        _, rew, _, _, infos = env.step({a: np.array([0.5 - step], np.float32)
                                        for a in env.agents})
        u = env.task
        geom = u.sim.geometry()
        region = u.bin_cells((2, 2)) if hasattr(u, "bin_cells") else None
        box = u.sim.tissue.box
        c = np.mod(geom.centre, box)
        region = (np.minimum((c[:, 1] * 2 / box[1]).astype(int), 1) * 2
                  + np.minimum((c[:, 0] * 2 / box[0]).astype(int), 1))
        if u.config["direction"] is None:
            order = local.region_pair_order(u.sim, geom.director, region, 4)
        else:
            order = local.region_direction_order(geom.director, u.episode_parameters["phi"],
                                                 region, 4)
        for k, agent in enumerate(env.possible_agents):
            terms = infos[agent]["reward_terms"]
            assert terms["order"] == pytest.approx(order[k], abs=1e-12)
            if prev is not None:
                assert terms["gain"] == 0.0  # weight 0 by default
            assert rew[agent] == pytest.approx(terms["order"], abs=1e-12)
            assert infos[agent]["task_reward"] == pytest.approx(infos[agent]["S"] if
                                                                u.config["direction"] is None
                                                                else infos[agent]["S_direction"])
        prev = order


def test_local_stray_of_defect_placement_sums_to_the_task_stray():
    env = make("vertex_env/DefectPlacement-v1", reward_mode="local", regions=(2, 2), grid=(4, 4))
    env.reset(seed=2)
    _, rew, _, _, infos = env.step({a: np.zeros(1, np.float32) for a in env.agents})
    stray = sum(infos[a]["reward_terms"]["stray"] for a in env.possible_agents)
    task_stray = infos[env.possible_agents[0]]["task_reward"] - \
        infos[env.possible_agents[0]]["reward_terms"]["placement"]
    assert stray == pytest.approx(task_stray, abs=1e-12)


def test_horizon_truncates_every_agent():
    env = make(max_episode_steps=2)
    env.reset(seed=0)
    a = {ag: np.zeros(1, np.float32) for ag in env.agents}
    _, _, _, trunc, _ = env.step(a)
    assert not any(trunc.values()) and env.agents
    _, _, term, trunc, _ = env.step(a)
    assert all(trunc.values()) and not any(term.values()) and env.agents == []


def test_parameter_sharing_with_sb3():
    from vertex_env.marl.sb3 import make_agent_vec_env

    venv = make_agent_vec_env("vertex_env/Nematic-v1", n_envs=2, seed=0, **SMALL)
    obs = venv.reset()
    assert obs.shape == (2 * 16, venv.observation_space.shape[0])
    for _ in range(4):
        obs, rew, dones, infos = venv.step(np.zeros((32, 1), np.float32))
    assert dones.all() and all("terminal_observation" in i for i in infos)
    venv.close()


def test_same_seed_same_actions_same_episode():
    rng = np.random.default_rng(7)
    steps = SMALL["max_episode_steps"]
    acts = rng.uniform(-1, 1, (steps, 16, 1)).astype(np.float32)

    def episode(env, seed):
        obs, _ = env.reset(seed=seed)
        trace, rewards, k = [obs], [], 0
        while env.agents:
            obs, rew, *_ = env.step({a: acts[k][i] for i, a in enumerate(env.agents)})
            trace.append(obs)
            rewards.append(rew)
            k += 1
        return trace, rewards

    a, b = make(reward_mode="local"), make(reward_mode="local")
    ta, ra = episode(a, 5)
    tb, rb = episode(b, 5)
    assert len(ta) == len(tb) == steps + 1 and ra == rb
    for oa, ob in zip(ta, tb):
        assert oa.keys() == ob.keys()
        assert all(np.array_equal(oa[agent], ob[agent]) for agent in oa)
    tc, _ = episode(a, 6)  # another seed: another tissue
    assert not np.array_equal(tc[0]["region_0_0"], ta[0]["region_0_0"])


def test_errors():
    with pytest.raises(ConfigError, match="action_mode"):
        make(action_mode="cells")
    with pytest.raises(ConfigError, match="multiple"):
        make(grid=(6, 6))
    with pytest.raises(ConfigError, match="task"):
        vertex_env.parallel_env("Pistonball-v6")
    with pytest.raises(ConfigError, match="window"):
        make(window=-1)
    p = make()
    p.reset(seed=0)
    with pytest.raises(ValueError, match="no action"):
        p.step({"region_0_0": np.zeros(1, np.float32)})
    with pytest.raises(ValueError, match="one number"):
        p.step({a: np.zeros(2, np.float32) for a in p.agents})
    with pytest.warns(UserWarning, match="not an option"):
        p.reset(seed=0, options={"colour": "red"})
    with pytest.raises(ConfigError):
        p.reset(seed=0, options={"start_index": -3})
    p.reset(seed=0, options={"reward_mode": "local"})
    for _ in range(SMALL["max_episode_steps"]):
        p.step({a: np.zeros(1, np.float32) for a in p.agents})
    assert p.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        p.step({})


def test_failure_ends_every_agent():
    # dt = 0.5 is far above the stable step (as in tests/envs/test_tasks.py): the core fails
    p = make(dt=0.5, control_interval=1.0, warmup=0.0, max_episode_steps=200)
    p.reset(seed=1)
    for _ in range(200):
        _, rew, term, trunc, infos = p.step({a: np.full(1, -1.0, np.float32) for a in p.agents})
        if any(term.values()):
            break
    assert all(term.values()) and not any(trunc.values())
    assert infos["region_0_0"]["failure"] is not None
    assert all(r == -1.0 for r in rew.values())
    assert p.agents == []


def test_render_rgb_array():
    p = make(render_mode="rgb_array")
    p.reset(seed=0)
    frame = p.render()
    assert frame.ndim == 3 and frame.shape[2] == 3
    p.close()
