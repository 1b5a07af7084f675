"""The policies: classical planners that fly UAVSuddenThreat-v0 from ``planner_view()`` alone.

``paper`` (the paper's spline-cluster planner, one module per section), ``paper_policy`` (it as a policy),
``paper_multi`` (its multi-threat extension), ``dwa``, ``vo`` and ``reactive`` (their shared rollout), and
``control`` (pure pursuit of the route). Nothing here imports ``baselines.agents`` or ``baselines.bench``.
"""
