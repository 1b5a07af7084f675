"""Rendering: frames drawn from the env's public snapshots (``PlannerView``, ``EpisodeLog``) and a policy
``Overlay``; rgb_array frames rasterised with Pillow, the same frames in a matplotlib window for 'human', and
the policy overlay (`Overlay`) through which a planner shows what it considered and what it chose.

This module owns the world→pixel transform (x right, y up in the world; image rows grow downward), the
palette (`COLORS`), the per-episode static layer and the per-frame moving parts:

* static layer, drawn once per episode (a new ``route`` array in the view) at ``SUPERSAMPLE``× and reduced,
  so its edges are anti-aliased: map area and boundary, known obstacles with their safety-margin rings, the raw A*
  polyline (faint), the smoothed route (green), start (square) and goal (disc of ``goal_radius``);
* per frame, on a copy of it: sensor range, the UAV's trail, the *visible* threats (``planner_view()``; a
  threat that has not appeared or is out of sensor range is not drawn) — static ones orange, moving ones
  purple with a velocity arrow (1 s of motion) and the predicted track of the next ``PREDICTION_HORIZON``
  seconds, each with its safety-margin ring — the policy overlay (cluster paths blue, chosen path thicker
  red, per-path labels), the UAV (disc, enlarged to at least 3 px, with a heading line; ringed red after a
  collision), and a status bar under the map (time, speed, min clearance, cumulative reward, visible threat
  count, event text, overlay note).
* with imperfect sensing (``uav_threat_env.sensing``) the frame shows the truth (``true_view()``), and with the
  env's ``render_sensed`` also what the UAV senses (``planner_view()``), in teal: each sensed threat as a hollow
  circle with its sensed velocity, the estimated UAV position as a ring with its heading, and the threat
  sensor's field of view as a wedge (when ``sensor_fov`` < π).

Pillow is imported when a `Renderer` is built and matplotlib only for ``render_mode="human"``, so an env
with ``render_mode=None`` pays nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from uav_threat_env.config import ENV_ID

RGB = tuple[int, int, int]

#: Colours of every drawn element (RGB, 0–255). The paper's Fig. 25: route green, cluster blue, chosen red.
COLORS: MappingProxyType[str, RGB] = MappingProxyType({
    "outside": (228, 228, 228),       # image area outside the map
    "background": (255, 255, 255),    # the map [0, world_size]²
    "boundary": (40, 40, 40),
    "obstacle": (150, 150, 150),
    "obstacle_edge": (95, 95, 95),
    "margin": (205, 205, 205),        # safety-margin ring (radius + safety_margin) around obstacles
    "raw_route": (180, 220, 180),     # raw A* polyline, faint
    "route": (20, 150, 50),           # smoothed route
    "start": (10, 90, 30),
    "goal": (245, 190, 20),
    "goal_edge": (150, 110, 0),
    "sensor": (165, 200, 235),        # sensor-range circle
    "trail": (70, 70, 70),
    "uav": (0, 0, 0),
    "static_threat": (240, 130, 20),
    "static_threat_edge": (170, 80, 0),
    "static_threat_margin": (250, 205, 160),
    "moving_threat": (165, 55, 200),
    "moving_threat_edge": (95, 20, 125),
    "moving_threat_margin": (220, 190, 235),
    "velocity": (95, 20, 125),        # velocity arrow of a moving threat
    "prediction": (200, 150, 225),    # predicted track and ghost disc of a moving threat
    "cluster": (40, 90, 230),         # overlay paths
    "chosen": (220, 20, 20),          # the overlay's chosen path
    "collision": (220, 20, 20),
    "status_bar": (245, 245, 245),
    "text": (25, 25, 25),
    "event": (200, 0, 0),
    "success": (20, 130, 40),
    "sensed": (0, 150, 160),          # what the UAV senses: threats (hollow), its own estimate, the field of view
})

DEFAULT_SIZE = (600, 600)
#: Smallest frame side accepted (px).
MIN_SIZE = 32
#: Factor at which the static layer is drawn before being reduced (anti-aliasing, once per episode).
SUPERSAMPLE = 3
#: Seconds of a moving threat's predicted track.
PREDICTION_HORIZON = 2.0
#: Seconds of motion a velocity arrow shows.
ARROW_SECONDS = 1.0
#: Seconds the status bar keeps showing "threat appeared".
EVENT_HOLD = 1.5
#: Padding between the map boundary and the image edge, as a fraction of the map's side in pixels.
PADDING = 0.015


# --- overlay -----------------------------------------------------------------------------------------
def _as_paths(paths: Any) -> tuple[np.ndarray, ...]:
    if isinstance(paths, np.ndarray):
        if paths.ndim != 3 or paths.shape[2] != 2:
            hint = " (wrap a single path in a list)" if paths.ndim == 2 else ""
            raise ValueError(f"Overlay.paths must be an (N, P, 2) array or a sequence of (P_i, 2) arrays in "
                             f"metres, got an array of shape {paths.shape}{hint}")
        items = list(paths)
    elif isinstance(paths, (str, bytes)) or not hasattr(paths, "__len__"):
        raise TypeError(f"Overlay.paths must be an (N, P, 2) array or a sequence of (P_i, 2) arrays, "
                        f"got {type(paths).__name__}: {paths!r}")
    else:
        items = list(paths)
    out = []
    for i, path in enumerate(items):
        try:
            a = np.array(path, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"Overlay.paths[{i}] is not a numeric (P, 2) array: {e}") from None
        if a.ndim != 2 or a.shape[1] != 2 or len(a) < 2:
            raise ValueError(f"Overlay.paths[{i}] must have shape (P, 2) with P >= 2 points (x, y in m), "
                             f"got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"Overlay.paths[{i}] has non-finite coordinates at rows "
                             f"{np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()}")
        a.flags.writeable = False
        out.append(a)
    return tuple(out)


def _as_color(value: Any, name: str) -> RGB:
    if isinstance(value, str):
        from PIL import ImageColor

        try:
            rgb = ImageColor.getrgb(value)
        except ValueError:
            raise ValueError(f"{name}={value!r} is not a colour; use a name Pillow knows ('red'), '#rrggbb' "
                             "or an (r, g, b) tuple of ints 0-255") from None
        return tuple(rgb[:3])
    if (isinstance(value, (tuple, list, np.ndarray)) and len(value) == 3
            and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v <= 255
                    for v in value)):
        return tuple(int(v) for v in value)
    raise ValueError(f"{name}={value!r} is not a colour; use a name Pillow knows ('red'), '#rrggbb' or an "
                     "(r, g, b) tuple of ints 0-255")


def _is_single_color(value: Any) -> bool:
    return isinstance(value, str) or (
        isinstance(value, (tuple, list, np.ndarray)) and len(value) == 3
        and all(isinstance(v, (int, np.integer)) for v in value))


@dataclass(frozen=True, eq=False)
class Overlay:
    """What a policy hands the renderer to draw over the map this frame: any set of polylines with styles.

    Set it with ``env.unwrapped.set_overlay(**fields)``; it is cleared on reset. With the defaults it draws
    the paper's Fig. 25 look: every path as the candidate cluster in blue, the chosen one thicker in red.

    * ``paths``: an (N, P, 2) array or a sequence of N (P_i, 2) arrays, world frame, metres (P_i >= 2).
    * ``chosen``: index of the chosen path (drawn last, on top), or None.
    * ``labels``: None or N strings, each drawn in the path's colour at its point farthest from the line
      joining its ends (so the labels of a cluster sharing both ends spread out).
    * ``colors``: None (cluster blue, chosen red), one colour for all paths, or N colours; a colour is a
      name Pillow knows, ``'#rrggbb'`` or an (r, g, b) tuple of ints.
    * ``widths``: None (scaled to the frame size, the chosen path thicker), one width, or N widths, in
      pixels of the frame (integers >= 1).
    * ``note``: None or one line of text shown in the status bar (e.g. the planner's decision).

    Bad values raise ``ValueError`` (``TypeError`` for the wrong kind of ``paths``) naming the field.
    """

    paths: Any = ()
    chosen: int | None = None
    labels: Any = None
    colors: Any = None
    widths: Any = None
    note: str | None = None

    def __post_init__(self) -> None:
        paths = _as_paths(self.paths)
        n = len(paths)
        chosen = self.chosen
        if chosen is not None:
            if isinstance(chosen, bool) or not isinstance(chosen, (int, np.integer)) or not 0 <= chosen < n:
                raise ValueError(f"Overlay.chosen={chosen!r} is out of range; allowed: None or an integer in "
                                 f"[0, {n}) (the number of paths)")
            chosen = int(chosen)
        labels = self.labels
        if labels is not None:
            if isinstance(labels, str) or len(labels) != n or not all(isinstance(s, str) for s in labels):
                raise ValueError(f"Overlay.labels={labels!r} must be None or a sequence of {n} strings, one "
                                 "per path (use note= for one line of text)")
            labels = tuple(labels)
        colors = self.colors
        if colors is not None:
            if _is_single_color(colors):
                colors = (_as_color(colors, "Overlay.colors"),) * n
            elif isinstance(colors, (tuple, list)) and len(colors) == n:
                colors = tuple(_as_color(c, f"Overlay.colors[{i}]") for i, c in enumerate(colors))
            else:
                raise ValueError(f"Overlay.colors={colors!r} must be None, one colour, or {n} colours (one "
                                 "per path)")
        widths = self.widths
        if widths is not None:
            single = not isinstance(widths, (tuple, list, np.ndarray))
            values = [widths] * n if single else list(widths)
            if len(values) != n or not all(isinstance(w, (int, np.integer)) and not isinstance(w, bool)
                                           and w >= 1 for w in values):
                raise ValueError(f"Overlay.widths={widths!r} must be None, one integer >= 1 (pixels), or {n} "
                                 "such integers")
            widths = tuple(int(w) for w in values)
        note = self.note
        if note is not None and not isinstance(note, str):
            raise ValueError(f"Overlay.note={note!r} must be None or a string")
        for name, value in (("paths", paths), ("chosen", chosen), ("labels", labels), ("colors", colors),
                            ("widths", widths)):
            object.__setattr__(self, name, value)


# --- renderer ----------------------------------------------------------------------------------------
def frame_size(config: Any, width: int | None, height: int | None) -> tuple[int, int]:
    """The frame (width, height) in pixels: ``width``/``height``, or ``config.render_size`` where None (600×600
    without one); ValueError naming the value out of range."""
    default = getattr(config, "render_size", None) or DEFAULT_SIZE
    if isinstance(default, (str, bytes)) or not hasattr(default, "__len__") or len(default) != 2:
        raise ValueError(f"render_size={default!r} must be (width, height) in pixels")
    size = (default[0] if width is None else width, default[1] if height is None else height)
    for name, value in zip(("width", "height"), size):
        integer = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        if not integer or not MIN_SIZE <= value <= 8192:
            raise ValueError(f"render {name}={value!r} is out of range; allowed: an integer in "
                             f"[{MIN_SIZE}, 8192] pixels")
    return int(size[0]), int(size[1])


class Renderer:
    """Draws an env's frames: ``render(env)`` returns an (H, W, 3) uint8 array for 'rgb_array' and shows the
    same picture in a matplotlib window (returning None) for 'human'.

    ``width``/``height`` (px) default to ``config.render_size`` when the config has one, else 600×600. The
    square map is fitted into the area above the status bar (``hud=False`` drops the bar), centred.
    """

    def __init__(self, config: Any, render_mode: str = "rgb_array", width: int | None = None,
                 height: int | None = None, *, hud: bool = True) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode={render_mode!r} is not supported by Renderer; valid: 'rgb_array', "
                             "'human'")
        from PIL import Image, ImageDraw, ImageFont

        self._Image, self._ImageDraw = Image, ImageDraw
        self.config = config
        self.render_mode = render_mode
        self.width, self.height = frame_size(config, width, height)
        self.hud = bool(hud)
        side = min(self.width, self.height)
        self._font_px = max(9, round(side / 42))
        self._text = _GlyphText(_load_font(ImageFont, self._font_px), Image, ImageDraw)
        self._small_text = _GlyphText(_load_font(ImageFont, max(8, round(self._font_px * 0.85))), Image,
                                      ImageDraw)
        self._line_px = math.ceil(self._font_px * 1.3)
        self.hud_height = 2 * self._line_px + max(4, self._font_px // 2) if self.hud else 0
        map_px = min(self.width, self.height - self.hud_height)
        if map_px < MIN_SIZE // 2:
            raise ValueError(f"render size {self.width}x{self.height} leaves no room for the map above the "
                             f"{self.hud_height} px status bar; make it larger or pass hud=False")
        pad = max(2.0, PADDING * map_px)
        self.scale = (map_px - 2 * pad) / float(config.world_size)
        """Pixels per metre."""
        map_top = (self.height - self.hud_height - map_px) / 2 + pad
        self._origin = np.array(((self.width - map_px) / 2 + pad, map_top + self.scale * config.world_size))
        self._map_box = (self._origin[0], self._origin[1] - self.scale * config.world_size,
                         self._origin[0] + self.scale * config.world_size, self._origin[1])
        self._lw = max(1, round(side / 300))  # base line width (px)
        self._boundary_px = max(1, round(1.5 * self._lw * SUPERSAMPLE)) / SUPERSAMPLE
        # Boxes outside the map's interior (boundary line included), restored after the moving parts.
        x0, y0, x1, y1 = self._map_box
        b = math.ceil(self._boundary_px)
        left, top, right, bottom = int(x0) + b, int(y0) + b, math.ceil(x1) + 1 - b, math.ceil(y1) + 1 - b
        boxes = [(0, 0, self.width, top), (0, bottom, self.width, self.height), (0, top, left, bottom),
                 (right, top, self.width, bottom)]
        self._clip_boxes = [box for box in boxes if box[2] > box[0] and box[3] > box[1]]
        self._route = self._obstacles = None
        self._static = None
        self._margins: list = []
        self._trail_px: list[float] = []
        self._trail_n = 0
        self._overlay = None
        self._overlay_px: list[list[float]] = []
        self._label_px: list[tuple[float, float]] = []
        self._time_decimals = max(1, math.ceil(-math.log10(config.dt) - 1e-9))
        self._figure = None
        self._image_artist = None
        self._interactive = False
        self._warned = False

    # --- geometry ------------------------------------------------------------------------------------
    def world_to_pixel(self, xy) -> np.ndarray:
        """(..., 2) world points (m, y up) → (..., 2) float pixel coordinates (col, row) of this renderer's
        frames; the pixel holding a point is ``frame[int(row), int(col)]``."""
        xy = np.asarray(xy, dtype=np.float64)
        out = np.empty(xy.shape)
        out[..., 0] = self._origin[0] + xy[..., 0] * self.scale
        out[..., 1] = self._origin[1] - xy[..., 1] * self.scale
        return out

    # --- frames --------------------------------------------------------------------------------------
    def render(self, env) -> np.ndarray | None:
        """The current frame of ``env`` (see ``draw``): (H, W, 3) uint8 for 'rgb_array'; for 'human' the frame
        is shown in a window and None is returned."""
        frame = self.draw(env)
        if self.render_mode == "human":
            self._show(frame, env.metadata.get("render_fps") or round(1.0 / self.config.dt))
            return None
        return frame

    def draw(self, env) -> np.ndarray:
        """The current frame of ``env`` (anything with ``planner_view()``, ``episode_log()`` and ``overlay``,
        e.g. an UAVSuddenThreatEnv after reset), whatever the render mode: the truth (``true_view()`` when the
        env has it), and what the UAV senses (``planner_view()``) when its ``render_sensed`` is true."""
        truth = env.true_view() if hasattr(env, "true_view") else env.planner_view()
        sensed = env.planner_view() if getattr(env, "render_sensed", False) else None
        return self.frame(truth, env.episode_log(), env.overlay, sensed=sensed)

    def frame(self, view, log, overlay: Overlay | None = None, sensed=None) -> np.ndarray:
        """The (H, W, 3) uint8 frame of a ``PlannerView``, an ``EpisodeLog``, an optional ``Overlay`` and an
        optional ``PlannerView`` of what the UAV senses (drawn over the truth ``view``). The map layer is
        redrawn when the view's ``route`` or ``obstacles`` array is a new object (a new episode)."""
        if view.route is not self._route or view.obstacles is not self._obstacles:
            self._new_episode(view, log)
        image = self._static.copy()
        draw = self._ImageDraw.Draw(image)
        self._draw_sensor(draw, view)
        self._draw_trail(draw, log.trail)
        self._draw_threats(draw, view)
        if sensed is not None:
            self._draw_sensed(draw, view, sensed)
        if overlay is not None:
            self._draw_overlay(draw, overlay)
        self._draw_uav(draw, view, log.collision)
        for box, margin in self._margins:  # clip to the map: restore what lies outside it
            image.paste(margin, box)
        if self.hud:
            self._draw_status(draw, view, log, overlay)
        return np.array(image)

    def _new_episode(self, view, log) -> None:
        self._route, self._obstacles = view.route, view.obstacles
        self._static = self._draw_static(view, log)
        self._margins = [(box, self._static.crop(box)) for box in self._clip_boxes]
        self._trail_px, self._trail_n = [], 0
        self._overlay, self._overlay_px, self._label_px = None, [], []

    def _draw_static(self, view, log):
        """The map layer, drawn at SUPERSAMPLE× and box-reduced."""
        cfg = self.config
        k = SUPERSAMPLE
        image = self._Image.new("RGB", (self.width * k, self.height * k), COLORS["outside"])
        draw = self._ImageDraw.Draw(image)
        s = self.scale * k

        def px(xy):
            return self.world_to_pixel(xy) * k

        x0, y0, x1, y1 = (v * k for v in self._map_box)
        draw.rectangle((x0, y0, x1, y1), fill=COLORS["background"])
        obstacles = view.obstacles
        if len(obstacles):
            centres = px(obstacles[:, :2])
            margins = (obstacles[:, 2] + cfg.safety_margin) * s
            radii = obstacles[:, 2] * s
            for (cx, cy), m in zip(centres.tolist(), margins.tolist()):
                draw.ellipse((cx - m, cy - m, cx + m, cy + m), outline=COLORS["margin"], width=self._lw * k)
            for (cx, cy), r in zip(centres.tolist(), radii.tolist()):
                draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=COLORS["obstacle"],
                             outline=COLORS["obstacle_edge"], width=self._lw * k)
        draw.line(px(log.raw_route).ravel().tolist(), fill=COLORS["raw_route"], width=self._lw * k,
                  joint="curve")
        draw.line(px(view.route).ravel().tolist(), fill=COLORS["route"], width=2 * self._lw * k,
                  joint="curve")
        gx, gy = px(view.goal).tolist()
        g = max(cfg.goal_radius * s, 3 * k)
        draw.ellipse((gx - g, gy - g, gx + g, gy + g), fill=COLORS["goal"], outline=COLORS["goal_edge"],
                     width=self._lw * k)
        sx, sy = px(log.start).tolist()
        h = max(1.2 * s, 3 * k)
        draw.rectangle((sx - h, sy - h, sx + h, sy + h), fill=COLORS["start"])
        # Clip to the map: whatever crossed its edge is painted over, then the boundary drawn on top.
        W, H = self.width * k, self.height * k
        for box in ((0, 0, W, y0), (0, y1, W, H), (0, y0, x0, y1), (x1, y0, W, y1)):
            draw.rectangle(box, fill=COLORS["outside"])
        if self.hud:
            draw.rectangle((0, (self.height - self.hud_height) * k, W, H), fill=COLORS["status_bar"])
        draw.rectangle((x0, y0, x1, y1), outline=COLORS["boundary"], width=round(self._boundary_px * k))
        return image.reduce(k)

    def _draw_sensor(self, draw, view) -> None:
        cx, cy = self.world_to_pixel(view.uav_position).tolist()
        r = view.sensor_range * self.scale
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), outline=COLORS["sensor"], width=self._lw)

    def _draw_trail(self, draw, trail) -> None:
        n = len(trail)
        if n < self._trail_n:  # a new trail list in the same world
            self._trail_px, self._trail_n = [], 0
        if n > self._trail_n:
            self._trail_px.extend(self.world_to_pixel(trail[self._trail_n:]).ravel().tolist())
            self._trail_n = n
        if n >= 2:
            draw.line(self._trail_px, fill=COLORS["trail"], width=self._lw)

    def _draw_threats(self, draw, view) -> None:
        threats = view.threats
        if not len(threats):
            return
        s = self.scale
        lw = self._lw
        centres = self.world_to_pixel(threats[:, :2])
        velocity = threats[:, 2:4] * np.array((s, -s))  # px/s, rows down
        radii = threats[:, 4] * s
        margins = (threats[:, 4] + self.config.safety_margin) * s
        for (cx, cy), (vx, vy), r, m, kind in zip(centres.tolist(), velocity.tolist(), radii.tolist(),
                                                  margins.tolist(), view.threat_kinds):
            moving = kind != "static"
            name = "moving_threat" if moving else "static_threat"
            draw.ellipse((cx - m, cy - m, cx + m, cy + m), outline=COLORS[name + "_margin"], width=lw)
            speed = math.hypot(vx, vy)
            if moving and speed > 0:
                fx, fy = cx + vx * PREDICTION_HORIZON, cy + vy * PREDICTION_HORIZON
                draw.line((cx, cy, fx, fy), fill=COLORS["prediction"], width=lw)
                draw.ellipse((fx - r, fy - r, fx + r, fy + r), outline=COLORS["prediction"], width=lw)
            draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=COLORS[name], outline=COLORS[name + "_edge"],
                         width=lw)
            if moving and speed > 0:
                ux, uy = vx / speed, vy / speed
                bx, by = cx + ux * r, cy + uy * r
                length = speed * ARROW_SECONDS
                tx, ty = bx + ux * length, by + uy * length
                head = max(4.0 * lw, 0.35 * length)
                draw.line((bx, by, tx - ux * head * 0.5, ty - uy * head * 0.5), fill=COLORS["velocity"],
                          width=2 * lw)
                draw.polygon((tx, ty, tx - ux * head - uy * head * 0.5, ty - uy * head + ux * head * 0.5,
                              tx - ux * head + uy * head * 0.5, ty - uy * head - ux * head * 0.5),
                             fill=COLORS["velocity"])

    def _draw_sensed(self, draw, truth, sensed) -> None:
        """What the UAV senses: the field-of-view wedge about the true heading, each sensed threat hollow with
        its sensed velocity, the estimated position as a ring with the estimated heading."""
        color, lw, s = COLORS["sensed"], self._lw, self.scale
        half_angle = getattr(self.config, "sensor_fov", math.pi)
        cx, cy = self.world_to_pixel(truth.uav_position).tolist()
        if half_angle < math.pi:
            r = truth.sensor_range * s
            for side in (-1.0, 1.0):
                angle = truth.uav_heading + side * half_angle
                draw.line((cx, cy, cx + r * math.cos(angle), cy - r * math.sin(angle)), fill=color, width=lw)
            start = -math.degrees(truth.uav_heading + half_angle)  # Pillow: degrees clockwise, rows down
            draw.arc((cx - r, cy - r, cx + r, cy + r), start, start + math.degrees(2 * half_angle), fill=color,
                     width=lw)
        if len(sensed.threats):
            centres = self.world_to_pixel(sensed.threats[:, :2]).tolist()
            for (tx, ty), (vx, vy, radius) in zip(centres, sensed.threats[:, 2:5].tolist()):
                r = radius * s
                draw.ellipse((tx - r, ty - r, tx + r, ty + r), outline=color, width=2 * lw)
                if vx or vy:
                    draw.line((tx, ty, tx + vx * s * ARROW_SECONDS, ty - vy * s * ARROW_SECONDS), fill=color,
                              width=lw)
        ex, ey = self.world_to_pixel(sensed.uav_position).tolist()
        ring = max(sensed.uav_radius * s, 3.0) + 2.0 * lw
        draw.ellipse((ex - ring, ey - ring, ex + ring, ey + ring), outline=color, width=lw)
        length = ring + 6.0 * lw
        draw.line((ex, ey, ex + length * math.cos(sensed.uav_heading), ey - length * math.sin(sensed.uav_heading)),
                  fill=color, width=lw)

    def _draw_overlay(self, draw, overlay: Overlay) -> None:
        if overlay is not self._overlay:
            self._overlay = overlay
            if overlay.paths:
                lengths = [len(p) for p in overlay.paths]
                flat = self.world_to_pixel(np.concatenate(overlay.paths))
                pieces = np.split(flat, np.cumsum(lengths)[:-1])
                self._overlay_px = [a.ravel().tolist() for a in pieces]
                self._label_px = [_farthest_from_chord(a) for a in pieces]
            else:
                self._overlay_px, self._label_px = [], []
        chosen = overlay.chosen
        order = [i for i in range(len(self._overlay_px)) if i != chosen]
        if chosen is not None:
            order.append(chosen)  # on top
        for i in order:
            if overlay.colors is not None:
                color = overlay.colors[i]
            else:
                color = COLORS["chosen"] if i == chosen else COLORS["cluster"]
            if overlay.widths is not None:
                width = overlay.widths[i]
            else:
                width = 3 * self._lw if i == chosen else self._lw
            draw.line(self._overlay_px[i], fill=color, width=width, joint="curve" if width > 2 else None)
            label = overlay.labels[i] if overlay.labels is not None else ""
            if label:
                x, y = self._label_px[i]
                x = min(max(x + 2, 0), self.width - self._small_text.length(label))
                y = min(max(y - self._font_px, 0), self.height - self.hud_height - self._font_px)
                self._small_text.draw(draw, (x, y), label, color)

    def _draw_uav(self, draw, view, collision) -> None:
        cx, cy = self.world_to_pixel(view.uav_position).tolist()
        r = max(view.uav_radius * self.scale, 3.0)
        c, s = math.cos(view.uav_heading), math.sin(view.uav_heading)
        length = max(3.0 * view.uav_radius * self.scale, r + 6.0 * self._lw)
        draw.line((cx, cy, cx + c * length, cy - s * length), fill=COLORS["uav"], width=max(1, self._lw))
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=COLORS["uav"])
        if collision is not None:
            ring = r + 3.0 * self._lw
            draw.ellipse((cx - ring, cy - ring, cx + ring, cy + ring), outline=COLORS["collision"],
                         width=2 * self._lw)

    def _draw_status(self, draw, view, log, overlay) -> None:
        top = self.height - self.hud_height + max(2, self._font_px // 4)
        left = max(3, self._font_px // 2)
        clearance = log.min_clearance
        clearance_text = f"{clearance:.2f} m" if math.isfinite(clearance) else "none"
        line = (f"t {log.time:.{self._time_decimals}f} s  v {view.uav_speed:.1f} m/s  clearance "
                f"{clearance_text}  return {log.episode_return:.1f}  threats {len(view.threats)}")
        self._text.draw(draw, (left, top), line, COLORS["text"])
        event = log.event
        if event is None or event == "threat appeared":
            recent = (log.time - log.appear_times) <= EVENT_HOLD + 1e-9
            event = "threat appeared" if recent.any() else None
        x = left
        if event is not None:
            color = COLORS["success"] if event == "goal reached" else COLORS["event"]
            x = self._text.draw(draw, (x, top + self._line_px), event + "   ", color)
        note = overlay.note if overlay is not None else None
        if note:
            self._text.draw(draw, (x, top + self._line_px), note, COLORS["text"])

    # --- human window --------------------------------------------------------------------------------
    @property
    def figure(self):
        """The matplotlib figure of 'human' mode once a frame was shown, else None."""
        return self._figure

    def _show(self, frame: np.ndarray, fps: float) -> None:
        """Show ``frame`` in this renderer's figure (one figure, updated with ``set_data``)."""
        import matplotlib

        if self._figure is not None and not _figure_open(self._figure):
            self._figure = None  # the user closed the window: open a new one
        if self._figure is None:
            # None when matplotlib will pick the backend itself (no MPLBACKEND, no matplotlib.use()).
            explicit = getattr(matplotlib.rcParams, "_get_backend_or_none", lambda: "unknown")()
            import matplotlib.pyplot as plt

            dpi = 100
            fig = plt.figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
            if fig.canvas.manager is not None:
                fig.canvas.manager.set_window_title(ENV_ID)
            ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image_artist = ax.imshow(frame, interpolation="nearest")
            self._figure = fig
            self._interactive = type(fig.canvas).required_interactive_framework is not None
            if self._interactive:
                fig.show()
            elif explicit is None and not self._warned:
                import gymnasium as gym

                self._warned = True
                gym.logger.warn(f"render_mode='human': matplotlib fell back to the non-interactive backend "
                                f"{matplotlib.get_backend()!r} (no display?), so no window is shown; frames "
                                "are drawn into an off-screen figure. Use render_mode='rgb_array' to get "
                                "frames, or set MPLBACKEND to an interactive backend.")
        else:
            self._image_artist.set_data(frame)
        if self._interactive:
            self._figure.canvas.draw_idle()
            self._figure.canvas.start_event_loop(1.0 / fps)

    def close(self) -> None:
        """Close the human window, if one was opened."""
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None
            self._image_artist = None


def _figure_open(figure) -> bool:
    import matplotlib.pyplot as plt

    return plt.fignum_exists(figure.number)


def _load_font(image_font, size: int):
    try:
        return image_font.load_default(size=size)
    except (ImportError, OSError):  # Pillow without FreeType: the fixed bitmap font
        return image_font.load_default()


class _GlyphText:
    """Text drawn from cached glyph masks: FreeType rasterises each character once, then a line costs one
    bitmap paste per character instead of a layout through ``ImageDraw.text``."""

    def __init__(self, font, image_module, draw_module) -> None:
        self.font = font
        self._Image, self._ImageDraw = image_module, draw_module
        self._glyphs: dict[str, tuple[Any, int, int, float]] = {}

    def _glyph(self, ch: str):
        glyph = self._glyphs.get(ch)
        if glyph is None:
            x0, y0, x1, y1 = self.font.getbbox(ch)
            mask = self._Image.new("L", (max(1, x1 - x0), max(1, y1 - y0)))
            self._ImageDraw.Draw(mask).text((-x0, -y0), ch, fill=255, font=self.font)
            glyph = self._glyphs[ch] = (mask if x1 > x0 else None, x0, y0, float(self.font.getlength(ch)))
        return glyph

    def length(self, text: str) -> float:
        """Advance width of ``text`` (px)."""
        return sum(self._glyph(ch)[3] for ch in text)

    def draw(self, draw, xy: tuple[float, float], text: str, fill: RGB) -> float:
        """Draw ``text`` with its top-left at ``xy``; returns the x after it."""
        x, y = xy
        y = int(y)
        for ch in text:
            mask, dx, dy, advance = self._glyph(ch)
            if mask is not None:
                draw.bitmap((int(x + dx), y + dy), mask, fill=fill)
            x += advance
        return x


def _farthest_from_chord(pixels: np.ndarray) -> tuple[float, float]:
    """The point of a (P, 2) pixel path farthest from the segment joining its ends (its last point if the
    path is straight), where its label goes."""
    chord = pixels[-1] - pixels[0]
    offset = pixels - pixels[0]
    distance = np.abs(chord[0] * offset[:, 1] - chord[1] * offset[:, 0])
    k = int(np.argmax(distance)) if distance.max() > 1.0 else len(pixels) - 1
    return float(pixels[k, 0]), float(pixels[k, 1])
