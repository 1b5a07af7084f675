"""The pymunk space: the UAV as a dynamic body, known obstacles as static circles, the map boundary as
static segments, and appeared threats as kinematic circles. pymunk's collision handling reports contacts.

The UAV follows unicycle kinematics (forward speed, heading, yaw rate): each sub-step sets the body's
velocity from speed and heading (plus the wind, when there is one) and lets pymunk integrate the position.
The UAV's shape is a sensor, so a contact is reported through ``Space.on_collision`` without a collision
response (the episode ends on it). The space is rebuilt on unpickling, since pymunk callbacks are bound to this object.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

UAV, OBSTACLE, THREAT, BOUNDARY = 1, 2, 3, 4
#: Collision kinds reported by ``Physics.contact``, by collision type.
CONTACT_KIND = {OBSTACLE: "obstacle", THREAT: "threat", BOUNDARY: "boundary"}


def substeps_for(relative_speed: float, dt: float, uav_radius: float) -> int:
    """Sub-steps so that nothing moving at up to ``relative_speed`` (m/s) relative to the UAV travels more
    than the UAV's radius between two collision checks: no obstacle or threat can be tunnelled through."""
    return max(1, math.ceil(relative_speed * dt / uav_radius))


class Physics:
    """One episode's pymunk space and the UAV's kinematic state."""

    def __init__(self, obstacles: np.ndarray, world_size: float, uav_radius: float,
                 position: np.ndarray, heading: float, speed: float) -> None:
        self._obstacles = np.array(obstacles, dtype=np.float64)
        self._world_size = float(world_size)
        self._uav_radius = float(uav_radius)
        self.heading = float(heading)
        self.speed = float(speed)
        self.contact: str | None = None
        self._threats: list[tuple[int, tuple[float, float], tuple[float, float], float]] = []
        self._build(tuple(map(float, position)))

    def _build(self, position: tuple[float, float]) -> None:
        """A fresh space: obstacles, then boundary, then the UAV, added in one ``Space.add`` (the order of
        the one-by-one adds this replaces, so the spatial index is the same), and one wildcard handler for
        the UAV's contacts (a handler per collision type costs more than the rest of the build)."""
        space = pymunk.Space()
        static = space.static_body
        shapes = []
        for x, y, r in self._obstacles.tolist():
            circle = pymunk.Circle(static, r, (x, y))
            circle.collision_type = OBSTACLE
            shapes.append(circle)
        w = self._world_size
        corners = [(0.0, 0.0), (w, 0.0), (w, w), (0.0, w)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            segment = pymunk.Segment(static, a, b, 0.0)
            segment.collision_type = BOUNDARY
            shapes.append(segment)
        self.body = pymunk.Body(1.0, math.inf)
        self.body.position = position
        self.position = position
        """UAV position (m), updated after each step."""
        self.body.velocity = (self.speed * math.cos(self.heading), self.speed * math.sin(self.heading))
        shape = pymunk.Circle(self.body, self._uav_radius)
        shape.sensor = True
        shape.collision_type = UAV
        space.add(self.body, *shapes, shape)
        space.on_collision(UAV, None, begin=self._on_contact)
        self.space = space
        self._threat_bodies: dict[int, pymunk.Body] = {}
        threats, self._threats = self._threats, []
        for threat_id, centre, velocity, radius in threats:
            self.add_threat(threat_id, centre, velocity, radius)

    def _on_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        if self.contact is None:
            a, b = arbiter.shapes
            self.contact = CONTACT_KIND[b.collision_type if a.collision_type == UAV else a.collision_type]

    def add_threat(self, threat_id: int, centre, velocity, radius: float) -> None:
        """Put an appeared threat into the space as a kinematic circle with constant velocity."""
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (float(centre[0]), float(centre[1]))
        body.velocity = (float(velocity[0]), float(velocity[1]))
        shape = pymunk.Circle(body, float(radius))
        shape.collision_type = THREAT
        self.space.add(body, shape)
        self._threat_bodies[threat_id] = body
        self._threats.append((threat_id, tuple(body.position), tuple(body.velocity), float(radius)))

    def step(self, acceleration: float, yaw_rate: float, dt: float, substeps: int, max_speed: float,
             wind: tuple[float, float] | None = None) -> float:
        """Advance up to ``dt`` seconds in ``substeps`` pymunk steps; on a contact the UAV stops where it hit
        and the rest of the step is not simulated. Speed saturates in [0, max_speed]. ``wind`` (m/s, world
        frame; ``uav_threat_env.wind``) adds to the body's velocity over the ground in every sub-step. Returns
        the seconds simulated."""
        h = dt / substeps
        body, space = self.body, self.space
        speed, heading = self.speed, self.heading
        taken = 0
        wx, wy = wind if wind is not None else (0.0, 0.0)
        while taken < substeps:
            speed = min(max(speed + acceleration * h, 0.0), max_speed)
            heading += yaw_rate * h
            if wind is None:  # the windless step, as it always was
                body.velocity = (speed * math.cos(heading), speed * math.sin(heading))
            else:
                body.velocity = (speed * math.cos(heading) + wx, speed * math.sin(heading) + wy)
            space.step(h)
            taken += 1
            if self.contact is not None:
                break
        self.speed = speed
        self.heading = math.atan2(math.sin(heading), math.cos(heading))
        p = body.position
        self.position = (p.x, p.y)
        return dt if taken == substeps else taken * h

    def threat_position(self, threat_id: int) -> tuple[float, float]:
        """Centre of an appeared threat as pymunk integrated it (m)."""
        p = self._threat_bodies[threat_id].position
        return p.x, p.y

    def __getstate__(self) -> dict:
        threats = [(i, tuple(self._threat_bodies[i].position), v, r) for i, _, v, r in self._threats]
        state = {k: v for k, v in self.__dict__.items() if k not in ("space", "body", "_threat_bodies")}
        state["_threats"] = threats
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._build(self.position)
