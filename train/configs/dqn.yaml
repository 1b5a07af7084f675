# DQN on UAVSuddenThreat-v0: Discrete actions only, so the candidate action type only.
# Observations are in [-1, 1] (cost features in [0, 1]); no VecNormalize for the off-policy learner.
candidate:
  n_timesteps: 30000
  n_envs: 1
  normalize: false
  wrapper: {n_candidates: 17, observe_costs: true}
  policy_kwargs: {net_arch: [128, 128]}
  hyperparams:
    learning_rate: 5.0e-4
    buffer_size: 30000
    learning_starts: 1000
    batch_size: 64
    gamma: 0.95
    train_freq: 4
    gradient_steps: 1
    target_update_interval: 500
    exploration_fraction: 0.3
    exploration_final_eps: 0.02
  eval: {freq: 2000, episodes: 30}
  checkpoint: {freq: 5000}
