"""The trigger vector: the bits of an ordered list of triggers, the Q coordinator's state.

Bit order is the list's order, high to low, as the paper writes its states: for
``[NEAR, CAN_INTERCEPT]`` the state ``"10"`` means NEAR true and CAN_INTERCEPT false.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ethogram.sim.percept import Percept
from ethogram.triggers.base import Trigger

__all__ = ["TriggerVector"]


class TriggerVector:
    """Ordered named triggers evaluated together into an integer state ``0 .. 2**k - 1``."""

    __slots__ = ("_items", "bits", "names", "triggers")

    def __init__(self, names: Sequence[str], triggers: Sequence[Trigger]) -> None:
        if len(names) != len(triggers):
            raise ValueError("one name per trigger")
        self.names = tuple(names)
        self.triggers = tuple(triggers)
        #: Each trigger, and whether it caches its calls as the base class does (so :meth:`bits`
        #: reads its cache, or evaluates it, without the frame of its ``__call__``).
        self._items = tuple((t, type(t).__call__ is Trigger.__call__) for t in self.triggers)
        #: ``bits(p)``: this tick's state, the first trigger the highest bit (every trigger
        #: called as ``t(p)`` would: :meth:`Trigger.__call__`'s per-tick cache, inline). Two
        #: triggers that cache as the base class does, the paper's state, are read written
        #: out (:func:`_bits2`); any other vector in a loop (:meth:`_bits`).
        self.bits: Callable[[Percept], int] = (
            _bits2(*self.triggers)
            if len(self._items) == 2 and all(c for _, c in self._items)
            else self._bits
        )

    def __len__(self) -> int:
        return len(self.triggers)

    @property
    def size(self) -> int:
        """The number of states, ``2**k``."""
        return 1 << len(self.triggers)

    def _bits(self, p: Percept) -> int:
        """:attr:`bits` in a loop over the triggers."""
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


def _bits2(t0: Trigger, t1: Trigger) -> Callable[[Percept], int]:
    """:meth:`TriggerVector._bits` for two triggers that cache as :class:`Trigger` does, the
    loop written out: the same evaluations in the same order, the same state."""

    def bits2(p: Percept) -> int:
        stamp = p.stamp
        if t0._tick == stamp:
            v0 = t0._value
        else:
            v0 = t0.evaluate(p)
            t0._tick = stamp
            t0._value = v0
        if t1._tick == stamp:
            v1 = t1._value
        else:
            v1 = t1.evaluate(p)
            t1._tick = stamp
            t1._value = v1
        return (2 if v0 else 0) | (1 if v1 else 0)

    return bits2
