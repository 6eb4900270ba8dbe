"""Plain-float 2D geometry for the per-tick path.

Everything here works on Python floats and tuples: small numpy arrays cost 12 to 17 times more
per call than ``math.hypot`` at the sizes a tick deals with (see stack-notes, section 1.6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = [
    "EPS",
    "Point",
    "clip_norm",
    "collision_course",
    "nearest_on_ring",
    "nearest_on_segment",
    "nearest_point_intercept",
    "point_in_ring",
    "unit",
]

Point = tuple[float, float]

#: Lengths below this (metres, or metres per second) count as zero: no direction is defined.
EPS = 1e-9


def unit(dx: float, dy: float) -> Point:
    """The unit vector along ``(dx, dy)``, or ``(0, 0)`` when it has no length or a NaN.

    An infinite component keeps its direction: ``unit(inf, 2)`` is ``(1, 0)``.
    """
    n = math.hypot(dx, dy)
    if n < EPS:
        return (0.0, 0.0)
    if n == math.inf:
        # hypot is inf when a component is infinite, even with a NaN beside it.
        if dx != dx or dy != dy:
            return (0.0, 0.0)
        dx = math.copysign(1.0, dx) if math.isinf(dx) else 0.0
        dy = math.copysign(1.0, dy) if math.isinf(dy) else 0.0
        n = math.hypot(dx, dy)
    elif n != n:
        return (0.0, 0.0)
    return (dx / n, dy / n)


def clip_norm(vx: float, vy: float, limit: float) -> Point:
    """``(vx, vy)`` shortened to length ``limit`` if longer; NaN becomes ``(0, 0)``.

    A NaN in either component is a stop; an infinite component keeps its direction only.
    """
    n = math.hypot(vx, vy)
    if n <= limit:
        return (vx, vy)
    if not math.isfinite(n):
        # hypot(inf, nan) is inf, so test the components, not only the norm.
        if n != n or vx != vx or vy != vy:
            return (0.0, 0.0)
        # An infinite component: keep its direction only.
        vx = math.copysign(1.0, vx) if math.isinf(vx) else 0.0
        vy = math.copysign(1.0, vy) if math.isinf(vy) else 0.0
        n = math.hypot(vx, vy)
    s = limit / n
    return (vx * s, vy * s)


def nearest_on_segment(
    px: float, py: float, ax: float, ay: float, bx: float, by: float
) -> tuple[float, float, float]:
    """The point of segment AB nearest to P, and the fraction ``s`` in [0, 1] along AB."""
    ex, ey = bx - ax, by - ay
    ll = ex * ex + ey * ey
    if ll < EPS * EPS:
        return (ax, ay, 0.0)
    s = ((px - ax) * ex + (py - ay) * ey) / ll
    if s <= 0.0:
        return (ax, ay, 0.0)
    if s >= 1.0:
        return (bx, by, 1.0)
    return (ax + s * ex, ay + s * ey, s)


def nearest_on_ring(px: float, py: float, ring: Sequence[Point]) -> tuple[float, float, float]:
    """The point of a closed ring's boundary nearest to P and its distance ``(qx, qy, d)``."""
    best = (ring[0][0], ring[0][1], math.inf)
    n = len(ring)
    for i in range(n):
        ax, ay = ring[i]
        bx, by = ring[(i + 1) % n]
        qx, qy, _ = nearest_on_segment(px, py, ax, ay, bx, by)
        d = math.hypot(px - qx, py - qy)
        if d < best[2]:
            best = (qx, qy, d)
    return best


def point_in_ring(px: float, py: float, ring: Sequence[Point]) -> bool:
    """Whether P lies inside the closed ring (even-odd rule)."""
    inside = False
    n = len(ring)
    j = n - 1
    for i in range(n):
        xi, yi = ring[i]
        xj, yj = ring[j]
        if (yi > py) != (yj > py) and px < (xj - xi) * (py - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


def collision_course(
    rx: float, ry: float, speed: float, tx: float, ty: float, tvx: float, tvy: float
) -> float | None:
    """The earliest time (s) at which a robot at R moving at ``speed`` can meet a target at T
    moving with constant velocity ``(tvx, tvy)``, or ``None`` when it cannot.

    Solves ``|T + v_T t - R| = v_R t`` (TeamBots ``v_Intercept_v``, with its precedence bug
    corrected): ``a t^2 + b t + c = 0`` with ``a = |v_T|^2 - v_R^2``, ``b = 2 v_T . (T - R)``,
    ``c = |T - R|^2``; the smallest positive root. ``a = 0`` gives ``t = -c / b``.
    """
    dx, dy = tx - rx, ty - ry
    a = tvx * tvx + tvy * tvy - speed * speed
    b = 2.0 * (tvx * dx + tvy * dy)
    c = dx * dx + dy * dy
    if c < EPS * EPS:
        return 0.0
    if abs(a) < 1e-12:
        if b >= 0.0:
            return None
        return -c / b
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return None
    sq = math.sqrt(disc)
    t1 = (-b - sq) / (2.0 * a)
    t2 = (-b + sq) / (2.0 * a)
    lo, hi = (t1, t2) if t1 <= t2 else (t2, t1)
    if lo > 0.0:
        return lo
    if hi > 0.0:
        return hi
    return None


def nearest_point_intercept(
    rx: float, ry: float, speed: float, tx: float, ty: float, tvx: float, tvy: float
) -> tuple[float, float, bool]:
    """The nearest-distance intercept point on a target's path, and whether it is reachable in time.

    With ``u`` the target's unit direction, ``s* = (R - T) . u`` is how far ahead of the target the
    point of its path nearest to the robot lies, ``P = T + max(s*, 0) u`` that point, and
    ``d_min = |(R - T) x u|`` the robot's distance to the path. The robot gets there first when
    ``s* > 0`` and ``d_min / v_R <= s* / |v_T|``. (A reconstruction of the paper's reference [14];
    see domain.md, section 3.) A target that does not move is its own intercept point, reachable.
    """
    vt = math.hypot(tvx, tvy)
    if vt < EPS:
        return (tx, ty, True)
    ux, uy = tvx / vt, tvy / vt
    s = (rx - tx) * ux + (ry - ty) * uy
    d_min = abs((rx - tx) * uy - (ry - ty) * ux)
    if s <= 0.0:
        return (tx, ty, False)
    return (tx + s * ux, ty + s * uy, d_min * vt <= s * speed)
