"""A coordinator kind from a plugin: ``Softmax``, Q-learning that explores by Boltzmann
(softmax) choice instead of epsilon-greedy.

A mission names it in an entry of ``learn.learners`` (``use: Softmax``); the entry takes every
option of ``QLearning`` and two of its own, ``temperature`` and ``temperature_decay``. At a
decision point in state ``s`` the action ``a`` is drawn with probability proportional to
``exp(Q(s, a) / temperature)``: near-equal values are tried about equally, clearly worse ones
rarely, and as the temperature falls (times ``temperature_decay`` once per scenario) the choice
becomes greedy. The greedy evaluation and the exported policy are the table's argmax, as for
``QLearning``; ``epsilon`` is not used, so the session's warnings and schedules name the
temperature instead.

The kind reuses ethogram's Q-learning pieces (the table, the update, the per-agent coordinators
and their exploration streams from the seed); it replaces only the choice. Everything else a
session does with a learner (outputs, checkpoints and ``--resume``, the evaluation, the export,
teams with own or shared tables) comes with it.
"""

from __future__ import annotations

import dataclasses
import math
import random
from typing import Any, Literal

from ethogram.learner.learners import QLearning
from ethogram.learner.qlearning import QLearner
from ethogram.missions.coordinators import coordinator_kind
from ethogram.missions.model import QLearnerModel
from ethogram.sim.params import Fraction, Positive, param


class SoftmaxModel(QLearnerModel):
    """A Q-learner that explores by softmax (Boltzmann) choice."""

    use: Literal["Softmax"] = param("Softmax", "the kind of learner")  # type: ignore[assignment]
    temperature: Positive = param(1.0, "the softmax temperature at the first scenario")
    temperature_decay: Fraction = param(0.99, "the temperature's factor, once per scenario")


@dataclasses.dataclass
class SoftmaxLearner(QLearner):
    """A :class:`QLearner` whose exploring choice is a softmax over the state's Q values."""

    temperature: float = 1.0
    temperature_decay: float = 0.99

    def choose(self, s: int, rng: random.Random | None) -> tuple[int, bool]:
        best = self.q.best(s)
        if rng is None:
            return best, False
        row = self.q.rows[s]
        top = max(row)
        weights = [math.exp((v - top) / self.temperature) for v in row]
        x = rng.random() * sum(weights)
        for a, w in enumerate(weights):
            x -= w
            if x < 0.0:
                return a, a != best
        return len(row) - 1, len(row) - 1 != best

    def end_scenario(self) -> None:
        super().end_scenario()
        self.temperature = max(self.temperature * self.temperature_decay, 1e-6)

    def state(self) -> dict[str, object]:
        return {**super().state(), "temperature": self.temperature}

    def restore(self, state: dict[str, Any]) -> None:
        super().restore(state)
        self.temperature = float(state["temperature"])


class SoftmaxLearning(QLearning):
    """The session's learner of one ``use: Softmax`` entry: ``QLearning`` with softmax tables
    (a table shared by a team stays one table)."""

    kind = "Softmax"
    #: Its warnings name its own options: it explores by temperature, not epsilon.
    explore_options = ("temperature", "temperature_decay")
    decaying = tuple(s for s in QLearning.decaying if s[0] != "epsilon")

    def schedules(self, agent: str) -> dict[str, float]:
        """The learning rate and the temperature (its epsilon is never used)."""
        L = self.tables[agent]
        return {"alpha": L.alpha, "temperature": L.temperature}  # type: ignore[attr-defined]

    def __init__(self, spec: Any, seed: int, tables: dict[str, QLearner] | None = None) -> None:
        super().__init__(spec, seed, tables)
        if tables is None:  # fresh tables: make each a SoftmaxLearner, keeping sharing
            made: dict[int, SoftmaxLearner] = {}
            for a in self.agents:
                L = self.tables[a]
                if id(L) not in made:
                    fields = {f.name: getattr(L, f.name) for f in dataclasses.fields(L)}
                    made[id(L)] = SoftmaxLearner(
                        **fields,
                        temperature=spec.block.temperature,
                        temperature_decay=spec.block.temperature_decay,
                    )
                self.tables[a] = made[id(L)]


coordinator_kind("Softmax", SoftmaxModel, SoftmaxLearning)
