"""The standard motor schemas (Arkin 1989; MissionLab and TeamBots as the anchors built them).

Each builder below binds its parameters and returns ``f(percept) -> (x, y)``. Magnitudes are
fractions of the agent's top speed. Distances to obstacles and agents are *clearances*, surface
to surface: the distance between centres minus both radii.

The repulsive schemas share one profile (Arkin's, in MissionLab's parametrisation): with ``c``
the clearance, ``m`` the safety margin and ``s`` the sphere (the width of the band of influence
beyond the margin),

    0                     if c > m + s
    (m + s - c) / s       if m < c <= m + s     (1 at the margin, 0 at the outer edge)
    BIG                   if c <= m             (BIG = 1e9: effectively infinite, but finite)

pointing from the obstacle's nearest point through the agent, summed over everything in range.
"""

from __future__ import annotations

import functools
import math
from typing import Annotated, Any, Literal

from pydantic import model_validator

from ethogram.assemblages.base import ZERO, SchemaFn, Vector, motor_schema
from ethogram.sim import rng
from ethogram.sim.geometry import EPS, collision_course, nearest_point_intercept
from ethogram.sim.params import (
    MAX_COUNT,
    MAX_GAIN,
    Angle,
    BuildContext,
    Distance,
    Flag,
    Length,
    Location,
    Params,
    Ref,
    Speed,
    Targeted,
    bounded,
    param,
)
from ethogram.sim.percept import Percept, Sensed

__all__ = ["BIG", "repulsion"]

#: The "infinite" repulsion inside a safety margin (finite, so sums never become NaN).
BIG = 1e9

_TWO_PI = 2.0 * math.pi
_hypot = math.hypot


def repulsion(clearance: float, margin: float, sphere: float) -> float:
    """The shared repulsive profile (see the module docstring)."""
    if clearance > margin + sphere:
        return 0.0
    if clearance <= margin:
        return BIG
    return (margin + sphere - clearance) / sphere


def _heading(p: Percept) -> Vector:
    return (math.cos(p.heading), math.sin(p.heading))


#: A gain of the road-following schema (never negative).
PathGain = bounded(ge=0, le=MAX_GAIN)


# -- move_to_goal -------------------------------------------------------------------------------
class MoveToGoalParams(Params):
    goal: Location = param(..., "the goal: [x, y] or the name of a place", unit="m")
    success_radius: Distance = param(0.1, "no pull within this distance of the goal", unit="m")
    slow_radius: Distance = param(
        0.0, "if larger than success_radius, the pull falls linearly to 0 inside it", unit="m"
    )


@motor_schema("move_to_goal", MoveToGoalParams)
def move_to_goal(pr: MoveToGoalParams, ctx: BuildContext) -> SchemaFn:
    """Attraction toward a fixed goal.

    Unit vector from the agent toward ``goal``; 0 within ``success_radius`` (m, default 0.1). With
    ``slow_radius`` (m, default 0: off) larger than ``success_radius`` the magnitude falls
    linearly from 1 at ``slow_radius`` to 0 at ``success_radius`` (TeamBots'
    ``v_LinearAttraction_v``), so the agent slows down as it arrives. Use it to go to a place;
    pair it with ``AtGoal`` to leave the state on arrival.
    """
    gx, gy = ctx.point(pr.goal)
    sr = pr.success_radius
    slow = pr.slow_radius if pr.slow_radius > sr else 0.0

    def f(p: Percept) -> Vector:
        dx, dy = gx - p.x, gy - p.y
        d = _hypot(dx, dy)
        if d <= sr or d < EPS:
            return ZERO
        if slow and d < slow:
            m = (d - sr) / (slow - sr) / d
            return (dx * m, dy * m)
        return (dx / d, dy / d)

    f.marker = lambda p: (gx, gy)  # type: ignore[attr-defined]
    return f


