"""Input checks at the package boundary: shapes, finiteness, ranges; each error names the argument."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _point(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _scalar(value: float, name: str, *, low: float | None = None, strict: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if low is not None and (x <= low if strict else x < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low}, got {x}")
    return x


def _vector(value: ArrayLike, name: str, *, allow_empty: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or (arr.size == 0 and not allow_empty):
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _rows(value: ArrayLike, name: str, ncols: int, radius_col: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0:
        return np.zeros((0, ncols))
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise ValueError(f"{name} must have shape (k, {ncols}), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if (arr[:, radius_col] < 0).any():
        raise ValueError(f"{name} radii must be >= 0, got {arr[:, radius_col].tolist()}")
    return arr


def _candidates(value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[0] < 1 or arr.shape[1] < 2:
        raise ValueError(f"candidates must have shape (N >= 1, P >= 2, 2), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("candidates must be finite")
    return arr


def _route(value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"route must have shape (M, 2), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("route must be finite")
    dup = (arr[1:, 0] == arr[:-1, 0]) & (arr[1:, 1] == arr[:-1, 1])
    if dup.any():  # consecutive duplicates carry no heading
        arr = arr[np.concatenate(([True], ~dup))]
    if arr.shape[0] < 2:
        raise ValueError(f"route must contain at least 2 distinct consecutive points, got {arr.shape[0]}")
    return arr


def _readonly(*arrays: NDArray) -> None:
    for a in arrays:
        a.flags.writeable = False

def _lambdas(lambda1: float, lambda2: float) -> tuple[float, float]:
    """λ1, λ2 of eq. (12): each >= 0, summing to 1."""
    l1 = _scalar(lambda1, "lambda1", low=0.0)
    l2 = _scalar(lambda2, "lambda2", low=0.0)
    if abs(l1 + l2 - 1.0) > 1e-9:
        raise ValueError(f"lambda1 + lambda2 must equal 1 (eq. (12)), got {l1} + {l2} = {l1 + l2}")
    return l1, l2


def _theta_max(value: float) -> float:
    """θ_max of eq. (11), radians in [0, π]."""
    t = _scalar(value, "theta_max", low=0.0)
    if t > math.pi:
        raise ValueError(f"theta_max must be in [0, pi] radians, got {t}")
    return t


def _integer(value: int, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _num_points(num_points: int) -> int:
    return _integer(num_points, "num_points", 2)


def _history(value: ArrayLike | None, n: int) -> NDArray | None:
    if value is None:
        return None
    h = np.asarray(value, dtype=float)
    if h.size == 0:
        return None
    if h.ndim != 2 or h.shape[1] != n:
        raise ValueError(f"acceleration_history must have shape (H, {n}), got shape {h.shape}")
    if not np.isfinite(h).all():
        raise ValueError("acceleration_history must be finite")
    return h
