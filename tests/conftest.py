"""Fixtures shared by the whole suite. Helpers live in ``helpers.py`` next to this file."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

import helpers  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _bank_dir(tmp_path_factory):
    """Start banks made by the tests go to a fresh folder (the real cache is left alone)."""
    folder = tmp_path_factory.mktemp("banks")
    old = os.environ.get("VERTEX_ENV_BANK_DIR")
    os.environ["VERTEX_ENV_BANK_DIR"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("VERTEX_ENV_BANK_DIR", None)
    else:
        os.environ["VERTEX_ENV_BANK_DIR"] = old


@pytest.fixture(scope="session")
def _t1_tissue_with_holds():
    return helpers.active_tissue_after_t1s(8, 8, seed=0, min_t1=30, want_holds=True)


@pytest.fixture(scope="session")
def _t1_tissue_without_holds():
    return helpers.active_tissue_after_t1s(8, 8, seed=1, min_t1=30, want_holds=False)


@pytest.fixture
def t1_tissue_with_holds(_t1_tissue_with_holds):
    """8 x 8 tissue at p0 = 3.6, zeta = -0.3 after >= 30 T1s, a four-fold vertex held now."""
    return _t1_tissue_with_holds.copy()


@pytest.fixture
def t1_tissue_without_holds(_t1_tissue_without_holds):
    """8 x 8 tissue at p0 = 3.6, zeta = -0.3 after >= 30 T1s, no four-fold vertex now, every
    cell a simple polygon (``from_cells`` accepts it)."""
    return _t1_tissue_without_holds.copy()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_report_header(config):
    import vertex_env

    return f"vertex_env under test: {os.path.dirname(vertex_env.__file__)}"