# -- avoid_obstacles ----------------------------------------------------------------------------
class AvoidObstaclesParams(Params):
    sphere: Length = param(3.0, "width of the band of influence beyond the margin", unit="m")
    safety_margin: Distance = param(
        0.5, "clearance below which repulsion is (effectively) infinite", unit="m"
    )
    cap: Flag = param(
        False,
        "TeamBots variant: if the sum is longer than 1, shorten it to the largest single "
        "repulsion, so a wall of many hits repels no more than its nearest point",
    )


@motor_schema(
    "avoid_obstacles", AvoidObstaclesParams, reach=lambda pr: pr.sphere + pr.safety_margin
)
def avoid_obstacles(pr: AvoidObstaclesParams, ctx: BuildContext) -> SchemaFn:
    """Repulsion from static obstacles (Arkin's avoid-static-obstacle).

    For each obstacle with clearance ``c`` (the distance from the agent's surface to the obstacle's
    boundary): the shared repulsive profile with ``safety_margin`` (m, default 0.5) and ``sphere``
    (m, default 3.0), pointing from the obstacle's nearest point through the agent, summed over
    obstacles. ``cap`` (default false) selects TeamBots' capped sum. Obstacles come from the
    world's grid index, never a scan of all obstacles.
    """
    sphere, margin, cap = pr.sphere, pr.safety_margin, pr.cap
    outer = margin + sphere

    def f(p: Percept) -> Vector:
        px, py, rad = p.x, p.y, p.radius
        sx = sy = 0.0
        top = 0.0
        # p.obstacles(), its per-tick cache inline (every agent's tick runs this)
        if p._obstacles_tick == p.stamp:
            obstacles = p._obstacles
        else:
            obstacles = p._obstacles = p._near(px, py)
            p._obstacles_tick = p.stamp
        for qx, qy, d in obstacles:
            c = d - rad
            if c > outer or d < EPS:
                continue
            m = BIG if c <= margin else (outer - c) / sphere
            k = m / d
            sx += (px - qx) * k
            sy += (py - qy) * k
            if m > top:
                top = m
        if cap:
            n = _hypot(sx, sy)
            if n > 1.0:
                k = top / n
                return (sx * k, sy * k)
        return (sx, sy)

    return f


# -- avoid_agents -------------------------------------------------------------------------------
class AvoidAgentsParams(Params):
    sphere: Length = param(2.0, "width of the band of influence beyond the margin", unit="m")
    safety_margin: Distance = param(0.3, "clearance of infinite repulsion", unit="m")
    class_: Annotated[str | None, Ref("class")] = param(
        None, "only agents of this class (default: every sensed agent)", alias="class"
    )


@motor_schema("avoid_agents", AvoidAgentsParams)
def avoid_agents(pr: AvoidAgentsParams, ctx: BuildContext) -> SchemaFn:
    """Repulsion from the other agents the sensor detects (MissionLab's avoid-robots).

    The shared repulsive profile over the clearance to each sensed agent (sensed distance minus
    both radii), with ``safety_margin`` (m, default 0.3) and ``sphere`` (m, default 2.0), pointing
    from the other agent's sensed centre through this one, summed. ``class`` limits it to agents
    of one class. Only what the sensor reports counts: noise and dropouts reach this schema.
    """
    sphere, margin, kind = pr.sphere, pr.safety_margin, pr.class_
    outer = margin + sphere

    def f(p: Percept) -> Vector:
        sensed = p.sensed
        if not sensed:  # alone: most ticks of a sparse crowd
            return ZERO
        px, py, rad = p.x, p.y, p.radius
        sx = sy = 0.0
        for s in sensed.values():
            if kind is not None and s.kind != kind:
                continue
            d = s.distance
            c = d - s.radius - rad
            if c > outer or d < EPS:
                continue
            k = (BIG if c <= margin else (outer - c) / sphere) / d
            sx += (px - s.x) * k
            sy += (py - s.y) * k
        return (sx, sy)

    return f


# -- move_away ----------------------------------------------------------------------------------
class MoveAwayParams(Targeted):
    sphere: Length = param(10.0, "width of the band of influence beyond the margin", unit="m")
    safety_margin: Distance = param(0.0, "clearance of infinite repulsion", unit="m")


