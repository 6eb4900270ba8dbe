"""Perceptual triggers: named boolean predicates over the Percept.

A :class:`Trigger` answers one question per tick (``NEAR``: is the tank within 2 m?). It reads
only the :class:`~ethogram.sim.Percept`: sensed, possibly noisy values, never the simulator's
ground truth. Values are cached per tick, so a trigger used by several transitions (or by both
an FSA and the Q coordinator's state) is computed once and a filter counts each tick once.

Stateful triggers (timers such as Wait, filters such as debounce) are reset when the FSA enters a
state that uses them: "Wait 5 s" means five seconds in this state.

Entries pair a parameter model (derived from :class:`TriggerParams`, which adds the ``debounce``
filter every trigger accepts) with a builder that binds parameters once.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar, TypeVar

from ethogram.sim.params import MAX_COUNT, BuildContext, Params, param
from ethogram.sim.percept import Percept
from ethogram.sim.registry import Registry

__all__ = [
    "TRIGGERS",
    "All",
    "Any_",
    "Constant",
    "Debounce",
    "Not",
    "Trigger",
    "TriggerKind",
    "TriggerParams",
    "trigger",
]


class Trigger:
    """Base of every trigger: subclasses implement :meth:`evaluate`; calls are cached per tick."""

    __slots__ = ("_tick", "_value")

    #: True when the value depends on history (timers, filters): such triggers are reset on state
    #: entry and evaluated every tick their state is active.
    stateful: ClassVar[bool] = False

    def __init__(self) -> None:
        self._tick = -1
        self._value = False

    def __call__(self, p: Percept) -> bool:
        if self._tick == p.stamp:
            return self._value
        v = self.evaluate(p)
        self._tick = p.stamp
        self._value = v
        return v

    #: ``check(p)`` is ``self(p)``, this tick's value, as a method: what the tick path calls.
    #: (CPython 3.11 runs a method call in the caller's own interpreter loop, where calling an
    #: instance goes through a C slot and a loop of its own: twice the cost, per guard and
    #: tick.) Every subclass's ``check`` is its own ``__call__``, wherever that comes from.
    check = __call__

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if "check" not in cls.__dict__:
            cls.check = cls.__call__  # type: ignore[method-assign]

    def evaluate(self, p: Percept) -> bool:
        raise NotImplementedError

    def value_at(self, stamp: int) -> bool | None:
        """What this trigger was on the tick stamped ``stamp`` (``Percept.stamp``), or ``None`` if
        it was not evaluated on that tick (its states were not running: MissionLab's
        demand-driven rule). Read-only; what a recording's trigger timeline shows. A trigger
        that does not cache its calls in :meth:`__call__` (a constant, a combination) reports
        ``None``; a plugin's trigger that overrides ``__call__`` overrides this to be recorded."""
        return self._value if self._tick == stamp else None

    def reset(self, p: Percept) -> None:
        """Forget history; called when a state using this trigger is entered."""
        self._tick = -1

    def clear(self) -> None:
        """Forget everything; called when a new scenario starts."""
        self._tick = -1

    def children(self) -> Sequence[Trigger]:
        return ()


class Constant(Trigger):
    """Always the same value (Immediate is ``Constant(True)``, Never ``Constant(False)``)."""

    __slots__ = ("value",)

    def __init__(self, value: bool) -> None:
        super().__init__()
        self.value = value

    def __call__(self, p: Percept) -> bool:
        return self.value

    def evaluate(self, p: Percept) -> bool:
        return self.value


class Not(Trigger):
    """``not child``."""

    __slots__ = ("child",)

    def __init__(self, child: Trigger) -> None:
        super().__init__()
        self.child = child

    @property
    def stateful(self) -> bool:  # type: ignore[override]
        return self.child.stateful

    def __call__(self, p: Percept) -> bool:
        return not self.child.check(p)

    evaluate = __call__

    def reset(self, p: Percept) -> None:
        self.child.reset(p)

    def children(self) -> Sequence[Trigger]:
        return (self.child,)


