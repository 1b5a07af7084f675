# TD3 on UAVSuddenThreat-v0: Box actions only, so the continuous action type only. Supported and
# smoke-tested, not tuned.
continuous:
  n_timesteps: 200000
  n_envs: 1
  normalize: false
  policy_kwargs: {net_arch: [256, 256]}
  hyperparams:
    learning_rate: 1.0e-3
    buffer_size: 200000
    learning_starts: 5000
    batch_size: 256
    gamma: 0.99
    train_freq: 1
    gradient_steps: 1
    action_noise: normal_0.1
  eval: {freq: 20000, episodes: 30}
  checkpoint: {freq: 50000}
