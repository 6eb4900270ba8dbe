"""ethogram.sim.obstacles: obstacle shapes, coverage fields and the grid index."""

from __future__ import annotations

import math
import random

import pytest

from ethogram.sim.geometry import point_in_ring
from ethogram.sim.obstacles import (
    CoverageError,
    Disc,
    ObstacleIndex,
    Polygon,
    Segment,
    coverage_of,
    fill_region,
)

REGION = (10.0, 5.0, 70.0, 45.0)  # 60 m x 40 m, offset from the origin on purpose
AREA = 60.0 * 40.0
KEEP_CLEAR = ((12.0, 25.0, 1.0), (40.0, 25.0, 2.0), (68.0, 25.0, 1.0))


# -- shapes -----------------------------------------------------------------------------------


def test_disc_nearest_and_area():
    d = Disc(1.0, 2.0, 0.5)
    assert d.area == pytest.approx(math.pi * 0.25)
    assert d.nearest(4.0, 6.0) == pytest.approx((1.3, 2.4, 4.5))
    assert d.nearest(1.0, 2.2) == (1.0, 2.2, 0.0)  # inside
    assert d.nearest(1.5, 2.0) == pytest.approx((1.5, 2.0, 0.0))  # on the boundary
    assert d.bounds() == (0.5, 1.5, 1.5, 2.5)


def test_segment_nearest_with_thickness():
    s = Segment((0.0, 0.0), (10.0, 0.0), 0.5)
    assert s.nearest(5.0, 3.0) == pytest.approx((5.0, 0.5, 2.5))
    assert s.nearest(-3.0, -4.0) == pytest.approx((-0.3, -0.4, 4.5))  # round end cap
    assert s.nearest(5.0, 0.2) == (5.0, 0.2, 0.0)  # inside the thickness
    assert s.bounds() == (-0.5, -0.5, 10.5, 0.5)
    thin = Segment((0.0, 0.0), (0.0, 4.0))
    assert thin.nearest(2.0, 1.0) == pytest.approx((0.0, 1.0, 2.0))


def test_polygon_nearest_and_bounds():
    p = Polygon(((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0)))
    assert p.nearest(3.0, 3.0) == pytest.approx((3.0, 2.0, 1.0))  # in the notch (a corner tie)
    assert p.nearest(6.0, 1.0) == pytest.approx((4.0, 1.0, 2.0))
    # inside: P itself at distance 0, like Disc and Segment (a solid shape)
    assert p.nearest(1.0, 1.5) == (1.0, 1.5, 0.0)
    assert p.bounds() == (0.0, 0.0, 4.0, 4.0)


def test_nearest_distances_match_shapely():
    import shapely

    shapes = [
        (Disc(3.0, 3.0, 1.5), shapely.Point(3.0, 3.0).buffer(1.5, quad_segs=256)),
        (
            Segment((1.0, 1.0), (6.0, 4.0), 0.3),
            shapely.LineString([(1.0, 1.0), (6.0, 4.0)]).buffer(0.3, quad_segs=256),
        ),
        (
            Polygon(((0.0, 0.0), (5.0, 1.0), (3.0, 5.0))),
            shapely.Polygon([(0.0, 0.0), (5.0, 1.0), (3.0, 5.0)]),
        ),
    ]
    r = random.Random(4)
    for ob, geom in shapes:
        for _ in range(100):
            x, y = r.uniform(-4, 10), r.uniform(-4, 10)
            pt = shapely.Point(x, y)
            qx, qy, d = ob.nearest(x, y)
            expected = 0.0 if geom.contains(pt) else geom.distance(pt)
            assert d == pytest.approx(expected, abs=1e-4)
            # The returned point is on the surface (or P itself, inside a solid shape).
            assert math.hypot(x - qx, y - qy) == pytest.approx(d, abs=1e-9)


# -- fill_region ------------------------------------------------------------------------------


