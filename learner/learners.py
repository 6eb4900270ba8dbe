"""One learner of a session: the ``QLearning`` coordinator kind.

A :class:`QLearning` is what a session holds for one of the mission's learners (see
:mod:`ethogram.missions.learners`): its tables (one per agent, or one for all with ``share:
true``) and, in one runtime, its agents' Q coordinators. It is also what a session asks of any
coordinator kind's learner (:mod:`ethogram.missions.coordinators`); a plugin's kind provides the
same methods:

- ``QLearning(spec, seed)``: a fresh learner (its tables drawn from the seed);
- ``coordinator(builder)``: the coordinator of ``builder.agent`` in a runtime being built (the
  runtime's ``choose``; a learner builds one per agent and keeps them in ``coordinators``);
- ``begin(k, learning)``: scenario ``k`` starts (``k`` None: greedy, no exploration);
  ``finish(terminal)``: it ended (``terminal[agent]``: the task ended for that agent, else the
  tick limit cut it short);
- ``learned(agent)``: what it has learned for that agent, a
  :class:`~ethogram.missions.coordinators.Learned` (state labels, schedules by name, a value
  per state and action or None, updates, any other data): every output of the session (the
  summary, ``--json``, metrics.csv, q.json, the recording) reads it, nothing else;
- ``warnings(agent, seat)``: its signs that nothing was learned, in terms of its own options
  (``seat`` holds the agent's ``rows``, ``tries``, ``states`` and ``evaluation``; a kind
  without the method gets the warnings every kind gets,
  :func:`~ethogram.learner.diagnostics.task_warnings`);
- ``state()``, ``restore(state)``, ``frozen()``: a checkpoint, and a greedy copy that does not
  learn (for the evaluation);
- ``policy(agent)``: what it exports (:class:`~ethogram.missions.coordinators.Policy`, or
  None: its choice cannot be written as transitions, and no ``policy.yaml`` is written).

:class:`QLearning` keeps a table per agent (``tables_of(agent)``, a
:class:`~ethogram.learner.qlearning.QLearner`), which only it and the environments read.

Randomness: the learn block's own learner (today's files) draws its table from ``(seed,
"q-init")`` and explores scenario ``k`` with ``(seed, "explore", k)``, as it always did; a named
learner draws from ``(seed, "q-init", NAME)`` (shared) or ``(seed, "q-init", NAME, AGENT)``
and explores with ``(seed, "explore", k, NAME, AGENT)``: every agent its own stream, and a
learner's numbers do not depend on the other learners.
"""

from __future__ import annotations

import dataclasses
import random
from typing import Any

from ethogram.learner.build import coordinator_for, learner_for, n_states
from ethogram.learner.coordinator import QCoordinator, TeamPurse, state_labels
from ethogram.learner.diagnostics import (
    EPSILON_OPTIONS,
    Q_SCHEDULES,
    LearnWarning,
    session_warnings,
)
from ethogram.learner.qlearning import QLearner
from ethogram.missions.coordinators import Learned, Policy
from ethogram.missions.learners import LearnerSpec
from ethogram.sim import rng

__all__ = ["QLearning"]


