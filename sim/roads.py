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


@dataclass(frozen=True, slots=True)
class Road:
    """A named polyline road: points in travel order (m) and its full ``width`` (m, default 4).

    Consecutive repeated points are dropped; at least two distinct points must remain.
    """

    name: str
    points: tuple[Point, ...]
    width: float = 4.0
    _lengths: tuple[float, ...] = field(default=(), repr=False, compare=False)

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

    @property
    def length(self) -> float:
        """Total centreline length, m."""
        return self._lengths[-1]

    @property
    def end(self) -> Point:
        return self.points[-1]

    def locate(self, px: float, py: float) -> RoadPoint:
        """The nearest centreline point to P with the road's tangent there."""
        pts = self.points
        best_d = math.inf
        best: tuple[float, float, int, float] = (pts[0][0], pts[0][1], 0, 0.0)
        for i in range(len(pts) - 1):
            ax, ay = pts[i]
            bx, by = pts[i + 1]
            qx, qy, s = nearest_on_segment(px, py, ax, ay, bx, by)
            d = math.hypot(px - qx, py - qy)
            if d < best_d - EPS:
                best_d = d
                best = (qx, qy, i, s)
        qx, qy, i, s = best
        ax, ay = pts[i]
        bx, by = pts[i + 1]
        seg = math.hypot(bx - ax, by - ay)
        tx, ty = ((bx - ax) / seg, (by - ay) / seg) if seg > EPS else (1.0, 0.0)
        along = self._lengths[i] + s * seg
        return RoadPoint(qx, qy, best_d, tx, ty, along, i == len(pts) - 2 and s >= 1.0)
