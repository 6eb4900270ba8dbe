"""The Q-table: one row of action values per state, greedy choice, Watkins's update.

Values are plain Python floats in lists of rows (a few dozen numbers: numpy would only add cost
per call). Ties in the greedy choice go to the first action in the list, so the policy is a pure
function of the table.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

__all__ = ["QTable"]


class QTable:
    """``n_states`` rows of ``n_actions`` values."""

    __slots__ = ("n_actions", "n_states", "rows")

    def __init__(self, rows: Sequence[Sequence[float]]) -> None:
        self.rows = [list(map(float, r)) for r in rows]
        self.n_states = len(self.rows)
        self.n_actions = len(self.rows[0]) if self.rows else 0

    @classmethod
    def uniform(
        cls, n_states: int, n_actions: int, rng: random.Random, low: float = 0.0, high: float = 1.0
    ) -> QTable:
        """Values drawn uniformly in ``[low, high)``, row by row (the paper: [0, 1))."""
        return cls(
            [[low + (high - low) * rng.random() for _ in range(n_actions)] for _ in range(n_states)]
        )

    def best(self, s: int) -> int:
        """The greedy action in state ``s`` (the first of equal values)."""
        row = self.rows[s]
        b = 0
        v = row[0]
        for a in range(1, len(row)):
            if row[a] > v:
                b, v = a, row[a]
        return b

    def max(self, s: int) -> float:
        return max(self.rows[s])

    def policy(self) -> list[int]:
        """The greedy action of every state."""
        return [self.best(s) for s in range(self.n_states)]

    def update(self, s: int, a: int, target: float, alpha: float) -> None:
        """``Q(s, a) += alpha * (target - Q(s, a))``; the target is ``r + gamma max Q(s', .)``
        (Watkins) or just ``r`` at an absorbing end."""
        row = self.rows[s]
        row[a] += alpha * (target - row[a])

    def copy(self) -> QTable:
        return QTable(self.rows)

    def flat(self) -> list[float]:
        return [v for row in self.rows for v in row]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, QTable) and self.rows == other.rows

    def __repr__(self) -> str:
        return f"QTable({self.n_states} states x {self.n_actions} actions)"
