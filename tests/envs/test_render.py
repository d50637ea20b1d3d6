"""rgb_array frames: shape, speed, content; human mode without a display."""

import numpy as np
import pytest
from conftest import make

from vertex_env.envs.render import fill_polygons


def test_rgb_array_frame(env_id):
    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    shape = env.action_space.shape
    env.step(np.linspace(-1.0, 1.0, int(np.prod(shape))).reshape(shape).astype(np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] % 2 == 0 and frame.shape[1] == 240  # 30 px per column, min 240
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3


def test_rgb_array_frames_are_images_that_change():
    """Render speed is measured by examples/benchmark_envs.py, not by a timed test."""
    env = make(nx=16, ny=16, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(3):
        env.step(env.action_space.sample())
    later = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape == later.shape and not np.array_equal(first, later)


def test_cells_tile_the_frame():
    """Almost every pixel belongs to exactly one cell (the rest are outline pixels)."""
    env = make(nx=8, ny=8, render_mode="rgb_array", render_width=400)
    env.reset(seed=0)
    u = env.unwrapped
    u.render()
    r = u._renderer
    from vertex_env.envs.render import periodic_copies

    verts, _, _ = r._cell_polygons(u.sim)
    idx, polys = periodic_copies(verts, r.box)
    label = fill_polygons(r._to_pixels(polys), idx, *r.size)
    assert np.mean(label > 0) > 0.99
    assert set(np.unique(label[label > 0]) - 1) == set(range(64))


def test_fill_polygons_square():
    sq = np.array([[[2.0, 2.0], [6.0, 2.0], [6.0, 5.0], [2.0, 5.0]]])
    lab = fill_polygons(sq, np.array([0]), 8, 8)
    assert lab.sum() == 12 and np.all(lab[2:5, 2:6] == 1)


def test_human_mode_without_display_warns_once():
    env = make(render_mode="human")
    with pytest.warns(RuntimeWarning, match="interactive matplotlib backend"):
        env.reset(seed=0)
    assert env.render() is None
    env.step(env.action_space.sample())
    env.close()
