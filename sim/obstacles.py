"""Static obstacles: discs, polygons and walls; coverage fields; a grid index for nearby queries.

Obstacles are plain geometry here; :mod:`ethogram.sim.world` turns them into pymunk shapes. The
per-tick question "which obstacles are near me?" is answered by :class:`ObstacleIndex`, a uniform
grid whose cells hold every obstacle that comes within the index's reach of the cell: one list
lookup per query, no scan of all obstacles and no pymunk call.
"""

from __future__ import annotations

import math
import random
import re
import sys
from collections import OrderedDict, defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ethogram.sim.errors import UserError
from ethogram.sim.geometry import Point, nearest_on_ring, nearest_on_segment, point_in_ring

__all__ = [
    "MAX_FIELD_DISCS",
    "MAX_FIELD_DRAWS",
    "MIN_POLYGON_AREA",
    "CoverageError",
    "Disc",
    "ObstacleIndex",
    "PlacementError",
    "Polygon",
    "Segment",
    "coverage_of",
    "fill_region",
    "polygon_problem",
    "scatter",
]


@dataclass(frozen=True, slots=True)
class Disc:
    """A circular obstacle: centre ``(x, y)`` and radius ``r``, metres."""

    x: float
    y: float
    r: float

    @property
    def area(self) -> float:
        return math.pi * self.r * self.r

    def nearest(self, px: float, py: float) -> tuple[float, float, float]:
        """The boundary point nearest to P and its distance from P (0 inside)."""
        dx, dy = px - self.x, py - self.y
        d = math.hypot(dx, dy)
        if d <= self.r:
            return (px, py, 0.0)
        s = self.r / d
        return (self.x + dx * s, self.y + dy * s, d - self.r)

    def bounds(self) -> tuple[float, float, float, float]:
        return (self.x - self.r, self.y - self.r, self.x + self.r, self.y + self.r)


@dataclass(frozen=True, slots=True)
class Polygon:
    """A polygonal obstacle given by its ring of vertices (any winding, convex or not), metres."""

    ring: tuple[Point, ...]

    def nearest(self, px: float, py: float) -> tuple[float, float, float]:
        """The boundary point nearest to P and its distance from P (0 inside, like Disc)."""
        if point_in_ring(px, py, self.ring):
            return (px, py, 0.0)
        return nearest_on_ring(px, py, self.ring)

    def bounds(self) -> tuple[float, float, float, float]:
        xs = [p[0] for p in self.ring]
        ys = [p[1] for p in self.ring]
        return (min(xs), min(ys), max(xs), max(ys))


@dataclass(frozen=True, slots=True)
class Segment:
    """A wall: the segment from ``a`` to ``b`` with half-thickness ``radius``, metres."""

    a: Point
    b: Point
    radius: float = 0.0

    def nearest(self, px: float, py: float) -> tuple[float, float, float]:
        """The surface point nearest to P and its distance from P."""
        qx, qy, _ = nearest_on_segment(px, py, self.a[0], self.a[1], self.b[0], self.b[1])
        dx, dy = px - qx, py - qy
        d = math.hypot(dx, dy)
        if d <= self.radius:
            return (px, py, 0.0)
        s = self.radius / d
        return (qx + dx * s, qy + dy * s, d - self.radius)

    def bounds(self) -> tuple[float, float, float, float]:
        r = self.radius
        return (
            min(self.a[0], self.b[0]) - r,
            min(self.a[1], self.b[1]) - r,
            max(self.a[0], self.b[0]) + r,
            max(self.a[1], self.b[1]) + r,
        )


Obstacle = Disc | Polygon | Segment


#: Most cells of an obstacle index: a larger world gets wider cells.
MAX_INDEX_CELLS = 1 << 18
#: Most discs a coverage field may hold: its physics shapes and grid index take about a second
#: to build at this size.
MAX_FIELD_DISCS = 10_000
#: Most draws a fill may take before it gives up, so a jammed or enormous field fails in a
#: couple of seconds, never minutes.
MAX_FIELD_DRAWS = 200_000


