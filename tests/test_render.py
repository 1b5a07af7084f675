"""Rendering: frame format and size, determinism, what is drawn where and when, overlays, Gymnasium's render
check, RecordVideo, human mode on a non-interactive backend, and zero cost without a render mode."""

import copy
import dataclasses
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID, EnvConfig, EpisodeLog, PlannerView
from uav_threat_env.arrays import readonly
from uav_threat_env.render import COLORS, Overlay, Renderer

MIXED = dict(num_static_threats=1, num_dynamic_threats=1)


def _mask(frame, name):
    """Pixels of ``frame`` exactly of colour ``COLORS[name]``."""
    return np.all(frame == np.array(COLORS[name], dtype=np.uint8), axis=-1)


def _disc_fraction(frame, renderer, centre, radius_m, name, inner=0.6):
    """Fraction of the pixels within ``inner`` × radius of ``centre`` (m) that have colour ``name``."""
    col, row = renderer.world_to_pixel(centre)
    r = inner * radius_m * renderer.scale
    rows, cols = np.mgrid[0:frame.shape[0], 0:frame.shape[1]]
    inside = (cols + 0.5 - col) ** 2 + (rows + 0.5 - row) ** 2 <= r * r
    assert inside.sum() >= 5, "disc too small to test"
    return _mask(frame, name)[inside].mean()


def test_frame_is_uint8_rgb_of_the_default_size():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.shape == (600, 600, 3)
    assert frame.flags.writeable and frame.flags.c_contiguous
    frame[:] = 0  # the caller owns the frame: the next one is unaffected
    assert env.render().any()
    env.close()


def test_frame_size_is_configurable_and_read_from_config_render_size():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=1)
    base = env.unwrapped
    assert Renderer(base.config, "rgb_array", 320, 240).draw(base).shape == (240, 320, 3)
    assert Renderer(base.config, "rgb_array", hud=False, width=64, height=64).draw(base).shape == (64, 64, 3)

    class WithSize:
        render_size = (200, 150)

        def __getattr__(self, name):
            return getattr(base.config, name)

    assert Renderer(WithSize(), "rgb_array").draw(base).shape == (150, 200, 3)
    for bad in (0, 31, 600.0, True):
        with pytest.raises(ValueError, match=rf"width={bad!r}"):
            Renderer(base.config, "rgb_array", width=bad)
    with pytest.raises(ValueError, match="render_mode='ansi'"):
        Renderer(base.config, "ansi")
    env.close()


def test_world_to_pixel_puts_y_up_and_the_map_inside_the_frame():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    r = Renderer(env.unwrapped.config, "rgb_array")
    w = env.unwrapped.config.world_size
    corners = r.world_to_pixel([[0, 0], [w, 0], [0, w], [w, w]])
    assert corners.shape == (4, 2)
    assert corners[1, 0] > corners[0, 0] and corners[0, 1] == corners[1, 1]  # x right
    assert corners[2, 1] < corners[0, 1] and corners[0, 0] == corners[2, 0]  # y up: rows decrease
    assert np.all(corners >= 0) and np.all(corners[:, 0] < r.width) and np.all(corners[:, 1] < r.height)
    assert r.world_to_pixel(np.zeros((3, 5, 2))).shape == (3, 5, 2)
    np.testing.assert_allclose(np.diff(corners[:2, 0]), w * r.scale)
    env.close()


def _frames(seed, steps, **overrides):
    env = gym.make(ENV_ID, render_mode="rgb_array", **overrides)
    rng = np.random.default_rng(5)
    env.reset(seed=seed)
    frames = [env.render()]
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    return frames


def test_same_seed_gives_identical_frames_and_another_seed_differs():
    a, b = _frames(4, 40, **MIXED), _frames(4, 40, **MIXED)
    assert len(a) == len(b) > 10
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], _frames(5, 0, **MIXED)[0])
    assert not np.array_equal(a[0], a[10])  # the UAV moved


def test_threats_are_drawn_at_their_position_once_appeared_and_not_before():
    env = gym.make(ENV_ID, render_mode="rgb_array", **MIXED)
    base = env.unwrapped
    policy = RouteFollowPolicy(env)
    seen = set()
    for seed in (11, 13):
        obs, _ = env.reset(seed=seed)
        renderer = Renderer(base.config, "rgb_array")
        while True:
            frame = renderer.draw(base)
            view = base.planner_view()
            appeared = np.isfinite(base.appear_time)
            for name, kinds in (("static_threat", {"static"}), ("moving_threat", {"along", "crossing"})):
                of_kind = np.array([k in kinds for k in base.schedule.kind])
                if not (appeared & of_kind).any():
                    assert not _mask(frame, name).any(), f"{name} drawn before it appeared (t={base.time})"
            for (x, y, _, _, r), i in zip(view.threats, view.threat_ids):
                name = "static_threat" if base.schedule.kind[i] == "static" else "moving_threat"
                assert _disc_fraction(frame, renderer, (x, y), r, name) > 0.5, (seed, base.time, i)
                seen.add(name)
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    assert seen == {"static_threat", "moving_threat"}
    env.close()


