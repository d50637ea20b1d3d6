"""The optional Ray RLlib route: PPO with two env runners on a local Ray instance, single- and
multi-agent, for a tiny task (skipped when ray[rllib] is not installed)."""
import math
import os

import pytest

pytest.importorskip("ray.rllib")

TINY = {"nx": 8, "ny": 8, "warmup": 5.0, "bank_size": 4, "control_interval": 0.5}


@pytest.fixture(scope="module")
def local_ray(tmp_path_factory):
    import ray

    os.environ["VERTEX_ENV_BANK_DIR"] = str(tmp_path_factory.mktemp("banks"))
    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"VERTEX_ENV_BANK_DIR": os.environ["VERTEX_ENV_BANK_DIR"],
                                       "PYTHONPATH": os.environ.get("PYTHONPATH", "")}})
    yield
    ray.shutdown()


@pytest.mark.parametrize("marl", [False, True])
def test_ppo_with_two_env_runners(local_ray, marl):
    from agents import rllib

    env_config = {**TINY, "max_episode_steps": 4}
    results = rllib.train("vertex_env/Nematic-v1", iterations=1, env_config=env_config,
                          marl=marl, env_runners=2, train_batch=64, minibatch=32, epochs=1)
    from ray.rllib.utils import metrics as M

    (result,) = results
    assert result["training_iteration"] == 1
    runners = result[M.ENV_RUNNER_RESULTS]
    assert runners[M.NUM_ENV_STEPS_SAMPLED_LIFETIME] >= 64
    # episodes ended (the horizon of 4 steps truncates them) and their returns are numbers
    assert runners[M.NUM_EPISODES] > 0
    assert 0 < runners[M.EPISODE_LEN_MEAN] <= env_config["max_episode_steps"]
    low, mean, high = (runners[k] for k in (M.EPISODE_RETURN_MIN, M.EPISODE_RETURN_MEAN,
                                             M.EPISODE_RETURN_MAX))
    assert all(math.isfinite(x) for x in (low, mean, high)) and low <= mean <= high
    # the learner updated its module (the shared policy with marl) on a finite loss
    losses = [m["total_loss"] for m in result[M.LEARNER_RESULTS].values()
              if isinstance(m, dict) and "total_loss" in m]
    assert losses and all(math.isfinite(float(x)) for x in losses)
