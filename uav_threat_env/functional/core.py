"""The functional core: ``UAVSuddenThreat-v0``'s step as pure JAX array code over a map bank.

State in, state out; one copy per call, ``jax.vmap`` for a batch (``reset_batch``, ``step_batch``), so it runs
inside ``jax.jit`` and ``jax.lax.scan`` on CPU or GPU with no host transfer. A reset picks a bank row
(``uav_threat_env.functional.bank``): maps, routes and schedules are the reference env's own, and so are the
first state and observation of every row (the bank records what the env's reset returns and leaves), so an
autoreset costs a gather.

How the step follows the reference (``env.py``, ``physics.py``, ``observation.py``; as ``vector.py`` replays it):

* Sub-steps: ``substeps_for`` of the fastest relative speed; per sub-step speed (saturated), heading, the
  velocity pymunk is given and ``p += v * h`` for the UAV and every appeared threat, then chipmunk's narrow
  phase on the new positions (sensor contacts are overlap tests: circle-circle ``d^2 < (r1 + r2)^2``, circle to
  boundary segment closest point ``d^2 < r^2``). A copy stops at its first contact. Written as ``max_substeps``
  masked sub-steps (a static count from the config and the bank's fastest threat).
* When contacts of several kinds begin in one sub-step, pymunk reports the first in its bounding-box tree; the
  core reports threat, then obstacle, then boundary (rare: a step's first contact touching two kinds at once).
* Threats as the env senses them move once per step by ``velocity * elapsed``; pymunk's bodies per sub-step.
* The route projection searches the same window of segments around the last index; look-ahead points, triggers
  (progress triggers; time triggers are refused), rewards (every term of ``info["rewards"]``, the optional
  ``clearance`` and ``shaping`` terms too), termination and the observation as the env computes them (on its
  scales, ``ObservationLayout.from_config``: ``observation_range`` and ``observation_speed_range`` too).
* The optional observation slots (``lidar_rays``, ``approach_threats``) are refused by name.

For speed under ``vmap`` on CPU the observation and the route search are written per value over the obstacles,
threats and segments (elementwise over the copies, no small reductions), only the nearest rows are transformed,
the route window and the look-ahead slots are each one contiguous slice of a bank table (a gather per small
field costs several times more), float32 sin and cos are polynomials XLA vectorises (``_sin_cos32``), the
float32 heading is wrapped by selects (``_wrap32``) rather than by ``atan2`` (a scalar libm call), and the
sub-steps and the step are computed once (``_once``) rather than fused into, and recomputed by, each of their
consumers.

Floats: the dtype of ``Core(bank, dtype=...)``. float64 (needs ``jax.config.update("jax_enable_x64", True)``)
follows the reference over whole episodes (``tests/test_functional_core.py``) when XLA rounds every product
before adding it, as numpy and Python do: XLA's CPU backend contracts ``a * b + c`` into fused multiply-adds
on CPUs that have them, which moves states by ~1e-14 and then flips near-ties (chiefly which of two route
segments meeting at a vertex the projection picks, and so the observation's route slots by one sample). Set
``XLA_FLAGS=--xla_cpu_max_isa=AVX`` before jax starts for float64 runs that must match (``strict_float_math()``
tells). float32 is for training speed: on the equivalence test's 37 episodes it ended every episode at the same
step the same way as the reference, with observations within ~1e-6 (median over episodes of the largest
difference; up to 3e-2 on the steps where a route-vertex tie went the other way) and rewards within 9e-3.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uav_threat_env.config import EnvConfig
from uav_threat_env.env import MAX_EPISODE_STEPS, REWARD_TERMS
from uav_threat_env.functional.bank import Bank, check_compatible
from uav_threat_env.observation import ObservationLayout

#: Collision codes of ``State.collision`` and ``info["collision"]``; the env's names by code.
NONE, OBSTACLE, THREAT, BOUNDARY = 0, 1, 2, 3
COLLISION_NAMES = ("", "obstacle", "threat", "boundary")
#: Options of EnvConfig (off when 0) the core does not compute.
UNSUPPORTED = ("lidar_rays", "approach_threats")


class Params(NamedTuple):
    """The bank on the device (``Core.params``): per row b, the arrays of ``Bank`` in the core's dtype, and the
    first state and observation of each row."""

    obstacles: jax.Array  # (B, K, 3)
    obstacle_mask: jax.Array  # (B, K) bool
    goal: jax.Array  # (B, 2)
    ahead: jax.Array  # (B, M, 1 + 2L) per route index i: the heading at i and the L look-ahead points from i
    segments: jax.Array  # (B, M, 7) per segment i: x0, y0, dx, dy, 1/length^2, s0, ds (Route's table)
    mind2: jax.Array  # (B, K) (uav_radius + r)^2 of each obstacle, -1 for padding (never touched)
    last: jax.Array  # (B,) int32: index of the last route point
    length: jax.Array  # (B,) route length (m)
    window: jax.Array  # (B,) int32
    stride: jax.Array  # (B,) int32
    trigger: jax.Array  # (B, T), inf padded
    spawn: jax.Array  # (B, T, 2)
    velocity: jax.Array  # (B, T, 2)
    threat_speed: jax.Array  # (B, T)
    threat_radius: jax.Array  # (B, T)
    dynamic: jax.Array  # (B, T)
    threat_mask: jax.Array  # (B, T) bool
    speed_scale: jax.Array  # (B,)
    first: State  # each field (B, ...): the state after the row's reset
    first_obs: jax.Array  # (B, obs_size) float32


class State(NamedTuple):
    """One copy's state. ``threat_pos`` are the threats as the env senses them, ``threat_body`` as pymunk
    moves them (they differ by rounding); both valid for appeared threats (index < ``next_threat``)."""

    row: jax.Array  # int32 bank row
    pos: jax.Array  # (2,) m
    heading: jax.Array  # rad, in (-pi, pi]
    speed: jax.Array  # m/s
    time: jax.Array  # s
    steps: jax.Array  # int32
    route_s: jax.Array  # m
    cross: jax.Array  # m, left +
    index: jax.Array  # int32 route segment of the projection
    next_threat: jax.Array  # int32 threats appeared so far
    threat_pos: jax.Array  # (T, 2)
    threat_body: jax.Array  # (T, 2)
    collision: jax.Array  # int32 code of the last step's contact (NONE ...)
    success: jax.Array  # bool, the last step reached the goal without a collision
    terminated: jax.Array  # bool
    appeared: jax.Array  # bool, a threat appeared in the last step (or at reset)
    terms: jax.Array  # (n_terms,) the last step's reward terms, ``Core.reward_terms`` order
    reward: jax.Array  # the last step's reward


class Core:
    """The step constants of one bank and the pure functions over them.

    ``Core(bank, dtype=jnp.float64, max_episode_steps=400)``; ``core.params`` is the bank on the device,
    passed explicitly to every function (``jit`` them with params as an argument, not a closure constant).
    """

    def __init__(self, bank: Bank, dtype=jnp.float64, max_episode_steps: int | None = MAX_EPISODE_STEPS):
        dtype = jnp.dtype(dtype)
        if dtype not in (jnp.dtype(jnp.float64), jnp.dtype(jnp.float32)):
            raise ValueError(f"dtype must be float64 or float32, got {dtype}")
        if dtype == jnp.float64 and not _x64():
            raise ValueError("dtype float64 needs 64-bit JAX: call jax.config.update('jax_enable_x64', True) (or "
                             "enter jax.enable_x64(True)) before building and using the Core, or pass "
                             "dtype=jnp.float32")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(
                max_episode_steps, (int, np.integer)) or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
        configs = bank.config_list()
        check_compatible(configs)
        cfg = configs[0]
        unsupported = [name for name in UNSUPPORTED if getattr(cfg, name)]
        if unsupported:
            raise ValueError(f"the functional core does not compute the optional observation slots "
                             f"{', '.join(f'{n}={getattr(cfg, n)!r}' for n in unsupported)}; set them to 0")
        self.config: EnvConfig = cfg
        self.dtype = dtype
        self.max_episode_steps = max_episode_steps
        self.layout = ObservationLayout.from_config(cfg)
        self.obs_size = self.layout.size
        self.reward_terms = REWARD_TERMS + (("clearance",) if cfg.shaping_clearance else ()) + (
            ("shaping",) if cfg.shaping_progress or cfg.shaping_deviation else ())
        self.n_obstacles, self.n_threats = bank.obstacles.shape[1], bank.trigger.shape[1]
        self.max_window = int(bank.window.max())
        fastest = float(bank.threat_speed.max(initial=0.0))
        self.max_substeps = max(1, math.ceil((cfg.max_speed + fastest) * cfg.dt / cfg.uav_radius))
        self.bank_size = len(bank)
        self.params = self._params(bank)

    # --- params ----------------------------------------------------------------------------------------
    def _params(self, bank: Bank) -> Params:
        f, i = self.dtype, jnp.int32
        k, t = self.n_obstacles, self.n_threats
        obstacle_mask = np.arange(k)[None, :] < bank.n_obstacles[:, None]
        threat_mask = np.arange(t)[None, :] < bank.n_threats[:, None]
        length = bank.s[np.arange(len(bank)), bank.n_points - 1]
        reach = self.config.uav_radius + bank.obstacles[:, :, 2]
        mind2 = np.where(obstacle_mask, reach * reach, -1.0)
        p = Params(obstacles=jnp.asarray(bank.obstacles, f), obstacle_mask=jnp.asarray(obstacle_mask),
                   goal=jnp.asarray(bank.goal, f),
                   ahead=jnp.asarray(_ahead(bank, self.config.route_lookahead_points), f),
                   segments=jnp.asarray(_segments(bank, 2 * self.max_window + 1), f), mind2=jnp.asarray(mind2, f),
                   last=jnp.asarray(bank.n_points - 1, i),
                   length=jnp.asarray(length, f), window=jnp.asarray(bank.window, i),
                   stride=jnp.asarray(bank.stride, i), trigger=jnp.asarray(bank.trigger, f),
                   spawn=jnp.asarray(bank.spawn, f), velocity=jnp.asarray(bank.velocity, f),
                   threat_speed=jnp.asarray(bank.threat_speed, f), threat_radius=jnp.asarray(bank.threat_radius, f),
                   dynamic=jnp.asarray(bank.dynamic, f), threat_mask=jnp.asarray(threat_mask),
                   speed_scale=jnp.asarray(bank.speed_scale, f), first=None, first_obs=None)
        return p._replace(first=self._first(bank), first_obs=jnp.asarray(bank.first_obs, jnp.float32))

    def _first(self, bank: Bank) -> State:
        """Every row's state after ``env.reset`` (batched along axis 0), from the bank's record of it: at the
        route's start, heading along it, at cruise speed, the start's projection, the threats due at once
        appeared at their spawn points."""
        f, i, b, t = self.dtype, jnp.int32, len(bank), self.n_threats
        appeared = (np.arange(t)[None, :] < bank.first_threats[:, None])[:, :, None]
        threats = jnp.asarray(np.where(appeared, bank.spawn, 0.0), f)
        zeros = jnp.zeros(b, f)
        return State(row=jnp.arange(b, dtype=i), pos=jnp.asarray(bank.start, f),
                     heading=jnp.asarray(bank.headings[:, 0], f), speed=jnp.full(b, self.config.cruise_speed, f),
                     time=zeros, steps=jnp.zeros(b, i), route_s=jnp.asarray(bank.first_s, f),
                     cross=jnp.asarray(bank.first_cross, f), index=jnp.asarray(bank.first_index, i),
                     next_threat=jnp.asarray(bank.first_threats, i), threat_pos=threats, threat_body=threats,
                     collision=jnp.zeros(b, i), success=jnp.zeros(b, bool), terminated=jnp.zeros(b, bool),
                     appeared=jnp.asarray(bank.first_threats > 0), terms=jnp.zeros((b, len(self.reward_terms)), f),
                     reward=zeros)

    # --- reset -----------------------------------------------------------------------------------------

    def reset(self, key, p: Params) -> tuple[State, jax.Array]:
        """A new episode on a uniformly drawn bank row: (state, first observation)."""
        return self.reset_to(self._row(key, ()), p)

    def reset_to(self, row, p: Params) -> tuple[State, jax.Array]:
        """The episode of bank row ``row``: (state, first observation)."""
        return jax.tree.map(lambda x: x[row], p.first), p.first_obs[row]

    # --- step ------------------------------------------------------------------------------------------
    def transition(self, state: State, action, p: Params) -> State:
        """``env.step(action)`` without autoreset: the next state, holding the step's reward, terms, collision
        and termination. ``action`` (2,) in [-1, 1] (not checked: keep it there, as the env requires)."""
        cfg, f = self.config, self.dtype
        row = state.row
        accel, yaw = action[0].astype(f), action[1].astype(f)
        appeared = jnp.arange(self.n_threats) < state.next_threat
        fastest_threat = jnp.max(jnp.where(appeared, p.threat_speed[row], 0.0), initial=0.0)
        acceleration = accel * cfg.max_acceleration
        speed = state.speed
        fastest = jnp.minimum(jnp.maximum(speed, speed + acceleration * cfg.dt), cfg.max_speed) + fastest_threat
        substeps = jnp.maximum(1, jnp.ceil(fastest * cfg.dt / cfg.uav_radius)).astype(jnp.int32)
        pos, heading, speed, body, contact, taken = _once(lambda: self._integrate(
            p, state, acceleration, yaw * cfg.max_yaw_rate, substeps, appeared), _one(p))
        h = cfg.dt / substeps.astype(f)
        elapsed = jnp.where(taken == substeps, jnp.asarray(cfg.dt, f), taken.astype(f) * h)
        threat_pos = jnp.where(appeared[:, None], state.threat_pos + p.velocity[row] * elapsed, state.threat_pos)
        route_s, cross, index = self._project(p, row, pos, state.index)
        moved = state._replace(pos=pos, heading=heading, speed=speed, time=state.time + elapsed,
                               steps=state.steps + 1, route_s=route_s, cross=cross, index=index,
                               threat_pos=threat_pos, threat_body=body)
        moved = self._trigger(p, moved)
        goal = p.goal[row]
        gx, gy = goal[0] - pos[0], goal[1] - pos[1]
        reached = jnp.sqrt(gx * gx + gy * gy) <= cfg.goal_radius
        collided = contact != NONE
        success = reached & ~collided
        terminated = reached | collided
        terms = [cfg.reward_progress * (route_s - state.route_s),
                 jnp.where(success, cfg.reward_goal, 0.0).astype(f),
                 jnp.where(collided, cfg.reward_collision, 0.0).astype(f),
                 cfg.reward_control * (accel * accel + yaw * yaw),
                 cfg.reward_deviation * jnp.abs(cross)]
        if cfg.shaping_clearance:
            closeness = 1.0 - self._min_clearance(p, moved) / cfg.shaping_clearance_distance
            terms.append(cfg.shaping_clearance * jnp.maximum(0.0, closeness))
        if cfg.shaping_progress or cfg.shaping_deviation:
            potential = jnp.where(terminated, 0.0, self._potential(route_s, cross))
            terms.append(cfg.shaping_gamma * potential - self._potential(state.route_s, state.cross))
        reward = jnp.zeros((), f)
        for term in terms:  # sum(rewards.values()), in its order
            reward = reward + term
        return moved._replace(collision=contact, success=success, terminated=terminated, terms=jnp.stack(terms),
                              reward=reward)

    def _potential(self, route_s, cross):
        cfg = self.config
        return cfg.shaping_progress * route_s - cfg.shaping_deviation * jnp.abs(cross)

    def _integrate(self, p: Params, state: State, acceleration, yaw_rate, substeps, appeared):
        """``Physics.step``: ``max_substeps`` masked sub-steps of pymunk's integration and narrow phase; stops
        at the first contact. Returns position, heading (wrapped), speed, threat bodies, contact code, sub-steps
        taken."""
        cfg, f = self.config, self.dtype
        row = state.row
        h = cfg.dt / substeps.astype(f)
        obstacles = p.obstacles[row]
        r = cfg.uav_radius
        mind2_o = p.mind2[row]
        radius_t = p.threat_radius[row]
        mind2_t = jnp.where(appeared, (r + radius_t) * (r + radius_t), -1.0)
        velocity = jnp.where(appeared[:, None], p.velocity[row], 0.0)
        w = cfg.world_size
        seg_a = jnp.asarray([(0.0, 0.0), (w, 0.0), (w, w), (0.0, w)], f)
        seg_d = jnp.roll(seg_a, -1, axis=0) - seg_a
        seg_l2 = seg_d[:, 0] * seg_d[:, 0] + seg_d[:, 1] * seg_d[:, 1]
        pos, heading, speed, body = state.pos, state.heading, state.speed, state.threat_body
        contact = jnp.zeros((), jnp.int32)
        taken = jnp.zeros((), jnp.int32)
        for j in range(self.max_substeps):
            live = (j < substeps) & (contact == NONE)
            new_speed = jnp.minimum(jnp.maximum(speed + acceleration * h, 0.0), cfg.max_speed)
            new_heading = heading + yaw_rate * h
            sin, cos = self._sin_cos(new_heading)
            vx, vy = new_speed * cos, new_speed * sin
            new_pos = jnp.stack([pos[0] + vx * h, pos[1] + vy * h])
            new_body = body + velocity * h
            px, py = new_pos[0], new_pos[1]
            dx, dy = obstacles[:, 0] - px, obstacles[:, 1] - py
            hit_o = jnp.any(dx * dx + dy * dy < mind2_o)
            dx, dy = new_body[:, 0] - px, new_body[:, 1] - py
            hit_t = jnp.any(dx * dx + dy * dy < mind2_t)
            rx, ry = px - seg_a[:, 0], py - seg_a[:, 1]
            tt = jnp.clip((seg_d[:, 0] * rx + seg_d[:, 1] * ry) / seg_l2, 0.0, 1.0)
            ex, ey = seg_a[:, 0] + seg_d[:, 0] * tt - px, seg_a[:, 1] + seg_d[:, 1] * tt - py
            hit_b = jnp.any(ex * ex + ey * ey < r * r)
            kind = jnp.where(hit_t, THREAT, jnp.where(hit_o, OBSTACLE, jnp.where(hit_b, BOUNDARY, NONE)))
            speed = jnp.where(live, new_speed, speed)
            heading = jnp.where(live, new_heading, heading)
            pos = jnp.where(live, new_pos, pos)
            body = jnp.where(live, new_body, body)
            taken = taken + live.astype(jnp.int32)
            contact = jnp.where(live, kind, contact).astype(jnp.int32)
        heading = jnp.arctan2(*self._sin_cos(heading)) if self.dtype == jnp.float64 else _wrap32(heading)
        return pos, heading, speed, body, contact, taken

    def _sin_cos(self, x):
        """(sin x, cos x): numpy's in float64; in float32 ``_sin_cos32``, which XLA vectorises (its own float32
        sin and cos are scalar libm calls, a fifth of the step's time)."""
        return (jnp.sin(x), jnp.cos(x)) if self.dtype == jnp.float64 else _sin_cos32(x)

    def _project(self, p: Params, row, pos, hint):
        """``Route.project(pos, hint, window)``: the nearest point of segments hint - window .. hint + window
        (the first of equal distances): (s, signed lateral, segment index)."""
        window, last_segment = p.window[row], p.last[row] - 1
        lo = jnp.maximum(hint - window, 0)
        hi = jnp.minimum(hint + window, last_segment)
        width = 2 * self.max_window + 1  # one contiguous slice of segments lo .. lo + width - 1 (the table is
        # padded by width rows), those past hi masked out: a gather per segment costs several times more on CPU
        per_row = p.segments.shape[1]
        table = jax.lax.dynamic_slice(p.segments.reshape(-1), ((row * per_row + lo) * 7,), (width * 7,))
        d2, values = [], []
        for j in range(width):  # per segment, so that under vmap every operation is elementwise over the copies
            ax, ay, dx, dy, inv_l2, s0, ds = (table[7 * j + c] for c in range(7))
            rx, ry = pos[0] - ax, pos[1] - ay
            t = jnp.clip((rx * dx + ry * dy) * inv_l2, 0.0, 1.0)
            ex, ey = rx - t * dx, ry - t * dy
            d2.append(jnp.where(lo + j <= hi, ex * ex + ey * ey, jnp.inf))
            values.append((s0, t, ds, dx, dy, rx, ry))
        best, index = d2[0], jnp.zeros((), jnp.int32)
        for j in range(1, width):  # argmin: the first of equal distances
            closer = d2[j] < best
            best, index = jnp.where(closer, d2[j], best), jnp.where(closer, j, index)
        s0, t, ds, dx, dy, rx, ry = (_pick([v[c] for v in values], index) for c in range(7))
        cross = dx * ry - dy * rx
        lateral = jnp.sqrt(best)
        return s0 + t * ds, jnp.where(cross >= 0.0, lateral, -lateral), lo + index

    def _trigger(self, p: Params, state: State) -> State:
        """``env._trigger_threats`` (progress triggers): every threat whose trigger the route progress has
        passed appears at its spawn point."""
        row = state.row
        due = jnp.sum(p.trigger[row] <= state.route_s).astype(jnp.int32)  # triggers are sorted, padding inf
        next_threat = jnp.maximum(state.next_threat, due)
        ids = jnp.arange(self.n_threats)
        new = ((ids >= state.next_threat) & (ids < next_threat))[:, None]
        spawn = p.spawn[row]
        return state._replace(next_threat=next_threat, threat_pos=jnp.where(new, spawn, state.threat_pos),
                              threat_body=jnp.where(new, spawn, state.threat_body),
                              appeared=next_threat > state.next_threat)

    # --- sensing and observation -----------------------------------------------------------------------
    def _sense(self, p: Params, state: State):
        """``env._sense``: world-frame offsets and boundary clearances of the obstacles and of the threats, and
        which threats are visible (appeared, boundary within sensor range)."""
        cfg, row = self.config, state.row
        obstacles = p.obstacles[row]
        offset_o = obstacles[:, :2] - state.pos
        clear_o = jnp.sqrt(offset_o[:, 0] ** 2 + offset_o[:, 1] ** 2) - (obstacles[:, 2] + cfg.uav_radius)
        offset_t = state.threat_pos - state.pos
        clear_t = jnp.sqrt(offset_t[:, 0] ** 2 + offset_t[:, 1] ** 2) - (p.threat_radius[row] + cfg.uav_radius)
        appeared = jnp.arange(self.n_threats) < state.next_threat
        visible = appeared & (clear_t <= cfg.sensor_range - cfg.uav_radius)
        return offset_o, clear_o, offset_t, clear_t, visible

    def _min_clearance(self, p: Params, state: State):
        _, clear_o, _, clear_t, visible = self._sense(p, state)
        nearest = jnp.min(jnp.where(p.obstacle_mask[state.row], clear_o, jnp.inf), initial=jnp.inf)
        return jnp.minimum(nearest, jnp.min(jnp.where(visible, clear_t, jnp.inf), initial=jnp.inf))

    def observation(self, state: State, p: Params) -> jax.Array:
        """``ObservationBuilder.build`` of a state: the (obs_size,) float32 observation.

        Written per value over the (few) obstacles and threats, so that under ``vmap`` every operation is
        elementwise over the copies (vectorised over N) rather than a small reduction per copy; only the
        nearest ``observed_*`` rows are transformed to the body frame."""
        cfg, layout, row = self.config, self.layout, state.row
        r, scale = cfg.uav_radius, layout.position_scale
        heading, speed, pos = state.heading, state.speed, state.pos
        px, py = pos[0], pos[1]
        s, c = self._sin_cos(heading)
        inv = 1.0 / scale
        width = p.ahead.shape[2]  # one contiguous slice: a gather per point costs several times more on CPU
        ahead = jax.lax.dynamic_slice(p.ahead.reshape(-1), ((row * p.ahead.shape[1] + state.index) * width,),
                                      (width,))
        error = heading - ahead[0]
        goal = p.goal[row]
        gx, gy = goal[0] - px, goal[1] - py
        goal_distance = jnp.sqrt(gx * gx + gy * gy)
        far = goal_distance > 0
        safe = jnp.where(far, goal_distance, 1.0)
        gx, gy = jnp.where(far, gx / safe, gx), jnp.where(far, gy / safe, gy)
        out = [speed / layout.max_speed, *self._sin_cos(error), state.cross * inv,
               state.route_s / p.length[row], c * gx + s * gy, c * gy - s * gx, goal_distance / layout.world_diagonal]
        r00, r01, r10, r11 = c * inv, -s * inv, s * inv, c * inv  # world offset . rot = body offset / scale

        def body(ox, oy):
            return [ox * r00 + oy * r10, ox * r01 + oy * r11]

        for k in range(cfg.route_lookahead_points):
            out += body(ahead[1 + 2 * k] - px, ahead[2 + 2 * k] - py)
        obstacles = p.obstacles[row]
        ox = [obstacles[j, 0] - px for j in range(self.n_obstacles)]
        oy = [obstacles[j, 1] - py for j in range(self.n_obstacles)]
        radius = [obstacles[j, 2] for j in range(self.n_obstacles)]
        clear = [jnp.sqrt(x ** 2 + y ** 2) - (rad + r) for x, y, rad in zip(ox, oy, radius)]
        mask = p.obstacle_mask[row]
        present = [mask[j] for j in range(self.n_obstacles)]
        one = _one(p)
        for index, shown in _once(lambda: _nearest_indices(clear, present, layout.observed_obstacles), one):
            x, y, cl, rad = (_pick(v, index) for v in (ox, oy, clear, radius))
            values = body(x, y) + [cl * inv, jnp.minimum(rad / scale, 1.0), jnp.ones_like(cl)]
            out += [jnp.where(shown, v, 0.0) for v in values]
        t = self.n_threats
        tx = [state.threat_pos[j, 0] - px for j in range(t)]
        ty = [state.threat_pos[j, 1] - py for j in range(t)]
        t_radius = [p.threat_radius[row, j] for j in range(t)]
        t_clear = [jnp.sqrt(x ** 2 + y ** 2) - (rad + r) for x, y, rad in zip(tx, ty, t_radius)]
        visible = [(j < state.next_threat) & (cl <= cfg.sensor_range - r) for j, cl in enumerate(t_clear)]
        velocity, dynamic = p.velocity[row], p.dynamic[row]
        relative_scale = scale / p.speed_scale[row]
        for index, shown in _once(lambda: _nearest_indices(t_clear, visible, layout.observed_threats), one):
            x, y, cl, rad, vx, vy, dyn = (_pick(v, index) for v in (
                tx, ty, t_clear, t_radius, [velocity[j, 0] for j in range(t)], [velocity[j, 1] for j in range(t)],
                [dynamic[j] for j in range(t)]))
            relative = body(vx, vy)  # minus the UAV's own velocity, (speed, 0) in its body frame
            values = body(x, y) + [(relative[0] - speed * inv) * relative_scale, relative[1] * relative_scale,
                                   cl * inv, jnp.minimum(rad / scale, 1.0), dyn, jnp.ones_like(cl)]
            out += [jnp.where(shown, v, 0.0) for v in values]
        return jnp.clip(jnp.stack(out), -1.0, 1.0).astype(jnp.float32)

    def info(self, state: State, p: Params) -> dict:
        """``info`` of the env's step for a state ``transition`` returned (the reset's for a first state)."""
        clearance = self._min_clearance(p, state)
        _, _, _, _, visible = self._sense(p, state)
        return {"rewards": {name: state.terms[i] for i, name in enumerate(self.reward_terms)},
                "cost": jnp.where(clearance < self.config.safety_margin, 1.0, 0.0), "is_success": state.success,
                "collision": state.collision, "min_clearance": clearance,
                "route_progress": state.route_s / p.length[state.row], "time": state.time,
                "visible_threats": jnp.sum(visible).astype(jnp.int32), "threat_appeared": state.appeared}

    # --- the trainer's step ----------------------------------------------------------------------------
    def step(self, state: State, action, key, p: Params):
        """One step with autoreset: ``(state, obs, reward, terminated, truncated, info)``. A copy that ends
        (terminated, or ``max_episode_steps`` reached) starts a new episode on a random bank row in the same
        call: ``state`` and ``obs`` are then the new episode's first, and ``info["final_obs"]`` is the ended
        episode's last observation (equal to ``obs`` otherwise); ``info`` holds the env's info of the step."""
        return self.step_to(state, action, self._row(key, ()), p)

    def step_to(self, state: State, action, row, p: Params):
        """``step`` with the bank row of the next episode given (used where the copy ends)."""
        moved, obs, truncated, info = self._advance(state, action, p)
        next_state, next_obs = self._restart(moved, obs, moved.terminated | truncated, row, p)
        return next_state, next_obs, moved.reward, moved.terminated, truncated, info

    def _restart(self, moved: State, obs, done, row, p: Params):
        """(state, observation) after a step: bank row ``row``'s first ones where the copy is done."""
        fresh, fresh_obs = self.reset_to(row, p)
        return jax.tree.map(lambda new, old: jnp.where(done, new, old), fresh, moved), jnp.where(done, fresh_obs, obs)

    def _advance(self, state: State, action, p: Params):
        """The step without its autoreset: (moved state, its observation, truncated, info)."""
        moved = _once(lambda: self.transition(state, action, p), _one(p))
        obs = self.observation(moved, p)
        truncated = (moved.steps >= self.max_episode_steps if self.max_episode_steps is not None
                     else jnp.zeros((), bool))
        info = self.info(moved, p)
        info["final_obs"] = obs
        info["bank_row"] = state.row
        return moved, obs, truncated, info

    def _row(self, key, shape):
        return jax.random.randint(key, shape, 0, self.bank_size, dtype=jnp.int32)

    def reset_batch(self, key, p: Params, num_envs: int) -> tuple[State, jax.Array]:
        """``num_envs`` new episodes on random bank rows: (states, observations), batched along axis 0."""
        return jax.vmap(self.reset_to, in_axes=(0, None))(self._row(key, (num_envs,)), p)

    def step_batch(self, state: State, action, key, p: Params):
        """``step`` of every copy (actions ``(N, 2)``); one draw of the N next rows from ``key``. The same as
        ``step_to`` per copy; when at most N/16 copies end (most steps) only theirs are gathered and written,
        instead of gathering a first state for every copy and selecting (1.05x at N = 1,024)."""
        n = action.shape[0]
        rows = self._row(key, (n,))
        moved, obs, truncated, info = jax.vmap(self._advance, in_axes=(0, 0, None))(state, action, p)
        done = moved.terminated | truncated
        capacity = max(1, n // 16)

        def few():  # the usual step: a few copies end; gather and write only theirs
            (ended,) = jnp.nonzero(done, size=capacity, fill_value=n)
            fresh, fresh_obs = jax.vmap(self.reset_to, in_axes=(0, None))(rows[jnp.minimum(ended, n - 1)], p)
            return (jax.tree.map(lambda old, new: old.at[ended].set(new, mode="drop"), moved, fresh),
                    obs.at[ended].set(fresh_obs, mode="drop"))

        def every():
            return jax.vmap(self._restart, in_axes=(0, 0, 0, 0, None))(moved, obs, done, rows, p)

        next_state, next_obs = jax.lax.cond(jnp.sum(done) <= capacity, few, every)
        return next_state, next_obs, moved.reward, moved.terminated, truncated, info


def _sin_cos32(x):
    """float32 (sin x, cos x) in polynomial arithmetic: Cephes' ``sinf``/``cosf`` (x reduced by pi/2 in three
    parts, minimax polynomials on [-pi/4, pi/4]); within 8e-8 of the exact values for |x| <= 20, against 3e-8
    for a correctly rounded float32 result."""
    f = np.float32
    q = jnp.round(x * f(2 / np.pi))
    r = ((x - q * f(1.5703125)) - q * f(4.837512969970703125e-4)) - q * f(7.54978995489188216e-8)
    z = r * r
    sin = ((f(-1.9515295891e-4) * z + f(8.3321608736e-3)) * z - f(1.6666654611e-1)) * z * r + r
    cos = ((f(2.443315711809948e-5) * z - f(1.388731625493765e-3)) * z + f(4.166664568298827e-2)) * z * z \
        - f(0.5) * z + f(1.0)
    quadrant = q.astype(jnp.int32) & 3
    return (jnp.select([quadrant == 0, quadrant == 1, quadrant == 2], [sin, cos, -sin], -cos),
            jnp.select([quadrant == 0, quadrant == 1, quadrant == 2], [cos, -sin, -cos], sin))


def _wrap32(x):
    """float32 ``x`` wrapped into (-pi, pi] by one turn (a step turns by far less): ``atan2(sin x, cos x)``
    within float32 rounding, without XLA's float32 ``atan2``, a scalar libm call."""
    pi, turn = np.float32(np.pi), np.float32(2 * np.pi)
    return jnp.where(x > pi, x - turn, jnp.where(x <= -pi, x + turn, x))


def _nearest_indices(clearance: list, present: list, count: int) -> list:
    """(index, shown) of the ``count`` least clearances among the present ones (``present`` None: all are),
    nearest first (the first of equal ones, as ``argmin``); ``shown`` is False past the number present (those
    rows are 0). Written as scalar comparisons, so that under ``vmap`` they are elementwise over the copies."""
    out = []
    if present is None:  # all present
        remaining, n_present = list(clearance), len(clearance)
    else:
        remaining = [jnp.where(ok, value, jnp.inf) for value, ok in zip(clearance, present)]
        n_present = sum(ok.astype(jnp.int32) for ok in present) if present else 0
    for k in range(count):
        if k >= len(remaining):
            out.append((jnp.zeros((), jnp.int32), jnp.zeros((), bool)))
            continue
        best, index = remaining[0], jnp.zeros((), jnp.int32)
        for j in range(1, len(remaining)):
            closer = remaining[j] < best
            best, index = jnp.where(closer, remaining[j], best), jnp.where(closer, j, index)
        out.append((index, k < n_present))
        remaining = [jnp.where(index == j, jnp.inf, value) for j, value in enumerate(remaining)]
    return out


def _pick(values: list, index):
    """``values[index]`` for a list of scalars and a traced index (a chain of selects; 0 for an empty list)."""
    if not values:
        return jnp.zeros(())
    out = values[0]
    for j in range(1, len(values)):
        out = jnp.where(index == j, values[j], out)
    return out


def _one(p: Params):
    """A traced int32 1 that XLA can neither fold nor bound (the bank's first look-ahead stride over itself: it
    is >= 1): a loop of ``_one`` iterations is not replaced by a select."""
    return p.stride[0] // p.stride[0]


def _once(fn, one):
    """``fn()`` computed once into buffers that XLA does not fuse into the consumers: evaluated inside a while
    loop of ``one`` (a traced 1) iterations. Without it XLA's CPU backend (which drops
    ``lax.optimization_barrier``) fuses shared intermediates into each of their consumers and recomputes them
    there: the sub-steps into every value of the observation, the nearest-obstacle search into each of its rows.
    Under ``vmap`` it stays one loop over the batch (the trip count is not batched)."""
    init = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), jax.eval_shape(fn))
    return jax.lax.while_loop(lambda c: c[0] < one, lambda c: (c[0] + 1, fn()), (jnp.zeros((), jnp.int32), init))[1]


