sessions:
- start_timesteps: 0
  end_timesteps: 10027008
  wall_time_s: 1242.7
  first_update_with_compile_s: 109.0
  train_steps_per_s: 12598
  resumed_from: null
  eval_success_rate: 0.6666666666666666
  eval_mean_reward: 91.10276209513346
  command: /work/wt/jaxppo/train/fast.py --out /tmp/jaxppo_runs/fast_ppo_10m --timesteps
    10000000 --set n_envs=2048 --set hyperparams.n_steps=16 --set hyperparams.batch_size=4096
    --set hyperparams.n_epochs=2 --set policy_kwargs.net_arch=[64, 64] --set hyperparams.learning_rate=lin_5e-4
    --set hyperparams.clip_range=0.2 --set eval.freq=1000000 --set eval.episodes=30
    --set checkpoint.freq=5000000 --bank-size 4096
