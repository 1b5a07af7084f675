sessions:
- start_timesteps: 0
  end_timesteps: 10027008
  wall_time_s: 149.6
  first_update_with_compile_s: 11.9
  train_steps_per_s: 109220
  resumed_from: null
  eval_success_rate: 0.8333333333333334
  eval_mean_reward: 115.26067606608073
  command: /work/main/train/fast.py --out /work/runs/fast_ppo_10m_s1 --seed 1 --timesteps
    10000000 --set n_envs=2048 --set hyperparams.n_steps=16 --set hyperparams.batch_size=4096
    --set hyperparams.n_epochs=2 --set policy_kwargs.net_arch=[64, 64] --set hyperparams.learning_rate=lin_5e-4
    --set hyperparams.clip_range=0.2 --set eval.freq=1000000 --set eval.episodes=30
    --set checkpoint.freq=5000000 --bank-size 4096 --bank-cache /work/runs/fastbank_s1
