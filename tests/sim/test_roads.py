"""ethogram.sim.roads: locating a point on a polyline road."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from ethogram.sim.roads import Road

# An L-shaped road: east 10 m, then north 10 m.
ELL = Road("ell", ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), width=4.0)


def _loc(road, x, y):
    p = road.locate(x, y)
    return (p.qx, p.qy, p.distance, p.tx, p.ty, p.along, p.at_end)


def test_length_and_end():
    assert ELL.length == pytest.approx(20.0)
    assert ELL.end == (10.0, 10.0)
    assert ELL.width == 4.0
    assert Road("r", ((0.0, 0.0), (3.0, 4.0))).length == pytest.approx(5.0)


@pytest.mark.parametrize(
    ("p", "expected"),
    [
        ((5.0, 2.0), (5.0, 0.0, 2.0, 1.0, 0.0, 5.0, False)),
        ((5.0, -1.5), (5.0, 0.0, 1.5, 1.0, 0.0, 5.0, False)),
        ((12.0, 5.0), (10.0, 5.0, 2.0, 0.0, 1.0, 15.0, False)),
        ((-3.0, 0.0), (0.0, 0.0, 3.0, 1.0, 0.0, 0.0, False)),
        ((10.0, 12.0), (10.0, 10.0, 2.0, 0.0, 1.0, 20.0, True)),
        ((10.0, 10.0), (10.0, 10.0, 0.0, 0.0, 1.0, 20.0, True)),
        ((8.0, 9.0), (10.0, 9.0, 2.0, 0.0, 1.0, 19.0, False)),
    ],
)
def test_locate_on_polyline(p, expected):
    assert _loc(ELL, *p) == pytest.approx(expected)


def test_at_end_only_at_the_last_point():
    # Beyond the first corner the nearest point is the end of the first segment (s = 1), which
    # is not the road's end.
    p = ELL.locate(12.0, -2.0)
    assert (p.qx, p.qy) == (10.0, 0.0)
    assert p.along == pytest.approx(10.0)
    assert p.at_end is False


def test_locate_prefers_the_nearer_segment():
    # (9, 3): 3 m from the first leg, 1 m from the second.
    p = ELL.locate(9.0, 3.0)
    assert (p.qx, p.qy, p.distance) == pytest.approx((10.0, 3.0, 1.0))
    assert (p.tx, p.ty) == (0.0, 1.0)
    assert p.along == pytest.approx(13.0)


def test_locate_tangent_is_unit_and_along_is_monotone_on_the_centreline():
    road = Road("w", ((0.0, 0.0), (3.0, 4.0), (10.0, 4.0), (10.0, -6.0)))
    prev = -1.0
    for k in range(0, 301):
        s = road.length * k / 300
        # Walk the centreline by arc length.
        rem = s
        pts = road.points
        for (ax, ay), (bx, by) in itertools.pairwise(pts):
            seg = math.hypot(bx - ax, by - ay)
            if rem <= seg:
                x, y = ax + (bx - ax) * rem / seg, ay + (by - ay) * rem / seg
                break
            rem -= seg
        p = road.locate(x, y)
        assert p.distance == pytest.approx(0.0, abs=1e-9)
        assert math.hypot(p.tx, p.ty) == pytest.approx(1.0)
        assert p.along == pytest.approx(s, abs=1e-9)
        assert p.along >= prev - 1e-9
        prev = p.along
    assert road.locate(10.0, -6.0).at_end
    assert road.locate(10.0, -9.0).at_end
    assert not road.locate(10.0, -5.9).at_end


def test_locate_distance_matches_shapely():
    import shapely

    pts = ((0.0, 0.0), (20.0, 5.0), (25.0, 20.0), (5.0, 30.0))
    road = Road("z", pts)
    line = shapely.LineString(pts)
    r = random.Random(2)
    for _ in range(300):
        x, y = r.uniform(-10, 35), r.uniform(-10, 40)
        p = road.locate(x, y)
        assert p.distance == pytest.approx(line.distance(shapely.Point(x, y)), abs=1e-9)
        assert p.along == pytest.approx(line.project(shapely.Point(x, y)), abs=1e-6)


def test_locate_tangent_skips_repeated_points():
    # A repeated point (easy to write in a mission file) is a zero-length segment; it has no
    # direction of its own, so the tangent there must be the road's real direction (+y), not
    # an arbitrary +x.
    road = Road("dup", ((0.0, 0.0), (0.0, 0.0), (0.0, 10.0)))
    p = road.locate(-1.0, -1.0)
    assert (p.qx, p.qy) == (0.0, 0.0)
    assert (p.tx, p.ty) == pytest.approx((0.0, 1.0))


@pytest.mark.parametrize("points", [(), ((1.0, 2.0),)])
def test_road_needs_two_points(points):
    with pytest.raises(ValueError, match="at least two points"):
        Road("short", points)


def test_roads_compare_by_name_points_width():
    a = Road("a", ((0.0, 0.0), (1.0, 0.0)))
    assert a == Road("a", ((0.0, 0.0), (1.0, 0.0)))
    assert a != Road("a", ((0.0, 0.0), (1.0, 0.0)), width=2.0)
