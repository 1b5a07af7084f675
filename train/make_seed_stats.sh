#!/bin/sh
# models/seeds.csv, docs/seed_stats.md and docs/learning_curve_seeds.png from the benchmark runs of the
# session 3 models (runs/bench/NAME/episodes.csv, NAME the model file's stem, one benchmark per model)
# and their training runs runs/ppo_*_sS
# (runs/ is not committed: retrain and benchmark with the commands in models/README.md first).
set -e
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
M=""
for spec in "models/ppo_continuous.zip=ppo-continuous:0" "models/seeds/ppo_continuous_s1.zip=ppo-continuous:1" "models/seeds/ppo_continuous_s2.zip=ppo-continuous:2" \
            "models/ppo_lidar.zip=ppo-lidar-v1obs:0" "models/seeds/ppo_lidar_s1.zip=ppo-lidar-v1obs:1" "models/seeds/ppo_lidar_s2.zip=ppo-lidar-v1obs:2" \
            "models/ppo_candidate_choice.zip=ppo-candidate-choice:0" "models/seeds/ppo_candidate_choice_s1.zip=ppo-candidate-choice:1" "models/seeds/ppo_candidate_choice_s2.zip=ppo-candidate-choice:2" \
            "models/ppo_candidate.zip=ppo-candidate:0"; do
  M="$M --model sb3:$spec"
done
E=""
for d in ppo_continuous ppo_continuous_s1 ppo_continuous_s2 ppo_lidar ppo_lidar_s1 ppo_lidar_s2 ppo_candidate_choice ppo_candidate_choice_s1 ppo_candidate_choice_s2 ppo_candidate; do
  [ -f runs/bench/$d/episodes.csv ] && E="$E runs/bench/$d/episodes.csv"
done
$PY -m train.seed_stats seeds --episodes $E $M --out models/seeds.csv
$PY -m train.seed_stats table --seeds models/seeds.csv --out docs/seed_stats.md > /dev/null
$PY -m train.learning_curve \
  --group "PPO raw control, ppo.yaml (seeds 1, 2; seed 0's log not kept)=runs/ppo_continuous_s1/eval/evaluations.npz,runs/ppo_continuous_s2/eval/evaluations.npz" \
  --group "PPO raw control + 32-ray scan + closest approach (v1 obs), seeds 0-2=runs/ppo_lidar_s0/eval/evaluations.npz,runs/ppo_lidar_s1/eval/evaluations.npz,runs/ppo_lidar_s2/eval/evaluations.npz" \
  --group "PPO candidate choice + observe_choice, seeds 0-2=runs/ppo_candidate_choice_s0/eval/evaluations.npz,runs/ppo_candidate_choice_s1/eval/evaluations.npz,runs/ppo_candidate_choice_s2/eval/evaluations.npz" \
  --xlabel "env steps" --xlabel "env steps" --xlabel "decisions" --baseline paper --out docs/learning_curve_seeds.png
