"""Roads: polylines with a width that agents follow (the ``stay_on_path`` schema).

A road is map knowledge, not a sensed object: an agent knows where the roads are, as a driver
knows the map. Direction of travel is the order of the road's points.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ethogram.sim.geometry import EPS, Point, nearest_on_segment

__all__ = ["Road", "RoadPoint"]


class RoadPoint(NamedTuple):
    """Where an agent stands relative to a road.

    ``(qx, qy)`` is the nearest centreline point, ``distance`` the distance to it (m), ``(tx, ty)``
    the unit tangent in the direction of travel there, ``along`` the arc length from the road's
    start to the nearest point (m), and ``at_end`` whether that point is the road's last point.
    """

    qx: float
    qy: float
    distance: float
    tx: float
    ty: float
    along: float
    at_end: bool


_hypot = math.hypot
#: nearest_on_segment's test of a degenerate segment, and what counts as a finite distance.
_EPS2, _FAR = EPS * EPS, math.inf - EPS

#: :meth:`Road.nearest`'s plain tuple: a :class:`RoadPoint`'s fields.
_Located = tuple[float, float, float, float, float, float, bool]


@dataclass(frozen=True, slots=True)
class Road:
    """A named polyline road: points in travel order (m) and its full ``width`` (m, default 4).

    Consecutive repeated points are dropped; at least two distinct points must remain.
    """

    name: str
    points: tuple[Point, ...]
    width: float = 4.0
    _lengths: tuple[float, ...] = field(default=(), repr=False, compare=False)
    #: Per segment: its ends, unit tangent, length and arc length at its start.
    _segments: tuple[tuple[float, ...], ...] = field(default=(), repr=False, compare=False)
    #: A straight road's one segment as :meth:`nearest` reads it: its ends, their difference
    #: and its squared length, unit tangent, length and arc length at its start (else None).
    _line: tuple[float, ...] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        # A repeated point is a zero-length segment with no direction of its own: drop it, so
        # every segment has a tangent and ``locate`` never has to make one up.
        pts: list[Point] = []
        for p in self.points:
            if not pts or math.hypot(p[0] - pts[-1][0], p[1] - pts[-1][1]) >= EPS:
                pts.append(p)
        if len(pts) < 2:
            raise ValueError(f"road {self.name!r} needs at least two points (distinct ones)")
        if len(pts) != len(self.points):
            object.__setattr__(self, "points", tuple(pts))
        cum = [0.0]
        for (ax, ay), (bx, by) in itertools.pairwise(pts):
            cum.append(cum[-1] + math.hypot(bx - ax, by - ay))
        object.__setattr__(self, "_lengths", tuple(cum))
        segments = []
        for i, ((ax, ay), (bx, by)) in enumerate(itertools.pairwise(pts)):
            seg = math.hypot(bx - ax, by - ay)
            tx, ty = ((bx - ax) / seg, (by - ay) / seg) if seg > EPS else (1.0, 0.0)
            segments.append((ax, ay, bx, by, tx, ty, seg, cum[i]))
        object.__setattr__(self, "_segments", tuple(segments))
        if len(segments) == 1:
            ax, ay, bx, by, tx, ty, seg, along = segments[0]
            ex, ey = bx - ax, by - ay
            line = (ax, ay, bx, by, ex, ey, ex * ex + ey * ey, tx, ty, seg, along)
            object.__setattr__(self, "_line", line)

    @property
    def length(self) -> float:
        """Total centreline length, m."""
        return self._lengths[-1]

    @property
    def end(self) -> Point:
        return self.points[-1]

    def locate(self, px: float, py: float) -> RoadPoint:
        """The nearest centreline point to P with the road's tangent there."""
        return RoadPoint(*self.nearest(px, py))

    def nearest(self, px: float, py: float) -> _Located:
        """:meth:`locate`'s answer as a plain tuple ``(qx, qy, distance, tx, ty, along,
        at_end)``, for the tick path."""
        line = self._line
        if line is not None:  # a straight road: the loop below, without the loop
            ax, ay, bx, by, ex, ey, ll, tx, ty, seg, along = line
            # nearest_on_segment(px, py, ax, ay, bx, by), inline (the tick path's)
            if ll < _EPS2:
                qx, qy, s = ax, ay, 0.0
            else:
                s = ((px - ax) * ex + (py - ay) * ey) / ll
                if s <= 0.0:
                    qx, qy, s = ax, ay, 0.0
                elif s >= 1.0:
                    qx, qy, s = bx, by, 1.0
                else:
                    qx, qy = ax + s * ex, ay + s * ey
            d = _hypot(px - qx, py - qy)
            if d < _FAR:
                return (qx, qy, d, tx, ty, along + s * seg, s >= 1.0)
            return (ax, ay, math.inf, tx, ty, along + 0.0 * seg, False)
        segments = self._segments
        hypot = _hypot
        best_d = math.inf
        best_q = (segments[0][0], segments[0][1])
        best_i, best_s = 0, 0.0
        for i, (ax, ay, bx, by, _, _, _, _) in enumerate(segments):
            qx, qy, s = nearest_on_segment(px, py, ax, ay, bx, by)
            d = hypot(px - qx, py - qy)
            if d < best_d - EPS:
                best_d = d
                best_q = (qx, qy)
                best_i, best_s = i, s
        _, _, _, _, tx, ty, seg, along = segments[best_i]
        at_end = best_i == len(segments) - 1 and best_s >= 1.0
        return (best_q[0], best_q[1], best_d, tx, ty, along + best_s * seg, at_end)
