"""Open-loop schedules as data, the CMA-ES search, and GlobalOrder-v1's feedback controller."""
import json

import numpy as np
import pytest

from agents.baselines import EnvSpec
from agents.controllers import PlusCoreFeedback, reference_policies, region_distances
from agents.rollouts import make_env
from agents.search import Pattern, Piecewise, cma_search, islands, schedule_from_json

TASK = "vertex_env/GlobalOrder-v1"
SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4, control_interval=0.5,
             max_episode_steps=3)


def test_piecewise_runs_through_its_knots_and_round_trips():
    s = Piecewise([-1.0, 0.5, 2.0], horizon=11)  # 2.0 is clipped to 1
    assert [s(0), s(5), s(10)] == [-1.0, 0.5, 1.0]
    assert s(2.5) == pytest.approx(-0.25)
    assert Piecewise([0.25], 7)(6) == 0.25
    again = schedule_from_json(json.loads(json.dumps(s.to_json())))
    assert [again(n) for n in range(11)] == [s(n) for n in range(11)]
    with pytest.raises(ValueError):
        schedule_from_json({"kind": "spiral"})


def test_islands_are_passive_discs_on_a_lattice():
    env = make_env(TASK, dict(SMALL, nx=12, ny=12, regions=(12, 12)))
    spec = EnvSpec.of(env)
    env.close()
    p = islands(spec, spacing=6.0, radius=1.0)  # 2 x 2 lattice points, each on 4 regions
    assert p(0).shape == (12, 12) and set(np.unique(p(5))) == {0.0, 1.0}
    assert int(p(0).sum()) == 4 * 4
    assert np.array_equal(schedule_from_json(p.to_json())(3), p(0))
    assert isinstance(schedule_from_json(p.to_json()), Pattern)


def test_the_feedback_passivates_exactly_the_regions_near_plus_one_defects():
    from vertex_env.observables import defect_table

    env = make_env(TASK, dict(SMALL, nx=12, ny=12, warmup=20.0))
    spec = EnvSpec.of(env)
    policy = PlusCoreFeedback(spec, radius=2.5, core=1.0, background=-0.5)
    seen_plus = 0
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        table = defect_table(env.unwrapped.engine.sims[0])
        plus = table[table["charge"] == 1.0]
        seen_plus += len(plus)
        want = np.full(spec.regions, -0.5, np.float32)
        if len(plus):
            d = region_distances(spec, np.stack([plus["x"], plus["y"]], axis=1))
            want[(d <= 2.5).any(axis=0)] = 1.0
        np.testing.assert_array_equal(policy.act(obs), want)
    env.close()
    assert seen_plus > 0  # the test saw a +1 defect at least once


def test_global_order_return_is_the_change_of_the_potential():
    from vertex_env.observables import global_orders

    env = make_env(TASK, dict(SMALL, max_episode_steps=5))
    obs, info = env.reset(seed=1)
    start = global_orders(env.unwrapped.engine.sims[0])[1]
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        total += r
        done = term or trunc
    end = global_orders(env.unwrapped.engine.sims[0])[1]
    env.close()
    assert total == pytest.approx(end - start, abs=1e-12)
    assert info["global_order"] == pytest.approx(end)
    assert info["is_success"] == (end > 0.5 and info["plus_defects"] <= 1)


def test_cma_search_and_the_stored_schedule_replay(tmp_path):
    best, value, history = cma_search(TASK, SMALL, range(2), horizon=3, knots=2, popsize=3,
                                      generations=2)
    assert len(history) == 2 and value >= max(h[2] for h in history) - 1e-12
    assert len(best.actions) == 2 and np.all(np.abs(best.actions) <= 1.0)
    ref = {"open_loop": "cma", "open_loop_schedule": best.to_json(),
           "feedback": {"class": "PlusCoreFeedback", "params": {"radius": 3.0}}}
    (tmp_path / "references.json").write_text(json.dumps(ref))
    policies = reference_policies(tmp_path / "references.json")
    env = make_env(TASK, SMALL)
    ol = policies["best open-loop cma"](env)
    acts = [ol.act(None)[0, 0] for _ in range(3)]
    env.close()
    assert acts == pytest.approx([best(n) for n in range(3)])


