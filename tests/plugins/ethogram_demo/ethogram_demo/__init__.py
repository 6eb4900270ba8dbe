"""A small ethogram plugin: the ``circle`` motor schema, the ``AfterTicks`` trigger, the
``Circle`` assemblage and two coordinator kinds, ``Softmax`` (:mod:`ethogram_demo.softmax`)
and ``Bandit``, one without a Q-table (:mod:`ethogram_demo.bandit`).
Importing the module registers them (ethogram does, through the ``ethogram.plugins`` entry
point)."""

from __future__ import annotations

import math

from ethogram.assemblages import Member, assemblage_kind, motor_schema
from ethogram.sim.params import BuildContext, Count, Location, Params, Positive, param
from ethogram.sim.percept import Percept
from ethogram.triggers import Trigger, TriggerParams, trigger


class CircleParams(Params):
    centre: Location = param(..., "the point to circle: [x, y] or a place name", unit="m")
    radius: Positive = param(5.0, "the circle's radius", unit="m")


@motor_schema("circle", CircleParams)
def circle(pr: CircleParams, ctx: BuildContext):  # type: ignore[no-untyped-def]
    """A unit vector along the circle of ``radius`` (m, default 5) around ``centre``,
    counter-clockwise, with a pull toward the circle: ``tangent + (d - radius) / radius`` times
    the unit vector to the centre."""
    cx, cy = ctx.point(pr.centre)
    r = pr.radius

    def f(p: Percept) -> tuple[float, float]:
        dx, dy = cx - p.x, cy - p.y
        d = math.hypot(dx, dy)
        if d < 1e-9:
            return (1.0, 0.0)
        ux, uy = dx / d, dy / d
        pull = (d - r) / r
        vx, vy = -uy + pull * ux, ux + pull * uy
        n = math.hypot(vx, vy)
        return (vx / n, vy / n)

    return f


class AfterTicksParams(TriggerParams):
    ticks: Count = param(..., "how many ticks of the scenario must have passed")


class _AfterTicks(Trigger):
    __slots__ = ("n",)

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    def evaluate(self, p: Percept) -> bool:
        return p.tick >= self.n


@trigger("AfterTicks", AfterTicksParams)
def after_ticks(pr: AfterTicksParams, ctx: BuildContext) -> Trigger:
    """True once ``ticks`` ticks of the scenario have passed (a tick counter, for tests)."""
    return _AfterTicks(pr.ticks)


assemblage_kind(
    "Circle",
    "Circle ``centre`` at ``radius`` (the ``circle`` schema, gain 1.0), avoiding obstacles.",
    [
        Member("circle", "circle", 1.0, promote=("centre", "radius")),
        Member("avoid_obstacles", "avoid_obstacle", 1.0),
    ],
)

from ethogram_demo import bandit as _bandit  # noqa: E402, F401  (registers Bandit)
from ethogram_demo import softmax as _softmax  # noqa: E402, F401  (registers Softmax)
