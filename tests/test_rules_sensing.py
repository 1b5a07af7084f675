"""Rules of the optional observation slots (``uav_threat_env.lidar``) and of the threat schedule's random
draws and placement (``uav_threat_env.threats``), pinned on hand-made scenes with hand-derived values."""

import math

import numpy as np
import pytest

from uav_threat_env.config import EnvConfig
from uav_threat_env.lidar import features, ray_directions, ray_ranges, threat_approach
from uav_threat_env.route import Route
from uav_threat_env.threats import ThreatSpec, _draw_spec, _kinds, place

NORTH = math.pi / 2


# --- lidar: range scan ------------------------------------------------------------------------------------
def test_rays_start_straight_ahead_and_turn_counter_clockwise_in_the_body_frame():
    assert ray_directions(4) == pytest.approx(np.array([[1, 0], [0, 1], [-1, 0], [0, -1]]), abs=1e-12)
    # heading north: ray 0 north, ray 1 west (left), ray 2 south, ray 3 east. A circle 10 m north (r 2) and one
    # 8 m east (r 1), UAV r 0.5: 10 - 2.5 = 7.5 and 8 - 1.5 = 6.5; west and south see the edge 49.5 m away
    circles = np.array([[50.0, 60.0, 2.0], [58.0, 50.0, 1.0]])
    ranges = ray_ranges((50.0, 50.0), NORTH, circles, 100.0, 0.5, 60.0, ray_directions(4))
    assert ranges == pytest.approx([7.5, 49.5, 49.5, 6.5])
    # capped at the maximum range
    assert ray_ranges((50.0, 50.0), NORTH, circles, 100.0, 0.5, 40.0, ray_directions(4))[1] == 40.0


def test_a_ray_stops_where_the_uav_boundary_first_touches_an_off_centre_circle():
    # circle (51, 70, r 2) seen along the north ray from (50, 50): |(1, 20) - (0, t)| = 2.5 at t = 20 - sqrt(5.25)
    ranges = ray_ranges((50.0, 50.0), NORTH, np.array([[51.0, 70.0, 2.0]]), 100.0, 0.5, 60.0, ray_directions(1))
    assert ranges[0] == pytest.approx(20.0 - math.sqrt(5.25))
    # a circle that the swept UAV misses (3 m beside the ray, reach 2.5) or that lies behind it does not count
    missed = ray_ranges((50.0, 50.0), NORTH, np.array([[53.0, 70.0, 2.0], [50.0, 30.0, 2.0]]), 100.0, 0.5, 60.0,
                        ray_directions(1))
    assert missed[0] == pytest.approx(49.5)


def test_overlapping_a_circle_already_gives_zero_range_on_every_ray():
    ranges = ray_ranges((50.0, 50.0), 0.3, np.array([[51.0, 50.0, 1.0]]), 100.0, 0.5, 40.0, ray_directions(8))
    assert (ranges == 0.0).all()


# --- lidar: closest approach ----------------------------------------------------------------------------
def test_a_receding_threat_has_zero_time_to_closest_approach_and_its_clearance_now():
    # UAV east at 5 m/s; threat 10 m ahead flying east at 8 m/s: the gap only grows, closest approach is now
    out = threat_approach((10.0, 10.0), 0.0, 5.0, np.array([[20.0, 10.0, 8.0, 0.0, 1.0]]), 0.5, 1, 10.0, 40.0)
    assert out[0] == pytest.approx([0.0, (10.0 - 1.5) / 40.0])