def test_seeds_by_index_start_from_their_bank_state():
    from agents.baselines import ConstantZeta
    from agents.rollouts import run_episode

    env = make_env(TASK, SMALL)
    policy = ConstantZeta(EnvSpec.of(env))
    for seed in (3, 0, 2):
        run_episode(env, policy, seed, by_index=True)
        assert env.unwrapped.engine.start_index[0] == seed
    env.close()


def test_noise_is_a_fixed_sequence_of_patterns():
    from agents.search import Noise

    a = Noise((3, 4), mean=0.5, amplitude=1.0, every=2, seed=7)
    b = schedule_from_json(json.loads(json.dumps(a.to_json())))
    steps = [5, 0, 1, 2, 9, 4]  # any order of asking gives the same patterns
    for n in steps:
        np.testing.assert_array_equal(a(n), b(n))
    assert np.array_equal(a(0), a(1)) and not np.array_equal(a(1), a(2))
    assert a(3).min() >= -1.0 and a(3).max() <= 1.0 and (a(3) == 1.0).any()  # clipped


def test_noisy_feedback_is_reproducible_from_its_seed():
    env = make_env(TASK, SMALL)
    spec = EnvSpec.of(env)
    obs, _ = env.reset(seed=0)
    env.close()
    p = PlusCoreFeedback(spec, noise=0.5, noise_every=2)
    p.reset(3)
    first = [p.act(obs) for _ in range(4)]
    p.reset(3)
    again = [p.act(obs) for _ in range(4)]
    for x, y in zip(first, again):
        np.testing.assert_array_equal(x, y)
    assert np.array_equal(first[0], first[1]) and not np.array_equal(first[1], first[2])


def test_the_task_test_reuses_what_it_measured(tmp_path, monkeypatch):
    from agents import search, suite
    from agents.rollouts import parse_seeds

    monkeypatch.setitem(suite.SEARCH, TASK, dict(knots=2, popsize=2, generations=1))
    full = search.global_order_basis
    monkeypatch.setitem(suite.BASES, TASK, lambda spec, h: {
        k: v for k, v in full(spec, h).items() if k.startswith("uniform")})
    cls = suite.FEEDBACK_GRIDS[TASK][0]
    monkeypatch.setitem(suite.FEEDBACK_GRIDS, TASK, (cls, {"radius": (2.0, 3.0)}))
    kw = dict(SMALL, max_episode_steps=2)
    quiet = dict(progress=lambda *a: None, env_kwargs=kw)
    first = suite.run(TASK, tmp_path, parse_seeds("0-1"), parse_seeds("0-1"), **quiet)
    # mark the stored means: a candidate run again would replace its mark
    ref = json.loads((tmp_path / "references.json").read_text())
    for means in (ref["selection"]["open_loop_means"], ref["selection"]["feedback_means"]):
        for name in means:
            means[name] = -5.0
    (tmp_path / "references.json").write_text(json.dumps(ref))
    # the grid grows a parameter and the basis gains schedules: only the new ones run
    monkeypatch.setitem(suite.BASES, TASK, full)
    monkeypatch.setitem(suite.FEEDBACK_GRIDS, TASK, (cls, {"radius": (2.0, 3.0),
                                                           "noise": (0.0, 1.0)}))
    again = suite.run(TASK, tmp_path, parse_seeds("0-1"), parse_seeds("0-1"), check_bank=4,
                      reuse=True, **quiet)
    ol, fb = again["selection"]["open_loop_means"], again["selection"]["feedback_means"]
    assert all(ol[name] == -5.0 for name in first["selection"]["open_loop_means"])
    assert all(fb[key[:-1] + ', "noise": 0.0}'] == -5.0
               for key in first["selection"]["feedback_means"])
    assert any(v != -5.0 for v in ol.values()) and any(v != -5.0 for v in fb.values())
    assert again["check"]["bank_seed"] == 4
    assert again["earlier_checks"][0]["check"]["bank_seed"] == 3
    assert (tmp_path / "task_test_bank3.csv").exists() and (tmp_path / "task_test.csv").exists()
