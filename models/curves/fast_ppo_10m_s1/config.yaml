algo: ppo
action: continuous
seed: 1
config_file: /work/main/train/configs/ppo.yaml
n_timesteps: 10000000
n_envs: 2048
vec_env: dummy
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
env_suite: mixed
env: {}
disturbances: null
wrapper: {}
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  activation_fn: tanh
  log_std_init: -1.0
hyperparams: {n_steps: 16, batch_size: 4096, n_epochs: 2, gamma: 0.99, gae_lambda: 0.95,
  learning_rate: lin_5e-4, clip_range: 0.2, ent_coef: 0.0}
eval: {freq: 1000000, episodes: 30}
checkpoint: {freq: 5000000, keep_replay_buffers: 1}
torch_threads: 1
init_from: null
trust_pickle: false
trainer: train.fast
bank_size: 4096
fast_env: UAVSuddenThreat-core
env_kwargs: {num_static_threats: 1, num_dynamic_threats: 1, dynamic_mode: mixed}
versions: {python: 3.11.7, stable_baselines3: 2.9.2, torch: 2.13.0+cpu, gymnasium: 1.4.0,
  numpy: 2.4.6, pymunk: 7.4.0, uav_threat_env: 0.4.0, git_commit: 71317615fc6a4332a8081c4daf5f2a39e95924da,
  jax: 0.10.2}
