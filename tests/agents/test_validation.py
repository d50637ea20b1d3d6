"""``agents.training.HarnessValidation``: the best validation is kept, the start model among
the candidates unless ``start_candidate=False`` (its score may be an earlier selection's
maximum, so it would win by regression to the mean alone)."""
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents import (  # noqa: E402
    loading,
    rollouts,
    training,  # noqa: E402
)


class _Model:
    def __init__(self):
        self.saved = []
        self.num_timesteps = 0

    def get_vec_normalize_env(self):
        return None

    def save(self, path):
        self.saved.append(self.num_timesteps)


@pytest.mark.parametrize("start_candidate, kept", [(True, [0]), (False, [10, 30])])
def test_the_start_is_a_candidate_only_when_asked(tmp_path, monkeypatch, start_candidate, kept):
    scores = iter([5.0, 4.0, 3.0, 4.5])  # the start scores best
    monkeypatch.setattr(loading, "sb3_policy", lambda *a, **k: None)
    monkeypatch.setattr(rollouts, "evaluate", lambda *a, **k: SimpleNamespace(
        episodes=[{"return": next(scores), "steps": 50}]))
    cb = training.HarnessValidation("vertex_env/TwoDisturbances-v1", {}, [2000], 1, tmp_path,
                                    start_candidate=start_candidate)
    model = _Model()
    cb.model = model
    for t in (0, 10, 20, 30):
        model.num_timesteps = cb.num_timesteps = t
        cb._validate()
    assert model.saved == kept  # saved at each new best
    record = np.load(tmp_path / "evaluations.npz")
    assert record["timesteps"].tolist() == [0, 10, 20, 30]  # every validation recorded
