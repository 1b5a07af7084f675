"""Hand-made planner views for the tests of the reactive anchors (baselines.planners.dwa, baselines.planners.vo)."""

from types import SimpleNamespace

import numpy as np

from uav_threat_env.view import PlannerView


def straight_view(threats=(), obstacles=(), position=(10.0, 50.0), heading=0.0, speed=8.0, goal_x=100.0,
                  world_size=100.0):
    """The UAV at ``position`` on a straight route along y = 50 from x = 0 to ``goal_x``, heading ``heading``
    at ``speed``; ``threats`` rows x, y, vx, vy, r and ``obstacles`` rows x, y, r; the env's default limits."""
    route = np.column_stack([np.linspace(0.0, goal_x, 2 * int(goal_x) + 1), np.full(2 * int(goal_x) + 1, 50.0)])
    threats = np.array(threats, dtype=float).reshape(-1, 5)
    return PlannerView(
        time=0.0, uav_position=np.array(position, dtype=float),
        uav_velocity=speed * np.array([np.cos(heading), np.sin(heading)]), uav_heading=heading, uav_speed=speed,
        uav_radius=0.5, route=route, route_s=float(position[0]),
        obstacles=np.array(obstacles, dtype=float).reshape(-1, 3),
        threats=threats, threat_ids=np.arange(len(threats)), goal=route[-1], dt=0.1, cruise_speed=8.0,
        max_speed=12.0, max_acceleration=4.0, max_yaw_rate=1.5, world_size=world_size, sensor_range=40.0)


def view_only_env(view):
    """Something shaped like a wrapped env that offers nothing but ``planner_view()`` (no rendering)."""
    return SimpleNamespace(unwrapped=SimpleNamespace(planner_view=lambda: view, render_mode=None))
