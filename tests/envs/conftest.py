"""Small, fast env set-ups shared by the env tests (8 x 8 tissues, short episodes)."""
import gymnasium as gym
import numpy as np
import pytest

from vertex_env.envs import ENV_IDS

IDS = tuple(ENV_IDS)  # every registered id
# 8 x 8 tissues in 4 x 4 regions (GlobalOrder-v1 has 12 x 12 by default), a 4-state bank
# warmed up for 5 time units, half-unit control steps
SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4, control_interval=0.5)


def make(env_id="vertex_env/Nematic-v1", **kw):
    return gym.make(env_id, **{**SMALL, **kw})


@pytest.fixture(params=IDS)
def env_id(request):
    return request.param


def same(a, b, path=""):
    """Equal bit for bit, with the same types and dtypes, recursively (tuples, dicts, arrays)."""
    if isinstance(a, (tuple, list)):
        assert isinstance(b, (tuple, list)) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{k}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), (path, set(a) ^ set(b))
        for k in a:
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, \
            (path, a.dtype, b.dtype, a.shape, b.shape)
        if a.dtype == object:
            for k, (x, y) in enumerate(zip(a, b)):
                same(x, y, f"{path}[{k}]")
        else:
            np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert type(a) is type(b), (path, type(a), type(b))
        assert a == b or (a != a and b != b), (path, a, b)
