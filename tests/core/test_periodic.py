"""vertex_env.periodic: minimum image, wrap and binning on a non-square box."""
import numpy as np
import pytest
from numba import njit

from vertex_env import periodic

BOX = np.array([7.0, 3.0])


def test_minimum_image_is_the_nearest_copy():
    rng = np.random.default_rng(0)
    d = rng.uniform(-30, 30, (500, 2))
    m = periodic.minimum_image(d, BOX)
    assert np.all(np.abs(m) <= BOX / 2 + 1e-12)
    k = (d - m) / BOX
    assert np.allclose(k, np.round(k), atol=1e-9)  # differs by whole box lengths
    # no other copy is closer: compare with the 9 nearest images by brute force
    shifts = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)]) * BOX
    best = np.min(np.hypot(*(m[:, None, :] + shifts[None]).transpose(2, 0, 1)), axis=1)
    assert np.allclose(np.hypot(m[:, 0], m[:, 1]), best)
    assert np.array_equal(periodic.minimum_image(-d, BOX), -m)  # odd: rint rounds half to even
    assert periodic.distance([0.1, 0.1], [6.9, 2.9], BOX) == pytest.approx(np.hypot(0.2, 0.2))


def test_wrap_and_offset():
    x = np.array([[-0.5, 3.5], [7.0, 0.0], [13.9, -2.9], [1.0, 1.0]])
    w = periodic.wrap(x, BOX)
    assert np.allclose(w, [[6.5, 0.5], [0.0, 0.0], [6.9, 0.1], [1.0, 1.0]])
    assert np.all((w >= 0) & (w < BOX))
    assert np.array_equal(w + periodic.image_offset(x, BOX), x)


def test_bin_index_rows_are_y_columns_are_x():
    pts = np.array([[0.1, 0.1], [6.9, 0.1], [0.1, 2.9], [3.6, 1.6], [-0.1, -0.1], [7.0, 3.0]])
    idx = periodic.bin_index(pts, BOX, (3, 7))  # 3 rows (y) of 7 columns (x): unit bins
    assert idx.tolist() == [0, 6, 14, 10, 20, 0]
    with pytest.raises(ValueError):
        periodic.bin_index(pts, BOX, (0, 2))


def test_kernels_give_the_numpy_bits():
    @njit
    def images(d, lx):
        out = np.empty_like(d)
        for i in range(d.shape[0]):
            out[i] = periodic.min_image_1d(d[i], lx)
        return out

    @njit
    def wraps(x, lx):
        out = np.empty_like(x)
        for i in range(x.shape[0]):
            out[i] = periodic.wrap_1d(x[i], lx)
        return out

    d = np.random.default_rng(1).uniform(-50, 50, 1000)
    assert np.array_equal(images(d, 7.0), periodic.minimum_image(d[:, None], BOX[:1])[:, 0])
    assert np.array_equal(wraps(d, 7.0), periodic.wrap(d[:, None], BOX[:1])[:, 0])
