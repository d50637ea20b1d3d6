# SAC hyperparameters per task (rl-baselines3-zoo format; see ppo.yml for the keys).
# Not tuned.

# the ids without an entry: what train.py used before the YAML files
default:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: false
  batch_size: 256
  learning_starts: 500
  buffer_size: 100000
  policy_kwargs: "dict(net_arch=[64, 64])"

vertex_env/Nematic-v1:
  n_envs: 4
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 500
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_kwargs:
    flat: true

vertex_env/DefectPlacement-v1:
  n_envs: 4
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  train_freq: 4
  gradient_steps: 4
  use_sde: true
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[128, 128])"
  env_kwargs:
    flat: true
