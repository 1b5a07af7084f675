# A2C on UAVSuddenThreat-v0 (one section per action type). Supported and smoke-tested, not tuned.
continuous:
  n_timesteps: 600000
  n_envs: 4
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {net_arch: [64, 64]}
  hyperparams: {n_steps: 16, gamma: 0.99, gae_lambda: 0.95, learning_rate: 7.0e-4, ent_coef: 0.0,
                use_rms_prop: true}
  eval: {freq: 25000, episodes: 30}
  checkpoint: {freq: 100000}

candidate:
  n_timesteps: 30000
  n_envs: 4
  normalize: {norm_obs: true, norm_reward: true}
  wrapper: {n_candidates: 17, observe_costs: true}
  policy_kwargs: {net_arch: [64, 64]}
  hyperparams: {n_steps: 8, gamma: 0.95, learning_rate: 7.0e-4, ent_coef: 0.01}
  eval: {freq: 2000, episodes: 30}
  checkpoint: {freq: 5000}
