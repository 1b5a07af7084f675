"""Imperfect sensing: what the UAV senses of the threats and of itself, as against the truth.

With every option off (the default) the env senses exactly: its observation and ``planner_view()`` are built
from the truth, this module is not used and no random number is drawn. With any on, the env asks a ``Sensor``
once per step (and at reset) for a ``Percept``, from which both the observation and ``planner_view()`` are
built, so the two always agree. The truth (physics, rewards, ``info``, ``episode_log()``) is untouched.

What is modelled (``EnvConfig`` fields):

* detection: a threat is sensed in a step when it has appeared in the world at least ``detection_latency``
  seconds ago (1e-9 s of slack for the float clock), its boundary is within ``sensor_range`` of the UAV, part
  of its circle lies within ``sensor_fov`` (a half-angle about the UAV's true heading: the sensor is fixed to
  the airframe), and it is not missed (``missed_detection_probability``, independent per threat and step).
  Detection is decided on the true geometry; known obstacles stay known from the map;
* threat estimates: position and velocity with white Gaussian errors (``threat_position_noise``,
  ``threat_velocity_noise``, per component, drawn afresh each step), radius and kind exact. The position is
  measured relative to the UAV and placed from the UAV's own estimate (estimate + true offset + error), so an
  own-position error shifts the threats with the UAV against the map, as it would on board;
* own state: position and heading with white Gaussian errors (``position_noise``, ``heading_noise``); speed
  exact (an airspeed sensor). The route progress and cross-track of the observation are those of the estimate.

Left out: tracking (no filter smooths the errors over time, there are no false alarms or track swaps), errors
correlated in time (an estimator's drift), range-dependent noise and occlusion by obstacles. The range scan
(``lidar_rays``, with its own field of view ``lidar_fov``) sees the sensed threats, at their estimates, from the
estimated pose.

A ``Sensor`` draws from its own generator, derived by the env from its ``np_random`` without consuming it, and
draws the same numbers every step whatever is visible, so a seed fixes every error.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uav_threat_env.config import EnvConfig

#: Sensing options and their off values; any other value turns imperfect sensing on.
SENSING_OFF = {"threat_position_noise": 0.0, "threat_velocity_noise": 0.0, "missed_detection_probability": 0.0,
               "detection_latency": 0.0, "sensor_fov": math.pi, "position_noise": 0.0, "heading_noise": 0.0}
#: Wind options (``uav_threat_env.wind``) and their off values.
WIND_OFF = {"wind_speed": 0.0, "gust_intensity": 0.0}
#: Seconds of slack in the latency test, for a clock summed step by step.
LATENCY_SLACK = 1e-9


def sensing_on(cfg: EnvConfig) -> bool:
    """True when some sensing option is on."""
    return any(getattr(cfg, name) != off for name, off in SENSING_OFF.items())


def disturbances_on(cfg: EnvConfig) -> list[str]:
    """``name=value`` of every wind and sensing option that is on (for the batched envs to refuse by name)."""
    return [f"{name}={getattr(cfg, name)!r}" for name, off in {**WIND_OFF, **SENSING_OFF}.items()
            if getattr(cfg, name) != off]


class Percept(NamedTuple):
    """What the UAV senses at one instant (world frame, m, m/s, rad)."""

    position: np.ndarray
    """(2,) estimated UAV position."""
    heading: float
    """Estimated UAV heading, in (-π, π]."""
    threat_position: np.ndarray
    """(A, 2) estimated centre of every threat that has appeared (row = threat id); only ``ids`` are sensed."""
    threat_velocity: np.ndarray
    """(A, 2) estimated velocity of every threat that has appeared."""
    ids: np.ndarray
    """Ids of the threats sensed now, ascending."""


def in_field_of_view(offset: np.ndarray, radius: np.ndarray, heading: float, half_angle: float) -> np.ndarray:
    """(n,) True where part of a circle (centre ``offset`` (n, 2) from the UAV, ``radius`` (n,)) lies within
    ``half_angle`` of ``heading``: the bearing of its centre is within ``half_angle`` plus the circle's angular
    half-width (and always when the UAV is inside it)."""
    distance = np.hypot(offset[:, 0], offset[:, 1])
    bearing = np.arctan2(offset[:, 1], offset[:, 0]) - heading
    off_axis = np.abs(np.arctan2(np.sin(bearing), np.cos(bearing)))
    inside = distance <= radius
    width = np.arcsin(np.minimum(radius / np.where(inside, 1.0, distance), 1.0))
    return inside | (off_axis <= half_angle + width)


class Sensor:
    """One episode's sensing errors for ``n_threats`` threats, drawn from ``rng``."""

    def __init__(self, cfg: EnvConfig, n_threats: int, rng: np.random.Generator) -> None:
        self._cfg = cfg
        self._n = n_threats
        self._rng = rng

    def perceive(self, time: float, position, heading: float, threat_position: np.ndarray,
                 threat_velocity: np.ndarray, radius: np.ndarray, appear_time: np.ndarray,
                 in_range: np.ndarray) -> Percept:
        """The percept of a step: true UAV ``position`` (2,) and ``heading``; true centres and velocities of the
        A threats that have appeared (A, 2), their radii and appearance times (A,); ``in_range`` the ids whose
        boundary is within the sensor range."""
        cfg, rng, n = self._cfg, self._rng, self._n
        position = np.asarray(position, dtype=np.float64)
        estimate = position + cfg.position_noise * rng.standard_normal(2) if cfg.position_noise else position.copy()
        estimated_heading = float(heading)
        if cfg.heading_noise:
            estimated_heading += cfg.heading_noise * float(rng.standard_normal())
            estimated_heading = math.atan2(math.sin(estimated_heading), math.cos(estimated_heading))
        a = len(threat_position)
        # the same draws every step (n rows), whatever has appeared: a seed fixes each threat's errors
        shift = estimate - position
        sensed_position = threat_position + shift
        if cfg.threat_position_noise:
            sensed_position = sensed_position + cfg.threat_position_noise * rng.standard_normal((n, 2))[:a]
        sensed_velocity = np.array(threat_velocity, dtype=np.float64)
        if cfg.threat_velocity_noise:
            sensed_velocity = sensed_velocity + cfg.threat_velocity_noise * rng.standard_normal((n, 2))[:a]
        ids = np.asarray(in_range, dtype=np.int64)
        if cfg.missed_detection_probability:
            ids = ids[rng.random(n)[ids] >= cfg.missed_detection_probability]
        if cfg.detection_latency and len(ids):
            ids = ids[time - appear_time[ids] >= cfg.detection_latency - LATENCY_SLACK]
        if cfg.sensor_fov < math.pi and len(ids):
            ids = ids[in_field_of_view(threat_position[ids] - position, radius[ids], heading, cfg.sensor_fov)]
        return Percept(estimate, estimated_heading, sensed_position, sensed_velocity, ids)