def test_a_threat_out_of_sensor_range_is_not_drawn():
    env = gym.make(ENV_ID, render_mode="rgb_array", num_static_threats=0, num_dynamic_threats=1,
                   dynamic_mode="crossing")
    base = env.unwrapped
    policy = RouteFollowPolicy(env)
    obs, _ = env.reset(seed=2)
    while np.isnan(base.appear_time[0]):
        obs, *_ = env.step(policy.predict(obs)[0])
    assert _mask(env.render(), "moving_threat").any()
    for _ in range(300):  # stop and let the crossing threat pass ahead and leave the sensor range
        _, _, terminated, _, _ = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        assert not terminated
        if len(base.planner_view().threats) == 0:
            break
    assert len(base.planner_view().threats) == 0 and np.isfinite(base.appear_time[0])
    frame = env.render()
    assert not _mask(frame, "moving_threat").any() and not _mask(frame, "velocity").any()
    env.close()


def _path_hits(frame, renderer, path, name):
    """Fraction of points sampled along ``path`` (m) with colour ``name`` within one pixel."""
    path = np.asarray(path, dtype=float)
    t = np.linspace(0, 1, 60)[:, None]
    samples = renderer.world_to_pixel(path[0] + t * (path[-1] - path[0])).astype(int)
    mask = _mask(frame, name)
    hits = [mask[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].any() for c, r in samples]
    return np.mean(hits)


def test_overlay_paths_are_drawn_in_cluster_and_chosen_colours_and_cleared_on_reset():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    base = env.unwrapped
    env.reset(seed=0)
    renderer = Renderer(base.config, "rgb_array")
    before = renderer.draw(base)
    assert not _mask(before, "cluster").any() and not _mask(before, "chosen").any()
    w = base.config.world_size
    paths = np.array([[[0.1 * w, y], [0.9 * w, y]] for y in (0.3 * w, 0.5 * w, 0.7 * w)])
    env.unwrapped.set_overlay(paths=paths, chosen=1, labels=["a", "b", "c"], note="chose b")
    frame = renderer.draw(base)
    assert _path_hits(frame, renderer, paths[0], "cluster") > 0.8
    assert _path_hits(frame, renderer, paths[2], "cluster") > 0.8
    assert _path_hits(frame, renderer, paths[1], "chosen") > 0.8
    assert _path_hits(frame, renderer, paths[1], "cluster") < 0.2
    assert _mask(frame, "chosen").sum() > 1.5 * _mask(frame, "cluster").sum() / 2  # thicker than one of two
    # the same drawing through env.render
    assert np.array_equal(env.render(), frame)

    env.unwrapped.set_overlay(paths=[paths[0], paths[1][:, ::-1]], colors="#00c8c8", widths=4)
    frame = renderer.draw(base)
    teal = np.all(frame == (0, 200, 200), axis=-1)
    assert teal.sum() > 0 and not _mask(frame, "cluster").any()

    env.reset(seed=0)
    assert base.overlay is None
    assert np.array_equal(renderer.draw(base), before)
    env.unwrapped.set_overlay(paths=paths)
    env.unwrapped.clear_overlay()
    assert np.array_equal(renderer.draw(base), before)
    env.close()


@pytest.mark.parametrize("kwargs, match", [
    (dict(paths=np.zeros((5, 2))), r"shape \(5, 2\).*single path in a list"),
    (dict(paths=[np.zeros((1, 2))]), r"paths\[0\].*P >= 2.*\(1, 2\)"),
    (dict(paths=[np.zeros((3, 2)), np.zeros((3, 3))]), r"paths\[1\].*\(3, 3\)"),
    (dict(paths=[[[0, 0], [np.nan, 1]]]), r"paths\[0\] has non-finite"),
    (dict(paths=[np.zeros((2, 2))], chosen=1), r"chosen=1.*\[0, 1\)"),
    (dict(paths=[np.zeros((2, 2))], chosen=True), r"chosen=True"),
    (dict(paths=[np.zeros((2, 2))] * 2, labels=["a"]), r"labels=\['a'\].*2 strings"),
    (dict(paths=[np.zeros((2, 2))], labels="title"), r"use note="),
    (dict(paths=[np.zeros((2, 2))], colors="not-a-colour"), r"colors='not-a-colour'"),
    (dict(paths=[np.zeros((2, 2))] * 2, colors=[(0, 0, 0)]), r"colors=.*2 colours"),
    (dict(paths=[np.zeros((2, 2))], widths=0), r"widths=0"),
    (dict(note=3), r"note=3"),
])
def test_overlay_rejects_bad_values_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Overlay(**kwargs)


