#!/bin/sh
# docs/learning_curve.png from the two shipped models' training runs (runs/ is not committed: retrain
# with the commands in models/README.md first).
set -e
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
$PY -m train.learning_curve \
    "runs/ppo_continuous/eval/evaluations.npz=PPO, continuous actions (models/ppo_continuous.zip)" \
    "runs/ppo_candidate/eval/evaluations.npz=PPO, candidate choice (models/ppo_candidate.zip)" \
    --xlabel "env steps" --xlabel "decisions (agent steps of CandidateActionWrapper)" \
    --baseline paper --out docs/learning_curve.png
