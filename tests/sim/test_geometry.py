"""ethogram.sim.geometry: vectors, nearest points, point in ring, intercept geometry."""

from __future__ import annotations

import math
import random

import pytest

from ethogram.sim.geometry import (
    clip_norm,
    collision_course,
    nearest_on_ring,
    nearest_on_segment,
    nearest_point_intercept,
    point_in_ring,
    unit,
)

INF = math.inf
NAN = math.nan


def _finite(v) -> bool:
    return all(math.isfinite(c) for c in v)


# -- unit ------------------------------------------------------------------------------------


def test_unit_of_ordinary_vectors():
    assert unit(3.0, 4.0) == pytest.approx((0.6, 0.8))
    assert unit(-2.0, 0.0) == (-1.0, 0.0)
    ux, uy = unit(1e-3, -7e-4)
    assert math.hypot(ux, uy) == pytest.approx(1.0)
    assert unit(1e300, 1e300) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))


@pytest.mark.parametrize("v", [(0.0, 0.0), (1e-12, 0.0), (0.0, -1e-10)])
def test_unit_of_zero_length_is_zero(v):
    assert unit(*v) == (0.0, 0.0)


@pytest.mark.parametrize(
    "v",
    [(NAN, 1.0), (1.0, NAN), (NAN, NAN), (INF, 0.0), (-INF, 2.0), (INF, INF), (INF, NAN)],
)
def test_unit_of_nan_or_inf_is_finite(v):
    u = unit(*v)
    assert _finite(u), f"unit{v} = {u}"
    assert math.hypot(*u) <= 1.0 + 1e-12


# -- clip_norm -------------------------------------------------------------------------------


def test_clip_norm_keeps_short_vectors_and_shortens_long_ones():
    assert clip_norm(0.3, 0.4, 1.0) == (0.3, 0.4)
    assert clip_norm(3.0, 4.0, 1.0) == pytest.approx((0.6, 0.8))
    assert clip_norm(0.0, 0.0, 1.0) == (0.0, 0.0)
    assert clip_norm(-10.0, 0.0, 2.5) == pytest.approx((-2.5, 0.0))
    vx, vy = clip_norm(1e200, -1e200, 2.0)
    assert math.hypot(vx, vy) == pytest.approx(2.0)


@pytest.mark.parametrize("v", [(NAN, 0.0), (0.0, NAN), (NAN, NAN), (NAN, INF), (INF, NAN)])
def test_clip_norm_nan_anywhere_is_a_stop(v):
    # Docstring: "NaN becomes (0, 0)". A command with a NaN component must not drive the agent.
    assert clip_norm(*v, 1.5) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("v", "expected"),
    [((INF, 0.0), (2.0, 0.0)), ((-INF, 5.0), (-2.0, 0.0)), ((0.0, -INF), (0.0, -2.0))],
)
def test_clip_norm_infinite_component_keeps_its_direction(v, expected):
    assert clip_norm(*v, 2.0) == pytest.approx(expected)


def test_clip_norm_both_infinite_is_diagonal():
    vx, vy = clip_norm(INF, -INF, 2.0)
    assert (vx, vy) == pytest.approx((math.sqrt(2.0), -math.sqrt(2.0)))


# -- nearest_on_segment / nearest_on_ring ------------------------------------------------------


@pytest.mark.parametrize(
    ("p", "expected"),
    [
        ((5.0, 3.0), (5.0, 0.0, 0.5)),
        ((-2.0, 1.0), (0.0, 0.0, 0.0)),
        ((13.0, -4.0), (10.0, 0.0, 1.0)),
        ((2.5, -1.0), (2.5, 0.0, 0.25)),
    ],
)
def test_nearest_on_segment(p, expected):
    assert nearest_on_segment(*p, 0.0, 0.0, 10.0, 0.0) == pytest.approx(expected)


def test_nearest_on_oblique_segment():
    qx, qy, s = nearest_on_segment(0.0, 2.0, 0.0, 0.0, 2.0, 2.0)
    assert (qx, qy, s) == pytest.approx((1.0, 1.0, 0.5))


def test_nearest_on_degenerate_segment_is_its_point():
    assert nearest_on_segment(4.0, 4.0, 1.0, 2.0, 1.0, 2.0) == (1.0, 2.0, 0.0)


