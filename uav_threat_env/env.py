"""UAVSuddenThreatEnv: reset, step, reward terms, info, and the public snapshots ``planner_view()`` and
``episode_log()``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uav_threat_env import lidar
from uav_threat_env.arrays import readonly
from uav_threat_env.config import EnvConfig
from uav_threat_env.observation import OBSERVATION_TABLE, ObservationBuilder, ObservationLayout, Sensed
from uav_threat_env.physics import Physics, substeps_for
from uav_threat_env.route import arc_lengths
from uav_threat_env.sensing import Percept, Sensor, sensing_on
from uav_threat_env.threats import ThreatSchedule, draw_schedule, place, preset_specs, schedule_from_specs
from uav_threat_env.view import EpisodeLog, PlannerView
from uav_threat_env.wind import Wind, wind_on
from uav_threat_env.world import ScenarioError, World, draw_world, scenario_for, scenario_world

#: Time limit registered with ``UAVSuddenThreat-v0`` (steps).
MAX_EPISODE_STEPS = 400
#: Names of the reward terms in ``info["rewards"]``: those of the config's ``reward_*`` weights, in order.
REWARD_TERMS = tuple(f.name.removeprefix("reward_") for f in dataclasses.fields(EnvConfig)
                     if f.name.startswith("reward_"))
#: Why a map draw fails at reset: (what the ``ScenarioError`` message counts, the fields that help).
MAP_FAILURES = {
    "endpoints": ("without start and goal start_goal_min_distance apart", ("start_goal_min_distance",)),
    "obstacles": ("without room for the obstacles clear of start and goal",
                  ("num_obstacles", "obstacle_radius_range", "route_margin")),
    "route": ("without a route", ("num_obstacles", "obstacle_radius_range", "route_margin", "uav_radius",
                                  "grid_resolution")),
    "threats": ("without room for the threats on the route",
                ("num_static_threats", "num_dynamic_threats", "threat_radius_range", "trigger_progress_range",
                 "static_ahead_range", "dynamic_lead_range", "route_margin", "start_goal_min_distance")),
}


class UAVSuddenThreatEnv(gym.Env):
    """
    ## Description
    A UAV flies its A*-planned, smoothed route across a square map of known circular obstacles toward a
    goal. Sudden threats appear during the flight — static circles on the route ahead and circles moving at
    constant velocity (head-on along the route, as in the paper's section 3.4, or crossing it) — each placed
    so that a UAV that keeps following its route would be hit. The agent must dodge them and carry on to the
    goal. Physics is pymunk (unicycle kinematics, contacts from pymunk's collision handling); the map,
    route and threat schedule are drawn from the env's ``np_random`` at reset.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``:

    | index | action | unit at ±1 |
    |---|---|---|
    | 0 | forward acceleration | ± ``max_acceleration`` m/s² (speed saturates in [0, ``max_speed``]) |
    | 1 | yaw rate, counter-clockwise positive | ± ``max_yaw_rate`` rad/s |

    Any integer or floating dtype is taken as float64; any other dtype (bool, complex, str, bytes, object,
    datetime, timedelta) raises ``TypeError``. An action that is not a finite 2-vector inside [-1, 1] raises
    ``ValueError``; nothing is clipped.

    ## Observation Space
    A flat float32 ``Box`` in [-1, 1] (speed, progress, goal distance in [0, 1]), body frame (x forward,
    y left); positions and clearances divided by R = ``observation_range`` (default: ``sensor_range``) and
    clipped. Threats that have not appeared, or are beyond ``sensor_range``, are absent (all-zero rows,
    present = 0).

    {observation_table}
    Optional slots after these (``uav_threat_env.lidar``): ``lidar_rays`` ranges (free distance along rays
    at 2π/n steps from straight ahead, or spread over ±``lidar_fov``, to known obstacles, visible threats and
    the map edge, reaching R and / R, in [0, 1]), then for the ``approach_threats`` nearest visible threats:
    time to closest approach / 10 s in [0, 1] and clearance at closest approach / R in [-1, 1].

    ## Rewards
    Sum of weighted terms, each also returned in ``info["rewards"]``: ``progress`` (``reward_progress`` ×
    metres of route arc length gained this step, negative when going back), ``goal`` (``reward_goal`` on
    success), ``collision`` (``reward_collision`` on any collision or leaving the map), ``control``
    (``reward_control`` × |action|²) and ``deviation`` (``reward_deviation`` × cross-track error in m);
    with their ``shaping_*`` weights non-zero also ``clearance`` and the potential-based ``shaping`` (see
    ``EnvConfig``).

    ## Starting State
    At the start of the route, heading along its tangent, at ``cruise_speed`` (8 m/s, the paper's v0).

    ## Episode End
    Terminated on a collision with an obstacle or a threat, on leaving the map, or on reaching the goal
    (within ``goal_radius``). Truncated by the registered time limit (``MAX_EPISODE_STEPS`` = 400 steps, 40 s
    at the default ``dt``). The limit counts steps: with another ``dt`` pass
    ``gym.make(..., max_episode_steps=round(40 / dt))`` to keep 40 s (the wrapped env cannot see the limit).

    ## Info
    Every key is present at reset and at every step, each always of one type (so a vector env's info arrays keep
    one dtype): ``rewards`` (dict of float terms), ``cost`` (float: 1.0 when ``min_clearance`` <
    ``safety_margin``, else 0.0), ``is_success`` (bool), ``collision`` (str: "obstacle", "threat" or
    "boundary", "" for none: the names every consumer compares against, false when empty; never None),
    ``min_clearance`` (float, m between the UAV's boundary and the nearest obstacle or visible threat boundary;
    inf when there is none), ``route_progress`` (float, 0–1), ``time`` (float, s), ``visible_threats`` (int),
    ``threat_appeared`` (bool, True on the step a threat appeared).

    ## Vectorising
    ``gym.make_vec("UAVSuddenThreat-v0", num_envs=N)`` gives the batched ``uav_threat_env.vector`` env (its
    ``vector_entry_point``; same episodes as ``vectorization_mode="sync"``). gymnasium refuses ``wrappers=``
    for a vector entry point ("Cannot use vector_entry_point vectorization mode with the wrappers argument"):
    pass ``vectorization_mode="sync"`` (or "async") with ``wrappers=``, or wrap the batched env in
    ``gymnasium.wrappers.vector`` wrappers. torchrl: ``torchrl.envs.GymEnv("UAVSuddenThreat-v0")`` for one
    env (torchrl's ``SerialEnv``/``ParallelEnv`` batch those); for a gymnasium batch
    ``GymWrapper(gym.make_vec(..., autoreset_mode=AutoresetMode.DISABLED))`` (batched) or ``vector_kwargs=
    {"autoreset_mode": AutoresetMode.DISABLED}`` (sync). torchrl refuses NEXT_STEP, and in SAME_STEP (also
    what ``GymEnv(..., num_envs=N)`` builds) its info reader takes every info key as a tensor, which the
    ``rewards`` dict and the ``collision`` names are not (torchrl 0.14).

    ## Arguments
    ``gym.make("UAVSuddenThreat-v0", render_mode=None, config=None, **overrides)``: any field of
    ``uav_threat_env.EnvConfig`` as a keyword (an unknown name raises ``TypeError`` in Python's own "got an
    unexpected keyword argument" form, with the closest field and the valid ones; a value of the wrong type
    raises ``TypeError``, a value out of range ``ValueError``, naming the field and the allowed range). A
    valid config for which ``reset`` cannot draw a map in ``max_map_attempts`` draws raises
    ``uav_threat_env.ScenarioError`` (a ``RuntimeError``) naming the fields to change.

    ``render_sensed=True`` (keyword of ``gym.make``, or set ``env.unwrapped.render_sensed``): frames also show what
    the UAV senses, over the truth (``uav_threat_env.render``).

    ``reset`` and ``step`` after ``close()`` raise ``gymnasium.error.ClosedEnvironmentError``.

    ## Wind and imperfect sensing
    Off by default. The ``wind_*`` and ``gust_*`` fields add a steady wind and Ornstein–Uhlenbeck gusts to the
    UAV's velocity over the ground (``uav_threat_env.wind``); the sensing fields (``threat_position_noise``,
    ``threat_velocity_noise``, ``missed_detection_probability``, ``detection_latency``, ``sensor_fov``,
    ``position_noise``, ``heading_noise``) change what the observation and ``planner_view()`` report, alike
    (``uav_threat_env.sensing``). The truth — physics, rewards, ``info`` (``min_clearance``, ``cost`` and
    ``visible_threats`` count the threats that have appeared within ``sensor_range``), ``episode_log()`` and
    ``true_view()`` — is unchanged by sensing. Their random numbers come from generators derived from
    ``np_random`` without drawing from it, so a seed draws the same map and threats with or without them.

    ## Version History
    * v0: initial release. ``info["collision"]`` is "" rather than None when there is none (0.5).
    * ``UAVSuddenThreatLidar-v0`` (named ``UAVSuddenThreat-v1`` in 0.4, an id kept one release as a deprecated
      alias): ``uav_threat_env.LIDAR_DEFAULTS``, a range scan (``lidar_rays`` 32) and the nearest threats'
      closest approach (``approach_threats`` 3) appended to the observation. Same dynamics, rewards and
      scenarios.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, config: EnvConfig | None = None, *,
                 render_sensed: bool = False, **overrides: Any):
        if config is not None and not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig or None, got {type(config).__name__}")
        if not isinstance(render_sensed, bool):
            raise TypeError(f"render_sensed must be True or False, got {render_sensed!r}")
        self.config = EnvConfig.from_kwargs(config, **overrides)
        self.render_sensed = render_sensed
        """Frames also show what the UAV senses (``uav_threat_env.render``); may be changed at any time."""
        self._scenario = scenario_for(self.config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not supported; valid: None, "
                             f"{', '.join(map(repr, self.metadata['render_modes']))}")
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.config.dt}
        self._observations = ObservationBuilder(ObservationLayout.from_config(self.config))
        self.observation_space = self._observations.layout.space()
        self._extra = feature_options(self.config)
        if self._extra:
            self.observation_space = extended_space(self.observation_space, self.config)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._no_ids = np.empty(0, dtype=np.int64)
        self._position = np.empty(2)  # the UAV's position as _sense() last read it from the physics
        # a threat is visible when its boundary is within sensor_range of the UAV's centre: clearance (boundary
        # to boundary, m) at most this
        self._visible_clearance = self.config.sensor_range - self.config.uav_radius
        self.world: World | None = None
        self.schedule: ThreatSchedule | None = None
        self.overlay = None
        self._renderer = None
        self._closed = False

    # --- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._require_open()
        if not (options is None or isinstance(options, dict)):
            raise TypeError(f"reset options must be None or a dict, got {type(options).__name__}: {options!r}")
        if options:
            raise ValueError(f"reset options {sorted(options)} are not supported; pass None or {{}}")
        super().reset(seed=seed)
        cfg = self.config
        # the wind's and the sensor's generators: derived from np_random's state without drawing from it, so the
        # map and threats of a seed are the same with the options on or off
        self._wind_rng = self._derived_rng(1) if wind_on(cfg) else None
        self._sensor_rng = self._derived_rng(2) if sensing_on(cfg) else None
        if self._scenario is not None:
            world = scenario_world(cfg, self._scenario)
            schedule = schedule_from_specs(cfg, world.route, preset_specs(self._scenario.threats, world.route.length))
        else:
            world, schedule = self._draw(cfg)
        self.world, self.schedule = world, schedule
        self._start_episode()
        if self.config.shaped:
            self._potential = self._shaping_potential()
        return self._first_observation()

    def _derived_rng(self, jumps: int) -> np.random.Generator:
        """A generator on ``np_random``'s state jumped ahead ``jumps`` × 2^127 draws: a stream of its own, fixed by
        the seed, that leaves ``np_random`` as it was."""
        bit_generator = self.np_random.bit_generator
        if not hasattr(bit_generator, "jumped"):
            raise TypeError(f"wind and sensing options need an np_random whose bit generator can jump ahead (PCG64, "
                            f"as gymnasium seeds it), got {type(bit_generator).__name__}")
        return np.random.Generator(bit_generator.jumped(jumps))

    def _draw(self, cfg: EnvConfig) -> tuple[World, ThreatSchedule]:
        """A random map with a route and placeable threats, redrawn up to ``max_map_attempts`` times; raises
        ``ScenarioError`` naming the fields to change when every draw fails."""
        failures = dict.fromkeys(MAP_FAILURES, 0)
        for _ in range(cfg.max_map_attempts):
            world = draw_world(cfg, self.np_random)
            if isinstance(world, str):
                failures[world] += 1
                continue
            schedule = draw_schedule(cfg, self.np_random, world.route, world.obstacles, world.goal)
            if schedule is not None:
                return world, schedule
            failures["threats"] += 1
        counts = ", ".join(f"{n} {MAP_FAILURES[kind][0]}" for kind, n in failures.items() if n)
        fields = ", ".join(dict.fromkeys(f for kind, n in failures.items() if n for f in MAP_FAILURES[kind][1]))
        raise ScenarioError(f"no map drawn in max_map_attempts={cfg.max_map_attempts} draws ({counts}); change "
                            f"{fields}, or raise max_map_attempts")

    def _start_episode(self) -> None:
        """Episode state for the drawn world and schedule: physics, clocks, per-episode tables."""
        cfg, world, schedule = self.config, self.world, self.schedule
        route = world.route
        self._views = None  # made by _episode_views() when first asked for
        # Obstacle centres then appeared threats' centres (moved each step), with their radius + UAV radius.
        self._n_obstacles = len(world.obstacles)
        self._circles = np.zeros((self._n_obstacles + len(schedule), 2))
        self._circles[: self._n_obstacles] = world.obstacles[:, :2]
        self._reach = np.concatenate([world.obstacles[:, 2], schedule.radius]) + cfg.uav_radius
        self._threat_velocity = schedule.velocity.copy()
        self._observations.start_episode(world.obstacles[:, 2], schedule.radius, schedule.dynamic)
        self._route_headings = route.headings.tolist()  # Python floats: cheaper to index and compute with
        spacing = route.length / (len(route.points) - 1)
        # The projection moves at most max_speed * dt per step: search that many segments, plus two.
        self._project_window = math.ceil(cfg.max_speed * cfg.dt / spacing) + 2
        self._route_spacing = spacing
        stride = max(1, round(cfg.route_lookahead_spacing / spacing))
        steps = stride * np.arange(1, cfg.route_lookahead_points + 1)
        last = len(route.points) - 1
        # (M, K, 2): the K look-ahead points for each route index, so a step only indexes it
        self._ahead = route.points[np.minimum(np.arange(last + 1)[:, None] + steps[None, :], last)]
        self.physics = Physics(world.obstacles, cfg.world_size, cfg.uav_radius, world.start,
                               float(route.headings[0]), cfg.cruise_speed)
        self.time = 0.0
        self.steps = 0
        # The route begins at world.start (plan_route keeps its endpoints), so its nearest point is on
        # segment 0 at distance 0: the windowed search from there finds what the full one would, cheaper.
        self.route_s, self.cross_track, self._route_index = route.project(world.start, hint=0,
                                                                          window=self._project_window)
        self.appear_time = np.full(len(schedule), np.nan)
        self._next_threat = 0
        self._next_trigger = float(schedule.trigger[0]) if len(schedule) else math.inf
        self._progress_triggers = schedule.trigger_mode == "progress"
        self._fastest_threat = 0.0
        self.collision: str | None = None
        self.trail = [tuple(map(float, world.start))]
        self.cumulative_reward = 0.0
        self.overlay = None
        self.event: str | None = None
        self.wind = Wind(cfg, self._wind_rng) if self._wind_rng is not None else None
        """The episode's wind (``uav_threat_env.wind.Wind``), None without one."""
        self._sensor = Sensor(cfg, len(schedule), self._sensor_rng) if self._sensor_rng is not None else None
        self._percept: Percept | None = None  # what the UAV senses now, with a sensor
        self._estimate: tuple[float, float, int] | None = None  # route s, cross-track, segment of the estimate

    def _episode_views(self) -> dict[str, np.ndarray]:
        """Read-only views of the episode's fixed arrays for planner_view() and episode_log(), made on first
        use: stable identity within the episode, and no way back to writing."""
        if self._views is None:
            world, route = self.world, self.world.route
            self._views = {"route": readonly(route.points, copy=False),
                           "route_arc": readonly(arc_lengths(route.points)),
                           "obstacles": readonly(world.obstacles, copy=False),
                           "goal": readonly(world.goal, copy=False), "start": readonly(world.start, copy=False),
                           "raw_route": readonly(route.raw, copy=False)}
        return self._views

    def _first_observation(self) -> tuple[np.ndarray, dict]:
        threat_appeared = self._trigger_threats()
        sensed = self._sense()
        rewards = dict.fromkeys(REWARD_TERMS, 0.0)
        return self._observation(sensed), self._info(sensed, threat_appeared, success=False, rewards=rewards)

    def _require_open(self) -> None:
        if self._closed:
            raise gym.error.ClosedEnvironmentError("this env was closed; make a new one to step or reset")

    def _require_reset(self) -> None:
        if self.world is None:
            raise gym.error.ResetNeeded("call reset() before step() or planner_view()")

    def step(self, action):
        self._require_open()
        self._require_reset()
        accel, yaw = self._validate_action(action)
        cfg = self.config
        physics = self.physics
        acceleration = accel * cfg.max_acceleration
        fastest = min(max(physics.speed, physics.speed + acceleration * cfg.dt), cfg.max_speed) + self._fastest_threat
        window = self._project_window
        if self.wind is None:
            substeps = substeps_for(fastest, cfg.dt, cfg.uav_radius)
            elapsed = physics.step(acceleration, yaw * cfg.max_yaw_rate, cfg.dt, substeps, cfg.max_speed)
        else:  # the wind adds up to its speed to the UAV's over the ground: more sub-steps, a wider projection
            wind = self.wind.velocity
            gust = math.hypot(*wind)
            substeps = substeps_for(fastest + gust, cfg.dt, cfg.uav_radius)
            elapsed = physics.step(acceleration, yaw * cfg.max_yaw_rate, cfg.dt, substeps, cfg.max_speed, wind)
            window += math.ceil(gust * cfg.dt / self._route_spacing)
            self.wind.advance(cfg.dt)
        self.time += elapsed
        if self._next_threat:  # appeared threats move on at constant velocity, as pymunk moves them
            k = self._n_obstacles
            self._circles[k : k + self._next_threat] += self._threat_velocity[: self._next_threat] * elapsed
        self.steps += 1
        position = physics.position
        self.trail.append(position)
        previous_s = self.route_s
        self.route_s, self.cross_track, self._route_index = self.world.route.project(
            position, hint=self._route_index, window=window)
        threat_appeared = self._trigger_threats()
        self.collision = physics.contact
        goal = self.world.goal.tolist()  # Python floats: cheaper to compute with than numpy scalars
        reached = math.hypot(position[0] - goal[0], position[1] - goal[1]) <= cfg.goal_radius
        success = reached and self.collision is None
        rewards = self._rewards(self.route_s - previous_s, success, accel, yaw)
        terminated = reached or self.collision is not None
        sensed = self._sense()
        if cfg.shaped:
            rewards.update(self._shaping_terms(sensed, terminated))
        reward = sum(rewards.values())
        self.cumulative_reward += reward
        self.event = ("collision: " + self.collision if self.collision else "goal reached" if success
                      else "threat appeared" if threat_appeared else None)
        info = self._info(sensed, threat_appeared, success, rewards)
        return self._observation(sensed), reward, terminated, False, info

    def _rewards(self, progress: float, success: bool, accel: float, yaw: float) -> dict[str, float]:
        """The weighted reward terms of a step (keys ``REWARD_TERMS``): ``progress`` metres of route gained,
        ``accel`` and ``yaw`` the normalised action; collision and cross-track error from the env's state."""
        cfg = self.config
        return {
            "progress": cfg.reward_progress * progress,
            "goal": cfg.reward_goal if success else 0.0,
            "collision": cfg.reward_collision if self.collision is not None else 0.0,
            "control": cfg.reward_control * (accel * accel + yaw * yaw),
            "deviation": cfg.reward_deviation * abs(self.cross_track),
        }

    def _shaping_potential(self) -> float:
        cfg = self.config
        return cfg.shaping_progress * self.route_s - cfg.shaping_deviation * abs(self.cross_track)

    def _shaping_terms(self, sensed: Sensed, terminated: bool) -> dict[str, float]:
        """The optional terms that are on: ``clearance`` (``shaping_clearance`` × max(0, 1 − clearance /
        ``shaping_clearance_distance``)) and the potential-based ``shaping`` (γΦ(s') − Φ(s), Φ = 0 after
        termination)."""
        cfg = self.config
        terms = {}
        if cfg.shaping_clearance:
            closeness = 1.0 - self._min_clearance(sensed) / cfg.shaping_clearance_distance
            terms["clearance"] = cfg.shaping_clearance * max(0.0, closeness)
        if cfg.shaping_progress or cfg.shaping_deviation:
            potential = 0.0 if terminated else self._shaping_potential()
            terms["shaping"] = cfg.shaping_gamma * potential - self._potential
            self._potential = potential
        return terms

    def _validate_action(self, action) -> tuple[float, float]:
        a = action if type(action) is np.ndarray else np.asarray(action)
        if a.dtype != np.float32 and a.dtype != np.float64:
            if a.dtype.kind not in "iuf":  # bool, complex, str, bytes, object, datetime, timedelta, ...
                raise TypeError(f"action must hold real numbers (an integer or floating dtype), got dtype "
                                f"{a.dtype}: {action!r}")
            a = a.astype(np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got shape {a.shape}: {action!r}")
        accel, yaw = a.tolist()
        if not (-1.0 <= accel <= 1.0 and -1.0 <= yaw <= 1.0):  # NaN fails these comparisons too
            if not (math.isfinite(accel) and math.isfinite(yaw)):
                raise ValueError(f"action must be finite, got {action!r}")
            raise ValueError(f"action must lie in [-1, 1] per component (acceleration, yaw rate), got {action!r}")
        return accel, yaw

    def _trigger_threats(self) -> bool:
        """Make every threat whose trigger has fired appear; True if any did."""
        clock = self.route_s if self._progress_triggers else self.time
        if clock < self._next_trigger:  # the common case: nothing due
            return False
        schedule = self.schedule
        appeared = False
        while self._next_threat < len(schedule) and clock >= schedule.trigger[self._next_threat]:
            i = self._next_threat
            spawn, velocity = schedule.spawn[i], schedule.velocity[i]
            if schedule.trigger_mode == "time":  # placed from where the UAV really is, not where a cruiser would be
                spec = dataclasses.replace(schedule.specs[i], s_trigger=self.route_s)
                spawn, velocity = place(spec, self.world.route, self.config.cruise_speed)
            self._circles[self._n_obstacles + i] = spawn
            self._threat_velocity[i] = velocity
            self.physics.add_threat(i, spawn, velocity, schedule.radius[i])
            self.appear_time[i] = self.time
            self._fastest_threat = max(self._fastest_threat, math.hypot(*velocity))
            self._next_threat += 1
            appeared = True
        self._next_trigger = (float(schedule.trigger[self._next_threat]) if self._next_threat < len(schedule)
                              else math.inf)
        return appeared

    # --- state ---------------------------------------------------------------------------------------
    def threat_states(self) -> np.ndarray:
        """(T, 5) x, y, vx, vy, r of every threat that has appeared (visible or not)."""
        n, k = self._next_threat, self._n_obstacles
        return np.column_stack([self._circles[k : k + n], self._threat_velocity[:n], self.schedule.radius[:n]])

    def _sense(self) -> Sensed:
        """Every known obstacle and appeared threat relative to the UAV, in one pass, and which threats are
        visible: appeared, boundary within ``sensor_range``."""
        n = self._n_obstacles + self._next_threat
        position = self._position
        position[0], position[1] = self.physics.position  # numpy converts a tuple operand more slowly
        offset = self._circles[:n] - position
        clearance = np.hypot(offset[:, 0], offset[:, 1])
        clearance -= self._reach[:n]
        if self._next_threat == 0:
            return Sensed(offset, clearance, self._no_ids)
        return Sensed(offset, clearance, (clearance[self._n_obstacles :] <= self._visible_clearance).nonzero()[0])

    def min_clearance(self) -> float:
        """Distance between the UAV's boundary and the nearest obstacle or visible threat boundary (m)."""
        return self._min_clearance(self._sense())

    def _min_clearance(self, sensed: Sensed) -> float:
        k, clearance, visible = self._n_obstacles, sensed.clearance, sensed.visible
        if len(visible) == self._next_threat:  # nothing hidden: one reduction over all
            return float(np.minimum.reduce(clearance)) if len(clearance) else math.inf
        nearest = float(np.minimum.reduce(clearance[:k])) if k else math.inf
        return min(nearest, float(np.minimum.reduce(clearance[k + visible]))) if len(visible) else nearest

    def _observation(self, sensed: Sensed) -> np.ndarray:
        if self._sensor is not None:
            return self._sensed_observation(sensed)
        route = self.world.route
        physics = self.physics
        observation = self._observations.build(self._position, physics.heading, physics.speed,
                                               self._route_headings[self._route_index], self.cross_track,
                                               self.route_s / route.length, self.world.goal.tolist(),
                                               self._ahead[self._route_index], sensed, self._threat_velocity)
        if not self._extra:
            return observation
        extra = lidar.features(self._position, physics.heading, physics.speed, self.world.obstacles,
                               self.threat_states()[sensed.visible], **self._extra)
        return np.concatenate([observation, extra.astype(np.float32)])

    def _sensed_observation(self, sensed: Sensed) -> np.ndarray:
        """The observation with imperfect sensing (``uav_threat_env.sensing``): a new ``Percept`` from the truth
        ``sensed``, kept for ``planner_view()``, and the observation of the estimated UAV state and threats."""
        cfg, physics, route = self.config, self.physics, self.world.route
        n, k = self._next_threat, self._n_obstacles
        truth = self.threat_states()
        percept = self._sensor.perceive(self.time, self._position, physics.heading, truth[:, :2], truth[:, 2:4],
                                        truth[:, 4], self.appear_time[:n], sensed.visible)
        self._percept = percept
        if cfg.position_noise:
            self._estimate = route.project(percept.position)
        else:
            self._estimate = (self.route_s, self.cross_track, self._route_index)
        s, cross_track, index = self._estimate
        circles = self._circles[: k + n].copy()
        circles[k:] = percept.threat_position
        offset = circles - percept.position
        clearance = np.hypot(offset[:, 0], offset[:, 1]) - self._reach[: k + n]
        estimated = Sensed(offset, clearance, percept.ids)
        observation = self._observations.build(percept.position, percept.heading, physics.speed,
                                               self._route_headings[index], cross_track, s / route.length,
                                               self.world.goal.tolist(), self._ahead[index], estimated,
                                               percept.threat_velocity)
        if not self._extra:
            return observation
        extra = lidar.features(percept.position, percept.heading, physics.speed, self.world.obstacles,
                               self._sensed_threats()[percept.ids], **self._extra)
        return np.concatenate([observation, extra.astype(np.float32)])

    def _sensed_threats(self) -> np.ndarray:
        """(A, 5) x, y, vx, vy, r of every appeared threat as the percept estimates it."""
        p = self._percept
        return np.column_stack([p.threat_position, p.threat_velocity, self.schedule.radius[: self._next_threat]])

    def _info(self, sensed: Sensed, threat_appeared: bool, success: bool, rewards: dict) -> dict:
        clearance = self._min_clearance(sensed)
        return {
            "rewards": rewards,
            "cost": 1.0 if clearance < self.config.safety_margin else 0.0,
            "is_success": success,
            "collision": self.collision or "",
            "min_clearance": clearance,
            "route_progress": self.route_s / self.world.route.length,
            "time": self.time,
            "visible_threats": len(sensed.visible),
            "threat_appeared": threat_appeared,
        }

    # --- rendering -----------------------------------------------------------------------------------
    def set_overlay(self, **overlay: Any) -> None:
        """Hand the renderer what a policy is thinking: ``uav_threat_env.render.Overlay``'s fields as
        keywords (e.g. ``paths=(N, P, 2) array, chosen=index, labels=...``). Cleared on reset."""
        from uav_threat_env.render import Overlay

        self.overlay = Overlay(**overlay)

    def clear_overlay(self) -> None:
        """Remove the policy overlay."""
        self.overlay = None

    def render(self):
        """An (H, W, 3) uint8 frame for ``render_mode='rgb_array'``; draws to a window for 'human'."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array' or 'human' "
                            "to gym.make")
            return None
        if self.world is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self._renderer is None:
            from uav_threat_env.render import Renderer

            self._renderer = Renderer(self.config, self.render_mode)
        return self._renderer.render(self)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_renderer"] = None  # windows and canvases are rebuilt on demand, not copied
        return state

    def close(self) -> None:
        """Close the window or canvas, if any; ``reset`` and ``step`` raise ``ClosedEnvironmentError`` after."""
        self._closed = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def planner_view(self) -> PlannerView:
        """An immutable snapshot of what a classical planner may know now: with imperfect sensing
        (``uav_threat_env.sensing``) the UAV's estimated state and the threats it senses, as in the
        observation; otherwise the truth (``true_view()``)."""
        self._require_reset()
        if self._sensor is None:
            return self.true_view()
        p = self._percept
        ids = p.ids.copy()
        return self._view(tuple(p.position.tolist()), p.heading, self._estimate[0], ids, self._sensed_threats()[ids])

    def true_view(self) -> PlannerView:
        """``planner_view()`` of the truth: the UAV's true state and the threats that have appeared within the
        sensor range. For rendering and analysis; a policy reads ``planner_view()``."""
        self._require_reset()
        ids = self._sense().visible.copy()
        return self._view(self.physics.position, self.physics.heading, self.route_s, ids, self.threat_states()[ids])

    def _view(self, position, heading: float, route_s: float, ids: np.ndarray, threats: np.ndarray) -> PlannerView:
        cfg = self.config
        physics = self.physics
        ids.flags.writeable = False
        views = self._episode_views()
        c, s = math.cos(heading), math.sin(heading)
        return PlannerView(
            time=self.time,
            uav_position=readonly(position),
            uav_velocity=readonly((physics.speed * c, physics.speed * s)),
            uav_heading=heading, uav_speed=physics.speed, uav_radius=cfg.uav_radius,
            route=views["route"], route_arc=views["route_arc"], route_s=float(route_s),
            obstacles=views["obstacles"], threats=readonly(threats), threat_ids=ids,
            threat_kinds=tuple(self.schedule.kind[i] for i in ids.tolist()), goal=views["goal"], dt=cfg.dt,
            cruise_speed=cfg.cruise_speed, max_speed=cfg.max_speed, max_acceleration=cfg.max_acceleration,
            max_yaw_rate=cfg.max_yaw_rate, world_size=cfg.world_size, sensor_range=cfg.sensor_range)


    def episode_log(self) -> EpisodeLog:
        """An immutable record of the episode so far, for rendering and analysis."""
        self._require_reset()
        n = self._next_threat
        views = self._episode_views()
        return EpisodeLog(
            start=views["start"], raw_route=views["raw_route"], trail=readonly(self.trail),
            steps=self.steps, time=self.time, episode_return=self.cumulative_reward, event=self.event,
            collision=self.collision, min_clearance=self.min_clearance(),
            appear_times=readonly(self.appear_time[:n]), threats=readonly(self.threat_states()),
            threat_kinds=self.schedule.kind[:n])


def feature_options(cfg: EnvConfig) -> dict:
    """``lidar.features`` keywords of a config's optional observation slots, on the observation's scale
    (``observation_scale``: the scan reaches it); {} when it has none."""
    if not (cfg.lidar_rays or cfg.approach_threats):
        return {}
    return {"lidar_rays": cfg.lidar_rays, "approach_threats": cfg.approach_threats, "world_size": cfg.world_size,
            "uav_radius": cfg.uav_radius, "scale": cfg.observation_scale, "horizon": lidar.APPROACH_HORIZON,
            "directions": lidar.ray_directions(cfg.lidar_rays, cfg.lidar_fov)}


def extended_space(space: spaces.Box, cfg: EnvConfig) -> spaces.Box:
    """``space`` with the optional slots appended: ranges and times to closest approach in [0, 1], clearances
    at closest approach in [-1, 1]."""
    low = [np.zeros(cfg.lidar_rays)] + [np.array((0.0, -1.0))] * cfg.approach_threats
    low = np.concatenate([space.low, *low]).astype(np.float32)
    high = np.concatenate([space.high, np.ones(lidar.feature_size(cfg.lidar_rays, cfg.approach_threats))])
    return spaces.Box(low=low, high=high.astype(np.float32), dtype=np.float32)


UAVSuddenThreatEnv.__doc__ = UAVSuddenThreatEnv.__doc__.replace(
    "{observation_table}", OBSERVATION_TABLE.replace("\n", "\n    "))