@motor_schema("move_away", MoveAwayParams)
def move_away(pr: MoveAwayParams, ctx: BuildContext) -> SchemaFn:
    """Repulsion from a sensed target (``target``) or from every sensed thing of a ``class``.

    The shared repulsive profile over the clearance to each, with ``safety_margin`` (m, default 0)
    and ``sphere`` (m, default 10), pointing away from the sensed centre. MissionLab's MoveAway:
    flee a predator, keep clear of a hazard.
    """
    sphere, margin = pr.sphere, pr.safety_margin
    target, kind = pr.target, pr.class_
    outer = margin + sphere

    def push(p: Percept, s: Sensed) -> Vector:
        d = s.distance
        c = d - s.radius - p.radius
        if c > outer or d < EPS:
            return ZERO
        k = (BIG if c <= margin else (outer - c) / sphere) / d
        return ((p.x - s.x) * k, (p.y - s.y) * k)

    def f(p: Percept) -> Vector:
        if target is not None:
            s = p.lookup(target)
            return push(p, s) if s is not None else ZERO
        sx = sy = 0.0
        for s in p.sensed.values():
            if s.kind == kind:
                x, y = push(p, s)
                sx += x
                sy += y
        for s in p.objects().values():
            if s.kind == kind:
                x, y = push(p, s)
                sx += x
                sy += y
        return (sx, sy)

    return f


# -- noise --------------------------------------------------------------------------------------
class NoiseParams(Params):
    persistence: int = param(
        10, "ticks a random direction is held before a new one", ge=1, le=MAX_COUNT, strict=True
    )


@motor_schema("noise", NoiseParams)
def noise(pr: NoiseParams, ctx: BuildContext) -> SchemaFn:
    """A random unit vector, held for ``persistence`` ticks (default 10), then redrawn.

    The direction is held in the world frame, as MissionLab's noise schema does. It is seeded:
    the angle for block ``tick // persistence`` is a hash of the run's seed, the agent, this
    schema's place in the mission and the block, so it does not depend on evaluation order and the
    same seed gives the same wander. Use it to escape the local minima of summed potential fields
    and to wander.
    """
    per = pr.persistence
    salt = ctx.salt
    # The vector of the last call's block and noise key: a cache of a pure function.
    key, block, vec = -1, -1, ZERO

    def f(p: Percept) -> Vector:
        nonlocal key, block, vec
        b = p.tick // per
        if b != block or p.noise_key != key:
            a = _TWO_PI * rng.uniform(p.noise_key ^ salt, b)
            key, block, vec = p.noise_key, b, (math.cos(a), math.sin(a))
        return vec

    return f


# -- move_to_intercept --------------------------------------------------------------------------
class InterceptParams(Targeted):
    aim: Literal["collision_course", "nearest_point"] = param(
        "collision_course",
        "collision_course: the point where the agent at top speed meets the target; "
        "nearest_point: the point of the target's path nearest to the agent",
    )
    speed: Speed | None = param(
        None, "the agent's speed for the geometry (default: its max_speed)", unit="m/s"
    )


