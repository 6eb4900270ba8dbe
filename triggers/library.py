"""The standard perceptual triggers (MissionLab's library, on sim time).

Distances are between centres unless a docstring says otherwise; times are sim seconds, never
the wall clock. Every trigger also takes ``debounce: k``.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from typing import Annotated, Literal

from pydantic import field_validator

from ethogram.sim.geometry import EPS, collision_course
from ethogram.sim.params import (
    MAX_COUNT,
    MAX_DURATION,
    MAX_SPEED,
    BuildContext,
    Distance,
    Duration,
    Flag,
    Length,
    Location,
    Ref,
    Speed,
    Targeted,
    TickCount,
    bounded,
    param,
)
from ethogram.sim.percept import Percept, Sensed
from ethogram.triggers.base import Constant, Trigger, TriggerParams, trigger

__all__: list[str] = []

_hypot = math.hypot

#: How far ahead an intercept may be looked for, s.
Horizon = bounded(gt=0, le=MAX_DURATION)
#: A speed below which a target counts as at rest, m/s.
SlowSpeed = bounded(ge=0, le=MAX_SPEED)
#: NoProgress's window, s: it keeps every tick's position over the window (at 1 ms ticks, ten
#: minutes are 600,000 positions).
MAX_WINDOW = 600.0
Window = bounded(gt=0, le=MAX_WINDOW)
#: How many carrying agents TeammateCarrying waits for.
CarrierCount = bounded(int, ge=1, le=MAX_COUNT)


class _Empty(TriggerParams):
    pass


class _TargetedParams(TriggerParams, Targeted):
    pass


# -- Immediate, Never ---------------------------------------------------------------------------
@trigger("Immediate", _Empty)
def immediate(pr: _Empty, ctx: BuildContext) -> Trigger:
    """Always true: leave the state on the next tick (MissionLab's Immediate / FirstTime).

    Use it after a one-shot assemblage (PickUp, Drop) to move on.
    """
    return Constant(True)


@trigger("Never", _Empty)
def never(pr: _Empty, ctx: BuildContext) -> Trigger:
    """Always false: a transition that never fires (useful while drafting a mission)."""
    return Constant(False)


# -- Script -------------------------------------------------------------------------------------
class ScriptParams(TriggerParams):
    at: list[tuple[TickCount, Flag]] = param(
        ...,
        "the value from each tick on, as [[tick, true|false], ...] with ticks increasing; "
        "false before the first",
    )

    @field_validator("at")
    @classmethod
    def _increasing(cls, v: list[tuple[int, bool]]) -> list[tuple[int, bool]]:
        if not v:
            raise ValueError("expected at least one [tick, value] pair")
        ticks = [t for t, _ in v]
        if any(b <= a for a, b in itertools.pairwise(ticks)):
            raise ValueError(f"expected increasing ticks, found {ticks}")
        return v


class _Script(Trigger):
    __slots__ = ("ticks", "values")

    def __init__(self, at: list[tuple[int, bool]]) -> None:
        super().__init__()
        self.ticks = [t for t, _ in at]
        self.values = [v for _, v in at]

    def evaluate(self, p: Percept) -> bool:
        value = False
        for t, v in zip(self.ticks, self.values, strict=True):
            if p.tick < t:
                break
            value = v
        return value


@trigger("Script", ScriptParams)
def script(pr: ScriptParams, ctx: BuildContext) -> Trigger:
    """A scripted value by the scenario's tick: ``at: [[0, false], [50, true]]`` is false until
    tick 50, then true. For testing a mission's logic without tuning a world (``--stub``)."""
    return _Script(list(pr.at))


# -- AtGoal -------------------------------------------------------------------------------------
class AtGoalParams(TriggerParams):
    goal: Location = param(..., "the goal: [x, y] or a place name", unit="m")
    tolerance: Distance = param(0.5, "how close the agent's centre must be", unit="m")


class _AtGoal(Trigger):
    __slots__ = ("gx", "gy", "tol")

    def __init__(self, gx: float, gy: float, tol: float) -> None:
        super().__init__()
        self.gx, self.gy, self.tol = gx, gy, tol

    def evaluate(self, p: Percept) -> bool:
        return _hypot(p.x - self.gx, p.y - self.gy) <= self.tol


@trigger("AtGoal", AtGoalParams)
def at_goal(pr: AtGoalParams, ctx: BuildContext) -> Trigger:
    """True when the agent's own position is within ``tolerance`` (m, default 0.5) of ``goal``."""
    gx, gy = ctx.point(pr.goal)
    return _AtGoal(gx, gy, pr.tolerance)


# -- Detect, NotDetected ------------------------------------------------------------------------
class DetectParams(_TargetedParams):
    range: Length | None = param(
        None, "only detections within this distance count (default: the sensor's range)", unit="m"
    )


class _Detect(Trigger):
    __slots__ = ("by_class", "key", "negate", "range")

    def __init__(self, pr: Targeted, rng: float | None, negate: bool) -> None:
        super().__init__()
        self.by_class, self.key = pr.selector()
        self.range, self.negate = rng, negate

    def evaluate(self, p: Percept) -> bool:
        s: Sensed | None = p.closest(self.key) if self.by_class else p.find(self.key)
        seen = s is not None and (self.range is None or s.distance <= self.range)
        return seen != self.negate


@trigger("Detect", DetectParams)
def detect(pr: DetectParams, ctx: BuildContext) -> Trigger:
    """True when the sensor reports ``target`` (or anything of ``class``) this tick.

    ``range`` (m, default the sensor's) narrows it. Sensor dropouts make it flicker false and ghost
    readings true: add ``debounce`` where that matters.
    """
    return _Detect(pr, pr.range, negate=False)


@trigger("NotDetected", DetectParams)
def not_detected(pr: DetectParams, ctx: BuildContext) -> Trigger:
    """True when the sensor does not report ``target`` (or anything of ``class``) this tick."""
    return _Detect(pr, pr.range, negate=True)


# -- Near ---------------------------------------------------------------------------------------
class NearParams(_TargetedParams):
    distance: Length = param(1.0, "centre-to-centre distance", unit="m")


class _Near(Trigger):
    __slots__ = ("by_class", "distance", "key")

    def __init__(self, pr: Targeted, distance: float) -> None:
        super().__init__()
        self.by_class, self.key = pr.selector()
        self.distance = distance

    def evaluate(self, p: Percept) -> bool:
        s = p.closest(self.key) if self.by_class else p.find(self.key)
        return s is not None and s.distance <= self.distance


@trigger("Near", NearParams)
def near(pr: NearParams, ctx: BuildContext) -> Trigger:
    """True when the sensed ``target`` (or the closest of ``class``) is within ``distance`` m.

    The distance is between centres, from the sensed (possibly noisy) position; default 1.0 m. The
    paper's NEAR is ``Near`` with the detonation range.
    """
    return _Near(pr, pr.distance)


# -- NearPlace ----------------------------------------------------------------------------------
class NearPlaceParams(_TargetedParams):
    place: Location = param(..., "the place: [x, y] or a place name", unit="m")
    distance: Length = param(1.0, "from the place to the target's sensed centre", unit="m")


class _NearPlace(Trigger):
    __slots__ = ("by_class", "distance", "key", "px", "py")

    def __init__(self, pr: Targeted, px: float, py: float, distance: float) -> None:
        super().__init__()
        self.by_class, self.key = pr.selector()
        self.px, self.py, self.distance = px, py, distance

    def evaluate(self, p: Percept) -> bool:
        s = p.closest(self.key) if self.by_class else p.find(self.key)
        return s is not None and _hypot(s.x - self.px, s.y - self.py) <= self.distance


@trigger("NearPlace", NearPlaceParams)
def near_place(pr: NearPlaceParams, ctx: BuildContext) -> Trigger:
    """True when the sensed ``target`` (or the closest sensed thing of ``class``) is within
    ``distance`` m (default 1.0) of ``place``.

    Where ``Near`` measures from the agent, this measures from a place, as the agent's sensor
    sees it (noise and dropouts included; false when not sensed): an intruder inside a guarded
    zone, a can already at the depot. Pair it with ``AtGoal`` for where the agent itself is.
    """
    px, py = ctx.point(pr.place)
    return _NearPlace(pr, px, py, pr.distance)


# -- CanIntercept -------------------------------------------------------------------------------
class CanInterceptParams(_TargetedParams):
    method: Literal["nearest_point", "collision_course"] = param(
        "nearest_point",
        "nearest_point: the agent reaches the point of the target's path nearest to it first; "
        "collision_course: some point of the path can be reached as the target gets there",
    )
    speed: Speed | None = param(
        None, "the agent's speed for the geometry (default: its max_speed)", unit="m/s"
    )
    horizon: Horizon | None = param(
        None, "collision_course only: the meeting must come within this time", unit="s"
    )
    min_speed: SlowSpeed = param(0.05, "a target estimated slower than this is at rest", unit="m/s")
    at_rest: Literal["hold", "not_interceptible", "interceptible"] = param(
        "hold",
        "for a target at rest (no course to intercept): hold the value it had when it "
        "stopped (a caught tank leaves the mine in the state it caught it in), or a fixed answer",
    )


class _CanIntercept(Trigger):
    __slots__ = (
        "at_rest",
        "by_class",
        "held",
        "horizon",
        "key",
        "method",
        "min_speed",
        "nearest",
        "speed",
    )

    @property
    def stateful(self) -> bool:  # type: ignore[override]
        # Holding a value needs every tick's reading, wherever the trigger is used.
        return self.at_rest == "hold"

    def __init__(self, pr: CanInterceptParams) -> None:
        super().__init__()
        self.by_class, self.key = pr.selector()
        self.method, self.speed, self.horizon = pr.method, pr.speed, pr.horizon
        self.nearest = pr.method == "nearest_point"
        self.min_speed, self.at_rest = pr.min_speed, pr.at_rest
        self.held = False

    def evaluate(self, p: Percept) -> bool:
        s = p.closest(self.key) if self.by_class else p.find(self.key)
        if s is None:
            self.held = False
            return False
        v = s.velocity
        if v is None:
            return False
        vx, vy = v
        slow = self.min_speed
        vt = _hypot(vx, vy)
        if vt < slow:
            return self._at_rest()
        last = s.last_speed  # stopped since the last detection: at rest at once
        if last is not None and last < slow:
            return self._at_rest()
        vr = self.speed if self.speed is not None else p.max_speed
        if self.nearest:
            # nearest_point_intercept(p.x, p.y, vr, s.x, s.y, vx, vy)[2], inline (its |v_T| is
            # vt): the tick runs this for the paper's mine every tick
            if vt < EPS:
                ok = True
            else:
                ux, uy = vx / vt, vy / vt
                rx, ry = p.x - s.x, p.y - s.y
                along = rx * ux + ry * uy
                ok = along > 0.0 and abs(rx * uy - ry * ux) * vt <= along * vr
        else:
            t = collision_course(p.x, p.y, vr, s.x, s.y, vx, vy)
            ok = t is not None and (self.horizon is None or t <= self.horizon)
        self.held = ok
        return ok

    def _at_rest(self) -> bool:
        """The answer for a target at rest (``at_rest``)."""
        return self.held if self.at_rest == "hold" else self.at_rest == "interceptible"

    def clear(self) -> None:
        super().clear()
        self.held = False


@trigger("CanIntercept", CanInterceptParams)
def can_intercept(pr: CanInterceptParams, ctx: BuildContext) -> Trigger:
    """True when the sensed target can be intercepted given its estimated velocity and the
    agent's top speed (the paper's CAN_INTERCEPT).

    The velocity is estimated from the sensor's track, so it is unknown (false) for the first
    detection. ``method: nearest_point`` (default, domain.md section 3): with ``u`` the target's
    direction of travel, ``s* = (R - T) . u`` and ``d_min = |(R - T) x u|``, true when ``s* > 0``
    and ``d_min / v_R <= s* / |v_T|``: the agent reaches the target's path ahead of it.
    ``method: collision_course``: true when ``|T + v_T t - R| = v_R t`` has a positive root (within
    ``horizon`` s if given). A target slower than ``min_speed`` (m/s, default 0.05), by the track's
    estimate or over its last two detections (so a sudden stop counts at once), is at rest: there
    is no course to intercept, and ``at_rest`` says what to answer: ``hold`` (default)
    the value it had when it came to rest, so the paper's mine, having caught the tank, "remains
    in state 10 or 11 until the tank is destroyed"; or ``not_interceptible``, or ``interceptible``.
    """
    return _CanIntercept(pr)


# -- Wait, Timeout ------------------------------------------------------------------------------
class WaitParams(TriggerParams):
    seconds: Duration = param(..., "sim time to spend in the state", unit="s")


class _Wait(Trigger):
    __slots__ = ("seconds", "since")
    stateful = True

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.since: float | None = None

    def evaluate(self, p: Percept) -> bool:
        if self.since is None:
            self.since = p.t
        return p.t - self.since >= self.seconds - 1e-9

    def reset(self, p: Percept) -> None:
        super().reset(p)
        self.since = p.t


@trigger("Wait", WaitParams)
def wait(pr: WaitParams, ctx: BuildContext) -> Trigger:
    """True once ``seconds`` of sim time have passed since the state was entered.

    Sim time, not the wall clock (MissionLab's Wait used wall-clock seconds), so runs are
    reproducible and faster than real time.
    """
    return _Wait(pr.seconds)


class TimeoutParams(TriggerParams):
    seconds: Duration = param(..., "sim time since the run (scenario) started", unit="s")


class _Timeout(Trigger):
    __slots__ = ("seconds",)

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds

    def evaluate(self, p: Percept) -> bool:
        return p.t >= self.seconds - 1e-9


@trigger("Timeout", TimeoutParams)
def timeout(pr: TimeoutParams, ctx: BuildContext) -> Trigger:
    """True once the run (the scenario) has lasted ``seconds`` of sim time, whatever the state."""
    return _Timeout(pr.seconds)


# -- MovedDistance ------------------------------------------------------------------------------
class MovedDistanceParams(TriggerParams):
    distance: Distance = param(5.0, "path length travelled since entering the state", unit="m")


class _MovedDistance(Trigger):
    __slots__ = ("distance", "start")
    stateful = True

    def __init__(self, distance: float) -> None:
        super().__init__()
        self.distance = distance
        self.start: float | None = None

    def evaluate(self, p: Percept) -> bool:
        if self.start is None:
            self.start = p.odometer
        return p.odometer - self.start >= self.distance

    def reset(self, p: Percept) -> None:
        super().reset(p)
        self.start = p.odometer


@trigger("MovedDistance", MovedDistanceParams)
def moved_distance(pr: MovedDistanceParams, ctx: BuildContext) -> Trigger:
    """True once the agent has travelled ``distance`` m (default 5.0, path length by odometry)
    since the state was entered."""
    return _MovedDistance(pr.distance)


# -- NoProgress ---------------------------------------------------------------------------------
class NoProgressParams(TriggerParams):
    seconds: Window = param(5.0, "the window looked back over", unit="s")
    distance: Distance = param(0.5, "less net displacement than this over the window", unit="m")


class _NoProgress(Trigger):
    __slots__ = ("distance", "history", "seconds")
    stateful = True

    def __init__(self, seconds: float, distance: float) -> None:
        super().__init__()
        self.seconds, self.distance = seconds, distance
        self.history: deque[tuple[float, float, float]] = deque()

    def evaluate(self, p: Percept) -> bool:
        h = self.history
        h.append((p.t, p.x, p.y))
        while len(h) > 1 and p.t - h[1][0] >= self.seconds - 1e-9:
            h.popleft()
        t0, x0, y0 = h[0]
        if p.t - t0 < self.seconds - 1e-9:
            return False
        return _hypot(p.x - x0, p.y - y0) < self.distance

    def reset(self, p: Percept) -> None:
        super().reset(p)
        self.history.clear()


@trigger("NoProgress", NoProgressParams)
def no_progress(pr: NoProgressParams, ctx: BuildContext) -> Trigger:
    """True when the agent's net displacement over the last ``seconds`` (default 5.0 s) is less
    than ``distance`` (default 0.5 m): it is stuck, e.g. in a local minimum among obstacles.

    False until the state has been active for the whole window.
    """
    return _NoProgress(pr.seconds, pr.distance)


# -- Carrying -----------------------------------------------------------------------------------
class CarryingParams(TriggerParams):
    class_: Annotated[str | None, Ref("class")] = param(
        None, "only an object of this class counts", alias="class"
    )


class _Carrying(Trigger):
    __slots__ = ("kind",)

    def __init__(self, kind: str | None) -> None:
        super().__init__()
        self.kind = kind

    def evaluate(self, p: Percept) -> bool:
        c = p.carrying
        return c is not None and (self.kind is None or c[1] == self.kind)


@trigger("Carrying", CarryingParams)
def carrying(pr: CarryingParams, ctx: BuildContext) -> Trigger:
    """True while the agent carries an object (of ``class``, if given)."""
    return _Carrying(pr.class_)


# -- TeammateCarrying ---------------------------------------------------------------------------
class TeammateCarryingParams(TriggerParams):
    class_: Annotated[str | None, Ref("class")] = param(
        None, "only sensed agents of this class count (default: any agent)", alias="class"
    )
    carrying: Annotated[str | None, Ref("class")] = param(
        None, "only an object of this class counts (default: any object)"
    )
    range: Length | None = param(
        None, "only agents within this distance count (default: the sensor's range)", unit="m"
    )
    count: CarrierCount = param(1, "true when at least this many such agents are seen carrying")


class _TeammateCarrying(Trigger):
    __slots__ = ("count", "kind", "object_kind", "range")

    def __init__(self, kind: str | None, object_kind: str | None, rng: float | None, count: int):
        super().__init__()
        self.kind, self.object_kind, self.range, self.count = kind, object_kind, rng, count

    def evaluate(self, p: Percept) -> bool:
        n = 0
        kind, okind, rng = self.kind, self.object_kind, self.range
        for s in p.sensed.values():
            c = s.carrying
            if (
                c is not None
                and (kind is None or s.kind == kind)
                and (okind is None or c[1] == okind)
                and (rng is None or s.distance <= rng)
            ):
                n += 1
                if n >= self.count:
                    return True
        return False


@trigger("TeammateCarrying", TeammateCarryingParams)
def teammate_carrying(pr: TeammateCarryingParams, ctx: BuildContext) -> Trigger:
    """True while the sensor reports at least ``count`` (default 1) other agents (of ``class``,
    default any) carrying an object (of class ``carrying``, default any) within ``range`` m
    (default the sensor's).

    Coordination through perception alone, as in Martinson and Arkin's role switching: a
    forager that sees a teammate already bringing a can home can take up another role. What an
    agent carries is visible with the agent: sensor dropouts hide it with the agent, a ghost
    reading carries nothing. The agent's own load is ``Carrying``.
    """
    return _TeammateCarrying(pr.class_, pr.carrying, pr.range, pr.count)