def test_an_approaching_threat_closest_approach_time_and_clearance():
    # UAV east at 5 m/s, threat at offset (10, 3) flying west at 5 m/s: relative (-10, 0), closest after 1 s at
    # offset (0, 3): clearance 3 - 1.5; time / 10 s horizon
    out = threat_approach((10.0, 10.0), 0.0, 5.0, np.array([[20.0, 13.0, -5.0, 0.0, 1.0]]), 0.5, 1, 10.0, 40.0)
    assert out[0] == pytest.approx([0.1, 1.5 / 40.0])
    # a slow approach saturates the time slot at 1 and a deep overlap the clearance slot at -1
    slow = threat_approach((0.0, 0.0), 0.0, 0.0, np.array([[30.0, 0.0, -1.0, 0.0, 1.0]]), 0.5, 1, 10.0, 40.0)
    assert slow[0, 0] == 1.0 and slow[0, 1] == pytest.approx(-1.5 / 40.0)
    deep = threat_approach((0.0, 0.0), 0.0, 0.0, np.array([[30.0, 0.0, -1.0, 0.0, 60.0]]), 0.5, 1, 10.0, 40.0)
    assert deep[0, 1] == -1.0


def test_approach_rows_are_the_nearest_threats_by_clearance_and_absent_rows_are_zero():
    # centre distances 12 (r 1), 10 (r 0.5), 15 (r 9): clearances 10.5, 9, 5.5 -> nearest by clearance 2, 1
    # (by centre distance it would be 1, 0); all at rest and the UAV at rest: closest approach now
    threats = np.array([[12.0, 0.0, 0.0, 0.0, 1.0], [0.0, 10.0, 0.0, 0.0, 0.5], [-15.0, 0.0, 0.0, 0.0, 9.0]])
    out = threat_approach((0.0, 0.0), 0.0, 0.0, threats, 0.5, 2, 10.0, 40.0)
    assert out == pytest.approx(np.array([[0.0, 5.5 / 40.0], [0.0, 9.0 / 40.0]]))
    # equal clearances (10.5) keep the rows' order (stable): the one at rest, then the one coming straight at
    # the UAV at 3 m/s (closest, centre on the UAV, after 13 / 3 s)
    tied = np.array([[12.0, 0.0, 0.0, 0.0, 1.0], [0.0, 13.0, 0.0, -3.0, 2.0]])
    assert threat_approach((0.0, 0.0), 0.0, 0.0, tied, 0.5, 2, 10.0, 40.0) == pytest.approx(
        np.array([[0.0, 10.5 / 40.0], [13.0 / 30.0, -2.5 / 40.0]]))
    assert threat_approach((0.0, 0.0), 0.0, 0.0, tied, 0.5, 1, 10.0, 40.0)[0] == pytest.approx([0.0, 10.5 / 40.0])
    assert (threat_approach((0.0, 0.0), 0.0, 0.0, threats[:1], 0.5, 3, 10.0, 40.0)[1:] == 0.0).all()


def test_features_are_ranges_over_the_scale_then_the_approach_rows():
    threat = np.array([[58.0, 50.0, 0.0, 0.0, 1.0]])
    out = features((50.0, 50.0), 0.0, 0.0, np.zeros((0, 3)), threat, lidar_rays=2, approach_threats=1,
                   world_size=100.0, uav_radius=0.5, scale=40.0, horizon=10.0)
    # ray 0 east hits the threat at 6.5 m; ray 1 west sees the edge 49.5 m away, capped at 40
    assert out == pytest.approx([6.5 / 40.0, 1.0, 0.0, 6.5 / 40.0])


# --- threats: random stream and placement ------------------------------------------------------------------
ROUTE = Route.from_polyline([[0.0, 50.0], [100.0, 50.0]], spacing=0.5)


