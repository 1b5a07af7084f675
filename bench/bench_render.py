"""Rendering throughput beside the env's step throughput, measured in the same run.

    python bench/bench_render.py [--duration SECONDS] [--repeats N]

Prints, as medians over repeats:
* env steps/s with ``gymnasium.utils.performance.benchmark_step`` (``gym.make``, no render mode, random
  actions, resets included), the reference the frame rate is read against;
* frames/s with ``gymnasium.utils.performance.benchmark_render`` at 600×600 (the default) for the default
  scene just after reset, and for a busy scene mid-episode (a static and a moving threat visible, a trail, a
  7-path candidate overlay); the target is >= 200 frames/s;
* the same busy scene at 300×300 and 1200×1200 (through ``Renderer`` directly);
* steps/s of step + render together (rgb_array, route-follower flying, resets included);
* the once-per-episode cost of the static layer (map, obstacles, routes; drawn at 3× and reduced).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_render, benchmark_step

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID
from uav_threat_env.render import Renderer

TARGET_FPS = 200
BUSY = dict(num_static_threats=1, num_dynamic_threats=1)


def median_of(fn, repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def busy_env(**kwargs) -> gym.Env:
    """Seed 11, flown by the route-follower until both threats are visible, with a candidate overlay."""
    env = gym.make(ENV_ID, render_mode="rgb_array", **BUSY, **kwargs)
    base = env.unwrapped
    policy = RouteFollowPolicy(env)
    obs, _ = env.reset(seed=11)
    while len(base.planner_view().threats) < 2:
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        assert not (terminated or truncated), "the busy scene ended before both threats were visible"
    route = base.world.route
    i = int(np.searchsorted(route.s, base.planner_view().route_s))
    ahead = route.points[i: i + 60]
    normal = np.array([0.0, 1.0])
    paths = np.stack([ahead + d * normal for d in np.linspace(-6.0, 6.0, 7)])
    base.set_overlay(paths=paths, chosen=4, labels=[f"c{i}" for i in range(7)], note="chose c4")
    return env


def renderer_fps(renderer: Renderer, env: gym.Env, seconds: float) -> float:
    renderer.draw(env.unwrapped)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        renderer.draw(env.unwrapped)
        n += 1
    return n / (time.perf_counter() - start)


def step_and_render_rate(seconds: float) -> float:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    policy = RouteFollowPolicy(env)
    obs, _ = env.reset(seed=0)
    env.render()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        env.render()
        n += 1
        if terminated or truncated:
            obs, _ = env.reset()
    rate = n / (time.perf_counter() - start)
    env.close()
    return rate


def static_layer_ms(n: int = 20) -> float:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    renderer = Renderer(env.unwrapped.config, "rgb_array")
    view, log = env.unwrapped.planner_view(), env.unwrapped.episode_log()
    start = time.perf_counter()
    for _ in range(n):
        renderer._draw_static(view, log)
    env.close()
    return 1e3 * (time.perf_counter() - start) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per figure (median reported)")
    args = parser.parse_args()
    d, k = args.duration, args.repeats

    env = gym.make(ENV_ID)
    steps = median_of(lambda: benchmark_step(env, target_duration=d, seed=0), k)
    env.close()

    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()  # the first frame draws the static layer
    reset_fps = median_of(lambda: benchmark_render(env, target_duration=d), k)
    env.close()
    env = busy_env()
    env.render()
    busy_fps = median_of(lambda: benchmark_render(env, target_duration=d), k)
    sizes = {}
    for side in (300, 1200):
        renderer = Renderer(env.unwrapped.config, "rgb_array", side, side)
        sizes[side] = median_of(lambda r=renderer: renderer_fps(r, env, d), k)
    env.close()
    loop = median_of(lambda: step_and_render_rate(d), k)
    static = median_of(static_layer_ms, k)

    print(f"medians of {k} runs of {d:g} s")
    print(f"benchmark_step   (no render mode, random actions)      {steps:10,.0f} steps/s")
    scenes = (("default scene after reset", reset_fps), ("busy scene, 2 threats + overlay", busy_fps))
    for name, fps in scenes:
        verdict = "ok" if fps >= TARGET_FPS else "BELOW TARGET"
        print(f"benchmark_render 600x600, {name:31s} {fps:10,.0f} frames/s = {1e3 / fps:.2f} ms "
              f"(target >= {TARGET_FPS}: {verdict})")
    for side, fps in sizes.items():
        label = f"{side}x{side}, busy scene"
        print(f"Renderer.draw    {label:41s}{fps:10,.0f} frames/s = {1e3 / fps:.2f} ms")
    print(f"step + render    600x600, route-follower, resets incl. {loop:10,.0f} steps/s")
    print(f"static layer     600x600 at 3x, once per episode       {static:10.1f} ms")


if __name__ == "__main__":
    main()
