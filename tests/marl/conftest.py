"""Banks of start states made by these tests go to a fresh folder."""
import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _bank_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("banks")
    old = os.environ.get("VERTEX_ENV_BANK_DIR")
    os.environ["VERTEX_ENV_BANK_DIR"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("VERTEX_ENV_BANK_DIR", None)
    else:
        os.environ["VERTEX_ENV_BANK_DIR"] = old