def test_a_fixed_crossing_angle_draws_no_random_number():
    """The default crossing_angle_range (π/2, π/2) is not drawn: a crossing threat takes exactly four draws
    (radius, distance, side, speed), so default streams are what they were before the option existed."""
    cfg = EnvConfig(num_dynamic_threats=1, dynamic_mode="crossing")
    rng = np.random.default_rng(5)
    spec = _draw_spec(cfg, rng, ROUTE, np.zeros((0, 3)), np.array([100.0, 50.0]), "crossing", 20.0)
    ref = np.random.default_rng(5)
    radius, distance = ref.uniform(2.0, 3.5), ref.uniform(12.0, 22.0)
    side = 1.0 if ref.random() < 0.5 else -1.0
    speed = ref.uniform(3.0, 6.0)
    assert (spec.radius, spec.distance, spec.side, spec.speed, spec.angle) == (radius, distance, side, speed,
                                                                             math.pi / 2)
    assert rng.random() == ref.random()  # the streams go on together
    # a range is drawn: a fifth number
    wide = EnvConfig(num_dynamic_threats=1, dynamic_mode="crossing", crossing_angle_range=(1.5, 1.6))
    rng = np.random.default_rng(5)
    spec = _draw_spec(wide, rng, ROUTE, np.zeros((0, 3)), np.array([100.0, 50.0]), "crossing", 20.0)
    ref = np.random.default_rng(5)
    ref.uniform(size=4)  # radius, distance, side, speed
    assert spec.angle == ref.uniform(1.5, 1.6) and 1.5 <= spec.angle <= 1.6 and rng.random() == ref.random()


def test_an_along_threat_is_offset_to_its_side_by_a_fraction_of_the_radius_sum():
    cfg = EnvConfig(num_dynamic_threats=1, dynamic_mode="along")
    rng = np.random.default_rng(11)
    spec = _draw_spec(cfg, rng, ROUTE, np.zeros((0, 3)), np.array([100.0, 50.0]), "along", 20.0)
    ref = np.random.default_rng(11)
    radius, distance = ref.uniform(2.0, 3.5), ref.uniform(12.0, 22.0)
    side = 1.0 if ref.random() < 0.5 else -1.0
    speed = ref.uniform(3.0, 6.0)
    lateral = side * ref.uniform(0.2, 0.6) * (radius + 0.5)
    assert (spec.radius, spec.distance, spec.speed, spec.lateral) == (radius, distance, speed, lateral)


def test_mixed_mode_draws_along_below_one_half():
    cfg = EnvConfig(num_dynamic_threats=6, dynamic_mode="mixed", num_static_threats=2)
    ref = np.random.default_rng(3)
    expected = ["static", "static"] + ["along" if ref.random() < 0.5 else "crossing" for _ in range(6)]
    assert _kinds(cfg, np.random.default_rng(3)) == expected


def test_moving_threats_reach_the_meeting_point_when_a_cruising_uav_does():
    # route along +x at y = 50; trigger at s = 20, meeting 15 m on (x = 35) after 15 / 8 s at cruise 8 m/s
    along = ThreatSpec("along", 20.0, 15.0, 2.0, lateral=-1.0, speed=4.0)
    spawn, velocity = place(along, ROUTE, 8.0)
    assert velocity == pytest.approx([-4.0, 0.0])  # head-on along the tangent
    assert spawn == pytest.approx([35.0 + 4.0 * 15.0 / 8.0, 49.0])
    # crossing from the left (side +1, left = +y) perpendicularly: moves -y
    left = ThreatSpec("crossing", 20.0, 15.0, 2.0, speed=4.0, side=1.0)
    spawn, velocity = place(left, ROUTE, 8.0)
    assert velocity == pytest.approx([0.0, -4.0]) and spawn == pytest.approx([35.0, 50.0 + 7.5])
    # at 60° to the tangent from the right: velocity 4 (cos 60°, sin 60°) (moving the UAV's way, +y)
    angled = ThreatSpec("crossing", 20.0, 15.0, 2.0, speed=4.0, side=-1.0, angle=math.pi / 3)
    spawn, velocity = place(angled, ROUTE, 8.0)
    assert velocity == pytest.approx([2.0, 4.0 * math.sin(math.pi / 3)])
    assert spawn == pytest.approx(np.array([35.0, 50.0]) - velocity * 15.0 / 8.0)
    static = ThreatSpec("static", 20.0, 15.0, 2.0, lateral=0.7)
    spawn, velocity = place(static, ROUTE, 8.0)
    assert spawn == pytest.approx([35.0, 50.7]) and (velocity == 0.0).all()
