"""The trigger vector: the bits of an ordered list of triggers, the Q coordinator's state.

Bit order is the list's order, high to low, as the paper writes its states: for
``[NEAR, CAN_INTERCEPT]`` the state ``"10"`` means NEAR true and CAN_INTERCEPT false.
"""

from __future__ import annotations

from collections.abc import Sequence

from ethogram.sim.percept import Percept
from ethogram.triggers.base import Trigger

__all__ = ["TriggerVector"]


class TriggerVector:
    """Ordered named triggers evaluated together into an integer state ``0 .. 2**k - 1``."""

    __slots__ = ("_items", "names", "triggers")

    def __init__(self, names: Sequence[str], triggers: Sequence[Trigger]) -> None:
        if len(names) != len(triggers):
            raise ValueError("one name per trigger")
        self.names = tuple(names)
        self.triggers = tuple(triggers)
        #: Each trigger, and whether it caches its calls as the base class does (so :meth:`bits`
        #: reads its cache, or evaluates it, without the frame of its ``__call__``).
        self._items = tuple((t, type(t).__call__ is Trigger.__call__) for t in self.triggers)

    def __len__(self) -> int:
        return len(self.triggers)

    @property
    def size(self) -> int:
        """The number of states, ``2**k``."""
        return 1 << len(self.triggers)

    def bits(self, p: Percept) -> int:
        """This tick's state: the first trigger is the highest bit. (Every trigger is called
        as ``t(p)`` would: :meth:`Trigger.__call__`'s per-tick cache, inline.)"""
        b = 0
        stamp = p.stamp
        for t, cached in self._items:
            if not cached:
                v = t.check(p)
            elif t._tick == stamp:
                v = t._value
            else:
                v = t.evaluate(p)
                t._tick = stamp
                t._value = v
            b = (b << 1) | (1 if v else 0)
        return b

    def label(self, state: int) -> str:
        """``state`` as a bit string in trigger order, e.g. ``"10"``."""
        return format(state, f"0{len(self.triggers)}b") if self.triggers else ""

    def values(self, state: int) -> dict[str, bool]:
        """``state`` as ``{trigger name: value}``."""
        k = len(self.triggers)
        return {n: bool(state >> (k - 1 - i) & 1) for i, n in enumerate(self.names)}

    def reset(self, p: Percept) -> None:
        for t in self.triggers:
            t.reset(p)
