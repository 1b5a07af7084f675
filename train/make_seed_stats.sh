#!/bin/sh
# models/seeds.csv, docs/seed_stats.md and the seed-spread learning curves from the benchmark runs of the
# shipped models (runs/bench/NAME/episodes.csv, NAME the model file's stem, one benchmark per model on every
# default suite) and the training runs' evaluation logs kept under models/curves/RUN/.
# (runs/ is not committed: benchmark with the commands in models/README.md first.)
set -e
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
M=""
E=""
for spec in ppo_continuous=ppo-continuous:0 seeds/ppo_continuous_s1=ppo-continuous:1 seeds/ppo_continuous_s2=ppo-continuous:2 \
            ppo_lidar=ppo-lidar-v1obs:0 seeds/ppo_lidar_s1=ppo-lidar-v1obs:1 seeds/ppo_lidar_s2=ppo-lidar-v1obs:2 \
            ppo_lidar_mix=ppo-lidar-mix:0 seeds/ppo_lidar_mix_s1=ppo-lidar-mix:1 seeds/ppo_lidar_mix_s2=ppo-lidar-mix:2 \
            ppo_candidate_choice=ppo-candidate-choice:0 seeds/ppo_candidate_choice_s1=ppo-candidate-choice:1 \
            seeds/ppo_candidate_choice_s2=ppo-candidate-choice:2 \
            ppo_candidate_multi=ppo-candidate-multi:0 seeds/ppo_candidate_multi_s1=ppo-candidate-multi:1 \
            seeds/ppo_candidate_multi_s2=ppo-candidate-multi:2 \
            dagger_paper_multi=dagger-paper-multi:0 seeds/dagger_paper_multi_s1=dagger-paper-multi:1 \
            seeds/dagger_paper_multi_s2=dagger-paper-multi:2 \
            ppo_dagger_finetune=ppo-dagger-finetune:0 seeds/ppo_dagger_finetune_s1=ppo-dagger-finetune:1 \
            seeds/ppo_dagger_finetune_s2=ppo-dagger-finetune:2 \
            ppo_candidate=ppo-candidate:0; do
  file=${spec%%=*}
  M="$M --model sb3:models/$file.zip=${spec#*=}"
  E="$E runs/bench/$(basename "$file")/episodes.csv"
done
$PY -m train.seed_stats seeds --episodes $E $M --out models/seeds.csv
$PY -m train.seed_stats table --seeds models/seeds.csv --out docs/seed_stats.md > /dev/null
C=models/curves
# session 3's runs (ppo-continuous, ppo-lidar-v1obs, ppo-candidate-choice) are drawn in docs/learning_curve_seeds.png;
# their logs were not kept
$PY -m train.learning_curve \
  --group "PPO raw control, v1 obs, suite mix, 2.5 M steps, seeds 0-2=$C/ppo_lidar_mix_s0/eval/evaluations.npz,$C/ppo_lidar_mix_s1/eval/evaluations.npz,$C/ppo_lidar_mix_s2/eval/evaluations.npz" \
  --group "PPO candidate choice over paper-multi's clusters, seeds 0-2=$C/ppo_candidate_multi_s0/eval/evaluations.npz,$C/ppo_candidate_multi_s1/eval/evaluations.npz,$C/ppo_candidate_multi_s2/eval/evaluations.npz" \
  --group "DAgger from paper-multi (raw control), seeds 0-2=$C/dagger_paper_multi_s0/eval/evaluations.npz,$C/dagger_paper_multi_s1/eval/evaluations.npz,$C/dagger_paper_multi_s2/eval/evaluations.npz" \
  --group "PPO fine-tuning of the DAgger policy (raw control), seeds 0-2=$C/ppo_dagger_finetune_s0/eval/evaluations.npz,$C/ppo_dagger_finetune_s1/eval/evaluations.npz,$C/ppo_dagger_finetune_s2/eval/evaluations.npz" \
  --xlabel "env steps" --xlabel "decisions" --xlabel "labelled env steps" --xlabel "env steps" --baseline paper --out docs/learning_curve_seeds_0_4.png