def _fill(coverage: float, seed: int = 1, gap: float = 0.0, **kw):
    return fill_region(
        random.Random(seed), REGION, coverage, (0.5, 1.5), gap=gap, keep_clear=KEEP_CLEAR, **kw
    )


@pytest.mark.parametrize("coverage", [0.05, 0.10, 0.20, 0.30])
def test_fill_region_reaches_target_coverage(coverage):
    discs = _fill(coverage)
    summed = sum(d.area for d in discs) / AREA
    assert abs(summed - coverage) <= 0.005
    # Independently: the union's share of the region, measured by shapely.
    measured = coverage_of(discs, REGION)
    assert abs(measured - coverage) <= 0.005
    assert measured == pytest.approx(summed, abs=2e-4)


@pytest.mark.parametrize("coverage", [0.05, 0.20])
def test_fill_region_with_gap_reaches_target(coverage):
    discs = _fill(coverage, gap=0.7)
    assert abs(coverage_of(discs, REGION) - coverage) <= 0.005


def _check_field(discs, gap: float) -> None:
    x0, y0, x1, y1 = REGION
    eps = 1e-9
    for d in discs:
        assert d.r > 0
        assert d.r <= 1.5 + eps
        assert x0 - eps <= d.x - d.r and d.x + d.r <= x1 + eps
        assert y0 - eps <= d.y - d.r and d.y + d.r <= y1 + eps
        for cx, cy, cr in KEEP_CLEAR:
            assert math.hypot(d.x - cx, d.y - cy) >= d.r + cr - eps
    for i, a in enumerate(discs):
        for b in discs[i + 1 :]:
            assert math.hypot(a.x - b.x, a.y - b.y) >= a.r + b.r + gap - eps


@pytest.mark.parametrize(("coverage", "gap"), [(0.2, 0.0), (0.3, 0.0), (0.2, 0.7), (0.1, 2.0)])
def test_fill_region_discs_inside_disjoint_gapped_and_clear(coverage, gap):
    discs = _fill(coverage, gap=gap, seed=5)
    assert len(discs) > 10
    _check_field(discs, gap)


def test_fill_region_keeps_large_and_many_circles_clear():
    # Circles wider than the placement grid's cells, and many small ones.
    clear = [(40.0, 25.0, 9.0)] + [(x, y, 0.9) for x in range(4, 80, 6) for y in (8.0, 42.0)]
    discs = fill_region(random.Random(3), REGION, 0.2, (0.5, 1.5), keep_clear=clear)
    assert len(discs) > 50
    for d in discs:
        for cx, cy, cr in clear:
            assert math.hypot(d.x - cx, d.y - cy) >= d.r + cr


def test_fill_region_radii_drawn_from_range():
    discs = _fill(0.2)
    # Only the last disc may be shrunk below the minimum radius to land on the target.
    assert all(d.r >= 0.5 - 1e-12 for d in discs[:-1])
    rs = [d.r for d in discs]
    assert min(rs[:-1]) < 0.7 and max(rs) > 1.3


def test_fill_region_same_seed_same_discs():
    assert _fill(0.2, seed=9) == _fill(0.2, seed=9)
    assert _fill(0.2, seed=9) != _fill(0.2, seed=10)


def test_fill_region_zero_coverage_is_empty():
    assert _fill(0.0) == []
    assert coverage_of([], REGION) == 0.0


def test_fill_region_unreachable_coverage_raises_with_numbers():
    with pytest.raises(CoverageError) as info:
        fill_region(random.Random(1), (0.0, 0.0, 30.0, 30.0), 0.55, (0.5, 1.5), gap=1.0)
    err = info.value
    assert err.target == 0.55
    assert 0.0 < err.reached < 0.55
    assert err.count > 0
    msg = str(err)
    assert "55.0%" in msg
    assert f"{err.reached:.1%}" in msg
    assert str(err.count) in msg
    assert isinstance(err, ValueError)


