# PPO with agents.policies.RegionConvPolicy on Disturbance-v1 (not tuned: the ppo.yml entry of
# the task with the convolutional policy; see docs/control.md for why).
vertex_env/Disturbance-v1: &disturbance
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: 'agents.policies.RegionConvPolicy'
  normalize: true
  n_steps: 64
  batch_size: 512
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-0.5)"
  env_kwargs:
    flat: true

# The two-patch task: the same entry.
vertex_env/TwoDisturbances-v1: *disturbance
