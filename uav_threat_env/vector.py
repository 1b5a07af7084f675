"""UAVSuddenThreatVectorEnv: N copies of ``UAVSuddenThreat-v0`` stepped in one batched call, the env's
``vector_entry_point`` (``gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point")``).

Why a second implementation of ``env.step``: stepping N single envs costs N pymunk spaces and N Python
passes per step; here physics, projection, sensing, rewards and observations are array operations over
the batch. The step is re-implemented (not shared) because the single env works on Python floats and one
pymunk space; ``tests/test_vector.py`` pins it to the single env: same seeds give the same episodes as
``vectorization_mode="sync"`` (observations bit for bit, rewards, terminations, truncations, info).

How the pieces match the single env:

* Resets call the functions ``env.reset`` draws with (``draw_world``, ``draw_schedule``, or a preset's
  ``scenario_world``), in its order, with each copy's own ``np_random`` seeded as ``env.reset(seed=...)``
  seeds it (``reset(seed=s)`` seeds copy i with ``s + i``, as gymnasium's sync vector env does); a failed
  draw raises the single env's own ``ScenarioError``. The first observation and info are the step's
  batched code. A preset's fixed map is planned once.
* Physics is pymunk's integration replayed in numpy: per sub-step the UAV's velocity is set from speed
  and heading and positions advance ``p += v * h`` (threats too), then chipmunk's narrow-phase tests run
  on the new positions (circle-circle ``distsq < (r1 + r2)^2``; circle-segment against the closest point
  of each boundary segment). All sub-steps of a step are computed at once; sub-step counts differ per
  copy (masked). When contacts of several kinds begin in the same sub-step, the kind pymunk reports
  depends on its bounding-box tree; that copy's episode is then replayed on a single env to ask pymunk
  (rare: an episode ends at its first contact).
* Scalar functions whose numpy versions round differently from ``math`` (``atan2``, ``hypot``) are
  evaluated with ``math`` per copy, so states stay bit-identical.
* The observation is on the single env's scales (``ObservationLayout.from_config``: ``observation_range`` and
  ``observation_speed_range`` too).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uav_threat_env.arrays import readonly
from uav_threat_env.config import EnvConfig
from uav_threat_env.env import MAX_EPISODE_STEPS, REWARD_TERMS, UAVSuddenThreatEnv
from uav_threat_env.observation import EGO_SIZE, ObservationLayout
from uav_threat_env.physics import BOUNDARY, CONTACT_KIND, OBSTACLE, THREAT
from uav_threat_env.route import arc_lengths
from uav_threat_env.sensing import disturbances_on
from uav_threat_env.threats import draw_schedule, place, preset_specs, schedule_from_specs
from uav_threat_env.view import EpisodeLog, PlannerView
from uav_threat_env.world import ScenarioError, draw_world, scenario_for, scenario_world

#: Collision codes of the batch (0: none) and their ``info["collision"]`` names.
_KINDS = (None, CONTACT_KIND[OBSTACLE], CONTACT_KIND[THREAT], CONTACT_KIND[BOUNDARY])
_NONE, _OBSTACLE, _THREAT, _BOUNDARY = range(4)
#: ``info["collision"]`` of each code, as ``env.step`` reports it ("" for none).
_KIND_NAMES = np.array(("",) + _KINDS[1:], dtype=object)
#: Events of ``EpisodeLog.event`` other than collisions.
_GOAL, _APPEARED = 1, 2
#: Why step refuses after a reset or step that raised part-way.
_UNFINISHED = "the last {} raised part-way, leaving the copies inconsistent"
#: Calls ``call(name)`` answers per copy.
CALLS = ("planner_view", "episode_log", "min_clearance")


#: EnvConfig options (off when 0) that only the single env computes: the optional observation slots
#: (``uav_threat_env.lidar``) and reward terms.
UNBATCHED_OPTIONS = ("lidar_rays", "approach_threats", "shaping_clearance", "shaping_progress", "shaping_deviation")


class UAVSuddenThreatVectorEnv(VectorEnv):
    """``num_envs`` copies of ``UAVSuddenThreatEnv`` (see its docstring for spaces, rewards, info and
    episode end) as a gymnasium ``VectorEnv``.

    ``UAVSuddenThreatVectorEnv(num_envs=1, render_mode=None, config=None, max_episode_steps=400,
    autoreset_mode=AutoresetMode.NEXT_STEP, **overrides)``: config keywords as for ``gym.make``; the time
    limit counts steps per copy (None: none). ``autoreset_mode`` is any of gymnasium's three: NEXT_STEP
    (the default: a copy that ended is reset by the next ``step``, whose reward is 0 and whose action is
    ignored), SAME_STEP (reset within the step; ``info["final_obs"]`` and ``info["final_info"]`` hold the
    ended episode's last observation and info) or DISABLED (``reset(options={"reset_mask": mask})``
    resets the chosen copies; stepping a copy that ended raises). ``reset_mask`` works in every mode.

    Actions are ``(num_envs, 2)``, validated per copy as ``env.step`` validates (no clipping; the error
    names the copy). ``info`` is a dict of arrays with ``_key`` masks, as gymnasium's sync vector env
    builds it. ``render()`` draws copy 0 (``render_mode="rgb_array"``); ``planner_views()`` (or
    ``call("planner_view")``) returns a ``PlannerView`` per copy.

    A ``reset`` or ``step`` that raises part-way (a ``ScenarioError`` from one copy's draw) leaves the copies
    inconsistent: ``step``, a masked ``reset`` and the snapshots then raise ``ResetNeeded`` until a full
    ``reset()``. ``reset`` and ``step`` after ``close()`` raise ``ClosedEnvironmentError``, as the sync env's
    copies do.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, config: EnvConfig | None = None,
                 max_episode_steps: int | None = MAX_EPISODE_STEPS,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **overrides: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(
                max_episode_steps, (int, np.integer)) or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
        modes = {m.value: m for m in AutoresetMode}
        if not (isinstance(autoreset_mode, AutoresetMode) or autoreset_mode in modes):
            raise ValueError(f"autoreset_mode must be an AutoresetMode or one of {sorted(modes)}, got "
                             f"{autoreset_mode!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not supported by the vector env; valid: None, "
                             f"{', '.join(map(repr, self.metadata['render_modes']))} (it draws copy 0)")
        first = UAVSuddenThreatEnv(config=config, **overrides)  # validates config and overrides, as gym.make
        self.config = cfg = first.config
        unbatched = [name for name in UNBATCHED_OPTIONS if getattr(cfg, name)]
        if unbatched:
            raise ValueError(f"the batched env does not compute {', '.join(unbatched)} (set to "
                             f"{', '.join(repr(getattr(cfg, n)) for n in unbatched)}); leave them at 0, or use "
                             f"gym.make_vec(..., vectorization_mode='sync')")
        disturbed = disturbances_on(cfg)
        if disturbed:
            raise ValueError(f"the batched env does not compute the wind and sensing options {', '.join(disturbed)}; "
                             f"leave them off, or use gym.make_vec(..., vectorization_mode='sync')")
        self._scenario = scenario_for(cfg)
        self._scenario_world = None  # a preset's map and route, planned once (env.reset plans it every time)
        self.num_envs = n = int(num_envs)
        self.np_randoms: list[np.random.Generator | None] = [None] * n
        """Each copy's ``np_random``, seeded as a single env's ``reset(seed=...)`` seeds its own."""
        self._draw_states: list[dict | None] = [None] * n
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.autoreset_mode = modes.get(autoreset_mode, autoreset_mode)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / cfg.dt, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._layout = layout = ObservationLayout.from_config(cfg)
        self._route_slice, self._obstacle_slice = layout.route_slice, layout.obstacle_slice
        self._threat_slice = layout.threat_slice
        self._renderer = None
        self._worlds: list = [None] * n
        self._schedules: list = [None] * n
        self._views: list = [None] * n
        self._ready = False
        self._unfinished: str | None = None  # why the batch's state is inconsistent: a reset or step that raised
        self.replays = 0
        """How many contacts were asked of pymunk by replaying an episode (see ``_replayed_contact``)."""

    # --- episodes ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Reset every copy (or those of ``options["reset_mask"]``): copy i with ``seed + i`` for an int
        seed, ``seed[i]`` for a list, unseeded for None. Returns the batch's observations and info."""
        self._require_open()
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):  # bools too: True is 1, as the sync env and env.reset take it
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple)) and len(seed) == n:
            seeds = list(seed)
        else:
            raise ValueError(f"seed must be None, an int or a list of {n} ints or None, got {seed!r}")
        if not (options is None or isinstance(options, dict)):
            raise TypeError(f"reset options must be None or a dict, got {type(options).__name__}: {options!r}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"reset options {sorted(options)} are not supported; pass None, {{}} or "
                             "{'reset_mask': (num_envs,) bool array}")
        if mask is None:
            mask = np.ones(n, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options['reset_mask'] must be a ({n},) bool numpy array with a True value, got "
                             f"{mask!r}")
        elif not self._ready or self._unfinished:
            raise gym.error.ResetNeeded(f"{self._unfinished or 'no reset() yet'}: call reset() without reset_mask "
                                        "first")
        if isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
        # while copies change: if a copy's draw raises (ScenarioError) the others may be half-loaded, so step and
        # a masked reset refuse until a full reset finishes
        self._unfinished = _UNFINISHED.format("reset()")
        obs, info = self._reset_copies(np.flatnonzero(mask).tolist(), seeds)
        self._obs[mask] = obs[mask]
        self._done[mask] = False
        self._unfinished = None
        return self._obs.copy(), _masked(_select(info, mask), mask)

    def _require_open(self) -> None:
        if self.closed:
            raise gym.error.ClosedEnvironmentError("this vector env was closed; make a new one to step or reset")

    def _reset_copies(self, indices: list[int], seeds: list[int | None]) -> tuple[np.ndarray, dict]:
        """Draw and load a new episode for each copy of ``indices`` (``seeds`` by copy index); returns the
        observations and info arrays of all copies, valid at ``indices``: what ``env.reset`` returns."""
        appeared = self._start_copies(indices, seeds)
        gx, gy, goal_distance = self._goal_offsets()
        sensed = self._sense()
        rewards = {term: np.zeros(self.num_envs) for term in REWARD_TERMS}
        return (self._observe(sensed, goal_distance, gx, gy),
                self._info(sensed, rewards, np.zeros(self.num_envs, dtype=bool), appeared))

    def _start_copies(self, indices: list[int], seeds: list[int | None]) -> np.ndarray:
        """Draw and load a new episode for each copy of ``indices``; True where a threat appeared at once."""
        for i in indices:
            world, schedule = self._draw(i, seeds[i])
            if not self._ready:
                self._allocate(len(world.obstacles), len(schedule))
            self._load(i, world, schedule)
        appeared = np.zeros(self.num_envs, dtype=bool)
        for i in indices:
            appeared[i] = self._trigger_copy(i)  # threats due at the start, as env.reset triggers them
        return appeared

    def _draw(self, i: int, seed: int | None) -> tuple:
        """Copy i's map, route and threat schedule, drawn with its ``np_random`` by the functions
        ``UAVSuddenThreatEnv.reset`` draws with, in the same order (so the same seed gives the same episode)."""
        cfg = self.config
        if seed is not None or self.np_randoms[i] is None:
            self.np_randoms[i] = seeding.np_random(seed)[0]
        rng = self.np_randoms[i]
        self._draw_states[i] = rng.bit_generator.state
        if self._scenario is not None:
            if self._scenario_world is None:
                self._scenario_world = scenario_world(cfg, self._scenario)
            world = self._scenario_world
            return world, schedule_from_specs(cfg, world.route, preset_specs(self._scenario.threats,
                                                                             world.route.length))
        for _ in range(cfg.max_map_attempts):
            world = draw_world(cfg, rng)
            if isinstance(world, str):
                continue
            schedule = draw_schedule(cfg, rng, world.route, world.obstacles, world.goal)
            if schedule is not None:
                return world, schedule
        raise self._single_env(i)[1]  # the single env's own ScenarioError, naming the fields to change

    def _single_env(self, i: int) -> tuple[UAVSuddenThreatEnv, ScenarioError | None]:
        """A single env reset to copy i's current episode (its ``np_random`` restored to the state before the
        episode's draw), and the ScenarioError of that reset when the draw fails."""
        env = UAVSuddenThreatEnv(config=self.config)
        env.np_random = np.random.Generator(np.random.PCG64())
        env.np_random.bit_generator.state = self._draw_states[i]
        try:
            env.reset()
        except ScenarioError as error:
            return env, error
        return env, None

    def _allocate(self, k: int, t: int) -> None:
        """The batch's arrays for ``k`` obstacles and ``t`` threats per copy (fixed by the config); route
        arrays grow with the longest route seen."""
        n, cfg = self.num_envs, self.config
        self._k, self._t = k, t
        z = np.zeros
        self._obs = z((n, self._layout.size), dtype=np.float32)
        self._pos, self._heading, self._speed = z((n, 2)), z(n), z(n)
        self._time, self._steps = z(n), z(n, dtype=np.int64)
        self._route_s, self._cross, self._index = z(n), z(n), z(n, dtype=np.int64)
        self._next_threat, self._next_trigger, self._fastest = z(n, dtype=np.int64), z(n), z(n)
        self._return, self._done = z(n), z(n, dtype=bool)
        self._collision, self._event = z(n, dtype=np.int64), z(n, dtype=np.int64)
        self._goal = z((n, 2))
        self._threat_radius, self._threat_mind2 = z((n, t)), z((n, t))
        # the env's circles: obstacles then threats (moved per step, as env.step moves them), radius + r_uav,
        # and the observation's rows of every obstacle and threat (as ObservationBuilder's tables: per step the
        # body-frame offset, relative velocity, clearance; fixed per episode radius, dynamic, present)
        self._circles, self._reach = z((n, k + t, 2)), z((n, k + t))
        self._obstacle_table, self._threat_table = z((n, k, 5)), z((n, t, 8))
        # pymunk's circles: obstacles then threats (centres, velocities, (r_uav + r)^2; -1 until it appears)
        self._bodies, self._body_velocity, self._mind2 = z((n, k + t, 2)), z((n, k + t, 2)), z((n, k + t))
        self._trigger = z((n, t))
        self._spawn, self._threat_velocity = z((n, t, 2)), z((n, t, 2))
        self._appear_time = np.full((n, t), np.nan)
        self._window, self._stride, self._last = z(n, dtype=np.int64), z(n, dtype=np.int64), z(n, dtype=np.int64)
        self._length = np.ones(n)
        self._rows = np.arange(n)
        self._route_cap = 0
        self._grow_route(2)
        self._trail_cap = 0
        self._grow_trail(64)
        self._progress_triggers = cfg.trigger_mode == "progress"
        self._visible_clearance = cfg.sensor_range - cfg.uav_radius
        self._lookahead = np.arange(1, cfg.route_lookahead_points + 1)
        self._span = np.arange(0)[None, :]  # 0, 1, ... for the projection's windows (grown on demand)
        w = cfg.world_size
        corners = np.array([(0.0, 0.0), (w, 0.0), (w, w), (0.0, w)])
        self._seg_a, self._seg_d = corners, np.roll(corners, -1, axis=0) - corners
        self._seg_l2 = np.einsum("ij,ij->i", self._seg_d, self._seg_d)
        self._ready = True

    @property
    def _threat_seen(self) -> np.ndarray:
        """(n, T, 2) the threats' circles, as the env moves them (a view: pickling keeps no views)."""
        return self._circles[:, self._k :]

    @property
    def _threat_reach(self) -> np.ndarray:
        return self._reach[:, self._k :]

    def _grow_route(self, m: int) -> None:
        """Room for routes of ``m`` points (padded arrays keep their contents)."""
        if m <= self._route_cap:
            return
        cap = max(m, 2 * self._route_cap)
        n = self.num_envs

        def grown(name, shape, fill=0.0):
            new = np.full((n, *shape), fill)
            if self._route_cap:
                old = getattr(self, name)
                new[:, : old.shape[1]] = old
            setattr(self, name, new)

        grown("_points", (cap, 2))
        grown("_headings", (cap,))
        grown("_segments", (cap - 1, 7))  # per segment x0, y0, dx, dy, 1/length^2, s0, ds, as Route keeps them
        self._route_cap = cap

    def _grow_trail(self, steps: int) -> None:
        """Room for ``steps`` + 1 trail points and ``steps`` actions per copy."""
        if steps < self._trail_cap:
            return
        cap = max(steps + 1, 2 * self._trail_cap)
        trail, actions = np.zeros((self.num_envs, cap, 2)), np.zeros((self.num_envs, cap, 2))
        if self._trail_cap:
            trail[:, : self._trail_cap], actions[:, : self._trail_cap] = self._trail, self._actions
        self._trail, self._actions, self._trail_cap = trail, actions, cap

    def _load(self, i: int, world, schedule) -> None:
        """Copy i's new episode into the batch, in ``env.reset``'s starting state (before its triggers)."""
        cfg = self.config
        if len(world.obstacles) != self._k or len(schedule) != self._t:
            raise RuntimeError(f"copy {i} drew {len(world.obstacles)} obstacles and {len(schedule)} threats; the "
                               f"batch holds {self._k} and {self._t} (fixed by the config)")
        self._worlds[i], self._schedules[i] = world, schedule
        route = world.route
        self._views[i] = {"route": readonly(route.points, copy=False), "route_arc": None,  # by planner_view
                          "obstacles": readonly(world.obstacles, copy=False), "goal": readonly(world.goal, copy=False),
                          "start": readonly(world.start, copy=False), "raw_route": readonly(route.raw, copy=False)}
        m = len(route.points)
        self._grow_route(m)
        pts = route.points
        d = np.diff(pts, axis=0)
        self._points[i, :m], self._points[i, m:] = pts, pts[-1]
        self._headings[i, :m] = route.headings
        inv_l2 = 1.0 / np.maximum(np.einsum("ij,ij->i", d, d), np.finfo(float).tiny)
        seg = self._segments[i, : m - 1]
        seg[:, 0:2], seg[:, 2:4], seg[:, 4], seg[:, 5], seg[:, 6] = pts[:-1], d, inv_l2, route.s[:-1], np.diff(route.s)
        self._length[i] = route.length
        spacing = route.length / (m - 1)
        self._window[i] = math.ceil(cfg.max_speed * cfg.dt / spacing) + 2
        self._stride[i] = max(1, round(cfg.route_lookahead_spacing / spacing))
        self._last[i] = m - 1
        obstacles = world.obstacles
        self._circles[i, : self._k] = obstacles[:, :2]
        self._reach[i] = np.concatenate([obstacles[:, 2], schedule.radius]) + cfg.uav_radius
        scale = self._layout.position_scale
        self._obstacle_table[i, :, 3], self._obstacle_table[i, :, 4] = np.minimum(obstacles[:, 2] / scale, 1.0), 1.0
        self._threat_table[i, :, 5], self._threat_table[i, :, 6] = np.minimum(schedule.radius / scale, 1.0), \
            schedule.dynamic
        self._threat_table[i, :, 7] = 1.0
        self._bodies[i, : self._k], self._body_velocity[i] = obstacles[:, :2], 0.0
        self._mind2[i, : self._k] = (cfg.uav_radius + obstacles[:, 2]) * (cfg.uav_radius + obstacles[:, 2])
        self._mind2[i, self._k :] = -1.0
        self._threat_radius[i] = schedule.radius
        self._threat_mind2[i] = (cfg.uav_radius + schedule.radius) * (cfg.uav_radius + schedule.radius)
        self._trigger[i] = schedule.trigger
        self._spawn[i], self._threat_velocity[i] = schedule.spawn, schedule.velocity
        self._goal[i] = world.goal
        self._pos[i] = world.start
        self._heading[i], self._speed[i] = float(route.headings[0]), cfg.cruise_speed
        self._time[i] = self._steps[i] = 0
        self._route_s[i], self._cross[i], self._index[i] = route.project(world.start, hint=None)
        self._return[i] = 0.0
        self._collision[i] = self._event[i] = 0
        self._trail[i, 0] = world.start
        self._appear_time[i] = np.nan
        self._next_threat[i] = 0
        self._next_trigger[i] = float(schedule.trigger[0]) if len(schedule) else math.inf
        self._fastest[i] = 0.0

    def _trigger_copy(self, i: int) -> bool:
        """``env._trigger_threats`` for copy i: every threat whose trigger has fired appears."""
        clock = self._route_s[i] if self._progress_triggers else self._time[i]
        schedule, j, appeared = self._schedules[i], int(self._next_threat[i]), False
        while j < len(schedule) and clock >= schedule.trigger[j]:
            spawn, velocity = schedule.spawn[j], schedule.velocity[j]
            if schedule.trigger_mode == "time":  # placed from where the UAV really is
                spec = dataclasses.replace(schedule.specs[j], s_trigger=float(self._route_s[i]))
                spawn, velocity = place(spec, self._worlds[i].route, self.config.cruise_speed)
            self._threat_seen[i, j] = spawn
            self._threat_velocity[i, j] = velocity
            c = self._k + j
            self._bodies[i, c], self._body_velocity[i, c] = (float(spawn[0]), float(spawn[1])), velocity
            self._mind2[i, c] = self._threat_mind2[i, j]
            self._appear_time[i, j] = self._time[i]
            self._fastest[i] = max(self._fastest[i], math.hypot(*velocity))
            j += 1
            appeared = True
        self._next_threat[i] = j
        self._next_trigger[i] = float(schedule.trigger[j]) if j < len(schedule) else math.inf
        return appeared

    # --- step ----------------------------------------------------------------------------------------
    def step(self, actions):
        self._require_open()
        if not self._ready or self._unfinished:
            raise gym.error.ResetNeeded(f"{self._unfinished or 'no reset() yet'}: call reset() before step()")
        n, cfg = self.num_envs, self.config
        mode = self.autoreset_mode
        resetting = self._done.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        if mode == AutoresetMode.DISABLED and self._done.any():
            raise gym.error.ResetNeeded(f"copies {np.flatnonzero(self._done).tolist()} have ended; reset them "
                                        "with reset(options={'reset_mask': mask}) (autoreset_mode=DISABLED)")
        stepped = ~resetting
        a = self._validate(actions, stepped)
        self._unfinished = _UNFINISHED.format("step()")  # cleared when the step returns (an autoreset can raise)
        accel, yaw = a[:, 0], a[:, 1]
        self._grow_trail(int(self._steps.max()) + 1)
        rows = self._rows
        self._actions[rows, self._steps] = a

        # physics: env.step's sub-step count, then pymunk's integration and narrow phase per sub-step
        acceleration = accel * cfg.max_acceleration
        speed = self._speed
        fastest = np.minimum(np.maximum(speed, speed + acceleration * cfg.dt), cfg.max_speed) + self._fastest
        substeps = np.maximum(1, np.ceil(fastest * cfg.dt / cfg.uav_radius)).astype(np.int64)
        h = cfg.dt / substeps
        contact, taken = self._integrate(acceleration, yaw * cfg.max_yaw_rate, h, substeps, stepped)
        elapsed = np.where(taken == substeps, cfg.dt, taken * h)
        self._time += elapsed
        self._circles[:, self._k :] += self._threat_velocity * elapsed[:, None, None]
        self._steps += 1
        self._trail[rows, self._steps] = self._pos
        previous_s = self._route_s  # _project binds a new array
        self._project()
        clock = self._route_s if self._progress_triggers else self._time
        appeared = np.zeros(n, dtype=bool)
        for i in np.flatnonzero(stepped & (clock >= self._next_trigger)).tolist():
            appeared[i] = self._trigger_copy(i)
        self._collision[:] = contact
        gx, gy, goal_distance = self._goal_offsets()
        reached = goal_distance <= cfg.goal_radius
        collided = contact != _NONE
        success = reached & ~collided
        rewards = {"progress": cfg.reward_progress * (self._route_s - previous_s),
                   "goal": np.where(success, cfg.reward_goal, 0.0),
                   "collision": np.where(collided, cfg.reward_collision, 0.0),
                   "control": cfg.reward_control * (accel * accel + yaw * yaw),
                   "deviation": cfg.reward_deviation * np.abs(self._cross)}
        reward = rewards["progress"] + rewards["goal"] + rewards["collision"] + rewards["control"] \
            + rewards["deviation"]
        self._return += reward
        self._event = np.where(collided, -contact, np.where(success, _GOAL, np.where(appeared, _APPEARED, 0)))
        terminated = reached | collided
        truncated = (self._steps >= self.max_episode_steps if self.max_episode_steps is not None
                     else np.zeros(n, dtype=bool))
        if resetting.any():  # NEXT_STEP: the copies that ended last step start again, reward 0
            reward[resetting], terminated[resetting], truncated[resetting] = 0.0, False, False
            success[resetting] = False
            for term in rewards.values():
                term[resetting] = 0.0
            appeared[resetting] = self._start_copies(np.flatnonzero(resetting).tolist(), [None] * n)[resetting]
            gx, gy, goal_distance = self._goal_offsets()  # their first observation is sensed with the rest
        sensed = self._sense()
        obs = self._observe(sensed, goal_distance, gx, gy)
        infos = self._info(sensed, rewards, success, appeared)
        done = terminated | truncated
        extra = {}
        if mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(n, None, dtype=object)
            for i in np.flatnonzero(done).tolist():
                final_obs[i] = obs[i].copy()
            extra = {"final_obs": final_obs, "_final_obs": done.copy(),
                     "final_info": _masked(_select(infos, done), done), "_final_info": done.copy()}
            infos = _copy_info(infos)
            self._overwrite(obs, infos, done)
            self._done[:] = False
        else:
            self._done = done
        self._obs = obs
        self._unfinished = None
        return obs.copy(), reward, terminated, truncated, {**extra, **_masked(infos, np.ones(n, dtype=bool))}

    def _overwrite(self, obs: np.ndarray, infos: dict, mask: np.ndarray) -> None:
        """Reset the copies of ``mask`` (unseeded), writing their first observation and info into the
        step's ``obs`` and ``infos`` rows."""
        fresh_obs, fresh = self._reset_copies(np.flatnonzero(mask).tolist(), [None] * self.num_envs)
        obs[mask] = fresh_obs[mask]
        _assign(infos, fresh, mask)

    def _goal_offsets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Goal minus UAV position (x, y) and their ``math.hypot`` (numpy's rounds differently), per copy."""
        gx, gy = self._goal[:, 0] - self._pos[:, 0], self._goal[:, 1] - self._pos[:, 1]
        return gx, gy, np.fromiter(map(math.hypot, gx.tolist(), gy.tolist()), float, len(gx))

    def _validate(self, actions, checked: np.ndarray) -> np.ndarray:
        """The (num_envs, 2) float64 (accel, yaw) batch, checked as ``env.step`` checks an action; copies not
        ``checked`` (resetting: their action is ignored) get zeros."""
        a = actions if type(actions) is np.ndarray else _as_array(actions, self.num_envs)
        if a.dtype.kind not in "iuf":
            raise TypeError(f"actions must hold real numbers (an integer or floating dtype), got dtype {a.dtype}: "
                            f"{actions!r}")
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got shape {a.shape}")
        a = a.astype(np.float64)
        if -1.0 <= a.min() and a.max() <= 1.0:  # the common case (NaN fails it too)
            return a
        bad = checked & ~((a >= -1.0) & (a <= 1.0)).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            what = "be finite" if not np.isfinite(a[i]).all() else \
                "lie in [-1, 1] per component (acceleration, yaw rate)"
            raise ValueError(f"action of env {i} must {what}, got {actions[i]!r}"
                             f"{f' (also envs {np.flatnonzero(bad)[1:].tolist()})' if bad.sum() > 1 else ''}")
        a[~checked] = 0.0
        return a

    def _integrate(self, acceleration, yaw_rate, h, substeps, stepped) -> tuple[np.ndarray, np.ndarray]:
        """``Physics.step`` for every stepped copy: per sub-step speed, heading, the velocity pymunk is given
        and ``p += v * h``, then chipmunk's narrow phase on the new positions; the copy stops at its first
        contact. All sub-steps are computed at once (positions as running sums, which numpy accumulates in
        order, as pymunk adds); those after a copy's last sub-step or first contact are dropped. Returns
        (contact code, sub-steps taken) per copy."""
        n, k, cfg = self.num_envs, self._k, self.config
        rows = self._rows
        depth = int(substeps[stepped].max()) if stepped.any() else 0
        if depth == 0:
            return np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        increments = np.empty((2, n, depth + 1))  # speed, heading: start value then per sub-step increments
        increments[0, :, 0], increments[1, :, 0] = self._speed, self._heading
        increments[0, :, 1:], increments[1, :, 1:] = (acceleration * h)[:, None], (yaw_rate * h)[:, None]
        speeds, headings = np.cumsum(increments, axis=2)  # the running sums pymunk's loop adds, in order
        inside = speeds[:, 1:]
        if not ((inside > 0.0) & (inside < cfg.max_speed)).all():  # a speed saturates: clip sub-step by sub-step
            dv = increments[0, :, 1]
            for j in range(depth):
                speeds[:, j + 1] = np.minimum(np.maximum(speeds[:, j] + dv, 0.0), cfg.max_speed)
        moves = np.empty((n, depth + 1, 2))
        moves[:, 0] = self._pos
        moves[:, 1:, 0] = speeds[:, 1:] * np.cos(headings[:, 1:]) * h[:, None]
        moves[:, 1:, 1] = speeds[:, 1:] * np.sin(headings[:, 1:]) * h[:, None]
        path = np.cumsum(moves, axis=1)  # (n, depth + 1, 2): p after 0..depth sub-steps
        px, py = path[:, 1:, 0, None], path[:, 1:, 1, None]  # (n, depth, 1): x and y apart (inner axis = bodies)
        moving = self._body_velocity[:, k:].any()
        if moving:
            threats = np.empty((n, depth + 1, self._t, 2))
            threats[:, 0] = self._bodies[:, k:]
            threats[:, 1:] = (self._body_velocity[:, k:] * h[:, None, None])[:, None]
            threat_path = np.cumsum(threats, axis=1)
            hit_o = _overlap(self._bodies[:, None, :k], px, py, self._mind2[:, None, :k]).any(axis=2)
            hit_t = _overlap(threat_path[:, 1:], px, py, self._mind2[:, None, k:]).any(axis=2)  # unappeared: -1
        else:  # no threat moves: every body is where it was, tested at once
            hits = _overlap(self._bodies[:, None], px, py, self._mind2[:, None])
            hit_o, hit_t = hits[..., :k].any(axis=2), hits[..., k:].any(axis=2)
        hit_b = np.zeros((n, depth), dtype=bool)
        w = cfg.world_size
        if (np.minimum(path, w - path).min() < cfg.uav_radius + 1e-6):  # near an edge: CircleToSegment
            sa, sd = self._seg_a, self._seg_d
            x, y = path[:, 1:, 0, None], path[:, 1:, 1, None]
            rx, ry = x - sa[:, 0], y - sa[:, 1]
            t = np.maximum(0.0, np.minimum((sd[:, 0] * rx + sd[:, 1] * ry) / self._seg_l2, 1.0))
            ex, ey = sa[:, 0] + sd[:, 0] * t - x, sa[:, 1] + sd[:, 1] * t - y
            hit_b = (ex * ex + ey * ey < cfg.uav_radius * cfg.uav_radius).any(axis=2)
        live = (np.arange(depth)[None, :] < substeps[:, None]) & stepped[:, None]
        hit = (hit_o | hit_t | hit_b) & live
        first = hit.argmax(axis=1)
        touched = hit[rows, first]
        taken = np.where(touched, first + 1, np.where(stepped, substeps, 0))
        contact = np.where(touched, np.where(hit_t[rows, first], _THREAT,
                                             np.where(hit_o[rows, first], _OBSTACLE, _BOUNDARY)), _NONE)
        if touched.any():
            kinds = hit_o[rows, first].astype(np.int64) + hit_t[rows, first] + hit_b[rows, first]
            for i in np.flatnonzero(touched & (kinds > 1)).tolist():
                contact[i] = self._replayed_contact(i, int(self._steps[i]) + 1)[0]
        at_taken = rows * (depth + 1) + taken  # flat index of each copy's last sub-step (take: faster than [rows, i])
        self._pos = path.reshape(-1, 2).take(at_taken, axis=0)
        if moving:
            self._bodies[:, k:] = threat_path.reshape(n * (depth + 1), -1, 2).take(at_taken, axis=0)
        self._speed = speeds.ravel().take(at_taken)
        heading = headings.ravel().take(at_taken)
        self._heading = np.fromiter(map(math.atan2, np.sin(heading).tolist(), np.cos(heading).tolist()), float, n)
        return contact, taken

    def _replayed_contact(self, i: int, steps: int) -> tuple[int, UAVSuddenThreatEnv]:
        """The contact code pymunk reports after copy i's first ``steps`` steps, by replaying them on a
        single env reset to the episode's start (used when contacts of several kinds begin in one sub-step:
        pymunk reports them in the order of its bounding-box tree), and that single env."""
        env = self._single_env(i)[0]
        self.replays += 1
        for accel, yaw in self._actions[i, :steps].tolist():
            env.step(np.array((accel, yaw)))
        return _KINDS.index(env.collision), env

    def _project(self) -> None:
        """``Route.project`` with the env's hint and window, for every copy."""
        w = int(self._window.max())
        hint, window, last = self._index, self._window, self._last - 1
        lo = np.maximum(hint - window, 0)
        if self._span.shape[1] < 2 * w + 1:
            self._span = np.arange(2 * w + 1)[None, :]
        seg = lo[:, None] + self._span[:, : 2 * w + 1]
        # past the window's end the last segment repeats: argmin keeps the first of equal distances, as the loop does
        np.minimum(seg, np.minimum(hint + window, last)[:, None], out=seg)
        cap = self._segments.shape[1]
        flat = self._segments.reshape(-1, 7)
        ax, ay, dx, dy, inv_l2 = flat.take(seg + (self._rows * cap)[:, None], axis=0).transpose(2, 0, 1)[:5]
        rx, ry = self._pos[:, 0:1] - ax, self._pos[:, 1:2] - ay
        t = np.minimum(np.maximum((rx * dx + ry * dy) * inv_l2, 0.0), 1.0)
        ex, ey = rx - t * dx, ry - t * dy
        d2 = ex * ex + ey * ey
        best = d2.argmin(axis=1)
        pick = (self._rows * seg.shape[1] + best)
        index = seg.ravel()[pick]
        _, _, dxb, dyb, _, s0, ds = flat.take(index + self._rows * cap, axis=0).T
        tb, rxb, ryb = t.ravel()[pick], rx.ravel()[pick], ry.ravel()[pick]
        s = s0 + tb * ds
        cross = dxb * ryb - dyb * rxb
        lateral = np.sqrt(d2.ravel()[pick])
        self._route_s, self._cross = s, np.where(cross >= 0.0, lateral, -lateral)
        self._index = index

    # --- sensing, observation, info ------------------------------------------------------------------
    def _sense(self) -> tuple:
        """``env._sense`` for every copy: offsets (world frame) of the obstacles then the threats, their
        boundary clearances, and which threats are visible (appeared, within sensor range)."""
        offset = self._circles - self._pos[:, None, :]
        clearance = np.hypot(offset[:, :, 0], offset[:, :, 1])
        clearance -= self._reach
        appeared = np.arange(self._t)[None, :] < self._next_threat[:, None]
        visible = appeared & (clearance[:, self._k :] <= self._visible_clearance)
        return offset, clearance, visible

    def _min_clearance(self, sensed) -> np.ndarray:
        _, clearance, visible = sensed
        nearest = clearance[:, : self._k].min(axis=1, initial=math.inf)
        threats = np.where(visible, clearance[:, self._k :], math.inf).min(axis=1, initial=math.inf)
        return np.minimum(nearest, threats)

    def _observe(self, sensed, goal_distance, gx, gy) -> np.ndarray:
        """``ObservationBuilder.build`` for every copy, term by term in the same floating-point order."""
        n, k, layout = self.num_envs, self._k, self._layout
        offset, clearance, visible = sensed
        heading, speed = self._heading, self._speed
        c, s = np.cos(heading), np.sin(heading)
        inv = 1.0 / layout.position_scale
        rows = self._rows
        cap = self._headings.shape[1]
        error = heading - self._headings.ravel().take(self._index + rows * cap)
        far = goal_distance > 0
        safe = np.where(far, goal_distance, 1.0)
        gx, gy = np.where(far, gx / safe, gx), np.where(far, gy / safe, gy)
        out = np.zeros((n, layout.size))
        ego = out[:, :EGO_SIZE].T  # one row per term
        ego[0], ego[1], ego[2], ego[3] = speed / layout.max_speed, np.sin(error), np.cos(error), self._cross * inv
        ego[4], ego[5], ego[6] = self._route_s / self._length, c * gx + s * gy, c * gy - s * gx
        ego[7] = goal_distance / layout.world_diagonal
        rot = np.empty((n, 2, 2))  # world offset . rot = body offset / scale
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c * inv, -s * inv, s * inv, c * inv
        ahead = np.minimum(self._index[:, None] + self._stride[:, None] * self._lookahead[None, :],
                           self._last[:, None])
        route = self._points.reshape(-1, 2).take(ahead + (rows * cap)[:, None], axis=0) - self._pos[:, None, :]
        out[:, self._route_slice] = np.matmul(route, rot).reshape(n, -1)
        body = np.matmul(offset, rot)  # every obstacle and threat at once
        scaled = clearance * inv
        picks = rows[:, None]
        shown = min(k, layout.observed_obstacles)
        if shown:
            order = clearance[:, :k].argsort(axis=1)[:, :shown]
            table = self._obstacle_table
            table[:, :, 0:2], table[:, :, 2] = body[:, :k], scaled[:, :k]
            block = out[:, self._obstacle_slice].reshape(n, layout.observed_obstacles, 5)
            block[:, :shown] = table.reshape(-1, 5).take(order + picks * k, axis=0)
        shown = min(self._t, layout.observed_threats)
        if shown and visible.any():
            table = self._threat_table
            relative = np.matmul(self._threat_velocity, rot)  # body frame, divided by position_scale
            relative[:, :, 0] -= (speed * inv)[:, None]  # minus the UAV's own velocity
            np.multiply(relative, layout.position_scale / layout.speed_scale, out=table[:, :, 2:4])
            table[:, :, 0:2], table[:, :, 4] = body[:, k:], scaled[:, k:]
            order = np.where(visible, clearance[:, k:], np.inf).argsort(axis=1)[:, :shown]
            block = out[:, self._threat_slice].reshape(n, layout.observed_threats, 8)[:, :shown]
            rows_shown = np.arange(shown)[None, :] < visible.sum(axis=1)[:, None]  # the others stay 0
            block[:] = np.where(rows_shown[:, :, None], table.reshape(-1, 8).take(order + picks * self._t, axis=0), 0.0)
        np.minimum(out, 1.0, out=out)
        return np.maximum(out, -1.0, out=out).astype(np.float32)

    def _info(self, sensed, rewards: dict, success: np.ndarray, appeared: np.ndarray) -> dict:
        """The info arrays of every copy (``env._info`` over the batch), without masks."""
        clearance = self._min_clearance(sensed)
        collision = _KIND_NAMES[self._collision]
        return {
            "rewards": {term: rewards[term] for term in REWARD_TERMS},  # float64 arrays of their own
            "cost": np.where(clearance < self.config.safety_margin, 1.0, 0.0),
            "is_success": success.copy(),
            "collision": collision,
            "min_clearance": clearance,
            "route_progress": self._route_s / self._length,
            "time": self._time.copy(),
            "visible_threats": sensed[2].sum(axis=1).astype(np.int64),
            "threat_appeared": appeared.copy(),
        }

    # --- per-copy snapshots --------------------------------------------------------------------------
    def _visible_ids(self, i: int) -> np.ndarray:
        n = int(self._next_threat[i])
        offset = self._threat_seen[i, :n] - self._pos[i]
        clearance = np.hypot(offset[:, 0], offset[:, 1])
        clearance -= self._threat_reach[i, :n]
        return (clearance <= self._visible_clearance).nonzero()[0]

    def _threat_states(self, i: int) -> np.ndarray:
        n = int(self._next_threat[i])
        return np.column_stack([self._threat_seen[i, :n], self._threat_velocity[i, :n], self._threat_radius[i, :n]])

    def _require(self, i: int) -> None:
        if not self._ready or self._unfinished:
            raise gym.error.ResetNeeded(f"{self._unfinished or 'no reset() yet'}: call reset() before "
                                        "planner_view(), episode_log() or render()")
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.num_envs):
            raise IndexError(f"env index must be in [0, {self.num_envs - 1}], got {i!r}")

    def planner_view(self, i: int) -> PlannerView:
        """Copy i's ``PlannerView``, as its single env's ``planner_view()`` would give it."""
        self._require(i)
        cfg, views = self.config, self._views[i]
        if views["route_arc"] is None:  # computed once per episode, on the first call
            views["route_arc"] = readonly(arc_lengths(views["route"]))
        ids = self._visible_ids(i)
        ids.flags.writeable = False
        heading, speed = float(self._heading[i]), float(self._speed[i])
        c, s = math.cos(heading), math.sin(heading)
        return PlannerView(
            time=float(self._time[i]), uav_position=readonly(self._pos[i]),
            uav_velocity=readonly((speed * c, speed * s)), uav_heading=heading, uav_speed=speed,
            uav_radius=cfg.uav_radius, route=views["route"],
            route_arc=views["route_arc"], route_s=float(self._route_s[i]), obstacles=views["obstacles"],
            threats=readonly(self._threat_states(i)[ids]), threat_ids=ids,
            threat_kinds=tuple(self._schedules[i].kind[j] for j in ids.tolist()), goal=views["goal"], dt=cfg.dt,
            cruise_speed=cfg.cruise_speed, max_speed=cfg.max_speed, max_acceleration=cfg.max_acceleration,
            max_yaw_rate=cfg.max_yaw_rate, world_size=cfg.world_size, sensor_range=cfg.sensor_range)

    def planner_views(self) -> tuple[PlannerView, ...]:
        """Every copy's ``PlannerView``."""
        return tuple(self.planner_view(i) for i in range(self.num_envs))

    def min_clearance(self, i: int) -> float:
        """Copy i's ``min_clearance()`` (m)."""
        self._require(i)
        return float(self._min_clearance(self._sense())[i])

    def episode_log(self, i: int) -> EpisodeLog:
        """Copy i's ``EpisodeLog``."""
        self._require(i)
        n, steps, views = int(self._next_threat[i]), int(self._steps[i]), self._views[i]
        code = int(self._event[i])
        event = ("collision: " + _KINDS[-code] if code < 0 else "goal reached" if code == _GOAL
                 else "threat appeared" if code == _APPEARED else None)
        return EpisodeLog(
            start=views["start"], raw_route=views["raw_route"], trail=readonly(self._trail[i, : steps + 1]),
            steps=steps, time=float(self._time[i]), episode_return=float(self._return[i]), event=event,
            collision=_KINDS[int(self._collision[i])], min_clearance=self.min_clearance(i),
            appear_times=readonly(self._appear_time[i, :n]), threats=readonly(self._threat_states(i)),
            threat_kinds=self._schedules[i].kind[:n])

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple:
        """``name`` of every copy, as ``SyncVectorEnv.call`` returns it: one of ``CALLS``."""
        if name not in CALLS:
            raise ValueError(f"call({name!r}) is not supported by the batched env; valid: {', '.join(CALLS)}")
        return tuple(getattr(self, name)(i, *args, **kwargs) for i in range(self.num_envs))

    # --- rendering -----------------------------------------------------------------------------------
    def render(self):
        """Copy 0's (H, W, 3) uint8 frame for ``render_mode='rgb_array'`` (drawn by the env's Renderer)."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array' to make_vec")
            return None
        self._require(0)
        if self._renderer is None:
            from uav_threat_env.render import Renderer

            self._renderer = Renderer(self.config, self.render_mode)
        return self._renderer.render(_Copy(self, 0))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_renderer"] = None  # rebuilt on demand
        return state


class _Copy:
    """One copy seen as the renderer sees an env: ``metadata``, ``planner_view()``, ``episode_log()``,
    ``overlay``."""

    overlay = None

    def __init__(self, envs: UAVSuddenThreatVectorEnv, index: int) -> None:
        self.metadata, self._envs, self._index = envs.metadata, envs, index

    def planner_view(self) -> PlannerView:
        return self._envs.planner_view(self._index)

    def episode_log(self) -> EpisodeLog:
        return self._envs.episode_log(self._index)


def _as_array(actions, n: int) -> np.ndarray:
    """``actions`` as an array; a ragged sequence raises what ``env.step`` says of the copy whose action has the
    wrong shape (numpy's own error names no copy)."""
    try:
        return np.asarray(actions)
    except ValueError:
        if not hasattr(actions, "__len__") or len(actions) != n:
            raise ValueError(f"actions must have shape ({n}, 2): one action per copy, got {actions!r}") from None
        for i, action in enumerate(actions):
            try:
                shape = np.shape(action)
            except ValueError:  # ragged itself
                shape = "ragged"
            if shape != (2,):
                raise ValueError(f"action of env {i} must have shape (2,), got shape {shape}: {action!r}") from None
        raise


def _overlap(centres: np.ndarray, px: np.ndarray, py: np.ndarray, mind2: np.ndarray) -> np.ndarray:
    """Chipmunk's CircleToCircle test of circles ``centres`` (..., 2) against the UAV at (px, py):
    ``dx^2 + dy^2 < (r1 + r2)^2`` with ``mind2`` the right side."""
    dx, dy = centres[..., 0] - px, centres[..., 1] - py
    dx *= dx
    dy *= dy
    dx += dy
    return dx < mind2


def _select(info: dict, mask: np.ndarray) -> dict:
    """The info arrays with the rows outside ``mask`` zeroed (None in object arrays), as gymnasium's vector
    info leaves the copies that did not report."""
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = _select(value, mask)
        else:
            out[key] = np.where(mask, value, None if value.dtype == object else 0).astype(value.dtype)
    return out


def _copy_info(info: dict) -> dict:
    return {key: _copy_info(value) if isinstance(value, dict) else value.copy() for key, value in info.items()}


def _assign(info: dict, fresh: dict, mask: np.ndarray) -> None:
    """Rows ``mask`` of ``fresh`` into ``info``, in place."""
    for key, value in fresh.items():
        if isinstance(value, dict):
            _assign(info[key], value, mask)
        else:
            info[key][mask] = value[mask]


def _masked(info: dict, rows: np.ndarray, masks=None) -> dict:
    """The info arrays with a ``_key`` mask after each key, as gymnasium's ``VectorEnv._add_info`` builds them
    (each mask a row of one array, copied from ``rows`` at once)."""
    if masks is None:
        masks = iter(np.tile(rows, (_keys(info), 1)))
    out = {}
    for key, value in info.items():
        out[key] = _masked(value, rows, masks) if isinstance(value, dict) else value
        out[f"_{key}"] = next(masks)
    return out


def _keys(info: dict) -> int:
    """How many keys ``info`` holds, nested dicts' keys included."""
    return sum(1 + _keys(value) if isinstance(value, dict) else 1 for value in info.values())
