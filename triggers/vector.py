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

    __slots__ = ("names", "triggers")

    def __init__(self, names: Sequence[str], triggers: Sequence[Trigger]) -> None:
        if len(names) != len(triggers):
            raise ValueError("one name per trigger")
        self.names = tuple(names)
        self.triggers = tuple(triggers)

    def __len__(self) -> int:
        return len(self.triggers)

    @property
    def size(self) -> int:
        """The number of states, ``2**k``."""
        return 1 << len(self.triggers)

    def bits(self, p: Percept) -> int:
        """This tick's state: the first trigger is the highest bit."""
        b = 0
        for t in self.triggers:
            b = (b << 1) | (1 if t(p) else 0)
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
