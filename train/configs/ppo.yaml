# PPO on UAVSuddenThreat-v0 for python -m train: its own format (keys: train/config.py), one section per
# action type. Not an rl-zoo3 file; train/zoo/ppo.yml holds the continuous section in rl-zoo3's format.
# Chosen by 150-600 k-step (continuous) and 6 k-decision (candidate) pilot runs on a 2-core CPU;
# models/README.md lists the pilots and their evaluation success rates.
continuous:
  n_timesteps: 600000
  n_envs: 4
  vec_env: dummy
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  # log_std_init -1 (std 0.37 instead of 1): far fewer actions clipped at the [-1, 1] bounds early on;
  # the pilots' largest gain (0.40 vs 0.33 eval success at 150 k steps, 0.30 vs 0.10 at 100 k).
  policy_kwargs: {net_arch: {pi: [128, 128], vf: [128, 128]}, activation_fn: tanh, log_std_init: -1.0}
  hyperparams:
    n_steps: 512
    batch_size: 256
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    # clip 0.1 and a linear lr decay: the second session's pilots (models/README.md) put clip 0.1 alone
    # at 0.53 eval success at 300 k against 0.20 for clip 0.2, and both together at 0.63 at 600 k.
    learning_rate: lin_3e-4
    clip_range: 0.1
    ent_coef: 0.0
  eval: {freq: 25000, episodes: 30}
  checkpoint: {freq: 100000}

# Residual control: the continuous section's settings, the agent's action added (× scale) to the route
# follower's command (baselines.agents.wrappers.ResidualActionWrapper); reported apart from raw control.
residual:
  n_timesteps: 600000
  n_envs: 4
  vec_env: dummy
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  wrapper: {scale: 1.0}
  policy_kwargs: {net_arch: {pi: [128, 128], vf: [128, 128]}, activation_fn: tanh, log_std_init: -1.0}
  hyperparams:
    n_steps: 512
    batch_size: 256
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: lin_3e-4
    clip_range: 0.1
    ent_coef: 0.0
  eval: {freq: 25000, episodes: 30}
  checkpoint: {freq: 100000}

candidate:
  n_timesteps: 20000
  n_envs: 4
  vec_env: dummy
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  wrapper: {n_candidates: 17, observe_costs: true}
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh}
  hyperparams:
    n_steps: 128
    batch_size: 128
    n_epochs: 10
    gamma: 0.95
    gae_lambda: 0.95
    learning_rate: 1.0e-3
    ent_coef: 0.01
  eval: {freq: 2000, episodes: 30}
  checkpoint: {freq: 5000}
