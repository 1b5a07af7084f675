"""EnvConfig: every tunable of the environment, with units, defaults and validation.

One frozen dataclass. ``EnvConfig.from_kwargs(**overrides)`` is how ``gym.make`` keyword arguments become a
config: an unknown name raises ``TypeError`` listing the valid ones, a value of the wrong type raises
``TypeError`` naming the field and the expected type, an out-of-range value raises ``ValueError`` naming the
field and its allowed range. Nothing is clamped. The upper bounds keep the work of one reset and one step
bounded for every valid config (see ``MAX_GRID_CELLS_PER_SIDE``, ``MAX_ROUTE_SAMPLES_PER_SIDE`` and the
field docstrings).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

#: The id this env is registered under with Gymnasium.
ENV_ID = "UAVSuddenThreat-v0"
TRIGGER_MODES = ("progress", "time")
DYNAMIC_MODES = ("along", "crossing", "mixed")
#: Distance of start and goal from the map edge (m); ``world.draw_endpoints`` draws them this far inside.
ENDPOINT_EDGE_MARGIN = 5.0
#: Largest ``start_goal_min_distance`` as a fraction of the diagonal of the area start and goal are drawn in:
#: a uniform pair reaches 0.8 of it with probability ~0.5 %, so the 16,384 pairs of one draw all fail with
#: probability ~1e-35.
START_GOAL_FRACTION = 0.8
#: Largest ``world_size / grid_resolution``: A* grid cells per side (the grid has at most its square).
MAX_GRID_CELLS_PER_SIDE = 500
#: Largest ``world_size / route_spacing``: bounds the route's samples (a route is a few map sides long).
MAX_ROUTE_SAMPLES_PER_SIDE = 5000
#: Largest ``max_yaw_rate`` (rad/s): a full turn per second, as ``max_speed`` <= 100 m/s bounds the speed.
MAX_YAW_RATE = 2 * math.pi
#: Largest ``wind_speed`` (m/s): above the default ``max_speed``, so a UAV can be blown backwards; the sub-steps of
#: a step grow with the wind's speed in it.
MAX_WIND_SPEED = 20.0
#: Largest ``gust_intensity`` (m/s, standard deviation per component).
MAX_GUST_INTENSITY = 10.0
#: Largest standard deviation of the position and velocity noises (m, m/s).
MAX_NOISE = 10.0
#: Largest ``detection_latency`` (s).
MAX_LATENCY = 10.0
#: Largest ``missed_detection_probability``: a threat is still sensed now and then.
MAX_MISS_PROBABILITY = 0.95
#: Largest absolute reward weight: every reward term, and their sum, stays finite (in float32 too).
MAX_REWARD_WEIGHT = 1e6


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of ``UAVSuddenThreat-v0``. Lengths in metres, times in seconds, angles in radians."""

    # --- world -------------------------------------------------------------------------------------
    world_size: float = 100.0
    """Side of the square map [0, world_size]² (m), in [20, 1000]."""
    num_obstacles: int = 12
    """Number of known circular obstacles, in [0, 500]."""
    obstacle_radius_range: tuple[float, float] = (3.0, 7.0)
    """Radius range of known obstacles (m), drawn uniformly, within (0, world_size/4]."""
    start_goal_min_distance: float = 80.0
    """Minimum straight-line distance between start and goal (m), at most ``START_GOAL_FRACTION`` (0.8) of the
    diagonal of the area start and goal are drawn in: (world_size - 10) × √2 × 0.8."""
    max_map_attempts: int = 50
    """Map draws allowed at reset when no route exists or threats cannot be placed, in [1, 100]; when all
    fail, reset raises ``uav_threat_env.ScenarioError``."""

    # --- route ---------------------------------------------------------------------------------------
    grid_resolution: float = 2.0
    """A* occupancy-grid cell size (m), with world_size / grid_resolution in [10, 500] cells per side."""
    route_margin: float = 1.5
    """Clearance the route keeps beyond the UAV radius from every known obstacle (m), in [0, world_size/10]."""
    route_spacing: float = 0.5
    """Arc-length spacing of the resampled route (m), at most min(1 m, grid_resolution) and at least
    world_size / 5000."""

    # --- UAV -----------------------------------------------------------------------------------------
    uav_radius: float = 0.5
    """Overall UAV radius (m), in [0.05, world_size/10); the physics takes a sub-step per uav_radius of
    relative motion."""
    cruise_speed: float = 8.0
    """Nominal speed (m/s); the paper's v0. The UAV starts at it."""
    max_speed: float = 12.0
    """Maximum forward speed (m/s), at most 100; speeds saturate in [0, max_speed]."""
    max_acceleration: float = 4.0
    """Forward acceleration at action[0] = ±1 (m/s²)."""
    max_yaw_rate: float = 1.5
    """Yaw rate at action[1] = ±1 (rad/s), positive counter-clockwise, at most ``MAX_YAW_RATE`` (2π: a full turn
    per second)."""
    dt: float = 0.1
    """Control period, one env step (s), in (0, 1]. With max_speed <= 100 m/s, threat speeds <= 50 m/s and
    uav_radius >= 0.05 m a step takes at most 3000 physics sub-steps (without wind; with it, 20 more per m/s of
    wind in that step)."""
    goal_radius: float = 2.0
    """Distance to the goal that counts as reached (m)."""

    # --- sensing -------------------------------------------------------------------------------------
    sensor_range: float = 40.0
    """A triggered threat is visible while its boundary is within this distance of the UAV (m)."""
    safety_margin: float = 1.0
    """Clearance below which a step costs 1.0 in ``info['cost']`` (m)."""

    # --- sudden threats ------------------------------------------------------------------------------
    num_static_threats: int = 1
    """Static sudden threats per episode, in [0, 100]."""
    num_dynamic_threats: int = 0
    """Constant-velocity sudden threats per episode, in [0, 100]."""
    threat_radius_range: tuple[float, float] = (2.0, 3.5)
    """Radius range of sudden threats (m), within (0, world_size/4]."""
    trigger_mode: str = "progress"
    """'progress': a threat appears when the UAV's route progress passes its trigger; 'time': at a time."""
    trigger_progress_range: tuple[float, float] = (0.15, 0.55)
    """Route fraction at which threats trigger (drawn uniformly; sorted across threats)."""
    static_ahead_range: tuple[float, float] = (16.0, 28.0)
    """Arc distance ahead of the trigger point at which a static threat's centre sits (m)."""
    static_lateral_fraction: float = 0.5
    """A static threat's centre is offset from the route by at most this fraction of its radius."""
    dynamic_mode: str = "mixed"
    """'along' (the paper's: head-on along the route tangent, offset left or right), 'crossing', or 'mixed'."""
    dynamic_speed_range: tuple[float, float] = (3.0, 6.0)
    """Speed range of moving threats (m/s), within (0, 50]."""
    dynamic_lead_range: tuple[float, float] = (12.0, 22.0)
    """Arc distance from the trigger point to the point where a moving threat would meet the UAV (m)."""
    crossing_angle_range: tuple[float, float] = (math.pi / 2, math.pi / 2)
    """Angle between a crossing threat's velocity and the route tangent at the meeting point (rad), drawn
    uniformly per crossing threat, within (0, π): π/2 crosses perpendicularly (the default), below it the
    threat moves the UAV's way, above it against it. A range with lo == hi is not drawn (no random number)."""

    # --- wind and imperfect sensing: all off by default (then no random number is drawn) ---------------
    # (``uav_threat_env.wind``, ``uav_threat_env.sensing``: what each models and leaves out)
    wind_speed: float = 0.0
    """Steady wind (m/s), in [0, ``MAX_WIND_SPEED`` = 20]; blows toward ``wind_direction``. It adds to the UAV's
    velocity over the ground (the UAV holds its airspeed and heading). 0: none."""
    wind_direction: float = 0.0
    """Direction the steady wind blows toward (rad, world frame, counter-clockwise from +x), in [-π, π]."""
    gust_intensity: float = 0.0
    """Standard deviation of each horizontal gust component (m/s), in [0, ``MAX_GUST_INTENSITY`` = 10]: a
    stationary Ornstein–Uhlenbeck process per component (the first-order Dryden form). 0: no gusts."""
    gust_time_constant: float = 2.0
    """Correlation time of the gusts (s), in [0.01, 100]; Dryden's L / V (turbulence scale length over
    airspeed)."""
    threat_position_noise: float = 0.0
    """Standard deviation of the error on each sensed threat position component (m), in [0, 10], drawn afresh
    every step. 0: exact."""
    threat_velocity_noise: float = 0.0
    """Standard deviation of the error on each sensed threat velocity component (m/s), in [0, 10], drawn afresh
    every step. 0: exact."""
    missed_detection_probability: float = 0.0
    """Probability that a threat the sensor could see is missed in a step (independent per threat and step),
    in [0, 0.95]."""
    detection_latency: float = 0.0
    """Time from a threat's appearance in the world to its first detection (s), in [0, 10]."""
    sensor_fov: float = math.pi
    """Half-angle of the threat sensor's field of view about the UAV's heading (rad), in (0, π]; a threat is
    sensed when part of its circle lies within it (and within ``sensor_range``). π: all around."""
    position_noise: float = 0.0
    """Standard deviation of the error on each component of the UAV's estimated position (m), in [0, 10], drawn
    afresh every step; the observation and ``planner_view()`` report the estimate, the physics flies the truth."""
    heading_noise: float = 0.0
    """Standard deviation of the error on the UAV's estimated heading (rad), in [0, π/4], drawn afresh every
    step."""

    scenario: str | None = None
    """A preset map and threats after the paper's figures (``uav_threat_env.scenarios.SCENARIOS``, e.g.
    'paper-1-left'); None draws random maps. A scenario fixes the map and threat fields; the name, those
    fields and the preset's route are checked when the env is made (``uav_threat_env.world.scenario_for``)."""

    # --- observation ---------------------------------------------------------------------------------
    route_lookahead_points: int = 5
    """Route points ahead in the observation (K), in [1, 100]."""
    route_lookahead_spacing: float = 5.0
    """Arc spacing of the look-ahead points (m), in [route_spacing, world_size], rounded to a whole number of
    route samples."""
    observed_obstacles: int = 4
    """Nearest known obstacles in the observation, in [1, 500]."""
    observed_threats: int = 3
    """Nearest visible threats in the observation, in [1, 200]."""
    lidar_rays: int = 0
    """Range-scan rays appended to the observation (``uav_threat_env.lidar``), in [0, 360]; 0: none."""
    lidar_fov: float = math.pi
    """Half-angle the range scan's rays span about the heading (rad), in (0, π]: π all around (the default),
    below it the rays spread evenly over [-lidar_fov, lidar_fov]."""
    approach_threats: int = 0
    """Nearest visible threats whose closest approach is appended to the observation, in [0, 200]; 0: none."""
    observation_range: float | None = None
    """The distance (m) the observation's positions and clearances (and the range scan's ranges) are divided
    by and saturate at, None or a finite number > 0; None: ``sensor_range``. It scales the observation only:
    which threats are sensed stays ``sensor_range`` and ``sensor_fov``'s. A model flies an env of another
    ``sensor_range`` on its training scale with it (``observation_scale``)."""
    observation_speed_range: float | None = None
    """The speed (m/s) the observation's relative threat velocities are divided by (and saturate at), None or a
    finite number > 0; None: ``max_speed + dynamic_speed_range[1]``. It scales the observation only: threats fly
    at ``dynamic_speed_range``'s speeds. A model flies an env of other threat speeds on its training scale with
    it (``observation_speed_scale``)."""

    # --- rendering -----------------------------------------------------------------------------------
    render_size: tuple[int, int] = (600, 600)
    """Frame width and height (pixels) of ``render()``."""

    # --- reward weights: each finite with |weight| <= MAX_REWARD_WEIGHT = 1e6 ---------------------------
    reward_progress: float = 1.0
    """Per metre of route progress."""
    reward_goal: float = 50.0
    """On reaching the goal."""
    reward_collision: float = -50.0
    """On any collision or leaving the map."""
    reward_control: float = -0.05
    """Times the squared action norm, per step."""
    reward_deviation: float = -0.01
    """Times the cross-track error (m), per step."""

    # --- optional reward terms (0: off; then ``info['rewards']`` has no key for them) -------------------
    shaping_clearance: float = 0.0
    """Per step, times max(0, 1 - min_clearance / shaping_clearance_distance): key ``clearance``."""
    shaping_clearance_distance: float = 3.0
    """Clearance (m) below which ``shaping_clearance`` applies, > 0."""
    shaping_progress: float = 0.0
    """Potential Φ = shaping_progress × route metres − shaping_deviation × |cross-track| (m); the term
    ``shaping`` is γΦ(s') − Φ(s) with Φ = 0 after termination (Ng et al. 1999)."""
    shaping_deviation: float = 0.0
    """See ``shaping_progress``."""
    shaping_gamma: float = 0.99
    """γ of the ``shaping`` term, in (0, 1]; match the agent's discount."""

    @property
    def shaped(self) -> bool:
        """True when an optional reward term is on."""
        return bool(self.shaping_clearance or self.shaping_progress or self.shaping_deviation)

    def __post_init__(self) -> None:
        _coerce_types(self)
        _validate(self)

    @classmethod
    def field_names(cls) -> list[str]:
        """Public field names, the valid keyword arguments of ``gym.make``."""
        return [f.name for f in fields(cls)]

    @classmethod
    def from_kwargs(cls, base: EnvConfig | None = None, **overrides: Any) -> EnvConfig:
        """A config from keyword overrides; unknown names raise ``TypeError`` (``unknown_fields_message``)."""
        valid = cls.field_names()
        unknown = sorted(set(overrides) - set(valid))
        if unknown:
            raise TypeError(unknown_fields_message(unknown, valid))
        return dataclasses.replace(base or cls(), **overrides)

    @property
    def observation_scale(self) -> float:
        """The observation's position scale (m): ``observation_range``, or ``sensor_range`` when None."""
        return self.sensor_range if self.observation_range is None else self.observation_range

    @property
    def observation_speed_scale(self) -> float:
        """The observation's relative-velocity scale (m/s): ``observation_speed_range``, or ``max_speed +
        dynamic_speed_range[1]`` when None."""
        if self.observation_speed_range is None:
            return self.max_speed + self.dynamic_speed_range[1]
        return self.observation_speed_range

    @property
    def route_clearance(self) -> float:
        """Distance the route keeps from every obstacle boundary (m)."""
        return self.uav_radius + self.route_margin