def test_nearest_on_segment_matches_brute_force():
    r = random.Random(3)
    for _ in range(200):
        ax, ay, bx, by, px, py = (r.uniform(-5, 5) for _ in range(6))
        qx, qy, s = nearest_on_segment(px, py, ax, ay, bx, by)
        d = math.hypot(px - qx, py - qy)
        samples = [(ax + (bx - ax) * i / 2000, ay + (by - ay) * i / 2000) for i in range(2001)]
        brute = min(math.hypot(px - x, py - y) for x, y in samples)
        assert 0.0 <= s <= 1.0
        assert d <= brute + 1e-9
        assert d >= brute - math.hypot(bx - ax, by - ay) / 2000


SQUARE = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
# An L: the notch is the square (2, 2)-(4, 4).
ELL = ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0))


@pytest.mark.parametrize(
    ("p", "expected"),
    [
        ((2.0, -3.0), (2.0, 0.0, 3.0)),
        ((6.0, 2.0), (4.0, 2.0, 2.0)),
        ((1.0, 2.0), (0.0, 2.0, 1.0)),  # inside: distance to the boundary
        ((7.0, 8.0), (4.0, 4.0, 5.0)),  # beyond a corner
    ],
)
def test_nearest_on_ring_square(p, expected):
    assert nearest_on_ring(*p, SQUARE) == pytest.approx(expected)


def test_nearest_on_ring_closing_edge_counts():
    # The nearest edge is the closing one, from the last vertex back to the first.
    qx, qy, d = nearest_on_ring(-1.0, 2.0, SQUARE)
    assert (qx, qy, d) == pytest.approx((0.0, 2.0, 1.0))


def test_nearest_on_ring_concave_notch():
    # In the notch: the edge y = 2 (0.8 away) is nearer than the edge x = 2 (1.5 away).
    qx, qy, d = nearest_on_ring(3.5, 2.8, ELL)
    assert (qx, qy, d) == pytest.approx((3.5, 2.0, 0.8))
    qx, qy, d = nearest_on_ring(3.0, 3.5, ELL)
    assert (qx, qy, d) == pytest.approx((2.0, 3.5, 1.0))
    qx, qy, d = nearest_on_ring(2.5, 2.5, ELL)
    assert d == pytest.approx(0.5)


# -- point_in_ring ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("p", "inside"),
    [
        ((2.0, 2.0), True),
        ((0.1, 3.9), True),
        ((-0.1, 2.0), False),
        ((2.0, 4.1), False),
        ((5.0, 5.0), False),
    ],
)
def test_point_in_square(p, inside):
    assert point_in_ring(*p, SQUARE) is inside
    assert point_in_ring(*p, tuple(reversed(SQUARE))) is inside


@pytest.mark.parametrize(
    ("p", "inside"),
    [((1.0, 1.0), True), ((1.0, 3.0), True), ((3.0, 1.0), True), ((3.0, 3.0), False)],
)
def test_point_in_concave_ring(p, inside):
    assert point_in_ring(*p, ELL) is inside


def test_point_in_ring_matches_shapely():
    import shapely

    star = []
    for i in range(10):
        a = 2 * math.pi * i / 10
        rad = 5.0 if i % 2 == 0 else 2.0
        star.append((rad * math.cos(a), rad * math.sin(a)))
    poly = shapely.Polygon(star)
    r = random.Random(8)
    for _ in range(500):
        x, y = r.uniform(-6, 6), r.uniform(-6, 6)
        pt = shapely.Point(x, y)
        if poly.exterior.distance(pt) < 1e-6:
            continue
        assert point_in_ring(x, y, star) == poly.contains(pt)


# -- collision_course -------------------------------------------------------------------------


def _meets(rx, ry, speed, tx, ty, tvx, tvy, t) -> bool:
    px, py = tx + tvx * t, ty + tvy * t
    return math.isclose(math.hypot(px - rx, py - ry), speed * t, rel_tol=1e-9, abs_tol=1e-9)


def test_collision_course_head_on():
    # Target 10 m ahead coming at 1 m/s, robot at 2 m/s: 10 - t = 2 t, t = 10/3.
    t = collision_course(0.0, 0.0, 2.0, 10.0, 0.0, -1.0, 0.0)
    assert t == pytest.approx(10.0 / 3.0)
    assert _meets(0.0, 0.0, 2.0, 10.0, 0.0, -1.0, 0.0, t)


