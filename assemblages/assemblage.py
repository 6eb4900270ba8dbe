"""An assemblage: a weighted sum of motor schemas, plus the effects it requests when it starts.

``V = sum_i g_i V_i`` (MissionLab's cooperative combination: no normalisation). The agent's
controller clips ``|V|`` to 1 and scales it by the agent's ``max_speed``. Members whose gain is 0
are dropped when the assemblage is built, so they cost nothing per tick.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Annotated, Any

from ethogram.assemblages.base import SchemaFn, Vector
from ethogram.sim.params import Distance, Flag, Params, Ref, param
from ethogram.sim.percept import Percept

__all__ = ["Assemblage", "Effects", "effect_requests", "weighted_sum"]


class Effects(Params):
    """Effects any assemblage can carry; each fires once, on the tick the assemblage starts."""

    detonate: Distance | None = param(
        None,
        "blow up: destroy every other agent whose surface is within this radius of the agent's "
        "centre, and the agent itself",
        unit="m",
    )
    end_scenario: Flag = param(False, "end the scenario (the run) after this tick")
    end_agent: Flag = param(False, "the agent stops for good: it no longer acts")
    pickup: Annotated[str | None, Ref("class")] = param(
        None, "pick up the nearest free object of this class within pickup_reach"
    )
    pickup_reach: Distance = param(1.0, "how far from its centre the agent can pick up", unit="m")
    drop: Flag = param(False, "put down what the agent carries (delivered if near its target)")


def effect_requests(fx: Effects, label: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """The world effect requests an :class:`Effects` block stands for, in the order applied."""
    out: list[tuple[str, dict[str, Any]]] = []
    if fx.pickup is not None:
        out.append(("pickup", {"kind": fx.pickup, "reach": fx.pickup_reach}))
    if fx.drop:
        out.append(("drop", {}))
    if fx.end_scenario:
        out.append(("end_scenario", {"reason": f"{label} ended the scenario"}))
    if fx.detonate is not None:
        out.append(("detonate", {"radius": fx.detonate}))
    elif fx.end_agent:
        out.append(("end_agent", {}))
    return tuple(out)


class Assemblage:
    """A named weighted sum of motor schemas.

    ``members`` are ``(label, schema function, gain)``; ``effects`` are world effect requests
    ``(effect, params)`` made when the assemblage starts (see :meth:`enter`).
    """

    __slots__ = ("_pairs", "_record", "act", "aims", "effects", "gains", "labels", "name")

    def __init__(
        self,
        name: str,
        members: Sequence[tuple[str, SchemaFn, float]],
        effects: Sequence[tuple[str, dict[str, Any]]] = (),
    ) -> None:
        self.name = name
        kept = [(label, fn, g) for label, fn, g in members if g != 0.0]
        self.labels = tuple(label for label, _, _ in kept)
        self.gains = tuple(g for _, _, g in kept)
        self._pairs = tuple((fn, g) for _, fn, g in kept)
        #: The members that can say where they aim: ``(label, marker)`` (see :meth:`markers`).
        self.aims = tuple(
            (label, fn.marker) for label, fn, _ in kept if getattr(fn, "marker", None) is not None
        )
        self.effects = tuple(effects)
        #: ``act(p)``: the summed vector ``sum_i g_i V_i(p)`` (unitless: 1 is full speed), the
        #: members called in order and their weighted vectors added in order, from 0.
        self.act: Callable[[Percept], Vector] = weighted_sum(self._pairs)
        self._record: list[float] | None = None

    @property
    def record(self) -> list[float] | None:
        """While a recording follows the agent: the list :attr:`act` appends each member's
        vector to, every tick it runs, as the schema returned it (``x0, y0, x1, y1, ...``,
        before the :attr:`gains`; floats only, so the recorder buffers them without creating
        objects and nothing is evaluated twice). ``None`` otherwise."""
        return self._record

    @record.setter
    def record(self, record: list[float] | None) -> None:
        self._record = record
        self.act = weighted_sum(self._pairs) if record is None else self._act_recorded

    def _act_recorded(self, p: Percept) -> Vector:
        """:attr:`act`, each member's vector appended to :attr:`record` as well."""
        vx = vy = 0.0
        record = self._record
        assert record is not None
        for fn, g in self._pairs:
            v = fn(p)
            record += v
            x, y = v
            vx += g * x
            vy += g * y
        return (vx, vy)

    def enter(self, p: Percept) -> None:
        """Start running: request this assemblage's effects from the world."""
        for effect, params in self.effects:
            p.request(effect, **params)

    def __call__(self, p: Percept) -> Vector:
        return self.act(p)

    def components(self, p: Percept) -> list[tuple[str, float, float]]:
        """Each member's weighted vector ``(label, x, y)``, for inspection and recordings."""
        out = []
        for label, (fn, g) in zip(self.labels, self._pairs, strict=True):
            x, y = fn(p)
            out.append((label, g * x, g * y))
        return out

    def markers(self, p: Percept) -> list[tuple[str, float, float]]:
        """Points the members aim at this tick (an intercept point, a goal): ``(label, x, y)``.

        A motor schema function may carry a ``marker(p)`` attribute returning such a point or
        ``None``; only recordings call it.
        """
        out = []
        for label, mark in self.aims:
            pt = mark(p)
            if pt is not None:
                out.append((label, pt[0], pt[1]))
        return out

    def leaf(self) -> Assemblage:
        """The assemblage running now (itself; an FSA answers with its active state's)."""
        return self

    @property
    def finished(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"Assemblage({self.name!r}, members={list(self.labels)})"


def weighted_sum(pairs: Sequence[tuple[SchemaFn, float]]) -> Callable[[Percept], Vector]:
    """``p -> sum_i g_i V_i(p)`` over ``(V_i, g_i)`` pairs: the members called in order, each
    weighted vector added in order to a sum that starts at 0 (so the floats come out as the
    loop ``vx += g * x`` gives them). Up to four members the calls are written out: the tick
    runs this for every agent, and the loop's own steps cost as much as a small schema."""
    n = len(pairs)
    if n == 1:
        ((f0, g0),) = pairs

        def sum1(p: Percept) -> Vector:
            x0, y0 = f0(p)
            return (0.0 + g0 * x0, 0.0 + g0 * y0)

        return sum1
    if n == 2:
        (f0, g0), (f1, g1) = pairs

        def sum2(p: Percept) -> Vector:
            x0, y0 = f0(p)
            x1, y1 = f1(p)
            return (0.0 + g0 * x0 + g1 * x1, 0.0 + g0 * y0 + g1 * y1)

        return sum2
    if n == 3:
        (f0, g0), (f1, g1), (f2, g2) = pairs

        def sum3(p: Percept) -> Vector:
            x0, y0 = f0(p)
            x1, y1 = f1(p)
            x2, y2 = f2(p)
            return (0.0 + g0 * x0 + g1 * x1 + g2 * x2, 0.0 + g0 * y0 + g1 * y1 + g2 * y2)

        return sum3
    if n == 4:
        (f0, g0), (f1, g1), (f2, g2), (f3, g3) = pairs

        def sum4(p: Percept) -> Vector:
            x0, y0 = f0(p)
            x1, y1 = f1(p)
            x2, y2 = f2(p)
            x3, y3 = f3(p)
            return (
                0.0 + g0 * x0 + g1 * x1 + g2 * x2 + g3 * x3,
                0.0 + g0 * y0 + g1 * y1 + g2 * y2 + g3 * y3,
            )

        return sum4
    members = tuple(pairs)

    def sum_n(p: Percept) -> Vector:
        vx = vy = 0.0
        for fn, g in members:
            x, y = fn(p)
            vx += g * x
            vy += g * y
        return (vx, vy)

    return sum_n
