"""An optional route beyond one machine: Ray RLlib's PPO on the vertex_env tasks, with several
env runners (processes, on this machine or on every node of a Ray cluster).

    pip install -e ".[rllib]"                # Ray RLlib: not a dependency otherwise
    python -m agents.rllib --env vertex_env/Nematic-v1 --iterations 20 --env-runners 2
    python -m agents.rllib --env vertex_env/Nematic-v1 --marl ...    # one agent per region,
                                                                     # one shared policy
    python -m agents.rllib ... --address auto                        # an existing Ray cluster

On a cluster: start Ray on the head node (``ray start --head``) and on each worker
(``ray start --address HEAD:6379``), with vertex_env installed on every node (the same version:
the envs are built where the env runners run), then run the command on the head with
``--address auto`` (or set ``RAY_ADDRESS``); ``--env-runners`` may then exceed the cores of one
machine. Each env runner builds its own envs, so the banks of start states are made (or read
from each node's cache) once per node.

``register()`` registers every task id with Ray's env registry under its Gymnasium id (single
agent, flat observations, the action flattened to one vector) and under ``<id>/marl`` (the
PettingZoo parallel env through RLlib's ``ParallelPettingZooEnv``). ``ppo_config(...)`` is the
``PPOConfig`` this module trains with.
"""
from __future__ import annotations

import argparse
import json

MARL_SUFFIX = "/marl"


def _single(env_id, env_config):
    import gymnasium as gym
    import numpy as np

    import vertex_env.envs  # noqa: F401  (registers the ids in the env runner's process)

    class FlatAction(gym.ActionWrapper):
        """The regions' (rows, cols) action as one vector (RLlib's distributions are 1-D)."""

        def __init__(self, env):
            super().__init__(env)
            self._shape = env.action_space.shape
            n = int(np.prod(self._shape))
            self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)

        def action(self, action):
            return np.asarray(action, np.float32).reshape(self._shape)

    return FlatAction(gym.make(env_id, **{"flat": True, **dict(env_config or {})}))


def _multi(env_id, env_config):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from vertex_env.envs import factory

    return ParallelPettingZooEnv(factory.make(env_id, "marl", **dict(env_config or {})))


def register(ids=None) -> list:
    """Register the task ids (default: every id) with Ray's env registry; returns the names."""
    from ray.tune.registry import register_env

    from vertex_env.envs import ENV_IDS

    names = []
    for env_id in (ids or list(ENV_IDS)):
        register_env(env_id, lambda cfg, _id=env_id: _single(_id, cfg))
        register_env(env_id + MARL_SUFFIX, lambda cfg, _id=env_id: _multi(_id, cfg))
        names += [env_id, env_id + MARL_SUFFIX]
    return names


def ppo_config(env_id, env_config=None, marl=False, env_runners=2, train_batch=512,
               minibatch=128, epochs=4, seed=0):
    """RLlib's ``PPOConfig`` for a task: ``env_runners`` env runner processes, one env each;
    with ``marl`` one policy shared by every region agent."""
    from ray.rllib.algorithms.ppo import PPOConfig

    config = (PPOConfig()
              .environment(env_id + (MARL_SUFFIX if marl else ""), env_config=env_config or {})
              .env_runners(num_env_runners=int(env_runners), num_envs_per_env_runner=1)
              .training(train_batch_size_per_learner=int(train_batch),
                        minibatch_size=int(minibatch), num_epochs=int(epochs))
              .debugging(seed=int(seed)))
    if marl:
        config = config.multi_agent(policies={"shared"},
                                    policy_mapping_fn=lambda agent_id, *a, **k: "shared")
    return config


def train(env_id, iterations=1, env_config=None, marl=False, env_runners=2, address=None,
          **config_kwargs) -> list:
    """``iterations`` PPO iterations; returns the result of each (RLlib's dicts)."""
    import ray

    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)
    register([env_id])
    algo = ppo_config(env_id, env_config, marl, env_runners, **config_kwargs).build_algo()
    try:
        return [algo.train() for _ in range(int(iterations))]
    finally:
        algo.stop()


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m agents.rllib", description=__doc__.split("\n")[0])
    p.add_argument("--env", default="vertex_env/Nematic-v1")
    p.add_argument("--marl", action="store_true", help="one agent per region, a shared policy")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--env-runners", type=int, default=2)
    p.add_argument("--train-batch", type=int, default=512)
    p.add_argument("--minibatch", type=int, default=128)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of env options")
    p.add_argument("--address", default=None, help="a Ray cluster ('auto' or HOST:PORT)")
    a = p.parse_args(argv)
    results = train(a.env, a.iterations, json.loads(a.env_kwargs), a.marl, a.env_runners,
                    a.address, train_batch=a.train_batch, minibatch=a.minibatch,
                    epochs=a.epochs, seed=a.seed)
    for k, r in enumerate(results):
        runners = r.get("env_runners", {})
        steps = r.get("num_env_steps_sampled_lifetime",
                      runners.get("num_env_steps_sampled_lifetime"))
        print(f"iteration {k + 1}: episode return mean "
              f"{runners.get('episode_return_mean', float('nan')):.3f}, env steps {steps}")
    return results


if __name__ == "__main__":
    main()
