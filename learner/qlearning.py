"""Q-learning over a Q-table: epsilon-greedy choice, Watkins's update, decaying schedules.

Semantics, each a named option of the mission's ``learn:`` block with the paper's value as the
default (Martinson, Stoytchev and Arkin 2002):

- ``Q(s, a) += alpha (R + gamma^k max_a' Q(s', a') - Q(s, a))``: ``R`` is the reward earned since
  the decision (summed, never lost); ``k`` is 1 (``discount: per_decision``) or the ticks between
  the decisions with ``R`` discounted per tick (``per_tick``, the semi-MDP form for options).
- ``alpha`` starts at 1.0 and is multiplied by 0.99 at each update (the paper: "reduced each time
  the table is updated"); ``epsilon`` starts at 0.5 and is multiplied by 0.99 once per scenario
  (the paper gives the factor, not the clock; per scenario leaves the exploration it describes
  around scenario 160). Each clock is an option: ``alpha_decay_on``, ``epsilon_decay_on``.
- The Q-table starts uniform in ``[0, 1)`` from the session's seed.
- At the end of a scenario the last decision is updated too: ``terminal: paper`` bootstraps from
  the state the agent stays in (so Q can exceed the largest reward, 11.47 > 10 in the paper's
  Table 1); ``terminal: absorbing`` uses the reward alone. At the tick limit (not an end of the
  task) ``truncation: bootstrap`` bootstraps from the state reached; ``drop`` skips the update.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from ethogram.learner.qtable import QTable

__all__ = ["QLearner"]


@dataclass
class QLearner:
    """The table and its schedules; shared by the coordinator across a session's scenarios."""

    q: QTable
    gamma: float = 0.9
    alpha: float = 1.0
    alpha_decay: float = 0.99
    epsilon: float = 0.5
    epsilon_decay: float = 0.99
    alpha_per_update: bool = True
    epsilon_per_update: bool = False
    per_tick: bool = False
    absorbing: bool = False
    truncation_bootstrap: bool = True
    updates: int = 0

    def choose(self, s: int, rng: random.Random | None) -> tuple[int, bool]:
        """Epsilon-greedy action for state ``s`` and whether it explored. With ``rng`` None the
        choice is greedy (evaluating a learned policy)."""
        if rng is not None and self.epsilon > 0.0 and rng.random() < self.epsilon:
            return rng.randrange(self.q.n_actions), True
        return self.q.best(s), False

    def update(self, s: int, a: int, reward: float, ticks: int, s_next: int | None) -> bool:
        """Watkins's update of ``Q(s, a)`` after ``ticks`` ticks; ``s_next`` None is an absorbing
        end. Returns whether the greedy action of ``s`` changed."""
        q = self.q
        before = q.best(s)
        if s_next is None:
            target = reward
        else:
            discount = self.gamma**ticks if self.per_tick else self.gamma
            target = reward + discount * q.max(s_next)
        q.update(s, a, target, self.alpha)
        self.updates += 1
        if self.alpha_per_update:
            self.alpha *= self.alpha_decay
        if self.epsilon_per_update:
            self.epsilon *= self.epsilon_decay
        return q.best(s) != before

    def end_scenario(self) -> None:
        """Decay the schedules that decay once per scenario."""
        if not self.alpha_per_update:
            self.alpha *= self.alpha_decay
        if not self.epsilon_per_update:
            self.epsilon *= self.epsilon_decay

    def state(self) -> dict[str, object]:
        """Everything needed to resume, JSON-ready (floats round-trip exactly through JSON)."""
        return {
            "q": self.q.rows,
            "alpha": self.alpha,
            "epsilon": self.epsilon,
            "updates": self.updates,
        }

    def restore(self, state: dict[str, object]) -> None:
        self.q = QTable(state["q"])  # type: ignore[arg-type]
        self.alpha = float(state["alpha"])  # type: ignore[arg-type]
        self.epsilon = float(state["epsilon"])  # type: ignore[arg-type]
        self.updates = int(state["updates"])  # type: ignore[call-overload]