def test_overlay_normalises_its_inputs():
    o = Overlay(paths=np.zeros((2, 4, 2)), chosen=np.int64(1), colors=(10, 20, 30), widths=[1, 2])
    assert isinstance(o.paths, tuple) and len(o.paths) == 2 and not o.paths[0].flags.writeable
    assert o.chosen == 1 and type(o.chosen) is int
    assert o.colors == ((10, 20, 30), (10, 20, 30)) and o.widths == (1, 2)
    assert Overlay(paths=[[[0, 0], [1, 1]]], colors=["red"]).colors == ((255, 0, 0),)
    with pytest.raises(TypeError, match="paths"):
        Overlay(paths=5)


def test_static_layer_is_drawn_once_per_episode(monkeypatch):
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    renderer = Renderer(env.unwrapped.config, "rgb_array")
    calls = []
    original = renderer._draw_static
    monkeypatch.setattr(renderer, "_draw_static", lambda view, log: calls.append(view) or original(view, log))
    for _ in range(5):
        renderer.draw(env.unwrapped)
        env.step(np.zeros(2, dtype=np.float32))
    assert len(calls) == 1
    env.reset(seed=0)
    renderer.draw(env.unwrapped)
    assert len(calls) == 2
    env.close()


def test_check_env_render_check_passes_without_warnings():
    import matplotlib

    matplotlib.use("Agg")  # check_env also renders a fresh 'human' env
    env = gym.make(ENV_ID, render_mode="rgb_array", **MIXED)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_record_video_writes_an_mp4(tmp_path):
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"
    env = RecordVideo(gym.make(ENV_ID, render_mode="rgb_array"), str(folder), episode_trigger=lambda e: True,
                      disable_logger=True)
    env.reset(seed=0)
    for _ in range(20):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        if terminated or truncated:
            break
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_human_mode_on_a_non_interactive_backend_draws_without_raising():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = gym.make(ENV_ID, render_mode="human")
    env.reset(seed=0)
    open_before = set(plt.get_fignums())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Agg chosen explicitly: no warning
        for _ in range(3):
            env.step(np.zeros(2, dtype=np.float32))
            assert env.render() is None
    new = set(plt.get_fignums()) - open_before
    assert len(new) == 1, "one figure, reused across frames"
    figure = plt.figure(new.pop())
    shown = np.asarray(figure.axes[0].images[0].get_array())
    assert np.array_equal(shown, Renderer(env.unwrapped.config, "rgb_array").draw(env.unwrapped))
    env.close()
    assert not plt.fignum_exists(figure.number)
    env.close()  # closing twice is fine


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs matplotlib's headless fallback")
def test_human_mode_warns_once_when_matplotlib_falls_back_to_agg_by_itself():
    code = ("import warnings, numpy as np, gymnasium as gym, uav_threat_env\n"
            "env = gym.make('UAVSuddenThreat-v0', render_mode='human'); env.reset(seed=0)\n"
            "with warnings.catch_warnings(record=True) as caught:\n"
            "    warnings.simplefilter('always')\n"
            "    for _ in range(3): env.step(np.zeros(2, dtype=np.float32)); env.render()\n"
            "env.close()\n"
            "msgs = [str(w.message) for w in caught]\n"
            "assert len(msgs) == 1 and 'non-interactive backend' in msgs[0], msgs\n")
    clean = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True,
                            timeout=60, env=clean)
    assert result.returncode == 0, result.stderr


def test_copies_of_a_rendering_env_render_the_same_frame():
    env = gym.make(ENV_ID, render_mode="rgb_array", **MIXED)
    env.reset(seed=3)
    for _ in range(10):
        env.step(np.array([0.2, 0.1], dtype=np.float32))
    frame = env.render()
    clone = copy.deepcopy(env)
    assert np.array_equal(clone.render(), frame)
    clone.close()
    env.close()


