"""Section 3.2, eqs. (10)-(11): the smoothness cost (integrated squared curvature) and the deflection-angle
constraint (readings 5-6 of the package docstring)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _candidates, _theta_max
from baselines.planners.paper._geometry import _Segs, _segs
from baselines.planners.paper.cluster import _cubic_eval, _curvature_sq, cubic_coefficients

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(10)
_GL_NODES.flags.writeable = False
_GL_WEIGHTS.flags.writeable = False

def smoothness_cost(omegas: ArrayLike, dx: float) -> NDArray[np.float64]:
    """Eq. (10): ``f_smooth(i) = ∫ K_i^2(x) dx`` over local x from O (0) to A (1.5 Δx), ``(N,)``, 1/m.

    ``K`` from the analytic derivatives of eq. (1) (:func:`curvature`). Quadrature: 10-point
    Gauss-Legendre on 9 panels per candidate, graded towards the curvature peaks at ``x = 0`` and
    ``x = Δx`` (width ~ ``Δx^2 / (6|ω|)``); relative error against adaptive quadrature < 1e-10 for
    ``|ω| ≤ Δx``, < 1e-7 for ``|ω| ≤ 3Δx``, < 1e-5 up to ``|ω| = 1000Δx``.
    """
    a, b = cubic_coefficients(omegas, dx)
    return _smoothness(a, b, float(dx))


def _smoothness(a: NDArray, b: NDArray, dx: float) -> NDArray:
    q = np.abs(b) * (dx / 3.0)  # |ω| / Δx
    d1 = np.minimum(0.05, 0.2 / (1.0 + q))
    d2 = np.minimum(0.25, 1.5 / (1.0 + q))
    one = np.ones_like(q)
    edges = np.stack([0.0 * one, d1, d2, 0.5 * one, 1.0 - d2, 1.0 - d1, one, 1.0 + d1, 1.0 + d2, 1.5 * one], axis=1)
    lo = edges[:, :-1, None]
    half = 0.5 * (edges[:, 1:, None] - lo)
    n = q.size
    u = (lo + half * (_GL_NODES + 1.0)).reshape(n, -1)
    w = (half * _GL_WEIGHTS).reshape(n, -1)
    _, dy, d2y = _cubic_eval(a, b, u * dx)
    k2 = _curvature_sq(dy, d2y)
    k2 *= w
    return k2.sum(axis=1) * dx


def deflection_angles(candidates: ArrayLike) -> NDArray[np.float64]:
    """Eq. (11): ``θ_i`` (radians) at samples ``i = 1 .. P-2`` of every candidate, ``(N, P-2)``.

    ``θ_i = arccos(û_i · v̂_i)`` with ``u_i = p_i - p_{i-1}`` (the step that arrives at sample i) and
    ``v_i = p_{N_h} - p_i`` (towards the candidate's last point ``N_h``, the end point A): how far the
    UAV's heading turns away from its local goal. Undefined at ``i = N_h`` (``v = 0``), so omitted;
    a zero-length step gives θ = 0.
    """
    return _deflection_angles(_candidates(candidates))


def _deflection_cos(pts: NDArray, segs: _Segs | None = None) -> NDArray:
    sg = _segs(pts) if segs is None else segs
    ux = sg.ex[:, :-1]
    uy = sg.ey[:, :-1]
    vx = pts[:, -1:, 0] - pts[:, 1:-1, 0]
    vy = pts[:, -1:, 1] - pts[:, 1:-1, 1]
    den = np.sqrt((ux * ux + uy * uy) * (vx * vx + vy * vy))
    dot = ux * vx
    dot += uy * vy  # (segs are shared: never write into ux, uy)
    return np.divide(dot, den, out=np.ones_like(den), where=den > 0.0)


def _deflection_angles(pts: NDArray) -> NDArray:
    return np.arccos(np.maximum(np.minimum(_deflection_cos(pts), 1.0), -1.0))


def _max_deflection(pts: NDArray, segs: _Segs | None = None) -> NDArray:
    """``max_i θ_i`` per candidate, ``(N,)``: arccos of the smallest cosine (0 when P < 3)."""
    c = _deflection_cos(pts, segs)
    return np.arccos(np.maximum(np.minimum(c.min(axis=1, initial=1.0), 1.0), -1.0))


def deflection_feasible(candidates: ArrayLike, theta_max: float) -> NDArray[np.bool_]:
    """The constraint under eq. (11): ``(N,)`` True where every ``θ_i ≤ θ_max`` (radians, in [0, π])."""
    t = _theta_max(theta_max)
    th = deflection_angles(candidates)
    return (th <= t).all(axis=1)