def test_collision_course_slower_target_moving_away():
    # 10 + 0.5 t = t: t = 20.
    t = collision_course(0.0, 0.0, 1.0, 10.0, 0.0, 0.5, 0.0)
    assert t == pytest.approx(20.0)


def test_collision_course_target_faster_and_moving_away_is_none():
    assert collision_course(0.0, 0.0, 1.0, 10.0, 0.0, 2.0, 0.0) is None
    assert collision_course(0.0, 0.0, 1.0, 10.0, 5.0, 1.5, 1.0) is None


def test_collision_course_robot_cannot_move():
    assert collision_course(0.0, 0.0, 0.0, 10.0, 0.0, 1.0, 0.0) is None
    # A target that comes straight at a stationary robot does meet it.
    assert collision_course(0.0, 0.0, 0.0, 10.0, 0.0, -2.0, 0.0) == pytest.approx(5.0)


def test_collision_course_equal_speeds():
    # a = 0: t = -c / b. Head-on: 10 - t = t, t = 5.
    assert collision_course(0.0, 0.0, 1.0, 10.0, 0.0, -1.0, 0.0) == pytest.approx(5.0)
    # Crossing: target at (10, -10) moving +y at 1 m/s; c = 200, b = -20, t = 10, P = (10, 0).
    t = collision_course(0.0, 0.0, 1.0, 10.0, -10.0, 0.0, 1.0)
    assert t == pytest.approx(10.0)
    assert _meets(0.0, 0.0, 1.0, 10.0, -10.0, 0.0, 1.0, t)
    # Equal speeds moving away (b >= 0): never.
    assert collision_course(0.0, 0.0, 1.0, 10.0, 0.0, 1.0, 0.0) is None
    assert collision_course(0.0, 0.0, 1.0, 10.0, 0.0, 0.0, 1.0) is None


def test_collision_course_robot_at_target_is_zero():
    assert collision_course(3.0, 4.0, 1.0, 3.0, 4.0, 5.0, 0.0) == 0.0
    assert collision_course(3.0, 4.0, 0.0, 3.0, 4.0, 0.0, 0.0) == 0.0


def test_collision_course_stationary_target():
    assert collision_course(0.0, 0.0, 2.0, 6.0, 8.0, 0.0, 0.0) == pytest.approx(5.0)


def test_collision_course_fast_crossing_target_takes_earliest_root():
    # Target faster than the robot (a > 0) but crossing in front: two positive roots.
    args = (0.0, 0.0, 1.0, -10.0, 3.0, 2.0, 0.0)
    t = collision_course(*args)
    assert t is not None and t > 0
    assert _meets(*args, t)
    # The other root is later; the returned one is the smallest positive one.
    a = 4.0 - 1.0
    b = 2.0 * (2.0 * -10.0)
    c = 109.0
    roots = sorted(
        (
            (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a),
            (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a),
        )
    )
    assert roots[0] > 0
    assert t == pytest.approx(roots[0])


def test_collision_course_returned_time_satisfies_the_equation():
    r = random.Random(17)
    found = 0
    for _ in range(2000):
        rx, ry, tx, ty = (r.uniform(-50, 50) for _ in range(4))
        tvx, tvy = r.uniform(-3, 3), r.uniform(-3, 3)
        speed = r.uniform(0.1, 3)
        t = collision_course(rx, ry, speed, tx, ty, tvx, tvy)
        if t is None:
            # No meeting: sampled times never bring the target within the robot's reach.
            for k in range(1, 200):
                tt = k * 0.5
                px, py = tx + tvx * tt, ty + tvy * tt
                assert math.hypot(px - rx, py - ry) > speed * tt - 1e-6
            continue
        found += 1
        assert t >= 0
        assert _meets(rx, ry, speed, tx, ty, tvx, tvy, t), (rx, ry, speed, tx, ty, tvx, tvy, t)
        # Earliest: just before t the robot could not yet reach the target.
        if t > 1e-3:
            tt = t * (1 - 1e-4)
            px, py = tx + tvx * tt, ty + tvy * tt
            assert math.hypot(px - rx, py - ry) > speed * tt
    assert found > 500