def _ahead(bank: Bank, count: int) -> np.ndarray:
    """(B, M, 1 + 2 count): per bank row and route index i, the route heading at i and the ``count`` look-ahead
    points ``points[min(i + stride * k, last)]``, k = 1 .. count (``ObservationBuilder``'s route slots)."""
    b, m = bank.points.shape[:2]
    out = np.zeros((b, m, 1 + 2 * count))
    out[:, :, 0] = bank.headings
    last = (bank.n_points - 1)[:, None]
    for k in range(1, count + 1):
        index = np.minimum(np.arange(m)[None, :] + bank.stride[:, None] * k, last)  # (B, M)
        out[:, :, 2 * k - 1:2 * k + 1] = np.take_along_axis(bank.points, index[:, :, None], axis=1)
    return out


def _segments(bank: Bank, padding: int) -> np.ndarray:
    """(B, M + padding, 7) the route segment table of ``Route`` (x0, y0, dx, dy, 1/length^2, s0, ds) per bank
    row; rows past a route's last segment are zeros (the projection reads them but masks them out)."""
    out = np.zeros((bank.points.shape[0], bank.points.shape[1] + padding, 7))
    m = bank.points.shape[1]
    out[:, :m - 1, 0:2] = bank.points[:, :-1]
    out[:, :m - 1, 2:4] = np.diff(bank.points, axis=1)
    out[:, :m, 4] = bank.inv_l2
    out[:, :m - 1, 5] = bank.s[:, :-1]
    out[:, :m - 1, 6] = np.diff(bank.s, axis=1)
    return out


def strict_float_math() -> bool:
    """True when XLA on the default backend rounds a product before adding it (no fused multiply-add
    contraction), so float64 cores follow numpy's arithmetic; False e.g. on an FMA CPU without
    ``XLA_FLAGS=--xla_cpu_max_isa=AVX``."""
    a, b, c = 1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30, -1.0  # a * b = 1 - 2^-60: rounds to 1 in float64
    dtype = jnp.float64 if _x64() else jnp.float32
    if dtype == jnp.float32:
        a, b = 1.0 + 2.0 ** -13, 1.0 - 2.0 ** -13  # a * b = 1 - 2^-26: rounds to 1 in float32
    x = jnp.asarray([a], dtype), jnp.asarray([b], dtype), jnp.asarray([c], dtype)
    return float(jax.jit(lambda a, b, c: a * b + c)(*x)[0]) == 0.0


def _x64() -> bool:
    """True when 64-bit JAX is on (the config or a ``jax.enable_x64`` context)."""
    return jax.dtypes.canonicalize_dtype(jnp.float64) == jnp.float64
