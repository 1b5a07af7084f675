"""Shared scenes and reference geometry for the tests of the baselines/planners/paper package."""

import math

import numpy as np


def hermite(u):
    return 3.0 * u**2 - 2.0 * u**3


def mirror(points, origin, alpha):
    """Reflect world points about the line through ``origin`` with direction ``alpha``."""
    u = np.array([math.cos(alpha), math.sin(alpha)])
    d = points - origin
    return origin + 2.0 * (d @ u)[..., None] * u - d


def min_dist_to_polyline(poly, q):
    a, b = poly[:-1], poly[1:]
    e = b - a
    t = np.clip(((q - a) * e).sum(1) / np.maximum((e * e).sum(1), 1e-300), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * e - q).T).min()


def straight_route(x0=-20.0, x1=80.0, y=0.0, m=400):
    xs = np.linspace(x0, x1, m)
    return np.stack([xs, np.full(m, y)], axis=1)


def fig17_threat(side=+1, x=30.0, edge=2.2, r=0.5, uav=0.5, speed=5.0):
    """A moving threat ahead of a UAV flying +x, travelling towards it along the route (Fig. 17)."""
    return np.array([[x, side * (edge + r + uav), -speed, 0.0, r]])


def scene(seed):
    rng = np.random.default_rng(seed)
    route = straight_route(-20.0, 120.0, float(rng.uniform(-0.5, 0.5)), 400)
    start = np.array([float(rng.uniform(0, 20)), 0.0])
    d = float(rng.uniform(4.0, 15.0))
    r = float(rng.uniform(0.3, 1.5))
    threat_c = start + [d, float(rng.uniform(-0.6, 0.6) * r)]  # on/near the centre line
    k = int(rng.integers(0, 9))
    obstacles = np.column_stack([rng.uniform(start[0], start[0] + 1.6 * d, k), rng.uniform(-10, 10, k),
                                 rng.uniform(0.2, 1.5, k)])
    threats = np.array([[*threat_c, 0.0, 0.0, r]])
    if rng.random() < 0.5:  # sometimes also a moving threat
        threats = np.vstack([threats, [start[0] + 2 * d, rng.uniform(-6, 6), -rng.uniform(1, 8), 0.0, 0.5]])
    return start, threat_c, r, route, obstacles, threats
