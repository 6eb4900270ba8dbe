"""The reward spec: terms of the form "``value`` each tick ``action`` runs while ``if`` holds".

The paper's is one term: ``{action: TERMINATE, if: NEAR, value: 10}``. A term without ``action``
applies whatever runs, one without ``if`` on every tick: ``{value: -0.01}`` is a per-tick cost.
A term with ``end: true`` ends the scenario when it pays (the paper "forcefully ends the scenario
after rewarding the Q-learner").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from ethogram.sim.percept import Percept
from ethogram.triggers import Trigger

__all__ = ["Payment", "RewardSpec", "RewardTerm"]


class RewardTerm:
    """One term: the action index it pays for (``None``: any), its guard (``None``: always)."""

    __slots__ = ("action", "end", "guard", "label", "value")

    def __init__(
        self, action: int | None, guard: Trigger | None, value: float, end: bool, label: str
    ) -> None:
        self.action = action
        self.guard = guard
        self.value = value
        self.end = end
        self.label = label


class Payment(NamedTuple):
    """One tick's reward: the ``total``; whether a ``positive`` term paid; the first paying term
    that ends the scenario (``ender``); whether an ``event`` paid: a term with an action or a
    guard, as opposed to an unconditional per-tick cost. Only events count as "a reward was
    received" for the decision rule, so a per-tick cost does not make the learner decide every
    tick."""

    total: float
    positive: bool
    ender: RewardTerm | None
    event: bool


class RewardSpec:
    """The sum of the terms that hold this tick."""

    __slots__ = ("terms",)

    def __init__(self, terms: Sequence[RewardTerm]) -> None:
        self.terms = tuple(terms)

    def __call__(self, p: Percept, action: int) -> Payment:
        """This tick's reward for running ``action`` (see :class:`Payment`)."""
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
            if t.value != 0.0 and (t.action is not None or t.guard is not None):
                event = True
            if t.end and ender is None:
                ender = t
        return Payment(total, positive, ender, event)
