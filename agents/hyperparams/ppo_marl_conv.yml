# PPO for the multi-agent route with agents.policies.WindowConvPolicy (the actor of
# RegionConvPolicy on each agent's window; not tuned: the ppo_conv.yml entry of the task).
vertex_env/Disturbance-v1: &disturbance
  n_envs: 2  # env copies: 2 x 16 agents = 32 PPO samples per environment step
  n_timesteps: !!float 1.6e6  # agent steps (1e5 environment steps)
  policy: 'agents.policies.WindowConvPolicy'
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
