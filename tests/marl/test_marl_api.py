"""The PettingZoo env: PettingZoo's own API tests, seeding, windows, own zeta, rewards, errors."""
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

import vertex_env
from vertex_env.envs import ConfigError
from vertex_env.marl import VertexParallelEnv, defect_placement_v0, nematic_v0

TASKS = ("vertex_env/Nematic-v0", "vertex_env/NematicDirected-v0",
         "vertex_env/DefectPlacement-v0")
SMALL = dict(nx=8, ny=8, episode_steps=4)


def make(task="vertex_env/Nematic-v0", **kw):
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
    quiet(api_test, vertex_env.env(task, **SMALL), num_cycles=20)


def test_version_modules_and_reexports():
    assert vertex_env.parallel_env is vertex_env.marl.parallel_env
    assert vertex_env.env is vertex_env.marl.env
    p = nematic_v0.parallel_env(**SMALL)
    assert p.metadata["name"] == "nematic_v0"
    assert defect_placement_v0.parallel_env(**SMALL).task_name == "vertex_env/DefectPlacement-v0"
    assert p.possible_agents[:2] == ["region_0_0", "region_0_1"] and len(p.possible_agents) == 16


def _episode(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rewards = []
    k = 0
    while env.agents:
        obs, rew, *_ = env.step({a: actions[k][i] for i, a in enumerate(env.agents)})
        trace.append(obs)
        rewards.append(rew)
        k += 1
    return trace, rewards


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_actions_same_episode(task):
    rng = np.random.default_rng(7)
    acts = rng.uniform(-1, 1, (SMALL["episode_steps"], 16, 1)).astype(np.float32)
    a = make(task, reward_mode="local")
    b = make(task, reward_mode="local")
    ta, ra = _episode(a, 5, acts)
    tb, rb = _episode(b, 5, acts)
    assert len(ta) == len(tb) == SMALL["episode_steps"] + 1
    for oa, ob in zip(ta, tb):
        assert oa.keys() == ob.keys()
        for agent in oa:
            assert np.array_equal(oa[agent], ob[agent])
    assert ra == rb
    tc, _ = _episode(a, 6, acts)  # another seed: another tissue
    assert not np.array_equal(tc[0]["region_0_0"], ta[0]["region_0_0"])
    td, rd = _episode(a, 5, acts)  # the same env again: the same episode
    assert rd == ra and all(np.array_equal(td[-1][k], ta[-1][k]) for k in ta[-1])


def test_observations_in_space_and_layout():
    for flat in (True, False):
        p = make("vertex_env/DefectPlacement-v0", flat=flat)
        obs, _ = p.reset(seed=0)
        for agent, o in obs.items():
            assert p.observation_space(agent).contains(o)
    p = make("vertex_env/NematicDirected-v0")
    lay = p.layout
    assert sum(int(np.prod(s)) for _, s in lay.values()) == p.observation_space("region_0_0").shape[0]
    assert lay["nematic"][1] == (2, 6, 6)  # 2 x 2 bins per region plus 2 on every side
    p.reset(seed=0)
    assert p.state().shape == p.state_space.shape


def test_window_is_the_periodic_neighbourhood_of_the_region():
    p = make(flat=False, window=1)
    obs, _ = p.reset(seed=3)
    grid = p._task_obs["nematic"]  # (2, 8, 8)
    # region (0, 0) owns bins rows 0..1, cols 0..1; its window starts one bin before, wrapped
    o = obs["region_0_0"]["nematic"]
    rows, cols = [7, 0, 1, 2], [7, 0, 1, 2]
    assert np.array_equal(o, grid[:, rows][:, :, cols])
    o = obs["region_2_3"]["nematic"]  # rows 4..5, cols 6..7
    assert np.array_equal(o, grid[:, [3, 4, 5, 6]][:, :, [5, 6, 7, 0]])


def test_own_zeta_is_the_last_action():
    p = make(flat=False)
    obs, _ = p.reset(seed=0)
    assert all(o["own_zeta"][0] == 0.0 for o in obs.values())  # -0.18 is action 0
    acts = {a: np.array([0.1 * (k % 7) - 0.3], np.float32) for k, a in enumerate(p.agents)}
    acts["region_1_1"] = np.array([3.0], np.float32)  # clipped to 1
    obs, *_ = p.step(acts)
    assert obs["region_1_1"]["own_zeta"][0] == 1.0
    assert np.isclose(obs["region_0_2"]["own_zeta"][0], acts["region_0_2"][0])
    zeta = p.task.sim.tissue.zeta
    region = p.task._region_of_cell
    assert np.allclose(zeta[region == 5], p.task.zeta_for_action(1.0))  # region (1, 1) = 5


def test_local_defects_are_inside_the_window():
    p = make("vertex_env/DefectPlacement-v0", flat=False, nx=12, ny=12, local_defects=8)
    obs, _ = p.reset(seed=1)
    for _ in range(3):
        obs, *_ = p.step({a: np.array([-1.0], np.float32) for a in p.agents})
    found = p.task._last_defects
    listed = sum(o["defect_mask"].sum() for o in obs.values())
    assert len(found) > 0 and listed >= len(found)  # windows overlap: each defect seen >= once
    for o in obs.values():
        rows = o["defects"][o["defect_mask"] == 1]
        assert np.all(np.abs(rows[:, 1:3]) <= 1.0)


def test_shared_reward_is_the_task_reward():
    p = make("vertex_env/DefectPlacement-v0")
    p.reset(seed=2)
    _, rew, _, _, infos = p.step({a: np.array([-0.5], np.float32) for a in p.agents})
    task_reward = infos["region_0_0"]["task_reward"]
    assert all(r == task_reward for r in rew.values())
    assert np.isclose(task_reward, sum(infos["region_3_3"]["reward_terms"].values()))


@pytest.mark.parametrize("task,key", [("vertex_env/Nematic-v0", "S"),
                                      ("vertex_env/NematicDirected-v0", "S_direction")])
def test_local_order_of_one_region_is_the_global_order(task, key):
    p = make(task, regions=(1, 1), reward_mode="local", reward_weights={"order": 1.0})
    p.reset(seed=4)
    for _ in range(2):
        _, rew, _, _, infos = p.step({"region_0_0": np.array([-1.0], np.float32)})
        assert np.isclose(rew["region_0_0"], infos["region_0_0"][key])


def test_local_stray_charges_add_up_to_the_global_term():
    p = make("vertex_env/DefectPlacement-v0", nx=12, ny=12, reward_mode="local")
    p.reset(seed=1)
    for _ in range(3):
        _, rew, _, _, infos = p.step({a: np.array([-1.0], np.float32) for a in p.agents})
    glob = infos["region_0_0"]["task_reward"]
    terms = [infos[a]["reward_terms"] for a in p.possible_agents]
    stray = sum(t["stray"] for t in terms)
    placement = terms[0]["placement"]
    assert all(t["placement"] == placement for t in terms)
    assert np.isclose(placement + stray, glob)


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
    obs, _ = p.reset(seed=0)
    with pytest.raises(ValueError, match="no action"):
        p.step({"region_0_0": np.zeros(1, np.float32)})
    with pytest.raises(ValueError, match="one number"):
        p.step({a: np.zeros(2, np.float32) for a in p.agents})
    with pytest.warns(UserWarning, match="not an option"):
        p.reset(seed=0, options={"colour": "red"})
    with pytest.raises(ConfigError):
        p.reset(seed=0, options={"episode_steps": -3})
    with pytest.raises(ConfigError, match="observation space"):
        p.reset(options={"window": 5})
    p.reset(seed=0, options={"episode_steps": 1, "reward_mode": "local"})
    p.step({a: np.zeros(1, np.float32) for a in p.agents})
    assert p.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        p.step({})


def test_failure_ends_every_agent():
    # dt = 0.5 is far above the stable step (as in tests/envs/test_failure.py): the core fails
    p = make(dt=0.5, episode_steps=50)
    p.reset(seed=0)
    for _ in range(50):
        _, rew, term, trunc, infos = p.step({a: np.zeros(1, np.float32) for a in p.agents})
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


def test_is_a_parallel_env_of_its_class():
    assert isinstance(make(), VertexParallelEnv)