def unknown_fields_message(unknown: list[str], valid: list[str]) -> str:
    """The ``TypeError`` message for keywords that are not fields: Python's own "got an unexpected keyword
    argument 'name'" (the form wrappers such as torchrl's ``GymEnv`` match to drop an optional keyword and
    retry), the closest field name of each, and every valid name."""
    named = []
    for name in unknown:
        close = difflib.get_close_matches(name, valid, n=1)
        named.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    also = f", and {', '.join(named[1:])}" if len(named) > 1 else ""
    return (f"unknown EnvConfig field(s) {unknown}: got an unexpected keyword argument {named[0]}{also}; "
            f"valid names: {', '.join(valid)}")


_EXPECTED = {"int": "an integer", "float": "a real number", "str": "a string", "str | None": "a string or None",
             "float | None": "a real number or None",
             "tuple[float, float]": "a pair of real numbers (tuple, list or array of length 2)",
             "tuple[int, int]": "a pair of integers (tuple, list or array of length 2)"}


def _coerce_types(cfg: EnvConfig) -> None:
    """numpy numbers become Python ones and pairs tuples of them; a value of the wrong type raises TypeError."""
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        if f.type in ("str", "str | None"):
            ok = isinstance(value, str) or (value is None and f.type == "str | None")
        elif f.type in ("int", "float"):
            ok = _is_number(value, f.type)
            if ok:
                object.__setattr__(cfg, f.name, int(value) if f.type == "int" else float(value))
        elif f.type == "float | None":
            ok = value is None or _is_number(value, "float")
            if ok and value is not None:
                object.__setattr__(cfg, f.name, float(value))
        else:
            item = "int" if f.type == "tuple[int, int]" else "float"
            ok = ((isinstance(value, (tuple, list)) or (isinstance(value, np.ndarray) and value.ndim == 1))
                  and len(value) == 2 and all(_is_number(v, item) for v in value))
            if ok:
                object.__setattr__(cfg, f.name, tuple(int(v) if item == "int" else float(v) for v in value))
        if not ok:
            raise TypeError(f"EnvConfig.{f.name}={value!r} has the wrong type {type(value).__name__}; "
                            f"expected {_EXPECTED[f.type]}")