class QLearning:
    """A Q-learner of a session (see the module docstring)."""

    kind = "QLearning"

    def __init__(
        self, spec: LearnerSpec, seed: int, tables: dict[str, QLearner] | None = None
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.block = spec.block
        self.agents = list(spec.agents)
        self.seed = int(seed)
        self.triggers = list(self.block.triggers)
        self.actions = list(self.block.actions)
        self.with_action = self.block.state == "bits_and_action"
        if tables is None:
            ns, na = n_states(self.block), len(self.actions)
            if spec.single:
                tables = {a: learner_for(self.block, ns, na, self.seed) for a in self.agents}
            elif spec.share:
                shared = learner_for(self.block, ns, na, self.seed, self.name)
                tables = dict.fromkeys(self.agents, shared)
            else:
                tables = {
                    a: learner_for(self.block, ns, na, self.seed, self.name, a) for a in self.agents
                }
        self.tables = tables
        self.coordinators: dict[str, QCoordinator] = {}
        self.purse = TeamPurse()
        self.learning = True

    # -- what it learns ---------------------------------------------------------------------
    @property
    def shared(self) -> bool:
        """One table for every agent."""
        return len(self.agents) > 1 and len(self.distinct()) == 1

    def distinct(self) -> list[QLearner]:
        """Its tables, each once, in agent order."""
        seen: dict[int, QLearner] = {}
        for a in self.agents:
            seen.setdefault(id(self.tables[a]), self.tables[a])
        return list(seen.values())

    def tables_of(self, agent: str) -> QLearner:
        return self.tables[agent]

    #: The options that make it explore more, and its decaying schedules, as its warnings name
    #: them (a kind built on this one that explores otherwise names its own).
    explore_options: tuple[str, ...] = EPSILON_OPTIONS
    decaying: tuple[tuple[str, str, str, tuple[str, ...]], ...] = Q_SCHEDULES

    def states_of(self) -> tuple[str, ...]:
        """The labels of its Q states: the trigger bits (with the running action)."""
        return tuple(state_labels(len(self.triggers), self.actions, self.with_action))

    def schedules(self, agent: str) -> dict[str, float]:
        """The numbers it tracks per scenario: the learning and exploration rates."""
        L = self.tables[agent]
        return {"alpha": L.alpha, "epsilon": L.epsilon}

    def learned(self, agent: str) -> Learned:
        """What ``agent``'s table holds: its values, schedules and updates."""
        L = self.tables[agent]
        return Learned(
            self.states_of(),
            self.schedules(agent),
            tuple(tuple(r) for r in L.q.rows),
            L.updates,
        )

    def warnings(self, agent: str, seat: Any) -> list[LearnWarning]:
        """The session's signs that ``agent``'s table learned nothing, naming its options."""
        return session_warnings(
            seat.rows,
            self.block,
            seat.states,
            self.actions,
            seat.tries,
            self.tables[agent].updates,
            seat.evaluation,
            explore=self.explore_options,
            schedules=self.decaying,
        )

    def state(self) -> list[dict[str, object]]:
        """The tables and schedules, JSON-ready, in :meth:`distinct` order."""
        return [L.state() for L in self.distinct()]

    def restore(self, state: list[dict[str, Any]]) -> None:
        for L, st in zip(self.distinct(), state, strict=True):
            L.restore(st)

    def frozen(self) -> QLearning:
        """A copy that chooses greedily and never updates (the tables copied, sharing kept)."""
        copies: dict[int, QLearner] = {}
        for L in self.distinct():
            copies[id(L)] = dataclasses.replace(L, q=L.q.copy())
        out = type(self)(self.spec, self.seed, {a: copies[id(self.tables[a])] for a in self.agents})
        out.learning = False
        return out

    def policy(self, agent: str) -> Policy:
        """The greedy choice of ``agent``'s table as a function of the trigger bits."""
        return Policy(
            tuple(self.triggers),
            tuple(self.actions),
            tuple(self.tables[agent].q.policy()),
            self.with_action,
        )

    # -- in a runtime -----------------------------------------------------------------------
    def coordinator(self, builder: Any) -> QCoordinator:
        """The coordinator of ``builder.agent`` over its own triggers and behaviours."""
        agent = builder.agent
        c = coordinator_for(builder, self.block, self.tables[agent], self.purse)
        self.coordinators[agent] = c
        return c

    def explore(self, k: int, agent: str) -> random.Random:
        """Agent ``agent``'s exploration stream for scenario ``k``."""
        if self.spec.single:
            return rng.stream(self.seed, "explore", k)
        return rng.stream(self.seed, "explore", k, self.name, agent)

    def begin(self, k: int | None, learning: bool = True) -> None:
        """Scenario ``k`` starts: each agent explores with its own stream (``k`` None: greedy);
        ``learning`` updates the tables."""
        learning = learning and self.learning
        for a, c in self.coordinators.items():
            c.begin(self.explore(k, a) if k is not None and self.learning else None, learning)

    def finish(self, terminal: dict[str, bool]) -> None:
        """The scenario is over: every agent's last decision is updated, then each table's
        once-per-scenario schedules decay (once, however many agents share it)."""
        learning = False
        for a, c in self.coordinators.items():
            learning = learning or c.learning
            c.finish(terminal[a])
        if learning:
            for L in self.distinct():
                L.end_scenario()