@motor_schema("move_to_intercept", InterceptParams)
def move_to_intercept(pr: InterceptParams, ctx: BuildContext) -> SchemaFn:
    """A unit vector toward the point where the agent can meet a moving target.

    From the target's sensed position T and its velocity v_T (estimated from the sensor's track),
    with ``aim: collision_course`` (default) the aim point is ``T + v_T t`` for the smallest
    positive ``t`` with ``|T + v_T t - R| = v_R t`` (v_R: ``speed``, default the agent's
    ``max_speed``); with ``aim: nearest_point`` it is the point of the target's straight path
    nearest to the agent, when the agent can get there first. With no solution (the target not
    sensed, its velocity not yet known, or out of reach) the agent moves straight along its
    current heading, as the paper's INTERCEPT does.
    """
    (by_class, key), aim, speed = pr.selector(), pr.aim, pr.speed
    course = aim == "collision_course"

    seen: list[Any] = [-1, None]  # (stamp, aim point) of the last call, for the marker

    def f(p: Percept) -> Vector:
        pt: tuple[float, float] | None = None
        s = p.closest(key) if by_class else p.find(key)
        if s is not None:
            # s.velocity, its per-tick cache read here (CanIntercept has mostly filled it)
            v = s._vel if s._vel_tick == s.tick else s.velocity
            if v is not None:
                vx, vy = v
                vr = speed if speed is not None else p.max_speed
                if course:
                    t = collision_course(p.x, p.y, vr, s.x, s.y, vx, vy)
                    if t is not None:
                        pt = (s.x + vx * t, s.y + vy * t)
                else:
                    ax, ay, ok = nearest_point_intercept(p.x, p.y, vr, s.x, s.y, vx, vy)
                    if ok:
                        pt = (ax, ay)
        seen[0] = p.stamp
        seen[1] = pt
        if pt is None:
            return _heading(p)
        dx, dy = pt[0] - p.x, pt[1] - p.y
        d = _hypot(dx, dy)
        return (dx / d, dy / d) if d > EPS else ZERO

    def marker(p: Percept) -> tuple[float, float] | None:
        if seen[0] != p.stamp:  # not run this tick: work the aim point out
            f(p)
        return seen[1]  # type: ignore[no-any-return]

    f.marker = marker  # type: ignore[attr-defined]
    return f


# -- move_to_target -----------------------------------------------------------------------------
class MoveToTargetParams(Targeted):
    success_radius: Distance = param(
        0.0, "no pull when the target's centre is this close", unit="m"
    )


@motor_schema("move_to_target", MoveToTargetParams)
def move_to_target(pr: MoveToTargetParams, ctx: BuildContext) -> SchemaFn:
    """A unit vector toward a sensed target (``target``) or the closest sensed thing of a ``class``.

    0 when nothing is sensed or within ``success_radius`` (m, default 0) of the target's sensed
    centre. MissionLab's MoveTo and Follow: approach an object to pick it up, follow a leader.
    """
    (by_class, key), sr = pr.selector(), pr.success_radius

    def f(p: Percept) -> Vector:
        s = p.closest(key) if by_class else p.find(key)
        if s is None:
            return ZERO
        dx, dy = s.x - p.x, s.y - p.y
        d = _hypot(dx, dy)
        if d <= sr or d < EPS:
            return ZERO
        return (dx / d, dy / d)

    return f


# -- move_ahead ---------------------------------------------------------------------------------
class MoveAheadParams(Params):
    direction: Angle | None = param(
        None,
        "a fixed direction, counter-clockwise from +x (default: the current heading)",
        unit="deg",
    )


@motor_schema("move_ahead", MoveAheadParams)
def move_ahead(pr: MoveAheadParams, ctx: BuildContext) -> SchemaFn:
    """A unit vector along the agent's current heading, or along a fixed ``direction`` (degrees).

    The heading is the direction the agent last moved in (its start heading until it moves).
    """
    if pr.direction is not None:
        a = math.radians(pr.direction)
        fixed = (math.cos(a), math.sin(a))
        return lambda p: fixed
    return _heading


# -- stay_on_path -------------------------------------------------------------------------------
class StayOnPathParams(Params):
    road: Annotated[str, Ref("road")] = param(
        ..., "the road to follow (a name from world.roads)", strict=True
    )
    off_path_gain: PathGain = param(1.0, "pull toward the centreline when outside the road (P)")
    on_path_gain: PathGain = param(
        0.5, "pull toward the centreline at the road's edge, falling to 0 at the centre (G)"
    )
    ahead: PathGain = param(1.0, "push along the road in its direction of travel")
    width: Length | None = param(None, "road width (default: the road's own)", unit="m")