def _is_number(value: Any, kind: str) -> bool:
    """An integer (kind 'int') or real number (kind 'float'), numpy ones included; bools are neither."""
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, numbers.Integral if kind == "int" else numbers.Real)


def check_field(ok: bool, name: str, value: Any, allowed: str) -> None:
    """ValueError naming ``EnvConfig.name``, its value and the allowed range unless ``ok``."""
    if not ok:
        raise ValueError(f"EnvConfig.{name}={value!r} is out of range; allowed: {allowed}")


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_range(cfg: EnvConfig, name: str, low: float, high: float, allowed: str) -> None:
    value = getattr(cfg, name)
    ok = (isinstance(value, tuple) and len(value) == 2 and all(_finite(v) for v in value)
          and low <= value[0] <= value[1] <= high)
    check_field(ok, name, value, f"a pair (lo, hi) with {allowed}")


def _validate(cfg: EnvConfig) -> None:
    positive = {"world_size": 1000.0, "grid_resolution": math.inf, "route_spacing": math.inf, "uav_radius": math.inf,
                "cruise_speed": math.inf, "max_speed": 100.0, "max_acceleration": math.inf,
                "max_yaw_rate": MAX_YAW_RATE, "dt": 1.0, "goal_radius": math.inf, "sensor_range": math.inf,
                "route_lookahead_spacing": math.inf}
    for name, high in positive.items():
        value = getattr(cfg, name)
        bound = " and <= 2π = 6.28319 rad/s (a full turn per second)" if name == "max_yaw_rate" else f" and <= {high:g}"
        check_field(_finite(value) and 0 < value <= high, name, value,
                    "a finite number > 0" + (bound if high < math.inf else ""))
    counts = {"num_obstacles": (0, 500), "num_static_threats": (0, 100), "num_dynamic_threats": (0, 100),
              "max_map_attempts": (1, 100), "route_lookahead_points": (1, 100),
              "observed_obstacles": (1, 500), "observed_threats": (1, 200), "lidar_rays": (0, 360),
              "approach_threats": (0, 200)}
    for name, (low, high) in counts.items():
        value = getattr(cfg, name)
        check_field(low <= value <= high, name, value, f"an integer in [{low}, {high}]")
    for name in ("route_margin", "safety_margin", "start_goal_min_distance"):
        value = getattr(cfg, name)
        check_field(_finite(value) and value >= 0, name, value, "a finite number >= 0")
    for f in fields(cfg):
        if f.name.startswith(("reward_", "shaping_")) and f.name not in ("shaping_clearance_distance",
                                                                       "shaping_gamma"):
            value = getattr(cfg, f.name)
            check_field(_finite(value) and abs(value) <= MAX_REWARD_WEIGHT, f.name, value,
                   f"a finite number in [-{MAX_REWARD_WEIGHT:g}, {MAX_REWARD_WEIGHT:g}] (the reward stays finite)")

    check_field(cfg.observation_range is None or (_finite(cfg.observation_range) and cfg.observation_range > 0),
                "observation_range", cfg.observation_range, "None (the sensor_range) or a finite number > 0 (m)")
    check_field(cfg.observation_speed_range is None
                or (_finite(cfg.observation_speed_range) and cfg.observation_speed_range > 0),
                "observation_speed_range", cfg.observation_speed_range,
                "None (max_speed + dynamic_speed_range[1]) or a finite number > 0 (m/s)")
    check_field(_finite(cfg.shaping_clearance_distance) and cfg.shaping_clearance_distance > 0,
                "shaping_clearance_distance", cfg.shaping_clearance_distance, "a finite number > 0 (m)")
    check_field(_finite(cfg.shaping_gamma) and 0 < cfg.shaping_gamma <= 1, "shaping_gamma", cfg.shaping_gamma,
                "a number in (0, 1]")
    w = cfg.world_size
    edge = ENDPOINT_EDGE_MARGIN
    check_field(w >= 4 * edge, "world_size", w, f">= {4 * edge} m (start and goal keep {edge} m from the edge)")
    usable = START_GOAL_FRACTION * (w - 2 * edge) * math.sqrt(2)
    check_field(cfg.start_goal_min_distance <= usable, "start_goal_min_distance", cfg.start_goal_min_distance,
           f"<= {START_GOAL_FRACTION} × diagonal of the area start and goal are drawn in = {usable:.1f} m "
           "(world_size fixes that area)")
    cells = w / cfg.grid_resolution
    check_field(cells <= MAX_GRID_CELLS_PER_SIDE, "grid_resolution", cfg.grid_resolution,
           f">= world_size / {MAX_GRID_CELLS_PER_SIDE} = {w / MAX_GRID_CELLS_PER_SIDE:g} m (at most "
           f"{MAX_GRID_CELLS_PER_SIDE} A* cells per side; world_size={w:g} m)")
    check_field(w / cfg.route_spacing <= MAX_ROUTE_SAMPLES_PER_SIDE, "route_spacing", cfg.route_spacing,
           f">= world_size / {MAX_ROUTE_SAMPLES_PER_SIDE} = {w / MAX_ROUTE_SAMPLES_PER_SIDE:g} m (it bounds the "
           f"route's samples; world_size={w:g} m)")
    check_field(cfg.goal_radius <= cfg.start_goal_min_distance / 4 or cfg.start_goal_min_distance == 0,
           "goal_radius", cfg.goal_radius,
           f"<= start_goal_min_distance / 4 = {cfg.start_goal_min_distance / 4:.1f} m")
    check_field(cfg.uav_radius >= 0.05, "uav_radius", cfg.uav_radius, ">= 0.05 m (it bounds the physics sub-steps)")
    check_field(cfg.route_margin <= w / 10, "route_margin", cfg.route_margin, f"<= world_size/10 = {w / 10} m")
    check_field(cfg.route_spacing <= min(1.0, cfg.grid_resolution), "route_spacing", cfg.route_spacing,
           f"<= min(1 m, grid_resolution = {cfg.grid_resolution} m): clearance is verified at the samples")
    check_field(cfg.route_spacing <= cfg.route_lookahead_spacing <= w, "route_lookahead_spacing",
           cfg.route_lookahead_spacing, f">= route_spacing = {cfg.route_spacing} m (look-ahead points are "
           f"route samples) and <= world_size = {w:g} m")
    _check_range(cfg, "obstacle_radius_range", 1e-9, w / 4, f"0 < lo <= hi <= world_size/4 = {w / 4} m")
    _check_range(cfg, "threat_radius_range", 1e-9, w / 4, f"0 < lo <= hi <= world_size/4 = {w / 4} m")
    check_field(cfg.uav_radius < w / 10, "uav_radius", cfg.uav_radius, f"< world_size/10 = {w / 10} m")
    check_field(cfg.grid_resolution <= w / 10, "grid_resolution", cfg.grid_resolution,
           f"<= world_size/10 = {w / 10} m")
    check_field(cfg.cruise_speed <= cfg.max_speed, "cruise_speed", cfg.cruise_speed,
           f"<= max_speed = {cfg.max_speed} m/s")
    check_field(cfg.trigger_mode in TRIGGER_MODES, "trigger_mode", cfg.trigger_mode, f"one of {TRIGGER_MODES}")
    check_field(cfg.dynamic_mode in DYNAMIC_MODES, "dynamic_mode", cfg.dynamic_mode, f"one of {DYNAMIC_MODES}")
    _check_range(cfg, "trigger_progress_range", 0.0, 0.9, "0 <= lo <= hi <= 0.9")
    _check_range(cfg, "dynamic_speed_range", 1e-9, 50.0, "0 < lo <= hi <= 50 m/s")
    check_field(0.0 <= cfg.static_lateral_fraction < 1.0, "static_lateral_fraction", cfg.static_lateral_fraction,
           "0 <= value < 1 (the threat must cover the route)")
    size = cfg.render_size
    check_field(isinstance(size, tuple) and len(size) == 2
           and all(isinstance(v, int) and not isinstance(v, bool) and 32 <= v <= 8192 for v in size),
           "render_size", size, "a pair (width, height) of integers in [32, 8192] pixels")
    _validate_disturbances(cfg)
    # A triggered threat must be visible at once: it appears inside the sensor range.
    r_hi = cfg.threat_radius_range[1]
    _check_range(cfg, "static_ahead_range", cfg.uav_radius + r_hi, cfg.sensor_range,
                 f"uav_radius + threat_radius_range[1] = {cfg.uav_radius + r_hi} m <= lo <= hi <= "
                 f"sensor_range = {cfg.sensor_range} m")
    if cfg.num_dynamic_threats or cfg.scenario is not None:
        speed_ratio = 1.0 + cfg.dynamic_speed_range[1] / cfg.cruise_speed
        lead_hi = (cfg.sensor_range - cfg.uav_radius) / speed_ratio
        _check_range(cfg, "dynamic_lead_range", cfg.uav_radius + r_hi, lead_hi,
                     f"uav_radius + threat_radius_range[1] = {cfg.uav_radius + r_hi} m <= lo <= hi <= "
                     f"(sensor_range - uav_radius) / (1 + dynamic_speed_range[1] / cruise_speed) = {lead_hi:.2f} m, "
                     "so a moving threat spawns inside the sensor range")
    _check_range(cfg, "crossing_angle_range", 1e-9, math.pi - 1e-9, "0 < lo <= hi < π rad")
    if cfg.num_dynamic_threats and cfg.dynamic_mode != "along" and cfg.crossing_angle_range[0] < math.pi / 2:
        # at the trigger a crossing threat is lead × |t - (v / cruise_speed) u| from the UAV on a straight route
        # (t the tangent, u its unit velocity); below π/2 that can be small, so the threat must not spawn on it
        cos_lo = math.cos(cfg.crossing_angle_range[0])  # the smallest angle gives the smallest distance
        v_lo, v_hi = cfg.dynamic_speed_range
        ratio = min(max(cos_lo, v_lo / cfg.cruise_speed), v_hi / cfg.cruise_speed)
        factor = math.sqrt(1.0 + ratio * ratio - 2.0 * ratio * cos_lo)
        gap = cfg.dynamic_lead_range[0] * factor
        check_field(gap >= cfg.uav_radius + r_hi - 1e-9, "crossing_angle_range", cfg.crossing_angle_range,
                    f"lo large enough that a crossing threat spawns clear of the UAV: dynamic_lead_range[0] × "
                    f"min |t - (v / cruise_speed) u| = {gap:.2f} m must be >= uav_radius + threat_radius_range[1] "
                    f"= {cfg.uav_radius + r_hi} m; raise lo or dynamic_lead_range[0], or change the speeds")


