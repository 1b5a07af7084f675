"""The agent adapters: every policy behind one Stable-Baselines3 ``predict`` and one name resolver.

``policies`` (the built-in policies by name and ``make_policy``, the resolver that the benchmark, the recorder
and training share), ``sb3_policy`` (trained SB3 models as policies) and ``wrappers`` (the env wrappers that let
an RL agent pick among or correct the planners' actions). Imports ``baselines.planners``, never
``baselines.bench``.
"""
