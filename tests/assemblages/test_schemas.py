"""Motor schemas against their docstrings: direction, magnitude at the band edges, coincident
points, fallbacks and the seeded noise."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from ethogram.assemblages import SCHEMAS, ZERO
from ethogram.assemblages.schemas import BIG, repulsion
from ethogram.sim import rng
from ethogram.sim.obstacles import Disc, Polygon, Segment
from ethogram.sim.params import Targeted

approx = pytest.approx


def finite(v) -> bool:
    return (
        isinstance(v, tuple)
        and len(v) == 2
        and all(isinstance(c, float) and math.isfinite(c) for c in v)
    )


def norm(v) -> float:
    return math.hypot(v[0], v[1])


# -- the shared repulsive profile ---------------------------------------------------------------
@pytest.mark.parametrize(
    ("clearance", "expected"),
    [
        (3.5 + 1e-9, 0.0),  # just beyond margin + sphere
        (3.5, 0.0),  # the outer edge
        (2.0, 0.5),
        (0.5 + 1e-9, 1.0),  # just outside the margin
        (0.5, BIG),  # at the margin: inside
        (0.0, BIG),
        (-1.0, BIG),
    ],
)
def test_repulsion_profile(clearance, expected):
    assert repulsion(clearance, 0.5, 3.0) == approx(expected, rel=1e-6, abs=1e-9)


def test_big_is_large_and_finite():
    assert math.isfinite(BIG)
    assert BIG >= 1e6


# -- move_to_goal -------------------------------------------------------------------------------
def test_move_to_goal_unit_vector_toward_goal(make_percept, schema):
    f = schema("move_to_goal", goal=[3.0, 4.0])
    assert f(make_percept()) == approx((0.6, 0.8))
    far = f(make_percept(x=-30.0, y=-40.0))
    assert norm(far) == approx(1.0)
    assert far == approx((0.6, 0.8))


def test_move_to_goal_place_name(make_percept, schema):
    f = schema("move_to_goal", goal="home")  # home is (3, 4)
    assert f(make_percept()) == approx((0.6, 0.8))


def test_move_to_goal_success_radius_edge(make_percept, schema):
    f = schema("move_to_goal", goal=[0.0, 0.0])  # success_radius defaults to 0.1
    assert f(make_percept(x=0.1)) == ZERO
    assert f(make_percept(x=0.05)) == ZERO
    v = f(make_percept(x=0.1 + 1e-6))
    assert v == approx((-1.0, 0.0))


def test_move_to_goal_on_the_goal_is_zero(make_percept, schema):
    f = schema("move_to_goal", goal=[2.0, 2.0], success_radius=0.0)
    v = f(make_percept(x=2.0, y=2.0))
    assert finite(v)
    assert v == ZERO


def test_move_to_goal_slow_radius_is_linear(make_percept, schema):
    f = schema("move_to_goal", goal=[0.0, 0.0], success_radius=0.5, slow_radius=2.0)
    assert f(make_percept(x=3.0)) == approx((-1.0, 0.0))
    assert f(make_percept(x=2.0)) == approx((-1.0, 0.0))
    assert f(make_percept(x=1.25)) == approx((-0.5, 0.0))
    assert f(make_percept(y=-0.875)) == approx((0.0, 0.25))
    assert norm(f(make_percept(x=0.5 + 1e-9))) == approx(0.0, abs=1e-6)
    assert f(make_percept(x=0.5)) == ZERO


def test_move_to_goal_slow_radius_inside_success_is_off(make_percept, schema):
    f = schema("move_to_goal", goal=[0.0, 0.0], success_radius=1.0, slow_radius=0.5)
    assert f(make_percept(x=1.5)) == approx((-1.0, 0.0))


# -- avoid_obstacles ----------------------------------------------------------------------------
# Agent radius 0.5, a disc of radius 1 at the origin, agent at (x, 0): clearance c = x - 1.5.
@pytest.mark.parametrize(
    ("x", "magnitude"),
    [
        (5.0 + 1e-6, 0.0),  # c just beyond margin 0.5 + sphere 3.0
        (5.0, 0.0),  # c = 3.5: the outer edge
        (3.5, 0.5),  # c = 2.0
        (2.0 + 1e-9, 1.0),  # c just beyond the margin
        (2.0, BIG),  # c = margin
        (1.8, BIG),
    ],
)
def test_avoid_obstacles_band(make_percept, schema, x, magnitude):
    f = schema("avoid_obstacles")
    v = f(make_percept(obstacles=[Disc(0.0, 0.0, 1.0)], x=x, radius=0.5))
    assert v[0] == approx(magnitude, rel=1e-6, abs=1e-9)
    assert v[1] == approx(0.0, abs=1e-9)


def test_avoid_obstacles_points_from_obstacle_through_agent(make_percept, schema):
    f = schema("avoid_obstacles")
    p = make_percept(obstacles=[Disc(1.0, 1.0, 1.0)], x=1.0 - 3.5 / math.sqrt(2), radius=0.5)
    p.y = p.x
    v = f(p)
    # distance from the centre 3.5, so c = 3.5 - 1 - 0.5 = 2: magnitude 0.5, toward (-1, -1)
    assert v == approx((-0.5 / math.sqrt(2), -0.5 / math.sqrt(2)))


def test_avoid_obstacles_clearance_subtracts_both_radii(make_percept, schema):
    f = schema("avoid_obstacles")
    # centre distance 3.5; agent radius 1.0, disc radius 1.0: c = 1.5, magnitude (3.5 - 1.5) / 3
    v = f(make_percept(obstacles=[Disc(0.0, 0.0, 1.0)], x=3.5, radius=1.0))
    assert v == approx((2.0 / 3.0, 0.0))
    # a point-sized agent: c = 2.5, magnitude 1/3
    v = f(make_percept(obstacles=[Disc(0.0, 0.0, 1.0)], x=3.5, radius=0.0))
    assert v == approx((1.0 / 3.0, 0.0))


def test_avoid_obstacles_custom_band(make_percept, schema):
    f = schema("avoid_obstacles", sphere=2.0, safety_margin=1.0)
    disc = [Disc(0.0, 0.0, 1.0)]
    assert f(make_percept(obstacles=disc, x=3.5))[0] == approx(0.5)  # c = 2: (3 - 2) / 2
    assert f(make_percept(obstacles=disc, x=4.5 + 1e-6)) == approx((0.0, 0.0))  # c > 3
    assert f(make_percept(obstacles=disc, x=2.5))[0] == approx(BIG)  # c = 1 = margin


def test_avoid_obstacles_wall_segment(make_percept, schema):
    f = schema("avoid_obstacles")
    wall = [Segment((-10.0, 0.0), (10.0, 0.0), 0.25)]
    # agent radius 0.5 at (0, 2.75): c = 2.75 - 0.25 - 0.5 = 2.0
    assert f(make_percept(obstacles=wall, y=2.75)) == approx((0.0, 0.5))
    assert f(make_percept(obstacles=wall, y=-2.75)) == approx((0.0, -0.5))


def test_avoid_obstacles_polygon(make_percept, schema):
    f = schema("avoid_obstacles")
    square = [Polygon(((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)))]
    # agent radius 0.5 at (6.5, 2): nearest boundary point (4, 2), c = 2.0
    assert f(make_percept(obstacles=square, x=6.5, y=2.0)) == approx((0.5, 0.0))


def test_avoid_obstacles_sums_obstacles(make_percept, schema):
    f = schema("avoid_obstacles")
    both = [Disc(-3.5, 0.0, 1.0), Disc(3.5, 0.0, 1.0)]  # each at c = 2: they cancel
    assert f(make_percept(obstacles=both)) == approx((0.0, 0.0), abs=1e-12)
    two = [Disc(-3.5, 0.0, 1.0), Disc(0.0, -3.5, 1.0)]
    assert f(make_percept(obstacles=two)) == approx((0.5, 0.5))


def _pair_above(c_centre: float) -> list[Disc]:
    """Two discs of radius 0.5 above the agent at 80 and 100 degrees, centres ``c_centre`` away."""
    return [
        Disc(c_centre * math.cos(math.radians(a)), c_centre * math.sin(math.radians(a)), 0.5)
        for a in (80.0, 100.0)
    ]


def test_avoid_obstacles_cap_shortens_long_sums_to_largest_single(make_percept, schema):
    # centre distance 2, radii 0.5 + 0.5: c = 1, each magnitude (3.5 - 1) / 3 = 5/6
    p = make_percept(obstacles=_pair_above(2.0))
    single = 2.5 / 3.0
    summed = 2.0 * single * math.cos(math.radians(10.0))
    assert summed > 1.0
    plain = schema("avoid_obstacles")(p)
    assert plain == approx((0.0, -summed))
    capped = schema("avoid_obstacles", cap=True)(p)
    assert capped == approx((0.0, -single))


def test_avoid_obstacles_cap_keeps_short_sums(make_percept, schema):
    # centre distance 3: c = 2, each magnitude 0.5, sum 0.985 < 1: unchanged
    p = make_percept(obstacles=_pair_above(3.0))
    assert schema("avoid_obstacles", cap=True)(p) == approx(schema("avoid_obstacles")(p))
    assert norm(schema("avoid_obstacles", cap=True)(p)) < 1.0


def test_avoid_obstacles_cap_inside_margin_stays_big(make_percept, schema):
    p = make_percept(obstacles=[Disc(1.8, 0.0, 1.0)], radius=0.5)  # c = 0.3 < 0.5
    v = schema("avoid_obstacles", cap=True)(p)
    assert v == approx((-BIG, 0.0))


def test_avoid_obstacles_far_away_is_zero(make_percept, schema):
    p = make_percept(obstacles=[Disc(20.0, 20.0, 1.0)])
    assert schema("avoid_obstacles")(p) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("obstacle", "x", "y"),
    [
        (Disc(0.0, 0.0, 1.0), 1.0, 0.0),  # on a disc's boundary
        (Disc(0.0, 0.0, 1.0), 0.0, 0.0),  # on the disc's centre
        (Segment((-1.0, 0.0), (1.0, 0.0), 0.0), 0.5, 0.0),  # on a wall
        (Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))), 2.0, 1.0),  # on an edge
        (Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))), 0.0, 0.0),  # on a vertex
    ],
)
@pytest.mark.parametrize("cap", [False, True])
def test_avoid_obstacles_on_the_boundary_is_finite(make_percept, schema, obstacle, x, y, cap):
    v = schema("avoid_obstacles", cap=cap)(make_percept(obstacles=[obstacle], x=x, y=y))
    assert finite(v)


@pytest.mark.parametrize(
    "obstacle",
    [
        Disc(2.0, 2.0, 2.0),
        Segment((0.0, 2.0), (4.0, 2.0), 1.2),
        Polygon(((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))),
    ],
    ids=["disc", "segment", "polygon"],
)
def test_avoid_obstacles_never_pushes_deeper_into_an_obstacle(make_percept, schema, obstacle):
    """With its centre inside an obstacle, 1 m from the surface at x = 0, the agent is pushed out
    (toward -x) or not at all, never further in."""
    p = make_percept(obstacles=[obstacle], x=1.0, y=2.0, radius=0.2)
    v = schema("avoid_obstacles")(p)
    assert finite(v)
    assert v[0] <= 0.0


# -- avoid_agents -------------------------------------------------------------------------------
# Both radii 0.5, the other agent at (x, 0): c = x - 1; margin 0.3 and sphere 2.0 by default.
@pytest.mark.parametrize(
    ("x", "magnitude"),
    [
        (3.3 + 1e-6, 0.0),
        (3.3, 0.0),
        (2.3, 0.5),
        (1.3 + 1e-6, 1.0),  # just outside the margin (0.3 is not exact in binary)
        (1.3 - 1e-9, BIG),
        (1.1, BIG),
    ],
)
def test_avoid_agents_band(make_percept, sense, schema, x, magnitude):
    p = make_percept(radius=0.5)
    sense(p, "o", x, 0.0, radius=0.5)
    v = schema("avoid_agents")(p)
    assert v[0] == approx(-magnitude, rel=1e-6, abs=1e-9)
    assert v[1] == approx(0.0, abs=1e-9)


def test_avoid_agents_ignores_undetected_and_other_classes(make_percept, sense, schema):
    p = make_percept()
    sense(p, "gone", 2.3, 0.0, detected=False)
    sense(p, "friend", 0.0, 2.3, kind="robot")
    assert schema("avoid_agents")(p) == approx((0.0, -0.5))
    assert schema("avoid_agents", **{"class": "tank"})(p) == (0.0, 0.0)
    assert schema("avoid_agents", **{"class": "robot"})(p) == approx((0.0, -0.5))


def test_avoid_agents_sums(make_percept, sense, schema):
    p = make_percept()
    sense(p, "a", 2.3, 0.0)
    sense(p, "b", 0.0, 2.3)
    assert schema("avoid_agents")(p) == approx((-0.5, -0.5))


def test_avoid_agents_coincident_is_finite(make_percept, sense, schema):
    p = make_percept(x=1.0, y=1.0)
    sense(p, "o", 1.0, 1.0)
    assert finite(schema("avoid_agents")(p))


# -- move_away ----------------------------------------------------------------------------------
# Defaults: margin 0, sphere 10; both radii 0.5, target at (x, 0): c = x - 1.
@pytest.mark.parametrize(
    ("x", "magnitude"),
    [(11.0 + 1e-6, 0.0), (11.0, 0.0), (6.0, 0.5), (1.0 + 1e-9, 1.0), (1.0, BIG), (0.8, BIG)],
)
def test_move_away_band(make_percept, sense, schema, x, magnitude):
    p = make_percept()
    sense(p, "t", x, 0.0)
    v = schema("move_away", target="t")(p)
    assert v[0] == approx(-magnitude, rel=1e-6, abs=1e-9)
    assert v[1] == approx(0.0, abs=1e-9)


def test_move_away_direction_and_unsensed(make_percept, sense, schema):
    p = make_percept(x=1.0, y=1.0)
    sense(p, "t", 1.0 + 6.0 * 0.6, 1.0 + 6.0 * 0.8)  # centre distance 6: c = 5, magnitude 0.5
    f = schema("move_away", target="t")
    assert f(p) == approx((-0.3, -0.4))
    del p.sensed["t"]  # lost from sight this tick
    assert f(p) == ZERO
    assert schema("move_away", target="nobody")(p) == ZERO


def test_move_away_class_sums_agents_and_objects(make_percept, sense, obj, schema):
    can = obj("can1", "hazard", 0.0, 6.0 - 0.3)  # object radius 0.2: c = 5.7 - 0.7 = 5
    p = make_percept(objects={"can1": can})
    sense(p, "h", 6.0, 0.0, kind="hazard")
    sense(p, "other", -6.0, 0.0, kind="tank")
    v = schema("move_away", **{"class": "hazard"})(p)
    assert v == approx((-0.5, -0.5))


def test_move_away_coincident_is_finite(make_percept, sense, schema):
    p = make_percept()
    sense(p, "t", 0.0, 0.0)
    assert finite(schema("move_away", target="t")(p))


# -- noise --------------------------------------------------------------------------------------
def test_noise_is_a_unit_vector_held_for_persistence_ticks(make_percept, schema):
    f = schema("noise", persistence=4)
    p = make_percept()
    values = []
    for tick in range(12):
        p.tick = p.stamp = tick
        values.append(f(p))
    for v in values:
        assert norm(v) == approx(1.0)
    assert values[0] == values[1] == values[2] == values[3]
    assert values[4] == values[5] == values[6] == values[7]
    assert values[8] == values[11]
    assert values[3] != values[4]
    assert values[7] != values[8]


def test_noise_default_persistence_is_10(make_percept, schema):
    f = schema("noise")
    p = make_percept()
    first = f(p)
    p.tick = 9
    assert f(p) == first
    p.tick = 10
    assert f(p) != first


def test_noise_is_a_pure_function_of_keys_and_block(make_percept, schema):
    p = make_percept(noise_key=99)
    a, b = schema("noise", salt=5), schema("noise", salt=5)
    forward = []
    for tick in (0, 13, 27, 41):
        p.tick = tick
        forward.append(a(p))
    backward = []
    for tick in (41, 27, 13, 0):
        p.tick = tick
        backward.append(b(p))
    assert forward == backward[::-1]
    # and it is the documented hash: 2 pi * uniform(noise_key ^ salt, tick // persistence)
    ang = 2 * math.pi * rng.uniform(99 ^ 5, 27 // 10)
    assert forward[2] == approx((math.cos(ang), math.sin(ang)))


def test_noise_differs_for_another_salt_or_agent(make_percept, schema):
    p = make_percept(noise_key=99)
    base = schema("noise", salt=1)(p)
    assert schema("noise", salt=1)(p) == base
    assert schema("noise", salt=2)(p) != base
    q = make_percept(noise_key=100)
    assert schema("noise", salt=1)(q) != base


def test_noise_follows_a_new_noise_key(make_percept, schema):
    """A new episode (new noise key) gets a new direction even in the same block."""
    f = schema("noise")
    p = make_percept(noise_key=1)
    first = f(p)
    p.noise_key = 2
    second = f(p)
    assert second != first
    assert second == schema("noise")(make_percept(noise_key=2))


@pytest.mark.parametrize("bad", [0, -1, 2.0, "3"])
def test_noise_persistence_is_a_positive_int(bad):
    with pytest.raises(ValidationError):
        SCHEMAS.get("noise").params.model_validate({"persistence": bad})


# -- move_to_intercept --------------------------------------------------------------------------
def test_intercept_collision_course_stationary_robot(make_percept, sense, schema):
    # target at (10, 0) moving (0, 0.5); robot speed 1: meet where sin(angle) = 0.5 (30 degrees)
    p = make_percept(max_speed=1.0)
    sense(p, "t", 10.0, 0.0, velocity=(0.0, 0.5))
    v = schema("move_to_intercept", target="t")(p)
    assert v == approx((math.cos(math.pi / 6), math.sin(math.pi / 6)))


def test_intercept_collision_course_equal_speeds(make_percept, sense, schema):
    # |v_T| = v_R (a = 0): t = -c / b = 125 / 20 = 6.25, aim (-3.75, 5)
    p = make_percept(max_speed=1.0)
    sense(p, "t", -10.0, 5.0, velocity=(1.0, 0.0))
    assert schema("move_to_intercept", target="t")(p) == approx((-0.6, 0.8))


def test_intercept_uses_speed_parameter(make_percept, sense, schema):
    # with speed 2 instead of max_speed 1: sin(angle) = 0.5 / 2
    p = make_percept(max_speed=1.0)
    sense(p, "t", 10.0, 0.0, velocity=(0.0, 0.5))
    v = schema("move_to_intercept", target="t", speed=2.0)(p)
    assert math.atan2(v[1], v[0]) == approx(math.asin(0.25))
    assert norm(v) == approx(1.0)


def test_intercept_nearest_point(make_percept, sense, schema):
    # target at (-10, 5) moving +x at 1; robot at the origin: the path's nearest point is (0, 5),
    # d_min / v_R = 5 <= s* / |v_T| = 10
    p = make_percept(max_speed=1.0)
    sense(p, "t", -10.0, 5.0, velocity=(1.0, 0.0))
    assert schema("move_to_intercept", target="t", aim="nearest_point")(p) == approx((0.0, 1.0))


def test_intercept_by_class_picks_the_closest(make_percept, sense, schema):
    p = make_percept()
    sense(p, "far", -20.0, 10.0, velocity=(1.0, 0.0))
    sense(p, "near", -10.0, 5.0, velocity=(1.0, 0.0))
    v = schema("move_to_intercept", aim="nearest_point", **{"class": "tank"})(p)
    assert v == approx((0.0, 1.0))


def test_intercept_stationary_target_is_pursuit(make_percept, sense, schema):
    p = make_percept()
    sense(p, "t", 3.0, 4.0, velocity=(0.0, 0.0))
    for aim in ("collision_course", "nearest_point"):
        assert schema("move_to_intercept", target="t", aim=aim)(p) == approx((0.6, 0.8))


@pytest.mark.parametrize("aim", ["collision_course", "nearest_point"])
def test_intercept_falls_back_to_heading_when_unsensed(make_percept, sense, schema, aim):
    heading = 2.0
    f = schema("move_to_intercept", target="t", aim=aim)
    p = make_percept(heading=heading)
    assert f(p) == approx((math.cos(heading), math.sin(heading)))  # never seen
    sense(p, "t", -10.0, 5.0, velocity=(1.0, 0.0), detected=False)
    assert f(p) == approx((math.cos(heading), math.sin(heading)))  # not seen this tick


@pytest.mark.parametrize("aim", ["collision_course", "nearest_point"])
def test_intercept_falls_back_to_heading_without_velocity(make_percept, sense, schema, aim):
    p = make_percept(heading=-1.0)
    sense(p, "t", -10.0, 5.0)  # a single detection: velocity unknown
    assert p.sensed["t"].velocity is None
    v = schema("move_to_intercept", target="t", aim=aim)(p)
    assert v == approx((math.cos(-1.0), math.sin(-1.0)))


def test_intercept_falls_back_to_heading_without_solution(make_percept, sense, schema):
    p = make_percept(heading=0.5, max_speed=1.0)
    # faster than the robot and running away: no collision course
    sense(p, "t", 10.0, 0.0, velocity=(2.0, 0.0))
    v = schema("move_to_intercept", target="t")(p)
    assert v == approx((math.cos(0.5), math.sin(0.5)))
    # already past: s* < 0
    sense(p, "t", 10.0, 0.0, velocity=(1.0, 0.0))
    v = schema("move_to_intercept", target="t", aim="nearest_point")(p)
    assert v == approx((math.cos(0.5), math.sin(0.5)))
    # ahead, but too fast to reach its path first: d_min / v_R = 10 > s* / |v_T| = 0.2
    sense(p, "t", -1.0, 10.0, velocity=(5.0, 0.0))
    v = schema("move_to_intercept", target="t", aim="nearest_point")(p)
    assert v == approx((math.cos(0.5), math.sin(0.5)))


@pytest.mark.parametrize("aim", ["collision_course", "nearest_point"])
@pytest.mark.parametrize("vel", [(0.0, 0.0), (1.0, 0.0), (0.3, -2.0)])
def test_intercept_on_the_target_is_finite(make_percept, sense, schema, aim, vel):
    p = make_percept(x=2.0, y=-1.0, heading=1.0)
    sense(p, "t", 2.0, -1.0, velocity=vel)
    v = schema("move_to_intercept", target="t", aim=aim)(p)
    assert finite(v)
    assert norm(v) <= 1.0 + 1e-9


def test_intercept_on_the_targets_path_is_finite(make_percept, sense, schema):
    # the agent stands on the path ahead of the target: the nearest point is the agent itself
    p = make_percept(x=5.0, y=0.0)
    sense(p, "t", 0.0, 0.0, velocity=(1.0, 0.0))
    v = schema("move_to_intercept", target="t", aim="nearest_point")(p)
    assert finite(v)


# -- move_to_target -----------------------------------------------------------------------------
def test_move_to_target(make_percept, sense, schema):
    p = make_percept(x=1.0, y=1.0)
    sense(p, "t", 4.0, 5.0)
    f = schema("move_to_target", target="t")
    assert f(p) == approx((0.6, 0.8))
    del p.sensed["t"]  # lost from sight this tick
    assert f(p) == ZERO
    assert schema("move_to_target", target="ghost")(p) == ZERO


def test_move_to_target_success_radius_edge(make_percept, sense, schema):
    f = schema("move_to_target", target="t", success_radius=1.0)
    p = make_percept()
    sense(p, "t", 1.0, 0.0)
    assert f(p) == ZERO
    sense(p, "t", 1.0 + 1e-6, 0.0)
    assert f(p) == approx((1.0, 0.0))


def test_move_to_target_on_the_target_is_zero(make_percept, sense, schema):
    p = make_percept(x=3.0, y=3.0)
    sense(p, "t", 3.0, 3.0)
    v = schema("move_to_target", target="t")(p)
    assert finite(v)
    assert v == ZERO


def test_move_to_target_class_and_objects(make_percept, sense, obj, schema):
    p = make_percept(objects={"can1": obj("can1", "can", 0.0, -2.0)})
    sense(p, "x", 5.0, 0.0, kind="can")
    assert schema("move_to_target", **{"class": "can"})(p) == approx((0.0, -1.0))
    assert schema("move_to_target", target="can1")(p) == approx((0.0, -1.0))
    assert schema("move_to_target", **{"class": "tank"})(p) == ZERO


def test_targeted_schemas_need_exactly_one_selector():
    for name in ("move_to_target", "move_away", "move_to_intercept"):
        model = SCHEMAS.get(name).params
        assert issubclass(model, Targeted)
        with pytest.raises(ValidationError):
            model.model_validate({})
        with pytest.raises(ValidationError):
            model.model_validate({"target": "t", "class": "tank"})


# -- move_ahead ---------------------------------------------------------------------------------
def test_move_ahead_follows_heading(make_percept, schema):
    f = schema("move_ahead")
    assert f(make_percept(heading=1.0)) == approx((math.cos(1.0), math.sin(1.0)))
    assert f(make_percept(heading=-2.5)) == approx((math.cos(-2.5), math.sin(-2.5)))


@pytest.mark.parametrize(
    ("deg", "expected"), [(90.0, (0.0, 1.0)), (-180.0, (-1.0, 0.0)), (45.0, (0.5**0.5,) * 2)]
)
def test_move_ahead_fixed_direction_in_degrees(make_percept, schema, deg, expected):
    f = schema("move_ahead", direction=deg)
    assert f(make_percept(heading=0.3)) == approx(expected, abs=1e-12)


# -- stay_on_path -------------------------------------------------------------------------------
# Road r: (0, 0) -> (10, 0) -> (10, 10), width 4 (half 2); P = 1.0, G = 0.5, ahead = 1.0.
@pytest.mark.parametrize(
    ("y", "expected"),
    [
        (0.0, (1.0, 0.0)),  # on the centreline: only the push along the road
        (1.0, (1.0, -0.25)),  # (1 / 2) * 0.5 toward the centre
        (-1.0, (1.0, 0.25)),
        (2.0, (1.0, -0.5)),  # at the edge: G
        (2.0 + 1e-6, (1.0, -1.0)),  # just outside: P
        (3.0, (1.0, -1.0)),
    ],
)
def test_stay_on_path_profile(make_percept, schema, y, expected):
    f = schema("stay_on_path", road="r")
    assert f(make_percept(x=5.0, y=y)) == approx(expected, abs=1e-9)


def test_stay_on_path_gains_and_width(make_percept, schema):
    f = schema("stay_on_path", road="r", off_path_gain=2.0, on_path_gain=1.0, ahead=0.5, width=8.0)
    assert f(make_percept(x=5.0, y=2.0)) == approx((0.5, -0.5))  # (2 / 4) * 1
    assert f(make_percept(x=5.0, y=5.0)) == approx((0.5, -2.0))


def test_stay_on_path_follows_the_order_of_points(make_percept, schema):
    f = schema("stay_on_path", road="r")
    assert f(make_percept(x=10.0, y=5.0)) == approx((0.0, 1.0))  # second leg goes +y
    assert f(make_percept(x=11.0, y=5.0)) == approx((-0.25, 1.0))


def test_stay_on_path_stops_at_the_end(make_percept, schema):
    f = schema("stay_on_path", road="r")
    assert f(make_percept(x=10.0, y=12.0)) == approx((0.0, -0.5))  # no push past the end
    v = f(make_percept(x=10.0, y=10.0))  # exactly on the end point
    assert finite(v)
    assert v == approx((0.0, 0.0))


@pytest.mark.parametrize(("x", "y"), [(0.0, 0.0), (10.0, 0.0), (3.3, 0.0), (10.0, 7.0)])
def test_stay_on_path_on_the_centreline_is_finite(make_percept, schema, x, y):
    v = schema("stay_on_path", road="r")(make_percept(x=x, y=y))
    assert finite(v)
    assert norm(v) == approx(1.0)


def test_stay_on_path_requires_road():
    with pytest.raises(ValidationError):
        SCHEMAS.get("stay_on_path").params.model_validate({})


# -- stop ---------------------------------------------------------------------------------------
def test_stop_is_zero(random_percepts, schema):
    f = schema("stop")
    for p in random_percepts(10):
        assert f(p) == (0.0, 0.0)


# -- move_to_free_space -------------------------------------------------------------------------
def _ring_discs(angles_deg, dist=3.0, r=0.1):
    return [
        Disc(dist * math.cos(math.radians(a)), dist * math.sin(math.radians(a)), r)
        for a in angles_deg
    ]


def _polar(mag, deg):
    return (mag * math.cos(math.radians(deg)), mag * math.sin(math.radians(deg)))


def test_free_space_clear_is_straight_ahead(make_percept, schema):
    f = schema("move_to_free_space")
    assert f(make_percept(heading=0.7)) == approx((math.cos(0.7), math.sin(0.7)))
    # an obstacle behind but out of the probe: still straight ahead
    far = make_percept(obstacles=_ring_discs([0.0], dist=3.0 + 0.1 + 0.1 + 3.0 + 1e-3), radius=0.1)
    assert f(far) == approx((1.0, 0.0))


def test_free_space_probe_edge(make_percept, schema):
    f = schema("move_to_free_space", probe=2.0)
    # clearance: centre 3.0 - disc 0.1 - agent 0.1 = 2.8 > 2.0 -> clear
    assert f(make_percept(obstacles=_ring_discs([0.0]), radius=0.1)) == approx((1.0, 0.0))
    g = schema("move_to_free_space", probe=2.8)
    v = g(make_percept(obstacles=_ring_discs([0.0]), radius=0.1))
    assert v == approx(_polar(5.0 / 6.0, 30.0))


def test_free_space_blocked_ahead_turns_left_first(make_percept, schema):
    f = schema("move_to_free_space")
    v = f(make_percept(obstacles=_ring_discs([0.0]), radius=0.1))
    assert v == approx(_polar(5.0 / 6.0, 30.0))


def test_free_space_relative_to_heading(make_percept, schema):
    f = schema("move_to_free_space")
    v = f(make_percept(obstacles=_ring_discs([90.0]), radius=0.1, heading=math.pi / 2))
    assert v == approx(_polar(5.0 / 6.0, 120.0))


def test_free_space_then_right(make_percept, schema):
    f = schema("move_to_free_space")
    v = f(make_percept(obstacles=_ring_discs([0.0, 30.0]), radius=0.1))
    assert v == approx(_polar(5.0 / 6.0, -30.0))
    v = f(make_percept(obstacles=_ring_discs([0.0, 30.0, -30.0]), radius=0.1))
    assert v == approx(_polar(4.0 / 6.0, 60.0))
    v = f(make_percept(obstacles=_ring_discs([0, 30, -30, 60, -60, 90]), radius=0.1))
    assert v == approx(_polar(3.0 / 6.0, -90.0))


def test_free_space_sector_boundaries(make_percept, schema):
    f = schema("move_to_free_space")
    # 14 degrees lies in sector 0, 16 degrees in sector 1 (sectors are centred on the heading)
    assert f(make_percept(obstacles=_ring_discs([14.0]), radius=0.01)) == approx(
        _polar(5.0 / 6.0, 30.0)
    )
    assert f(make_percept(obstacles=_ring_discs([16.0]), radius=0.01)) == approx((1.0, 0.0))
    assert f(make_percept(obstacles=_ring_discs([-14.0]), radius=0.01)) == approx(
        _polar(5.0 / 6.0, 30.0)
    )
    assert f(make_percept(obstacles=_ring_discs([344.0]), radius=0.01)) == approx((1.0, 0.0))


def _free_space_by_the_loop(p, probe=3.0):
    """move_to_free_space as first written (a list of sectors, marked and searched by loops)."""
    two_pi = 2.0 * math.pi
    width = two_pi / 12
    blocked = None
    for qx, qy, d in p.obstacles():
        if d - p.radius > probe or d < 1e-9:
            continue
        rel = (math.atan2(qy - p.y, qx - p.x) - p.heading) % two_pi
        half = math.asin(min(1.0, p.radius / d))
        lo = int(((rel - half + width / 2) % two_pi) // width)
        hi = int(((rel + half + width / 2) % two_pi) // width)
        blocked = blocked or [False] * 12
        i = lo
        while True:
            blocked[i % 12] = True
            if i % 12 == hi:
                break
            i += 1
    if blocked is None:
        return (math.cos(p.heading), math.sin(p.heading))
    for i in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6):
        if not blocked[i % 12]:
            a = p.heading + i * width
            m = 1.0 - abs(i) / 6.0
            return (m * math.cos(a), m * math.sin(a))
    return (0.0, 0.0)


def test_free_space_is_the_loop_bit_for_bit(make_percept, schema):
    import random

    r = random.Random(3)
    f = schema("move_to_free_space")
    for _ in range(400):
        discs = [
            Disc(r.uniform(-4, 4), r.uniform(-4, 4), r.uniform(0.05, 1.0))
            for _ in range(r.randrange(0, 9))
        ]
        p = make_percept(
            obstacles=discs, radius=r.uniform(0.1, 0.8), heading=r.uniform(-7, 7), x=0.0, y=0.0
        )
        assert f(p) == _free_space_by_the_loop(p)


def test_free_space_widened_by_the_agents_angular_size(make_percept, schema):
    # agent radius 0.5 and boundary 1.9 m away: half-width asin(0.5 / 1.9) = 15.3 degrees, so the
    # obstacle straight ahead blocks sectors -1, 0 and 1
    f = schema("move_to_free_space")
    p = make_percept(obstacles=[Disc(2.0, 0.0, 0.1)], radius=0.5)
    assert f(p) == approx(_polar(4.0 / 6.0, 60.0))


def test_free_space_all_blocked_is_zero(make_percept, schema):
    f = schema("move_to_free_space")
    v = f(make_percept(obstacles=_ring_discs(range(0, 360, 30)), radius=0.1))
    assert v == ZERO
    # only the sector behind is clear: magnitude 1 - 6/6 = 0
    behind_open = [a for a in range(0, 360, 30) if a != 180]
    v = f(make_percept(obstacles=_ring_discs(behind_open), radius=0.1))
    assert norm(v) == approx(0.0, abs=1e-12)
    assert finite(v)


@pytest.mark.parametrize(
    "heading", [0.0, 1e-17, -1e-17, math.pi, -math.pi, 2 * math.pi - 1e-16, 0.5]
)
@pytest.mark.parametrize("angle", [-15.0, 15.0, 345.0, 195.0, -165.0, 0.0, 180.0])
def test_free_space_sector_edges_are_finite(make_percept, schema, heading, angle):
    """Obstacles exactly on sector edges, any heading: a valid sector, no IndexError or hang."""
    f = schema("move_to_free_space")
    for radius in (1e-9, 0.1, 0.5):
        v = f(
            make_percept(obstacles=_ring_discs([angle], dist=2.0), radius=radius, heading=heading)
        )
        assert finite(v)
        assert norm(v) <= 1.0 + 1e-12


def test_free_space_on_an_obstacle_is_finite(make_percept, schema):
    f = schema("move_to_free_space")
    v = f(make_percept(obstacles=[Disc(1.0, 0.0, 1.0)], x=0.0, y=0.0, radius=0.5))
    assert finite(v)


# -- every registered schema --------------------------------------------------------------------
@pytest.mark.parametrize("name", SCHEMAS.names())
def test_every_schema_builds_with_defaults_and_is_finite(
    name, default_params, ctx, random_percepts
):
    entry = SCHEMAS.get(name)
    assert entry.summary, f"{name} has no docstring"
    variants = [default_params(entry.params)]
    if issubclass(entry.params, Targeted):
        variants.append(default_params(entry.params, **{"class": "tank"}))
        variants.append(default_params(entry.params, **{"class": "can"}))
    for pr in variants:
        reach = entry.reach(pr)
        assert isinstance(reach, float)
        assert math.isfinite(reach)
        assert reach >= 0.0
        f = entry.build(pr, ctx(3))
        for p in random_percepts():
            v = f(p)
            assert finite(v), (name, pr, p, v)


# -- avoid_past ---------------------------------------------------------------------------------
def walk_east(f, p, x0: float = 5.0, ticks: int = 30, step: float = 0.1):
    """Run ``f`` while the agent walks east one ``step`` per tick; the last vector."""
    v = (0.0, 0.0)
    for i in range(ticks):
        p.x, p.y = x0 + i * step, 5.5
        v = f(p)
        p.tick += 1
        p.stamp += 1
    return v


def test_avoid_past_pushes_away_from_the_trail(make_percept, schema):
    f = schema("avoid_past")
    p = make_percept()
    p.tick = p.stamp = 0
    vx, vy = walk_east(f, p)
    # three metres of trail behind (west of) the agent: pushed on east, not sideways
    assert vx > 0.5 and abs(vy) < 1e-9
    assert norm((vx, vy)) <= 1.0 + 1e-12


def test_avoid_past_is_zero_with_no_past_and_clipped_to_one(make_percept, schema):
    f = schema("avoid_past", saturation=1)
    p = make_percept()
    p.x, p.y = 5.5, 5.5
    assert f(p) == (0.0, 0.0)  # only its own cell is visited
    vx, vy = walk_east(f, p, ticks=60, step=0.05)
    assert norm((vx, vy)) == approx(1.0)


def test_avoid_past_forgets_at_a_new_scenario(make_percept, schema):
    f = schema("avoid_past")
    p = make_percept()
    p.tick = p.stamp = 0
    walk_east(f, p)
    p.x, p.y = 9.0, 5.5
    remembered = f(p)
    assert remembered[0] > 0
    # a new episode (another noise key) at the same place: nothing remembered
    p.noise_key += 1
    p.tick = 0
    assert f(p) == (0.0, 0.0)
    # the same episode run again (the tick counter starts over): forgotten too
    walk_east(f, p)
    p.tick = 0
    assert f(p) == (0.0, 0.0)


def test_avoid_past_is_deterministic_over_the_same_walk(make_percept, schema):
    a, b = schema("avoid_past", cell=0.5, radius=2.0), schema("avoid_past", cell=0.5, radius=2.0)
    pa, pb = make_percept(), make_percept()
    assert walk_east(a, pa, ticks=40) == walk_east(b, pb, ticks=40)


def test_avoid_past_radius_is_bounded_in_cells() -> None:
    model = SCHEMAS.get("avoid_past").params
    model.model_validate({"cell": 1.0, "radius": 20.0})
    with pytest.raises(ValidationError, match="spans more than 20 cells"):
        model.model_validate({"cell": 0.1, "radius": 3.0})