def _validate_disturbances(cfg: EnvConfig) -> None:
    """The wind and sensing options (``uav_threat_env.wind``, ``uav_threat_env.sensing``)."""
    bounded = {"wind_speed": (MAX_WIND_SPEED, "m/s"), "gust_intensity": (MAX_GUST_INTENSITY, "m/s"),
               "threat_position_noise": (MAX_NOISE, "m"), "threat_velocity_noise": (MAX_NOISE, "m/s"),
               "position_noise": (MAX_NOISE, "m"), "detection_latency": (MAX_LATENCY, "s"),
               "missed_detection_probability": (MAX_MISS_PROBABILITY, ""),
               "heading_noise": (math.pi / 4, "rad")}
    for name, (high, unit) in bounded.items():
        value = getattr(cfg, name)
        check_field(_finite(value) and 0.0 <= value <= high, name, value,
                    f"a finite number in [0, {high:g}]" + (f" {unit}" if unit else ""))
    check_field(_finite(cfg.wind_direction) and -math.pi <= cfg.wind_direction <= math.pi, "wind_direction",
                cfg.wind_direction, "a finite number in [-π, π] rad")
    check_field(_finite(cfg.gust_time_constant) and 0.01 <= cfg.gust_time_constant <= 100.0, "gust_time_constant",
                cfg.gust_time_constant, "a finite number in [0.01, 100] s")
    check_field(_finite(cfg.sensor_fov) and 0.0 < cfg.sensor_fov <= math.pi, "sensor_fov", cfg.sensor_fov,
                "a finite number in (0, π] rad (a half-angle; π: all around)")
    check_field(_finite(cfg.lidar_fov) and 0.0 < cfg.lidar_fov <= math.pi, "lidar_fov", cfg.lidar_fov,
                "a finite number in (0, π] rad (a half-angle; π: all around)")