# -- nearest_point_intercept ------------------------------------------------------------------


def test_nearest_point_intercept_reachable():
    # Tank at (-10, 0) going +x at 1 m/s; robot 5 m off the path at (0, 5), 1 m/s.
    # s* = 10, d_min = 5: 5 / 1 <= 10 / 1.
    px, py, ok = nearest_point_intercept(0.0, 5.0, 1.0, -10.0, 0.0, 1.0, 0.0)
    assert (px, py) == pytest.approx((0.0, 0.0))
    assert ok is True


def test_nearest_point_intercept_too_slow():
    # Same geometry, robot at 0.4 m/s: 5 / 0.4 = 12.5 > 10.
    px, py, ok = nearest_point_intercept(0.0, 5.0, 0.4, -10.0, 0.0, 1.0, 0.0)
    assert (px, py) == pytest.approx((0.0, 0.0))
    assert ok is False


def test_nearest_point_intercept_boundary_is_reachable():
    # d_min / v_R == s* / |v_T| exactly: 4 / 2 == 6 / 3.
    _, _, ok = nearest_point_intercept(6.0, 4.0, 2.0, 0.0, 0.0, 3.0, 0.0)
    assert ok is True
    _, _, ok = nearest_point_intercept(6.0, 4.0, 1.99, 0.0, 0.0, 3.0, 0.0)
    assert ok is False


def test_nearest_point_intercept_oblique_path():
    # Target at the origin moving along (1, 1)/sqrt2 at sqrt2 m/s; robot at (4, 0).
    # u = (1, 1)/sqrt2, s* = 4/sqrt2, P = (2, 2), d_min = 4/sqrt2 = 2 sqrt2.
    px, py, ok = nearest_point_intercept(4.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0)
    assert (px, py) == pytest.approx((2.0, 2.0))
    # d_min / v_R = 2.828 > s* / |v_T| = 2.828 / 1.414 = 2.
    assert ok is False
    _, _, ok = nearest_point_intercept(4.0, 0.0, 1.5, 0.0, 0.0, 1.0, 1.0)
    assert ok is True


def test_nearest_point_intercept_passed_target_is_not_reachable():
    # The tank is already past the robot: s* < 0.
    px, py, ok = nearest_point_intercept(0.0, 5.0, 10.0, 3.0, 0.0, 1.0, 0.0)
    assert ok is False
    assert (px, py) == (3.0, 0.0)
    # Exactly abreast (s* = 0) is not ahead either.
    _, _, ok = nearest_point_intercept(3.0, 5.0, 10.0, 3.0, 0.0, 1.0, 0.0)
    assert ok is False
    # Even on the target itself: s* = 0 is not "ahead" (domain.md: CAUGHT only for s* > 0).
    _, _, ok = nearest_point_intercept(3.0, 0.0, 10.0, 3.0, 0.0, 1.0, 0.0)
    assert ok is False


def test_nearest_point_intercept_stationary_target():
    px, py, ok = nearest_point_intercept(0.0, 0.0, 1.0, 7.0, -2.0, 0.0, 0.0)
    assert (px, py, ok) == (7.0, -2.0, True)


def test_nearest_point_intercept_matches_domain_formula():
    r = random.Random(23)
    for _ in range(500):
        rx, ry, tx, ty = (r.uniform(-20, 20) for _ in range(4))
        tvx, tvy = r.uniform(-2, 2), r.uniform(-2, 2)
        speed = r.uniform(0.2, 3)
        vt = math.hypot(tvx, tvy)
        ux, uy = tvx / vt, tvy / vt
        s = (rx - tx) * ux + (ry - ty) * uy
        d_min = abs((rx - tx) * uy - (ry - ty) * ux)
        px, py, ok = nearest_point_intercept(rx, ry, speed, tx, ty, tvx, tvy)
        assert (px, py) == pytest.approx((tx + max(s, 0.0) * ux, ty + max(s, 0.0) * uy))
        assert ok == (s > 0 and d_min / speed <= s / vt)
        # P is the point of the path nearest to R when it lies ahead.
        if s > 0:
            assert math.hypot(px - rx, py - ry) == pytest.approx(d_min)
