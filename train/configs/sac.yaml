# SAC on UAVSuddenThreat-v0: Box actions only, so the continuous action type only. Supported and
# smoke-tested, not tuned (an off-policy learner costs ~1 gradient step per env step on this CPU).
# python -m train's format (keys: train/config.py); train/zoo/sac.yml holds the same numbers in rl-zoo3's.
continuous:
  n_timesteps: 200000
  n_envs: 1
  normalize: false
  policy_kwargs: {net_arch: [256, 256]}
  hyperparams:
    learning_rate: 3.0e-4
    buffer_size: 200000
    learning_starts: 5000
    batch_size: 256
    gamma: 0.99
    tau: 0.005
    train_freq: 1
    gradient_steps: 1
    ent_coef: auto
  eval: {freq: 20000, episodes: 30}
  checkpoint: {freq: 50000}
