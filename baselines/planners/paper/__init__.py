"""The paper's candidate cluster and four-term cost selector (sections 2 and 3) as pure numpy.

This package owns eqs. (1)-(21) of "Dynamic Path Planning of the UAV Avoiding Static and Moving
Obstacles" (``paper.md``), one paper section per module:

- ``cluster``: section 2, eqs. (1)-(7), the cubic-spline candidates and their rotation onto the threat.
- ``safety``: section 3.1, eqs. (8)-(9), the collision indicator R (and our predicted R), static safety.
- ``smoothness``: section 3.2, eqs. (10)-(11), integrated squared curvature, the deflection constraint.
- ``consistency``: section 3.3, eq. (12), distance and heading difference to the route.
- ``dynamic``: section 3.4, eqs. (13)-(19), collision points, accelerations, speed limits, the filter.
- ``total``: section 3.5, eqs. (20)-(21), normalisation, the weighted total, the selector.
- ``parameters``: the paper's constants and ``CostParameters``, the validated settings of a planning step.
- ``evaluate``: ``evaluate_cluster``, one planning step (cluster, costs, choice).
- ``pilot``: ``ClusterPilot``, the decision loop on the env (decision points, commit, path following).

The cost modules have no environment dependency; a policy calls :func:`evaluate_cluster` once per
planning step. Every equation lives in one function whose docstring cites it; everything is vectorised
over candidates and points. Inputs are checked at the public functions; ``CostParameters`` checks itself.

Conventions
-----------
Metres, seconds, radians; world frame x right, y up. Known obstacles ``(K, 3)``, rows ``(x, y, r)``.
Threats ``(T, 5)``, rows ``(x, y, vx, vy, r)``; ``vx = vy = 0`` is a static threat. Route ``(M, 2)``,
a polyline in flight order. Candidates ``(N, P, 2)`` world points, in the order of ``omegas``.
Every collision test pads radii by the UAV radius. Empty obstacle/threat arrays are allowed.

Cluster frame and sampling
--------------------------
The local frame has its origin at O = ``start`` and its x-axis from O to the threat centre, so the
threat sits at local ``(Δx, 0)`` (``Δx = x_mid - x_start``, eq. (1)). Candidate ``ω`` is the cubic
``y = a x^3 + b x^2`` of eq. (1) with ``c = 0`` and ``y_mid = ω`` (eq. (2); ``y_start = 0`` locally),
over ``x ∈ [0, 1.5 Δx]`` (O to the common end point A), rotated back to the world by
``α = atan2(threat - O)`` (eq. (7)). Samples are **uniform in local x** (the paper's integrals are
``dx`` integrals), not in arc length; ``y'``, ``y''`` and the curvature are analytic (:func:`cubic_local`).

Where we read the paper
-----------------------
The printed equations are ambiguous or inconsistent in places. Our readings, each repeated in the
docstring of the function that implements it:

1. Eqs. (1)-(2), (5)-(6): ``a = -2ω/Δx^3``, ``b = 3ω/Δx^2``; then ``y(Δx) = ω`` with ``y'(Δx) = 0``
   (the purple extreme points of Fig. 1) and ``y(1.5Δx) = 0`` (point A), as the paper derives.
2. "As long as ``|ω| ≥ r`` the candidate path must surround the sudden threat" holds exactly only when
   ``Δx ≥ κ|ω|`` with ``κ = SURROUND_RATIO ≈ 2.5215``: then the candidate's closest approach to the
   threat centre is ``|ω|`` (at ``x_mid``). For ``Δx < κ|ω|`` the curve passes closer than ``|ω|``
   just beyond ``x_mid``. Conversely ``|ω| < r + uav_radius`` always collides (at ``x_mid``).
3. R (section 3.1) uses the distance from each circle centre to the candidate *polyline* (segments,
   not just samples), radii padded by the UAV radius, strict ``<``; threats at their current position
   (their motion is the dynamic cost's job).
4. Eqs. (8)-(9): the kernel is indexed by the offset k, ``g[k] ∝ exp(-k^2 / 2σ^2)`` (the printed
   ``(k - i)`` in (9), combined with ``R[k + i]`` in (8), would shift twice); half-width ``N = n // 2``
   (the paper's ``2N + 1`` candidates); R is padded with **1 outside the cluster** ("outside is
   unsafe") - the only common edge rule that reproduces Fig. 10a (argmin at the second candidate for
   ``R = [0,0,0,1,1,1,1,1,1]``; zero or edge padding put it at the first). Normalisation
   ``1/(sqrt(2π) σ)`` (the printed ``1/sqrt(2πσ)`` is available); it only matters in eq. (17).
5. Eq. (10) integrates ``K^2`` over local x (not arc length) from O to A, ``K = y''/(1+y'^2)^{3/2}``
   analytic, by Gauss-Legendre on panels graded to each candidate's curvature peaks.
6. Eq. (11): ``θ_i`` is the angle between the step ``p_{i-1} -> p_i`` and the direction ``p_i -> p_{N_h}``
   to the candidate's last point A, for ``i = 1 .. N_h - 1``; a candidate is feasible when
   ``max_i θ_i ≤ θ_max``. The paper gives no ``θ_max``; ``CostParameters.theta_max`` defaults to π/2.
7. Eq. (12): ``λ1/(x_start - x_mid) ∫_{x_mid}^{x_start}`` is a mean over the printed span
   ``[x_start, x_mid]`` (O to the extreme point) - kept as the default, the whole candidate is an
   option. The distance is to the nearest point of the route polyline (``y_plan(x)`` presumes a route
   that is a function of x). ``Δθ`` divides a sum over 0.05 m samples by their count: the mean over the
   span of ``|θ_route - θ_candidate|`` (wrapped to [0, π]), the route heading being that of its
   nearest segment. Metres and radians are mixed, as in the paper; it gives no λ, we default 0.5/0.5.
8. Collision points (section 3.4, Figs. 16-17): the threat moves at constant velocity; its swept band
   for the UAV centre has half-width ``S_c`` (threat + UAV radius); the collision point is the first
   intersection of the candidate with the band's near edge, a ray from the threat's current position
   forward. "Near" is the edge on the UAV's side of the threat's line of motion - the paper's "bottom
   when the threat is on the UAV's left, top when on its right" (:func:`threat_side`) in its Fig. 17
   situation, a threat moving along the route. Only approaching threats (``v·(O - P0) > 0``) count;
   a static, receding or non-intersecting threat costs 0. ``Δs`` is arc length along the polyline.
   The model degenerates, as in the paper, when O is already inside the band (a threat coming
   straight at the UAV): only candidates that leave it across the near edge are costed.
9. Eq. (14) as printed is ``S_g = max(S0, Δs)``; then (19), ``|a|Δs - S_g|a| = -|a| max(0, S0 - Δs)``,
   is never positive. We keep its zero set (no cost when the collision point is at least as far along
   the candidate as the threat is from the UAV) and its magnitude, and flip the sign:
   ``f = |a| |Δs - S_g|``, which is largest for candidates that meet the threat early (Fig. 19a). The
   same signed distance ``Δs - S_g`` in the denominator of (18) is read as ``|Δs - S_g|``.
10. Eq. (13) is the constant deceleration ``2(S_c - S_g) v0^2 / (Δs - S_c)^2``; its denominator
    vanishes at ``Δs = S_c``. ``|a|`` saturates at ``a_max`` (default the paper's 5000) as
    ``Δs - S_c`` shrinks to 0 and below, so it stays finite and, for fixed ``S_g``, monotone in Δs.
11. Eq. (16) with zero curvature gives ``v_sm = inf`` (no curvature limit). Eq. (17) is floored at 0
    (a speed limit cannot be negative; reached only if ``f_safe^2 > 1/k_safe``).
12. Eq. (18) bounds ``a`` from above: ``a <- min(a, bound)``; it binds only when ``v_lim < v0`` (the
    UAV must brake to ``v_lim`` before the collision point). ``|a| ≤ a_max`` afterwards as well.
13. "Gaussian filtering ... of the acceleration": a causal Gaussian average, per candidate index, of
    the accelerations of the last H planning steps (σ in steps), applied before (19).
14. Several moving threats: per candidate, the threat with the largest (19) value is kept.
15. Eq. (20): each sub-cost is divided by its maximum over the candidates (all-zero stays zero), so
    each lies in [0, 1] before weighting. With ``σ = 0.5`` and the paper's weights a collision-free
    candidate always beats a colliding one: ``0.65 * (1 - 2Σ_{k≥1} e^{-2k^2}) / (1 + 2Σ_{k≥1}
    e^{-2k^2}) = 0.3725 > 0.15 + 0.10 + 0.10``. The printed weighted sum of the raw sub-costs, whose units
    differ (f_dynamic is an acceleration and dominates wherever it is non-zero), is
    ``CostParameters(total_sum="printed")``, which the ``paper-literal`` policy uses.
16. Ties in the selector go to the lowest index.
"""