class CoverageError(UserError, ValueError):
    """A coverage field could not be filled to its target; says how far it got."""

    def __init__(self, target: float, reached: float, count: int, reason: str) -> None:
        self.target = target
        self.reached = reached
        self.count = count
        got = f"; reached {reached:.1%} with {count} discs" if count else ""
        super().__init__(f"coverage {target:.1%} cannot be reached: {reason}{got}")


def fill_region(
    rng: random.Random,
    region: tuple[float, float, float, float],
    coverage: float,
    radius: tuple[float, float],
    *,
    gap: float = 0.0,
    keep_clear: Iterable[tuple[float, float, float]] = (),
    max_failures: int = 5000,
    tolerance: float = 0.005,
) -> list[Disc]:
    """Random non-overlapping discs inside ``region`` until they cover ``coverage`` of its area.

    MissionLab's ``fill_region``: draw a radius uniformly in ``radius`` (m) and a centre so the
    disc lies inside ``region`` (``x0, y0, x1, y1``, m); keep it when it is at least ``gap`` (m)
    from every disc placed so far and clear of every ``keep_clear`` circle ``(x, y, r)``; stop
    when the discs' area reaches ``coverage`` (a fraction, 0 to 1) of the region's. The last disc
    is shrunk to land on the target, so the reached coverage is within ``tolerance`` of it.

    Raises :class:`CoverageError` after ``max_failures`` consecutive rejected draws (the field is
    jammed: lower the coverage, the gap or the radii), when the field would need more than
    :data:`MAX_FIELD_DISCS` discs, or after :data:`MAX_FIELD_DRAWS` draws in all.
    """
    x0, y0, x1, y1 = region
    width, height = x1 - x0, y1 - y0
    r_min, r_max = radius
    if not (r_min > 0.0 and width > 2 * r_max and height > 2 * r_max):
        raise CoverageError(coverage, 0.0, 0, "the region is narrower than the largest disc")
    target = coverage * width * height
    mean_area = math.pi * (r_min * r_min + r_min * r_max + r_max * r_max) / 3.0
    if target / mean_area > MAX_FIELD_DISCS:
        raise CoverageError(
            coverage,
            0.0,
            0,
            f"it would take about {target / mean_area:,.0f} discs of radius {r_min:g} to "
            f"{r_max:g} m, more than the {MAX_FIELD_DISCS:,} a field may hold (raise the radii, "
            "or lower the coverage or the region)",
        )
    clear = _ClearGrid(keep_clear, r_max + gap)
    cell = 2.0 * r_max + gap
    grid: dict[tuple[int, int], list[Disc]] = {}
    discs: list[Disc] = []
    covered = 0.0
    failures = 0
    draws = 0
    while target - covered > tolerance * width * height * 0.5:
        draws += 1
        if draws > MAX_FIELD_DRAWS or len(discs) >= MAX_FIELD_DISCS:
            raise CoverageError(
                coverage,
                covered / (width * height),
                len(discs),
                f"{MAX_FIELD_DRAWS:,} draws placed too few discs (the field is nearly jammed)"
                if draws > MAX_FIELD_DRAWS
                else f"a field holds at most {MAX_FIELD_DISCS:,} discs",
            )
        r = rng.uniform(r_min, r_max)
        remaining = target - covered
        if math.pi * r * r > remaining:
            r = math.sqrt(remaining / math.pi)
        x = rng.uniform(x0 + r, x1 - r)
        y = rng.uniform(y0 + r, y1 - r)
        if clear.fits(x, y, r) and _fits(x, y, r, gap, grid, cell):
            disc = Disc(x, y, r)
            discs.append(disc)
            grid.setdefault((int(x // cell), int(y // cell)), []).append(disc)
            covered += disc.area
            failures = 0
        else:
            failures += 1
            if failures >= max_failures:
                raise CoverageError(
                    coverage,
                    covered / (width * height),
                    len(discs),
                    f"{max_failures} draws in a row found no free place (the field is jammed)",
                )
    return discs


class _ClearGrid:
    """The circles a field keeps clear of, in a grid whose cells are as wide as the largest
    circle plus the largest disc, so a disc can only touch circles of its own and the eight
    neighbouring cells."""

    __slots__ = ("cell", "cells")

    def __init__(self, circles: Iterable[tuple[float, float, float]], r_max: float) -> None:
        items = list(circles)
        self.cell = max((cr for _, _, cr in items), default=0.0) + r_max
        self.cells: dict[tuple[int, int], list[tuple[float, float, float]]] = {}
        for c in items:
            self.cells.setdefault((int(c[0] // self.cell), int(c[1] // self.cell)), []).append(c)

    def fits(self, x: float, y: float, r: float) -> bool:
        if not self.cells:
            return True
        i, j = int(x // self.cell), int(y // self.cell)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                for cx, cy, cr in self.cells.get((i + di, j + dj), ()):
                    if math.hypot(x - cx, y - cy) < r + cr:
                        return False
        return True


def _fits(
    x: float,
    y: float,
    r: float,
    gap: float,
    grid: dict[tuple[int, int], list[Disc]],
    cell: float,
) -> bool:
    i, j = int(x // cell), int(y // cell)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for d in grid.get((i + di, j + dj), ()):
                if math.hypot(x - d.x, y - d.y) < r + d.r + gap:
                    return False
    return True


#: Smallest area of a polygonal obstacle, m^2 (a 1 cm square): below it the physics and the
#: triangulation have nothing to hold on to.
MIN_POLYGON_AREA = 1e-4


def polygon_problem(ring: Sequence[Point]) -> str | None:
    """What makes ``ring`` unusable as an obstacle, or ``None``: it must enclose at least
    :data:`MIN_POLYGON_AREA` and be simple (no edge crossing or touching another)."""
    import shapely

    poly = shapely.Polygon(ring)
    if shapely.MultiPoint(ring).convex_hull.area < MIN_POLYGON_AREA:
        return (
            f"the polygon encloses less than {MIN_POLYGON_AREA:g} m^2: its vertices are (nearly) "
            "in a line or too close together"
        )
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        m = re.search(r"\[(\S+) (\S+)\]", reason)
        at = f" at ({float(m.group(1)):g}, {float(m.group(2)):g})" if m else ""
        return (
            f"the polygon's edges cross or touch{at}: list its vertices in order around it, "
            "each once"
        )
    if poly.area < MIN_POLYGON_AREA:
        return (
            f"the polygon encloses {poly.area:.3g} m^2, less than {MIN_POLYGON_AREA:g}: it is "
            "too thin"
        )
    return None


class PlacementError(UserError, ValueError):
    """Objects could not be scattered clear of the obstacles; says how many were placed."""


#: Draws :func:`scatter` may take per point, and in all.
MAX_PLACEMENT_TRIES = 1000
MAX_PLACEMENT_DRAWS = 200_000


def scatter(
    rng: random.Random,
    region: tuple[float, float, float, float],
    count: int,
    clearance: float,
    obstacles: Sequence[Obstacle],
) -> list[Point]:
    """``count`` random points in ``region`` (``x0, y0, x1, y1``), each ``clearance`` m clear of
    every obstacle: a point is drawn uniformly until it fits, at most
    :data:`MAX_PLACEMENT_TRIES` times per point and :data:`MAX_PLACEMENT_DRAWS` in all, else
    :class:`PlacementError`. Obstacles are looked up in a grid index, so a draw costs the
    obstacles near it, not all of them."""
    x0, y0, x1, y1 = region
    index = ObstacleIndex.build(obstacles, region, clearance) if obstacles else None
    out: list[Point] = []
    draws = 0
    for k in range(count):
        for _ in range(MAX_PLACEMENT_TRIES):
            draws += 1
            if draws > MAX_PLACEMENT_DRAWS:
                raise PlacementError(
                    f"placed {k} of {count} points {clearance:g} m clear of the obstacles in "
                    f"{MAX_PLACEMENT_DRAWS:,} draws; lower the count or enlarge the region"
                )
            x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
            if index is None or _clear_of(index, x, y, clearance):
                break
        else:
            raise PlacementError(
                f"found no place {clearance:g} m clear of the obstacles for point {k} of "
                f"{count} in {MAX_PLACEMENT_TRIES} draws; enlarge the region or move obstacles"
            )
        out.append((x, y))
    return out


def _clear_of(index: ObstacleIndex, x: float, y: float, clearance: float) -> bool:
    c = index.cell_of(x, y)
    for ox, oy, r in index.discs[c]:
        d = math.hypot(x - ox, y - oy)
        if (d - r if d > r else 0.0) < clearance:
            return False
    return all(ob.nearest(x, y)[2] >= clearance for ob in index.others[c])


def coverage_of(discs: Sequence[Disc], region: tuple[float, float, float, float]) -> float:
    """The share of ``region`` covered by the union of ``discs``, measured with shapely.

    Overlaps count once and parts outside the region not at all, so for a field from
    :func:`fill_region` this equals the discs' summed area over the region's (to about 1e-4,
    the polygonal approximation of each disc).
    """
    import numpy as np
    import shapely

    box = shapely.box(*region)
    if not discs:
        return 0.0
    centres = shapely.points(np.array([(d.x, d.y) for d in discs]))
    polys = shapely.buffer(centres, np.array([d.r for d in discs]), quad_segs=64)
    return float(shapely.union_all(polys).intersection(box).area / box.area)


def _other_cells(
    obstacles: tuple[Polygon | Segment, ...], grid: tuple[float, float, float, float, int, int]
) -> tuple[tuple[Polygon | Segment, ...], ...]:
    """Per cell of the grid ``(x0, y0, reach, cell, nx, ny)``, the ``obstacles`` (walls,
    polygons: not discs) whose bounds come within ``reach`` of it, in their order (what
    :data:`_OTHER_CELLS` keeps)."""
    x0, y0, reach, cell, nx, ny = grid
    other_cells: defaultdict[int, list[Polygon | Segment]] = defaultdict(list)
    for ob in obstacles:
        bx0, by0, bx1, by1 = ob.bounds()
        j0 = max(0, int((by0 - reach - y0) // cell))
        j1 = min(ny - 1, int((by1 + reach - y0) // cell))
        i0 = max(0, int((bx0 - reach - x0) // cell))
        i1 = min(nx - 1, int((bx1 + reach - x0) // cell))
        for i in range(i0, i1 + 1):  # _cell_distance, with the bounds computed once
            cx0 = x0 + i * cell
            dx = max(cx0 - bx1, 0.0, bx0 - (cx0 + cell))
            for j in range(j0, j1 + 1):
                cy0 = y0 + j * cell
                if math.hypot(dx, max(cy0 - by1, 0.0, by0 - (cy0 + cell))) <= reach:
                    other_cells[j * nx + i].append(ob)
    out: list[tuple[Polygon | Segment, ...]] = [()] * (nx * ny)
    for k, o in other_cells.items():
        out[k] = tuple(o)
    return tuple(out)


#: Most bytes :data:`_OTHER_CELLS` keeps (about 4 MB: the cells of ten 1000-agent worlds of
#: the scaling benchmark, or one world of the largest grid, :data:`MAX_INDEX_CELLS`, whose
#: pointers alone take 2 MB).
MAX_CACHED_CELL_BYTES = 4 << 20


class _CellCache:
    """:func:`_other_cells` by its arguments, least recently used first out, at most
    ``limit`` bytes in all (the tuples of cells, by ``sys.getsizeof``; an answer larger than
    that is not kept). The worlds of a session's scenarios and evaluation differ in their
    fields' discs, not in their walls and polygons: each such world after the first finds its
    cells here."""

    __slots__ = ("entries", "limit", "size")

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.entries: OrderedDict[Any, tuple[tuple[tuple[Polygon | Segment, ...], ...], int]]
        self.entries = OrderedDict()
        #: Bytes held now.
        self.size = 0

    def cells(
        self,
        obstacles: tuple[Polygon | Segment, ...],
        grid: tuple[float, float, float, float, int, int],
    ) -> tuple[tuple[Polygon | Segment, ...], ...]:
        key = (obstacles, grid)
        try:
            hit = self.entries.get(key)
        except TypeError:  # an obstacle that cannot be hashed (a plugin's): not kept
            return _other_cells(obstacles, grid)
        if hit is not None:
            self.entries.move_to_end(key)
            return hit[0]
        cells = _other_cells(obstacles, grid)
        size = sys.getsizeof(cells) + sum(sys.getsizeof(c) for c in cells if c)
        if size <= self.limit:
            self.entries[key] = (cells, size)
            self.size += size
            while self.size > self.limit:
                _, (_, old) = self.entries.popitem(last=False)
                self.size -= old
        return cells

    def clear(self) -> None:
        self.entries.clear()
        self.size = 0


#: The cells of walls and polygons of the grids built so far in this process.
_OTHER_CELLS = _CellCache(MAX_CACHED_CELL_BYTES)


@dataclass(slots=True)
class ObstacleIndex:
    """A uniform grid over the world for "obstacles near P" queries.

    Each cell holds the obstacles whose boundary comes within ``reach`` metres of some point of the
    cell. A query at P returns the candidates of P's cell: every obstacle within ``reach`` of P is
    among them (some may be farther; callers check distances). Queries outside the grid clamp to the
    border cells. Discs are kept as ``(x, y, r)`` tuples for the fast path, other obstacles as
    objects with a ``nearest(px, py)`` method.
    """

    bounds: tuple[float, float, float, float]
    reach: float
    cell: float
    nx: int = 0
    ny: int = 0
    discs: list[tuple[tuple[float, float, float], ...]] = field(default_factory=list)
    others: list[tuple[Polygon | Segment, ...]] = field(default_factory=list)

    @classmethod
    def build(
        cls,
        obstacles: Sequence[Obstacle],
        bounds: tuple[float, float, float, float],
        reach: float,
        cell: float | None = None,
    ) -> ObstacleIndex:
        """The index of ``obstacles`` over ``bounds`` for queries within ``reach`` m. Cells are
        ``reach / 2`` wide (at least 1 m), and wider when the grid would exceed
        :data:`MAX_INDEX_CELLS` cells (a large world)."""
        x0, y0, x1, y1 = bounds
        if cell is None:
            cell = max(1.0, reach / 2.0, math.sqrt((x1 - x0) * (y1 - y0) / MAX_INDEX_CELLS))
        nx = max(1, math.ceil((x1 - x0) / cell))
        ny = max(1, math.ceil((y1 - y0) / cell))
        while nx * ny > MAX_INDEX_CELLS:  # rounding up the counts can overshoot the cap
            cell *= 1.01
            nx = max(1, math.ceil((x1 - x0) / cell))
            ny = max(1, math.ceil((y1 - y0) / cell))
        # Only the cells something reaches get a list: most of a large world's are empty.
        disc_cells: defaultdict[int, list[tuple[float, float, float]]] = defaultdict(list)
        walls: list[Polygon | Segment] = []
        for ob in obstacles:
            if not isinstance(ob, Disc):
                walls.append(ob)
                continue
            _, by0, _, by1 = ob.bounds()
            j0 = max(0, int((by0 - reach - y0) // cell))
            j1 = min(ny - 1, int((by1 + reach - y0) // cell))
            # Row by row, the cells within reach form one run: those whose span meets
            # [x - hx, x + hx], hx the half-chord of the disc grown by reach at the row's
            # nearest height (a little wider, so rounding never drops a cell).
            item = (ob.x, ob.y, ob.r)
            grown = ob.r + reach
            for j in range(j0, j1 + 1):
                cy0 = y0 + j * cell
                dy = max(cy0 - ob.y, 0.0, ob.y - (cy0 + cell))
                if dy > grown:
                    continue
                hx = math.sqrt(grown * grown - dy * dy) * (1 + 1e-9) + 1e-9
                i0 = max(0, int((ob.x - hx - x0) // cell))
                i1 = min(nx - 1, int((ob.x + hx - x0) // cell))
                row = j * nx
                for i in range(i0, i1 + 1):
                    disc_cells[row + i].append(item)
        discs: list[tuple[tuple[float, float, float], ...]] = [()] * (nx * ny)
        for k, c in disc_cells.items():
            discs[k] = tuple(c)
        others = list(_OTHER_CELLS.cells(tuple(walls), (x0, y0, reach, cell, nx, ny)))
        return cls(bounds=bounds, reach=reach, cell=cell, nx=nx, ny=ny, discs=discs, others=others)

    def cell_of(self, x: float, y: float) -> int:
        """The index of the cell holding P, clamped to the grid."""
        b, c, nx, ny = self.bounds, self.cell, self.nx, self.ny
        i = int((x - b[0]) // c)
        j = int((y - b[1]) // c)
        i = 0 if i < 0 else (nx - 1 if i >= nx else i)
        j = 0 if j < 0 else (ny - 1 if j >= ny else j)
        return j * nx + i

    def querier(self) -> Callable[[float, float], list[tuple[float, float, float]]]:
        """:meth:`near` as a function of its own, over the index's fields bound once (the tick
        path's: it asks for every agent every tick). Same answers, in the same order."""
        bx, by = self.bounds[0], self.bounds[1]
        w, nx, ny, reach = self.cell, self.nx, self.ny, self.reach
        lastx, lasty = nx - 1, ny - 1
        discs, others = self.discs, self.others
        hypot = math.hypot

        def near(px: float, py: float) -> list[tuple[float, float, float]]:
            i = int((px - bx) // w)
            j = int((py - by) // w)
            c = (lasty if j >= ny else (0 if j < 0 else j)) * nx + (
                lastx if i >= nx else (0 if i < 0 else i)
            )
            out: list[tuple[float, float, float]] = []
            for ox, oy, r in discs[c]:
                dx, dy = px - ox, py - oy
                d = hypot(dx, dy)
                if d > r:
                    if d - r <= reach:
                        s = r / d
                        out.append((ox + dx * s, oy + dy * s, d - r))
                else:
                    out.append((px, py, 0.0))
            walls = others[c]
            if walls:
                for ob in walls:
                    q = ob.nearest(px, py)
                    if q[2] <= reach:
                        out.append(q)
            return out

        return near

    def near(self, px: float, py: float) -> list[tuple[float, float, float]]:
        """The obstacles within ``reach`` of P: ``(qx, qy, d)`` each, ``q`` the boundary point
        nearest to P and ``d`` (m) the distance to it (0 inside), in the order of the index's
        obstacles (discs first). Runs for every agent every tick."""
        # self.cell_of(px, py), inlined
        b, w, nx, ny = self.bounds, self.cell, self.nx, self.ny
        i = int((px - b[0]) // w)
        j = int((py - b[1]) // w)
        c = (ny - 1 if j >= ny else (0 if j < 0 else j)) * nx + (
            nx - 1 if i >= nx else (0 if i < 0 else i)
        )
        reach = self.reach
        hypot = math.hypot
        out: list[tuple[float, float, float]] = []
        append = out.append
        for ox, oy, r in self.discs[c]:
            dx, dy = px - ox, py - oy
            d = hypot(dx, dy)
            if d > r:
                if d - r <= reach:
                    s = r / d
                    append((ox + dx * s, oy + dy * s, d - r))
            else:
                append((px, py, 0.0))
        others = self.others[c]
        if others:
            for ob in others:
                q = ob.nearest(px, py)
                if q[2] <= reach:
                    append(q)
        return out
