"""The optional Ray RLlib route: PPO with two env runners on a local Ray instance, single- and
multi-agent, for a tiny task (skipped when ray[rllib] is not installed)."""
import json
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
    runners = results[0]["env_runners"]
    assert runners["num_env_steps_sampled_lifetime"] >= 64
    assert "episode_return_mean" in runners  # episodes ended (the horizon truncates them)
    json.dumps(str(results[0]))