def test_fill_region_region_too_small_raises():
    with pytest.raises(CoverageError, match="narrower"):
        fill_region(random.Random(0), (0.0, 0.0, 2.5, 50.0), 0.1, (0.5, 1.5))


def test_coverage_of_counts_overlap_once_and_clips_to_region():
    region = (0.0, 0.0, 10.0, 10.0)
    one = Disc(5.0, 5.0, 1.0)
    assert coverage_of([one], region) == pytest.approx(math.pi / 100, rel=1e-3)
    assert coverage_of([one, one], region) == pytest.approx(math.pi / 100, rel=1e-3)
    # Half outside the region.
    assert coverage_of([Disc(0.0, 5.0, 1.0)], region) == pytest.approx(math.pi / 200, rel=1e-3)


# -- ObstacleIndex ----------------------------------------------------------------------------


def _mixed_obstacles(seed: int):
    r = random.Random(seed)
    obs: list = []
    for _ in range(60):
        obs.append(Disc(r.uniform(-2, 52), r.uniform(-2, 32), r.uniform(0.2, 3.0)))
    for _ in range(10):
        cx, cy = r.uniform(0, 50), r.uniform(0, 30)
        n = r.randint(3, 7)
        ring = []
        for k in range(n):
            a = 2 * math.pi * k / n + r.uniform(-0.2, 0.2)
            rad = r.uniform(0.5, 4.0)
            ring.append((cx + rad * math.cos(a), cy + rad * math.sin(a)))
        obs.append(Polygon(tuple(ring)))
    for _ in range(10):
        a = (r.uniform(0, 50), r.uniform(0, 30))
        b = (a[0] + r.uniform(-10, 10), a[1] + r.uniform(-10, 10))
        obs.append(Segment(a, b, r.uniform(0.0, 0.5)))
    # A wall hugging the border, as the world builds them.
    obs.append(Segment((-0.5, -0.5), (50.5, -0.5), 0.5))
    return obs


@pytest.mark.parametrize(("reach", "cell"), [(5.0, None), (3.0, 1.0), (1.0, 4.0), (8.0, 2.5)])
def test_obstacle_index_candidates_cover_everything_within_reach(reach, cell):
    bounds = (0.0, 0.0, 50.0, 30.0)
    obs = _mixed_obstacles(2)
    idx = ObstacleIndex.build(obs, bounds, reach, cell)
    r = random.Random(6)
    checked = 0
    points = [(r.uniform(0, 50), r.uniform(0, 30)) for _ in range(1500)]
    # Cell borders and the region's corners are the usual off-by-one places.
    c = idx.cell
    points += [(i * c, j * c) for i in range(int(50 / c) + 1) for j in range(int(30 / c) + 1)]
    points += [(50.0, 30.0), (0.0, 30.0), (50.0, 0.0), (49.999999, 29.999999)]
    for px, py in points:
        cell_i = idx.cell_of(px, py)
        discs = set(idx.discs[cell_i])
        others = set(idx.others[cell_i])
        for ob in obs:
            if ob.nearest(px, py)[2] <= reach:
                checked += 1
                if isinstance(ob, Disc):
                    assert (ob.x, ob.y, ob.r) in discs, (px, py, ob)
                else:
                    assert ob in others, (px, py, ob)
    assert checked > 1000


def test_obstacle_index_cells_are_not_everything():
    # The index must actually prune: a far corner's cell does not hold a disc 40 m away.
    obs = [Disc(45.0, 25.0, 1.0), Disc(2.0, 2.0, 1.0)]
    idx = ObstacleIndex.build(obs, (0.0, 0.0, 50.0, 30.0), 5.0)
    assert idx.discs[idx.cell_of(1.0, 1.0)] == ((2.0, 2.0, 1.0),)
    assert idx.discs[idx.cell_of(46.0, 26.0)] == ((45.0, 25.0, 1.0),)
    assert idx.discs[idx.cell_of(25.0, 15.0)] == ()


