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
