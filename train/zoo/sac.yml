# rl-zoo3 hyperparameters of SAC on UAVSuddenThreat-v0 (continuous Box(-1, 1, (2,)) actions):
#   python -m rl_zoo3.train --algo sac --env UAVSuddenThreat-v0 --gym-packages uav_threat_env \
#       --conf-file train/zoo/sac.yml --num-threads 1
# The numbers are the `continuous:` section of train/configs/sac.yaml (supported and smoke-tested, not
# tuned), written in rl-zoo3's format; env_kwargs are the overrides of the `mixed` suite
# (baselines/bench/suites.py), python -m train's default training env (env_suite: mixed). No normalisation, as
# there. Not expressible here: python -m train's training seeds (from baselines.bench.suites.TRAIN_SEEDS) and its
# evaluation and checkpoint schedules, which rl-zoo3 takes on the command line (--eval-freq 20000
# --eval-episodes 30 --save-freq 50000).
UAVSuddenThreat-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  n_envs: 1
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    num_static_threats: 1
    num_dynamic_threats: 1
    dynamic_mode: mixed
