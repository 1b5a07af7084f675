"""Wind: a steady component plus gusts, as the velocity the air adds to the UAV's over the ground (m/s).

The UAV holds its airspeed and heading (the unicycle of ``uav_threat_env.physics``), so the wind adds to the
velocity pymunk integrates: ground velocity = speed × (cos ψ, sin ψ) + wind. The wind of a step is held over
its physics sub-steps.

Gusts are an Ornstein–Uhlenbeck process per horizontal component, ``dg = -g / τ dt + σ √(2 / τ) dW``, sampled
exactly at the control period: ``g' = e^(-dt/τ) g + σ √(1 - e^(-2 dt/τ)) ξ``, ξ ~ N(0, I), started from its
stationary law N(0, σ² I). Why this model: it is the first-order Dryden shaping filter of MIL-HDBK-1797
(the longitudinal one, ``H(s) = σ √(2L / πV) / (1 + (L / V) s)``, τ = L / V), the simplest coloured noise
with a given spread and correlation time, and exact to sample at any step. Simplified against Dryden: both
components use the first-order (longitudinal) filter (Dryden's lateral filter is second order), σ and τ are
configured rather than derived from altitude, the field is uniform in space (no frozen-turbulence
transport, no shear) and has no vertical component (the world is 2D).

A ``Wind`` draws from its own generator (the env derives one from its ``np_random`` without consuming it), so
turning wind on changes neither the map nor the threats of a seed.
"""

from __future__ import annotations

import math

import numpy as np

from uav_threat_env.config import EnvConfig


def wind_on(cfg: EnvConfig) -> bool:
    """True when the config has a steady wind or gusts."""
    return bool(cfg.wind_speed or cfg.gust_intensity)


class Wind:
    """One episode's wind: ``velocity`` now (m/s, world frame); ``advance(dt)`` moves the gusts on."""

    def __init__(self, cfg: EnvConfig, rng: np.random.Generator) -> None:
        self._steady = np.array((cfg.wind_speed * math.cos(cfg.wind_direction),
                                 cfg.wind_speed * math.sin(cfg.wind_direction)))
        self._sigma = cfg.gust_intensity
        self._tau = cfg.gust_time_constant
        self._rng = rng
        self.gust = self._sigma * rng.standard_normal(2) if self._sigma else np.zeros(2)
        """Gust velocity now (m/s), each component N(0, gust_intensity²) at every instant."""

    @property
    def velocity(self) -> tuple[float, float]:
        """Steady wind plus gust now (m/s)."""
        x, y = (self._steady + self.gust).tolist()
        return x, y

    def advance(self, dt: float) -> None:
        """The gusts ``dt`` seconds later (the exact OU transition)."""
        if self._sigma:
            decay = math.exp(-dt / self._tau)
            self.gust = decay * self.gust + self._sigma * math.sqrt(1.0 - decay * decay) * self._rng.standard_normal(2)
