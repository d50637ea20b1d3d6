"""Banks of start states: reproducible from their seed, the same from disk as made fresh, and a
reset that copies a state in place gives what a copy gives."""
import numpy as np
import pytest

import vertex_env as ve
from vertex_env.envs.bank import StartBank, bank_key, bank_root, state_seeds

SCENE = ve.Scene(nx=8, ny=8, dt=0.05)


def _same_state(a, b):
    for x, y in zip(a.tissue, b.tissue):
        np.testing.assert_array_equal(x, y)
    assert a.t1_count == b.t1_count and a.scene == b.scene


def test_bank_is_reproducible_from_its_seed(_bank_dir):
    first = StartBank.get(SCENE, 5.0, 3, bank_seed=11, cache=False)
    again = StartBank.get(SCENE, 5.0, 3, bank_seed=11, cache=False)
    for a, b in zip(first.states, again.states):
        _same_state(a, b)
        assert a.t == pytest.approx(5.0) and a.t1_count >= 0
    # state i is the lattice of seed state_seeds(...)[i] run for the warm-up, nothing else
    alone = ve.Simulation(SCENE.replace(seed=int(state_seeds(11, 3)[1])))
    alone.run(5.0)
    _same_state(first.state(1), alone)
    other = StartBank.get(SCENE, 5.0, 3, bank_seed=12, cache=False)
    assert not np.array_equal(other.state(0).tissue.pos, first.state(0).tissue.pos)
    assert list(state_seeds(11, 5)[:3]) == list(first.seeds)  # a larger bank extends it


def test_bank_from_disk_equals_the_bank_made(_bank_dir):
    made = StartBank.get(SCENE, 2.0, 2, bank_seed=3, cache=False)
    cached = StartBank.get(SCENE, 2.0, 2, bank_seed=3)      # made and saved
    folder = bank_root() / bank_key(SCENE, 2.0, 2, 3)
    assert (folder / "bank.json").exists() and (folder / "state_0001.npz").exists()
    from vertex_env.envs import bank as bank_module

    bank_module._BANKS.clear()  # forget the process copy: read it back from disk
    loaded = StartBank.get(SCENE, 2.0, 2, bank_seed=3)
    assert loaded is not cached
    for i in range(2):
        _same_state(made.state(i), loaded.state(i))


def test_restore_in_place_equals_a_copy():
    src = ve.Simulation(ve.Scene(nx=8, ny=8, dt=0.05, seed=0))  # the paper's scene
    src.run(20.0)
    dst = ve.Simulation(ve.Scene(nx=8, ny=8, dt=0.05, seed=5))
    dst.run(3.0)
    arrays = [id(a) for a in dst.tissue]
    copy = src.copy()
    dst.restore(src)
    assert [id(a) for a in dst.tissue] == arrays  # in place: a batch holding it stays valid
    _same_state(dst, copy)
    for s in (dst, copy):
        s.step(300)
    _same_state(dst, copy)
    assert dst.t1_count == len(dst.t1_events) > 0
    with pytest.raises(ValueError, match="same tissue size"):
        dst.restore(ve.Simulation(ve.Scene(nx=10, ny=10)))


def test_bank_replaces_a_state_whose_warm_up_fails(monkeypatch):
    """A lattice that folds during the warm-up is replaced by the next spare seed (the default
    16 x 16 bank of the paper's scene has one such state under crossings='raise')."""
    import vertex_env.batch as batch_mod
    from vertex_env import Scene
    from vertex_env.envs.bank import make_states, state_seeds
    from vertex_env.simulation import NumericalInstabilityError

    real = batch_mod.SimulationBatch
    calls = []

    class FailsOnce(real):
        def step(self, n):
            status = super().step(n)
            if not calls:  # the first call: replica 1 "fails"
                self.errors[1] = NumericalInstabilityError("fold", time=0.1, step=2,
                                                           reason="crossing")
            calls.append(len(self.sims) if hasattr(self, "sims") else None)
            return status

    monkeypatch.setattr(batch_mod, "SimulationBatch", FailsOnce)
    scene = Scene(nx=6, ny=6, dt=0.05)
    with pytest.warns(RuntimeWarning, match="replaced"):
        sims = make_states(scene, 0.5, 3, bank_seed=7)
    seeds = state_seeds(7, 3)
    got = [s.scene.seed for s in sims]
    assert got[0] == seeds[0] and got[2] == seeds[2] and got[1] != seeds[1]
    assert len(calls) == 2 and all(s.t == pytest.approx(0.5) for s in sims)


def _default_banks():
    """(id, scene, warm-up, size, bank seed) of every distinct default bank of the registry."""
    import importlib

    from vertex_env.envs.config import build_scene
    from vertex_env.registry import ENV_IDS

    seen, out = set(), []
    for env_id, (entry, kwargs, *_rest) in ENV_IDS.items():
        module, name = entry.split(":")
        cfg = getattr(importlib.import_module(module), name).default_config()
        cfg.update(kwargs)
        scene = build_scene(cfg)
        key = (scene, cfg["warmup"], cfg["bank_size"], cfg["bank_seed"])
        if key not in seen:
            seen.add(key)
            out.append((env_id, *key))
    return out


@pytest.mark.parametrize("bank", _default_banks(), ids=lambda b: b[0])
def test_every_default_bank_warms_up_without_a_replacement(bank):
    """With the crossing repair every warm-up of every registered id's default start bank
    succeeds: no start state is replaced, so no bank selects its states (under 'raise', 9 of
    the 64 warm-ups of the 24x24 bank failed and were replaced)."""
    import warnings

    from vertex_env.envs.bank import make_states

    _, scene, warmup, size, bank_seed = bank
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a replacement is reported so
        sims = make_states(scene, warmup, size, bank_seed)
    assert [s.scene.seed for s in sims] == [int(x) for x in state_seeds(bank_seed, size)]
    assert all(s.t == pytest.approx(warmup) for s in sims)