def test_render_mode_none_returns_none_and_imports_no_pillow_or_pyplot():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert env.render() is None
    assert env.unwrapped._renderer is None
    env.close()
    code = ("import sys, numpy as np, gymnasium as gym, uav_threat_env\n"
            "env = gym.make('UAVSuddenThreat-v0'); env.reset(seed=0)\n"
            "for _ in range(5): env.step(np.zeros(2, dtype=np.float32))\n"
            "env.close()\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('PIL', 'matplotlib', 'baselines')]\n"
            "assert not bad, bad\n")
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr


def _made_up_view_and_log(threats, kinds):
    """A PlannerView and EpisodeLog built by hand, no env: a 100 m map with one obstacle at (50, 50)."""
    ro = lambda a: readonly(np.asarray(a, dtype=float))  # noqa: E731
    route = ro(np.column_stack([np.linspace(10, 90, 81), np.full(81, 20.0)]))
    view = PlannerView(
        time=1.0, uav_position=ro((30.0, 20.0)), uav_velocity=ro((8.0, 0.0)), uav_heading=0.0, uav_speed=8.0,
        uav_radius=0.5, route=route, route_arc=ro(np.linspace(0, 80, 81)), route_s=20.0,
        obstacles=ro([[50.0, 50.0, 6.0]]), threats=ro(threats), threat_ids=np.arange(len(threats)),
        threat_kinds=tuple(kinds), goal=ro((90.0, 20.0)), dt=0.1, cruise_speed=8.0, max_speed=12.0,
        max_acceleration=4.0, max_yaw_rate=1.5, world_size=100.0, sensor_range=40.0)
    log = EpisodeLog(start=ro((10.0, 20.0)), raw_route=route, trail=ro([[10.0, 20.0], [30.0, 20.0]]), steps=10,
                     time=1.0, episode_return=3.5, event=None, collision=None, min_clearance=2.0,
                     appear_times=ro([0.5] * len(threats)), threats=ro(threats), threat_kinds=tuple(kinds))
    return view, log


def _pixel(renderer, frame, xy):
    col, row = renderer.world_to_pixel(xy)
    return tuple(int(v) for v in frame[int(row), int(col)])


def test_renderer_draws_a_made_up_view_and_log_without_an_env():
    cfg = EnvConfig()
    renderer = Renderer(cfg, "rgb_array")
    view, log = _made_up_view_and_log(np.array([[60.0, 20.0, 0.0, 0.0, 3.0], [30.0, 45.0, -4.0, 0.0, 2.0]]),
                                      ("static", "along"))
    frame = renderer.frame(view, log)
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8
    assert _pixel(renderer, frame, (50.0, 50.0)) == COLORS["obstacle"]
    assert _pixel(renderer, frame, (60.0, 20.0)) == COLORS["static_threat"]  # kind from view.threat_kinds
    assert _pixel(renderer, frame, (30.0, 45.0)) == COLORS["moving_threat"]
    assert _pixel(renderer, frame, (30.0, 20.0)) == COLORS["uav"]
    assert _pixel(renderer, frame, (75.0, 20.0)) == COLORS["route"]
    assert _pixel(renderer, frame, (90.0, 20.0)) == COLORS["goal"]
    assert _pixel(renderer, frame, (10.0, 20.9)) == COLORS["start"]  # beside the trail drawn over it
    # the overlay's chosen path is drawn over the map, in red
    path = np.column_stack([np.linspace(20, 80, 30), np.full(30, 80.0)])
    with_overlay = renderer.frame(view, log, Overlay(paths=[path], chosen=0))
    assert _pixel(renderer, with_overlay, (50.0, 80.0)) == COLORS["chosen"]
    assert _pixel(renderer, frame, (50.0, 80.0)) == COLORS["background"]
    # the log's collision rings the UAV; the status bar changes with the log's return
    hit = renderer.frame(view, dataclasses.replace(log, collision="threat"))
    ring = 0.5 * renderer.scale + 3.0 * renderer._lw + 0.5
    assert _pixel(renderer, hit, (30.0 + ring / renderer.scale, 20.0)) == COLORS["collision"]
    bar = slice(600 - renderer.hud_height, 600)
    other = renderer.frame(view, dataclasses.replace(log, episode_return=-7.0))
    assert not np.array_equal(other[bar], frame[bar]) and np.array_equal(other[:bar.start], frame[:bar.start])


def test_env_frames_are_drawn_from_its_public_snapshots():
    env = gym.make(ENV_ID, render_mode="rgb_array", num_dynamic_threats=1)
    env.reset(seed=2)
    u = env.unwrapped
    for _ in range(60):
        env.step(np.zeros(2, dtype=np.float32))
    renderer = Renderer(u.config, "rgb_array")
    assert np.array_equal(env.render(), renderer.frame(u.planner_view(), u.episode_log(), u.overlay))
    env.close()
