algo: ppo
action: candidate
seed: 2
config_file: /work/main/train/configs/ppo.yaml
n_timesteps: 20000
n_envs: 4
vec_env: dummy
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
env_suite: mixed
env: {}
wrapper: {n_candidates: 17, observe_costs: true, observe_choice: true, pilot: paper-multi}
policy: MlpPolicy
policy_kwargs:
  net_arch: [128, 128]
  activation_fn: tanh
hyperparams: {n_steps: 128, batch_size: 128, n_epochs: 10, gamma: 0.95, gae_lambda: 0.95,
  learning_rate: 0.001, ent_coef: 0.01}
eval: {freq: 2000, episodes: 30}
checkpoint: {freq: 5000, keep_replay_buffers: 1}
torch_threads: 1
env_kwargs: {num_static_threats: 1, num_dynamic_threats: 1, dynamic_mode: mixed}
versions: {python: 3.11.7, stable_baselines3: 2.9.2, torch: 2.13.0+cpu, gymnasium: 1.4.0,
  numpy: 2.4.6, pymunk: 7.4.0, uav_threat_env: 0.1.0, git_commit: d93c126e76ecf400663c36be00971a05eebf357f}
