"""Stable-Baselines3 training for UAVSuddenThreat-v0: ``python -m train`` (see ``train.__main__``).

Modules: ``config`` (YAML configs under ``configs/``, which algorithm takes which action type, validation),
``envs`` (seeded training and evaluation envs), ``callbacks`` (evaluation with success rate, exact-resume
checkpoints), ``trainer`` (one run: build or resume, learn, save the model with its metadata),
``learning_curve`` (the figure from evaluations.npz).
"""
