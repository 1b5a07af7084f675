"""The evaluation stack: what judges the policies.

``suites`` (the frozen seed suites and splits), ``benchmark`` (``uav-threat-bench``) with ``journal`` and
``ray_backend``, ``stats`` and ``leaderboard_stats`` (intervals and paired tests), ``oracle`` (feasibility
search), ``record`` and ``demo`` (GIFs), ``paper_figures`` (the paper's figures regenerated). Imports
``baselines.planners`` and ``baselines.agents``; they never import it.
"""
