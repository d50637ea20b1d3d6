"""The multi-agent env on the -v1 tasks: PettingZoo's API tests, the one-gather observations
against windows cut from the task's own observation, the local rewards against a reference
computed from the tissue, the horizon, and parameter sharing with SB3."""
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

import vertex_env
from vertex_env.marl import VertexParallelEnvV1, defect_placement_v1, local, nematic_v1
from vertex_env.periodic import minimum_image

TASKS = ("vertex_env/Nematic-v1", "vertex_env/NematicDirected-v1",
         "vertex_env/DefectPlacement-v1")
SMALL = dict(nx=8, ny=8, warmup=5.0, bank_size=4, control_interval=0.5, max_episode_steps=4)


@pytest.fixture(autouse=True, scope="module")
def _banks(tmp_path_factory):
    """Banks of start states made here go to a fresh folder."""
    mp = pytest.MonkeyPatch()
    mp.setenv("VERTEX_ENV_BANK_DIR", str(tmp_path_factory.mktemp("banks")))
    yield
    mp.undo()


def make(task="vertex_env/Nematic-v1", **kw):
    return vertex_env.parallel_env(task, **{**SMALL, **kw})


def quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the test's {"options": 1} reset option is ignored
        return fn(*args, **kw)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("reward_mode", ["shared", "local"])
def test_parallel_api(task, reward_mode):
    quiet(parallel_api_test, make(task, reward_mode=reward_mode), num_cycles=10)


@pytest.mark.parametrize("task", TASKS)
def test_aec_api(task):
    quiet(api_test, vertex_env.env(task, **SMALL), num_cycles=12)


def test_versions():
    p = nematic_v1.parallel_env(**SMALL)
    assert isinstance(p, VertexParallelEnvV1) and p.metadata["name"] == "nematic_v1"
    assert defect_placement_v1.parallel_env(**SMALL).task_name == "vertex_env/DefectPlacement-v1"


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
