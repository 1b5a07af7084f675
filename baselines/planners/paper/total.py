"""Section 3.5, eqs. (20)-(21): per-candidate max-normalisation, the weighted total, the safety-focus test
and the selector (readings 15-16 of the package docstring)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _vector
from baselines.planners.paper.parameters import PAPER_WEIGHTS, check_weights


def normalise_cost(f: ArrayLike) -> NDArray[np.float64]:
    """A sub-cost ``(N,) >= 0`` divided by its maximum over the candidates (all zeros stay zeros), in [0, 1]."""
    arr = _vector(f, "f")
    if (arr < 0).any():
        raise ValueError(f"a sub-cost must be >= 0, got {arr.tolist()}")
    return _normalise(arr)


def _normalise(arr: NDArray) -> NDArray:
    m = arr.max()
    return arr / m if m > 0.0 else np.zeros_like(arr)


def is_safety_focused(weights: ArrayLike = PAPER_WEIGHTS) -> bool:
    """Eq. (21): the total cost focuses on safety when ``β1 > max(β2, β3, β4)`` (weights valid for (20))."""
    w = check_weights(weights)
    return bool(w[0] > max(w[1:]))


def total_cost(
    f_safe: ArrayLike,
    f_smooth: ArrayLike,
    f_coherence: ArrayLike,
    f_dynamic: ArrayLike,
    weights: ArrayLike = PAPER_WEIGHTS,
    normalised: bool = True,
) -> NDArray[np.float64]:
    """Eq. (20): ``f_z = β1 f_safe + β2 f_smooth + β3 f_coherence + β4 f_dynamic``, ``(N,)``.

    ``Σβ = 1``, ``β >= 0`` (ValueError otherwise). The sub-costs have different units, so by default each is
    first normalised across the candidates (:func:`normalise_cost`: divided by its max, all-zero stays 0) and
    the total is in [0, 1]; ``normalised=False`` is the printed sum of the raw sub-costs.
    """
    w = check_weights(weights)
    fs = [_vector(f, name) for f, name in zip((f_safe, f_smooth, f_coherence, f_dynamic),
                                              ("f_safe", "f_smooth", "f_coherence", "f_dynamic"))]
    if len({f.size for f in fs}) != 1:
        raise ValueError(f"sub-costs must have equal lengths, got {[f.size for f in fs]}")
    for f, name in zip(fs, ("f_safe", "f_smooth", "f_coherence", "f_dynamic")):
        if (f < 0).any():
            raise ValueError(f"{name} must be >= 0, got {f.tolist()}")
    return _total(fs, w, normalised)


def _total(fs: list[NDArray], w: tuple[float, float, float, float], normalised: bool = True) -> NDArray:
    if not normalised:
        return w[0] * fs[0] + w[1] * fs[1] + w[2] * fs[2] + w[3] * fs[3]
    return w[0] * _normalise(fs[0]) + w[1] * _normalise(fs[1]) + w[2] * _normalise(fs[2]) + w[3] * _normalise(fs[3])


class Selection(NamedTuple):
    """The chosen candidate: ``index``; ``fallback`` True when no candidate was feasible."""

    index: int
    fallback: bool


def select_candidate(total: ArrayLike, feasible: ArrayLike | None = None) -> Selection:
    """Least total cost (eq. (20)) among the feasible candidates; the least overall, flagged, if none is.

    Ties go to the lowest index. ``feasible`` ``(N,)`` bool, default all True.
    """
    t = _vector(total, "total")
    if feasible is None:
        return Selection(int(t.argmin()), False)
    f = np.asarray(feasible)
    if f.shape != t.shape or f.dtype != np.bool_:
        raise ValueError(f"feasible must be a bool array of shape {t.shape}, got {f.dtype} {f.shape}")
    return _select(t, f)


def _select(t: NDArray, f: NDArray) -> Selection:
    if f.any():
        return Selection(int(np.where(f, t, np.inf).argmin()), False)
    return Selection(int(t.argmin()), True)