from baselines.planners.paper.cluster import (
    END_FACTOR,
    MIN_DX,
    SURROUND_RATIO,
    candidate_paths,
    cluster_frame,
    cubic_coefficients,
    cubic_local,
    curvature,
    paper_omegas,
    rotate_to_world,
)
from baselines.planners.paper.consistency import consistency_cost
from baselines.planners.paper.dynamic import (
    CollisionPoints,
    DynamicSafety,
    GaussianAccelerationFilter,
    NearEdges,
    bound_acceleration,
    collision_points,
    curvature_speed,
    dynamic_safety,
    dynamic_safety_cost,
    gap_distance,
    gaussian_filter_accelerations,
    required_acceleration,
    safety_speed,
    speed_limit,
    swept_near_edges,
    threat_side,
)
from baselines.planners.paper.evaluate import ClusterEvaluation, evaluate_cluster
from baselines.planners.paper.parameters import (
    A_LAT_MAX,
    DEFAULT_COHERENCE_POINTS,
    DEFAULT_NUM_POINTS,
    K_SAFE,
    PAPER_PARAMETERS,
    PAPER_WEIGHTS,
    SIGMA,
    V0,
    V_K,
    CostParameters,
)
from baselines.planners.paper.pilot import ClusterPilot, Decision, Episode, cost_selector
from baselines.planners.paper.safety import (
    collision_indicator,
    gaussian_kernel,
    predicted_collision_indicator,
    static_safety_cost,
)
from baselines.planners.paper.smoothness import deflection_angles, deflection_feasible, smoothness_cost
from baselines.planners.paper.total import Selection, is_safety_focused, normalise_cost, select_candidate, total_cost