@motor_schema("stay_on_path", StayOnPathParams)
def stay_on_path(pr: StayOnPathParams, ctx: BuildContext) -> SchemaFn:
    """Road following: a pull toward the road's centreline plus a push along the road.

    With ``d`` the distance to the centreline and ``W`` the width (m, default the road's): toward
    the centreline with magnitude ``off_path_gain`` (P, default 1.0) when ``d > W/2``, else
    ``(d / (W/2)) * on_path_gain`` (G, default 0.5); plus ``ahead`` (default 1.0) along the road's
    tangent in the direction of travel (the order of its points), which stops at the road's end.
    """
    road = ctx.road(pr.road)
    half = (pr.width if pr.width is not None else road.width) / 2.0
    P, G, ahead = pr.off_path_gain, pr.on_path_gain, pr.ahead
    nearest = road.nearest

    def f(p: Percept) -> Vector:
        qx, qy, d, tx, ty, _, at_end = nearest(p.x, p.y)
        vx = vy = 0.0
        if d > EPS:
            m = (P if d > half else (d / half) * G) / d
            vx = (qx - p.x) * m
            vy = (qy - p.y) * m
        if not at_end:
            vx += ahead * tx
            vy += ahead * ty
        return (vx, vy)

    return f


# -- stop ---------------------------------------------------------------------------------------
class StopParams(Params):
    pass


@motor_schema("stop", StopParams)
def stop(pr: StopParams, ctx: BuildContext) -> SchemaFn:
    """The zero vector: stand still (the traction brakes the agent to rest)."""
    return lambda p: ZERO


# -- move_to_free_space -------------------------------------------------------------------------
class FreeSpaceParams(Params):
    probe: Length = param(3.0, "how far ahead of its surface the agent looks", unit="m")


#: The free-space probe's sectors: how many, and how wide (rad).
_SECTORS = 12
_SECTOR = _TWO_PI / _SECTORS


def _arc(lo: int, hi: int) -> int:
    """The sectors from ``lo`` up to ``hi``, wrapping past the last, as a bit mask."""
    mask, i = 0, lo
    while True:
        mask |= 1 << i
        if i == hi:
            return mask
        i = (i + 1) % _SECTORS


def _first_clear(mask: int) -> tuple[float, float] | None:
    """For the blocked sectors ``mask``: the clear sector nearest to straight ahead (searching
    0, 1, -1, 2, -2, ... 6) as its angle from the heading (rad) and its magnitude, or ``None``."""
    for i in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6):
        if not mask >> (i % _SECTORS) & 1:
            return (i * _SECTOR, 1.0 - abs(i) / 6.0)
    return None


@functools.cache
def _free_space_tables() -> tuple[tuple[int, ...], tuple[tuple[float, float] | None, ...]]:
    """``_arc(lo, hi)`` at ``lo * _SECTORS + hi``, and ``_first_clear`` of every mask: tables,
    so the schema's tick is a few lookups; made when the first move_to_free_space is built (4,096
    masks: a few milliseconds a command without the schema does not pay)."""
    arcs = tuple(_arc(lo, hi) for lo in range(_SECTORS) for hi in range(_SECTORS))
    return arcs, tuple(_first_clear(m) for m in range(1 << _SECTORS))


