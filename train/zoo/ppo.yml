# rl-zoo3 hyperparameters of PPO on UAVSuddenThreat-v0 (continuous Box(-1, 1, (2,)) actions):
#   python -m rl_zoo3.train --algo ppo --env UAVSuddenThreat-v0 --gym-packages uav_threat_env \
#       --conf-file train/zoo/ppo.yml --num-threads 1
# The numbers are the `continuous:` section of train/configs/ppo.yaml (python -m train's tuned PPO; the
# reasons for each are given there), written in rl-zoo3's format; env_kwargs are the overrides of the
# `mixed` suite (baselines/bench/suites.py), python -m train's default training env (env_suite: mixed).
# Not expressible here: python -m train's training seeds (TrainSeeds draws each episode's seed from
# baselines.bench.suites.TRAIN_SEEDS; rl-zoo3 seeds env i with --seed + i once), and its evaluation and checkpoint
# schedules, which rl-zoo3 takes on the command line (--eval-freq 25000 --eval-episodes 30
# --save-freq 100000).
UAVSuddenThreat-v0:
  n_timesteps: !!float 6e5
  policy: 'MlpPolicy'
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.1
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.Tanh, log_std_init=-1.0)"
  env_kwargs:
    num_static_threats: 1
    num_dynamic_threats: 1
    dynamic_mode: mixed