class All(Trigger):
    """``a and b and ...``; all are evaluated if any is stateful (so filters see each tick)."""

    __slots__ = ("_eager", "items")

    def __init__(self, items: Sequence[Trigger]) -> None:
        super().__init__()
        self.items = tuple(items)
        self._eager = any(t.stateful for t in self.items)

    @property
    def stateful(self) -> bool:  # type: ignore[override]
        return self._eager

    def __call__(self, p: Percept) -> bool:
        if self._eager:
            return all([t.check(p) for t in self.items])
        return all(t.check(p) for t in self.items)

    evaluate = __call__

    def reset(self, p: Percept) -> None:
        for t in self.items:
            t.reset(p)

    def children(self) -> Sequence[Trigger]:
        return self.items


class Any_(Trigger):
    """``a or b or ...``; every child is evaluated when any is stateful."""

    __slots__ = ("_eager", "items")

    def __init__(self, items: Sequence[Trigger]) -> None:
        super().__init__()
        self.items = tuple(items)
        self._eager = any(t.stateful for t in self.items)

    @property
    def stateful(self) -> bool:  # type: ignore[override]
        return self._eager

    def __call__(self, p: Percept) -> bool:
        if self._eager:
            return any([t.check(p) for t in self.items])
        return any(t.check(p) for t in self.items)

    evaluate = __call__

    def reset(self, p: Percept) -> None:
        for t in self.items:
            t.reset(p)

    def children(self) -> Sequence[Trigger]:
        return self.items


class Debounce(Trigger):
    """True only after ``k`` consecutive true ticks of ``child`` (a filter against false readings,
    as the paper's real robot needed)."""

    __slots__ = ("child", "count", "k")
    stateful = True

    def __init__(self, child: Trigger, k: int) -> None:
        super().__init__()
        self.child = child
        self.k = k
        self.count = 0

    def evaluate(self, p: Percept) -> bool:
        if self.child.check(p):
            self.count += 1
        else:
            self.count = 0
        return self.count >= self.k

    def reset(self, p: Percept) -> None:
        super().reset(p)
        self.count = 0
        self.child.reset(p)

    def children(self) -> Sequence[Trigger]:
        return (self.child,)


class TriggerParams(Params):
    """Base of every trigger's parameters."""

    debounce: int = param(
        1,
        "filter: true only after this many consecutive true ticks (1: no filter)",
        ge=1,
        le=MAX_COUNT,
        strict=True,
    )


P = TypeVar("P", bound=TriggerParams)


@dataclass(frozen=True, slots=True)
class TriggerKind:
    """A registered trigger: its ``name``, parameter model, builder and documentation."""

    name: str
    params: type[TriggerParams]
    build: Callable[[TriggerParams, BuildContext], Trigger]
    doc: str

    @property
    def summary(self) -> str:
        return self.doc.strip().splitlines()[0] if self.doc.strip() else ""

    def make(self, pr: TriggerParams, ctx: BuildContext) -> Trigger:
        """The built trigger, wrapped in its debounce filter if ``debounce > 1``."""
        t = self.build(pr, ctx)
        return Debounce(t, pr.debounce) if pr.debounce > 1 else t


#: Every trigger by name (built-ins and plugins).
TRIGGERS: Registry[TriggerKind] = Registry("trigger")


def trigger(
    name: str, params: type[P], *, source: str | None = None
) -> Callable[[Callable[[P, BuildContext], Trigger]], Callable[[P, BuildContext], Trigger]]:
    """Register the decorated builder as trigger ``name``; its docstring documents it."""

    def deco(build: Callable[[P, BuildContext], Trigger]) -> Callable[[P, BuildContext], Trigger]:
        TRIGGERS.register(
            name,
            TriggerKind(name, params, build, inspect.cleandoc(build.__doc__ or "")),  # type: ignore[arg-type]
            source=source,
        )
        return build

    return deco
