algo: ppo
action: continuous
seed: 1
config_file: /work/main/train/configs/ppo.yaml
n_timesteps: 800000
n_envs: 4
vec_env: dummy
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
env_suite: [mixed, static, dynamic, multi]
env: {lidar_rays: 32, approach_threats: 3}
wrapper: {}
policy: MlpPolicy
policy_kwargs:
  net_arch:
    pi: [256, 256]
    vf: [64]
  activation_fn: tanh
  log_std_init: -1.6
hyperparams: {n_steps: 512, batch_size: 256, n_epochs: 10, gamma: 0.99, gae_lambda: 0.95,
  learning_rate: lin_1e-4, clip_range: 0.1, ent_coef: 0.0}
eval: {freq: 50000, episodes: 30}
checkpoint: {freq: 200000, keep_replay_buffers: 1}
torch_threads: 1
init_from: models/seeds/dagger_paper_multi_s1.zip
env_kwargs: {num_static_threats: 1, num_dynamic_threats: 1, dynamic_mode: mixed, lidar_rays: 32,
  approach_threats: 3}
versions: {python: 3.11.7, stable_baselines3: 2.9.2, torch: 2.13.0+cpu, gymnasium: 1.4.0,
  numpy: 2.4.6, pymunk: 7.4.0, uav_threat_env: 0.1.0, git_commit: bd7437ad279f575f7f1bb5e9deb562ce71672a1e+dirty}
