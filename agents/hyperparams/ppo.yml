# PPO hyperparameters per task, in the format of rl-baselines3-zoo's hyperparams/*.yml: one
# entry per Gymnasium id (``default`` for the others); ``n_envs`` env copies (the
# replicas of one native vector env), ``n_timesteps``, ``policy``, ``normalize`` (VecNormalize:
# true, or "dict(norm_obs=True, norm_reward=False)"), ``env_kwargs`` (options of the env) and
# every other key a keyword argument of the SB3 class (``policy_kwargs`` and schedules such as
# ``lin_3e-4`` as in the zoo). ``train.py --hyperparams '{...}'`` overrides single keys.
# Not tuned: starting points that train in minutes on two cores (see docs/training.md).

# the ids without an entry: what train.py used before the YAML files
default:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: false
  n_steps: 256
  batch_size: 64
  policy_kwargs: "dict(net_arch=[64, 64])"

vertex_env/Nematic-v1:
  n_envs: 16
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[64, 64])"
  env_kwargs:
    flat: true

vertex_env/NematicDirected-v1:
  n_envs: 16
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[64, 64])"
  env_kwargs:
    flat: true

vertex_env/DefectPlacement-v1:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[128, 128])"
  env_kwargs:
    flat: true

# Not tuned: the Nematic-v1 entry made lighter (the PPO update, not the env, was 75% of the
# time at n_epochs 10 with gSDE: 92 against 355 env steps/s of the vector env alone).
vertex_env/Disturbance-v1: &disturbance
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 512
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-0.5, net_arch=[64, 64])"
  env_kwargs:
    flat: true

vertex_env/TwoDisturbances-v1: *disturbance  # the two-patch task: the same entry

# The same task with a policy that has the tissue's symmetry (agents/policies.py): periodic
# convolutions over the grids, one shared rule per region for the actor. Use with
# --hyperparams-file agents/hyperparams/ppo_conv.yml (the id's entry there).
