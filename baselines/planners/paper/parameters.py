"""The paper's constants and ``CostParameters``, the frozen, self-validating settings of the cost selector.

``CostParameters`` holds every constant of one planning step (``evaluate_cluster``): what the paper prints
(σ, β, ``|a_l|max``, ``k_safe``, ``v_k``), what it leaves open (θ_max, λ1/λ2, the span of eq. (12)) and our
extensions (``moving_threats``). It validates itself once, on construction; the cost functions trust it.
``to_dict()`` / ``from_dict()`` round-trip it through JSON (the model metadata of ``python -m train``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from baselines.planners.paper._checks import _integer, _lambdas, _scalar, _theta_max

V0 = 8.0
"""UAV speed of the paper, m/s (eq. (13))."""
A_LAT_MAX = 5000.0
"""Maximum lateral acceleration ``|a_l|max`` of eq. (16), as printed (m/s^2)."""
K_SAFE = 0.9
"""Safety gain of eq. (17)."""
V_K = 50.0
"""Reference speed of eq. (17), m/s."""
SIGMA = 0.5
"""Standard deviation of eq. (9), in candidate indices (Fig. 10)."""
PAPER_WEIGHTS = (0.65, 0.15, 0.10, 0.10)
"""β1..β4 of eq. (20) used in section 5.1."""
DEFAULT_NUM_POINTS = 61
"""Samples per candidate (uniform in local x; index 40 is x_mid)."""
DEFAULT_COHERENCE_POINTS = 11
"""Samples over the span of eq. (12) (every 0.1 Δx over [x_start, x_mid])."""

Normalisation = Literal["standard", "printed", "unit_sum"]
CoherenceSpan = Literal["start_to_mid", "start_to_end"]
MovingThreats = Literal["current", "predicted"]
TotalSum = Literal["normalised", "printed"]

_CHOICES = {"normalisation": ("standard", "printed", "unit_sum"),
            "coherence_span": ("start_to_mid", "start_to_end"),
            "moving_threats": ("current", "predicted"),
            "total_sum": ("normalised", "printed")}


def check_weights(weights) -> tuple[float, float, float, float]:
    """β1..β4 of eq. (20) as a tuple of floats: 4 finite numbers >= 0 summing to 1 (ValueError otherwise)."""
    w = np.asarray(weights, dtype=float)
    if w.shape != (4,):
        raise ValueError(f"weights must be 4 numbers (β1..β4 of eq. (20)), got shape {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"weights must be finite and >= 0, got {w.tolist()}")
    if abs(w.sum() - 1.0) > 1e-9:
        raise ValueError(f"weights must sum to 1 (eq. (20)), got {w.tolist()} (sum {w.sum()})")
    return tuple(float(x) for x in w)


@dataclass(frozen=True)
class CostParameters:
    """The constants of one planning step; invalid values raise ValueError naming the field and its range."""

    num_points: int = DEFAULT_NUM_POINTS
    """Samples per candidate, >= 2."""
    sigma: float = SIGMA
    """σ of eq. (9), candidate indices, > 0."""
    normalisation: Normalisation = "standard"
    """Constant of eq. (9): "standard" 1/(sqrt(2π) σ), "printed" 1/sqrt(2πσ), "unit_sum"."""
    theta_max: float | None = math.pi / 2
    """Largest deflection of eq. (11), radians in [0, π]; None: no constraint."""
    lambda1: float = 0.5
    """Distance weight of eq. (12), >= 0; lambda1 + lambda2 = 1."""
    lambda2: float = 0.5
    """Heading weight of eq. (12), >= 0."""
    coherence_span: CoherenceSpan = "start_to_mid"
    """Span of eq. (12): O to the extreme point (as printed) or the whole candidate."""
    coherence_points: int = DEFAULT_COHERENCE_POINTS
    """Samples over the span of eq. (12), >= 2."""
    weights: tuple[float, float, float, float] = PAPER_WEIGHTS
    """β1..β4 of eq. (20), >= 0, summing to 1."""
    total_sum: TotalSum = "normalised"
    """Eq. (20)'s sum: of each sub-cost divided by its max over the candidates ("normalised", our reading), or
    of the raw sub-costs, as printed ("printed")."""
    v_sign: float = V_K
    """The UAV's maximum speed in eq. (15), m/s, >= 0."""
    a_lat_max: float = A_LAT_MAX
    """``|a_l|max`` of eq. (16), m/s^2, > 0."""
    k_safe: float = K_SAFE
    """Safety gain of eq. (17), >= 0."""
    v_k: float = V_K
    """Reference speed of eq. (17), m/s, >= 0."""
    a_max: float = A_LAT_MAX
    """Saturation of |a| in eqs. (13) and (18), m/s^2, > 0."""
    filter_sigma: float = 1.0
    """σ of the acceleration filter, planning steps, > 0."""
    moving_threats: MovingThreats = "current"
    """R for moving threats: "current" position (the paper) or "predicted" in space-time (our extension)."""

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        put("num_points", _integer(self.num_points, "num_points", 2))
        put("coherence_points", _integer(self.coherence_points, "coherence_points", 2))
        lambda1, lambda2 = _lambdas(self.lambda1, self.lambda2)
        put("lambda1", lambda1)
        put("lambda2", lambda2)
        for name in ("v_sign", "k_safe", "v_k"):
            put(name, _scalar(getattr(self, name), name, low=0.0))
        for name in ("sigma", "a_lat_max", "a_max", "filter_sigma"):
            put(name, _scalar(getattr(self, name), name, low=0.0, strict=True))
        if self.theta_max is not None:
            put("theta_max", _theta_max(self.theta_max))
        put("weights", check_weights(self.weights))
        for name, valid in _CHOICES.items():
            if getattr(self, name) not in valid:
                raise ValueError(f"{name} must be one of {', '.join(map(repr, valid))}, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        """Every field as plain JSON values (``weights`` a list); ``from_dict`` reads it back."""
        out = dataclasses.asdict(self)
        out["weights"] = list(self.weights)
        return out

    @classmethod
    def from_dict(cls, values: dict) -> CostParameters:
        """From ``to_dict()`` output, or any subset of the fields (the rest default): the ``cost_options``
        dict older model metadata holds is such a subset. Unknown keys raise ValueError listing the fields."""
        if not isinstance(values, dict):
            raise TypeError(f"cost parameters must be a dict, got {type(values).__name__}")
        fields = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(fields))
        if unknown:
            raise ValueError(f"unknown cost parameters {unknown}; valid: {', '.join(fields)}")
        return cls(**values)


PAPER_PARAMETERS = CostParameters()
"""The defaults: the paper's constants, our readings where it gives none."""