def test_obstacle_index_grid_shape():
    idx = ObstacleIndex.build([], (0.0, 0.0, 50.0, 30.0), 5.0)
    assert idx.cell == 2.5
    assert (idx.nx, idx.ny) == (20, 12)
    assert len(idx.discs) == len(idx.others) == 240
    idx = ObstacleIndex.build([], (0.0, 0.0, 10.0, 10.0), 1.0)
    assert idx.cell == 1.0  # never below 1 m by default
    idx = ObstacleIndex.build([], (0.0, 0.0, 10.0, 7.0), 1.0, cell=3.0)
    assert (idx.nx, idx.ny) == (4, 3)


def test_obstacle_index_clamps_queries_outside_bounds():
    idx = ObstacleIndex.build([], (10.0, 20.0, 60.0, 50.0), 5.0)
    nx, ny = idx.nx, idx.ny
    assert idx.cell_of(-100.0, -100.0) == 0
    assert idx.cell_of(1e6, 1e6) == nx * ny - 1
    assert idx.cell_of(1e6, -1e6) == nx - 1
    assert idx.cell_of(-1e6, 1e6) == (ny - 1) * nx
    assert idx.cell_of(35.0, -5.0) == idx.cell_of(35.0, 20.0)
    assert idx.cell_of(60.0, 50.0) == nx * ny - 1  # the far corner itself
    for x, y in [(9.0, 30.0), (61.0, 30.0), (30.0, 19.0), (30.0, 51.0)]:
        assert 0 <= idx.cell_of(x, y) < nx * ny


def test_obstacle_index_clamped_query_sees_border_obstacles():
    # A point just outside the bounds still gets the obstacles near the border it is beside.
    disc = Disc(1.0, 15.0, 0.5)
    idx = ObstacleIndex.build([disc], (0.0, 0.0, 50.0, 30.0), 5.0)
    assert (1.0, 15.0, 0.5) in idx.discs[idx.cell_of(-0.2, 15.0)]


def test_obstacle_index_polygon_interior_is_a_candidate():
    # Deep inside a big polygon its boundary is far, but the point is in it: it is listed.
    big = Polygon(((5.0, 5.0), (45.0, 5.0), (45.0, 25.0), (5.0, 25.0)))
    idx = ObstacleIndex.build([big], (0.0, 0.0, 50.0, 30.0), 2.0)
    assert point_in_ring(25.0, 15.0, big.ring)
    assert big in idx.others[idx.cell_of(25.0, 15.0)]


def test_wall_cells_are_kept_for_the_next_world_within_a_byte_budget():
    # the cells of walls and polygons are built once for the worlds of a session (same walls,
    # other discs) and the cache never holds more than its budget, whatever is built
    from ethogram.sim.obstacles import _CellCache

    walls = (Segment((0.0, 0.0), (40.0, 0.0), 0.5), Polygon(((5.0, 5.0), (9.0, 5.0), (7.0, 9.0))))
    one = ObstacleIndex.build([*walls, Disc(20.0, 20.0, 1.0)], (0.0, 0.0, 40.0, 40.0), 3.0)
    two = ObstacleIndex.build([Disc(30.0, 10.0, 1.0), *walls], (0.0, 0.0, 40.0, 40.0), 3.0)
    assert one.others == two.others and any(one.others)
    cache = _CellCache(150_000)
    grids = [(0.0, 0.0, 3.0, 1.5, n, n) for n in (30, 60, 90, 120, 150)]
    first = cache.cells(walls, grids[0])
    assert cache.cells(walls, grids[0]) is first  # a hit
    for g in grids:
        cells = cache.cells(walls, g)
        assert len(cells) == g[4] * g[5]
        assert cache.size <= cache.limit
        assert cache.size == sum(size for _, size in cache.entries.values())
    assert (walls, grids[0]) not in cache.entries  # the oldest went first
    assert (walls, grids[-1]) not in cache.entries  # too large alone: not kept
    assert (walls, grids[-2]) in cache.entries