__all__ = [
    "A_LAT_MAX",
    "DEFAULT_COHERENCE_POINTS",
    "DEFAULT_NUM_POINTS",
    "END_FACTOR",
    "K_SAFE",
    "MIN_DX",
    "PAPER_PARAMETERS",
    "PAPER_WEIGHTS",
    "SIGMA",
    "SURROUND_RATIO",
    "V0",
    "V_K",
    "ClusterEvaluation",
    "ClusterPilot",
    "CollisionPoints",
    "CostParameters",
    "Decision",
    "DynamicSafety",
    "Episode",
    "GaussianAccelerationFilter",
    "NearEdges",
    "Selection",
    "bound_acceleration",
    "candidate_paths",
    "cluster_frame",
    "collision_indicator",
    "collision_points",
    "consistency_cost",
    "cost_selector",
    "cubic_coefficients",
    "cubic_local",
    "curvature",
    "curvature_speed",
    "deflection_angles",
    "deflection_feasible",
    "dynamic_safety",
    "dynamic_safety_cost",
    "evaluate_cluster",
    "gap_distance",
    "gaussian_filter_accelerations",
    "gaussian_kernel",
    "is_safety_focused",
    "normalise_cost",
    "paper_omegas",
    "predicted_collision_indicator",
    "required_acceleration",
    "rotate_to_world",
    "safety_speed",
    "select_candidate",
    "smoothness_cost",
    "speed_limit",
    "static_safety_cost",
    "swept_near_edges",
    "threat_side",
    "total_cost",
]
