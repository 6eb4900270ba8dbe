"""The reward spec: terms of the form "``value`` each tick ``action`` runs while ``if`` holds".

The paper's is one term: ``{action: TERMINATE, if: NEAR, value: 10}``. A term without ``action``
applies whatever runs, one without ``if`` on every tick: ``{value: -0.01}`` is a per-tick cost.
A term with ``end: true`` ends the scenario when it pays (the paper "forcefully ends the scenario
after rewarding the Q-learner").

A tick on which a term paid is followed by a decision (the paper queries the table "every time
the robot's perceptual state changes or a reward is received") when the term ``decides``: by
default a term with an ``action`` or an ``if`` does, and a term that pays on every tick whatever
runs (``{value: -0.01}``, a cost of time) does not, since it brings no news and would make every
tick a decision. A term's ``decide`` key says it explicitly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from ethogram.sim.percept import Percept
from ethogram.triggers import Trigger

__all__ = ["Payment", "RewardSpec", "RewardTerm"]


class RewardTerm:
    """One term: the action index it pays for (``None``: any), its guard (``None``: always),
    whether it ends the scenario when it pays, and whether a tick it paid on ``decides``
    (``None``: a term with an action or a guard does, an unconditional one does not)."""

    __slots__ = ("action", "decides", "end", "guard", "label", "value")

    def __init__(
        self,
        action: int | None,
        guard: Trigger | None,
        value: float,
        end: bool,
        label: str,
        decides: bool | None = None,
    ) -> None:
        self.action = action
        self.guard = guard
        self.value = value
        self.end = end
        self.label = label
        self.decides = (action is not None or guard is not None) if decides is None else decides


class Payment(NamedTuple):
    """One tick's reward: the ``total``; whether a ``positive`` term paid; the first term that
    held and ends the scenario (``ender``); whether a term that ``decides`` paid a non-zero value
    (``event``: "a reward was received", for the decision rule)."""

    total: float
    positive: bool
    ender: RewardTerm | None
    event: bool


_NOTHING = Payment(0.0, False, None, False)


class RewardSpec:
    """The sum of the terms that hold this tick."""

    __slots__ = ("terms",)

    def __init__(self, terms: Sequence[RewardTerm]) -> None:
        self.terms = tuple(terms)

    def can_pay(self, action: int) -> bool:
        """Whether some term can pay while ``action`` runs (one without an action always can):
        on the ticks of an action none can, :meth:`__call__` answers nothing earned."""
        return any(t.action is None or t.action == action for t in self.terms)

    def __call__(self, p: Percept, action: int) -> Payment:
        """This tick's reward for running ``action`` (see :class:`Payment`)."""
        if not self.terms:
            return _NOTHING
        total = 0.0
        positive = event = False
        ender: RewardTerm | None = None
        for t in self.terms:
            if t.action is not None and t.action != action:
                continue
            if t.guard is not None and not t.guard(p):
                continue
            total += t.value
            if t.value > 0:
                positive = True
            if t.value != 0.0 and t.decides:
                event = True
            if t.end and ender is None:
                ender = t
        if total == 0.0 and not event and ender is None and not positive:
            return _NOTHING  # most ticks: no allocation
        return Payment(total, positive, ender, event)