@motor_schema("move_to_free_space", FreeSpaceParams, reach=lambda pr: pr.probe)
def move_to_free_space(pr: FreeSpaceParams, ctx: BuildContext) -> SchemaFn:
    """Toward the clear 30-degree sector nearest to straight ahead (MissionLab's probe).

    Twelve sectors around the heading; a sector is blocked when an obstacle's boundary within
    ``probe`` (m, default 3.0) of the agent's surface falls in it (widened by the agent's angular
    size at that distance). The first clear sector, searching outward from straight ahead, wins:
    a unit vector through its centre with magnitude ``1 - i/6`` at ``i`` sectors from ahead (0 if
    all are blocked). Sector indices wrap, so the anchor's "sector 12" bug cannot happen.
    """
    probe = pr.probe
    width = _SECTOR
    half_width = width / 2
    atan2, asin, cos, sin = math.atan2, math.asin, math.cos, math.sin
    arcs, first_clear = _free_space_tables()

    def f(p: Percept) -> Vector:
        px, py, rad, h = p.x, p.y, p.radius, p.heading
        blocked = 0  # a bit per sector
        for qx, qy, d in p.obstacles():
            if d - rad > probe or d < EPS:
                continue
            rel = (atan2(qy - py, qx - px) - h) % _TWO_PI
            half = asin(min(1.0, rad / d))
            lo = int(((rel - half + half_width) % _TWO_PI) // width) % _SECTORS
            hi = int(((rel + half + half_width) % _TWO_PI) // width) % _SECTORS
            blocked |= arcs[lo * _SECTORS + hi]
        if not blocked:
            return (cos(h), sin(h))
        clear = first_clear[blocked]
        if clear is None:
            return ZERO
        a = h + clear[0]
        m = clear[1]
        return (m * cos(a), m * sin(a))

    return f


# -- avoid_past ---------------------------------------------------------------------------------
#: How many cells across ``avoid_past``'s radius may span (its cost per tick grows as the square).
MAX_PAST_CELLS = 20


class AvoidPastParams(Params):
    cell: Length = param(1.0, "side of the square cells in which visits are counted", unit="m")
    radius: Length = param(
        3.0, f"visited cells within this distance repel (at most {MAX_PAST_CELLS} cells)", unit="m"
    )
    saturation: int = param(
        10,
        "ticks spent in a cell after which it counts as fully visited",
        ge=1,
        le=MAX_COUNT,
        strict=True,
    )

    @model_validator(mode="after")
    def _cells(self) -> AvoidPastParams:
        if self.radius > MAX_PAST_CELLS * self.cell:
            raise ValueError(
                f"radius {self.radius:g} m spans more than {MAX_PAST_CELLS} cells of "
                f"{self.cell:g} m: use larger cells or a smaller radius"
            )
        return self


@motor_schema("avoid_past", AvoidPastParams)
def avoid_past(pr: AvoidPastParams, ctx: BuildContext) -> SchemaFn:
    """Repulsion from the places the agent has already been (Balch and Arkin 1993).

    The schema keeps a grid of ``cell`` m squares (default 1.0) and counts the ticks the agent's
    centre spends in each while the schema runs. Each visited cell other than the agent's own
    whose centre is within ``radius`` m (default 3.0) of the agent's cell's centre pushes away
    from it, along the line between the two centres, with weight
    ``min(visits, saturation) / saturation * (1 - d / radius)`` (``saturation`` default 10
    ticks, ``d`` the distance between the centres); the sum is clipped to length 1. Behind a
    moving agent lies its trail, so the push is mostly forward, away from where it came from;
    with a radius of several metres it turns the agent from a region it has swept toward one it
    has not; among cells visited all around it cancels. Use it with noise to explore.

    Its memory is the one exception to schemas being pure functions of the Percept: it is a
    deterministic function of the positions seen so far in the scenario, and it is forgotten
    when a new scenario starts (a new episode, or the tick counter starting again).
    """
    cell, radius, sat = pr.cell, pr.radius, float(pr.saturation)
    reach = math.ceil(radius / cell)
    inv = 1.0 / cell
    # (dx, dy, push x, push y) for every cell around the agent's within the radius
    ring: list[tuple[int, int, float, float]] = []
    for ox in range(-reach, reach + 1):
        for oy in range(-reach, reach + 1):
            d = cell * _hypot(ox, oy)
            if (ox or oy) and d < radius:
                k = (1.0 - d / radius) / d * cell / sat
                ring.append((ox, oy, -ox * k, -oy * k))
    visits: dict[tuple[int, int], int] = {}
    held = [-1, -1]  # (noise key, last tick): which scenario the memory belongs to

    def f(p: Percept) -> Vector:
        if p.noise_key != held[0] or p.tick < held[1]:
            visits.clear()
            held[0] = p.noise_key
        held[1] = p.tick
        ix, iy = math.floor(p.x * inv), math.floor(p.y * inv)
        here = (ix, iy)
        visits[here] = visits.get(here, 0) + 1
        sx = sy = 0.0
        get = visits.get
        for ox, oy, wx, wy in ring:
            n = get((ix + ox, iy + oy))
            if n is not None:
                w = n if n < sat else sat
                sx += wx * w
                sy += wy * w
        n = _hypot(sx, sy)
        if n > 1.0:
            return (sx / n, sy / n)
        return (sx, sy)

    return f
