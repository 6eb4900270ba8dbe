"""Coordinators: what decides, tick by tick, which behaviour an agent runs.

A coordinator is a port. The hand-drawn FSA (:class:`ethogram.missions.fsa.FSA`) and the
Q-table (:class:`ethogram.learner.coordinator.QCoordinator`) are two implementations of one
protocol, :class:`Coordinator`; a plugin adds another (a behaviour tree, a DQN policy) by
registering a :class:`CoordinatorKind` under a name, as schemas and triggers are registered. A
mission names a kind with ``use:`` in an entry of ``learn.learners`` (``QLearning`` by default).

The protocol, per agent and per place it chooses (an agent's whole behaviour, or one FSA state
that hands its choice over with ``run: {learn: NAME}``):

- ``enter(p)``: it starts choosing (the scenario's first tick, or its state was entered);
- ``act(p)``: this tick's vector (or ``None``: it waits for a decision from outside, see
  :func:`ethogram.sim.loop.tick_steps`), running the behaviour it chose;
- ``exit(p)``: its state was left through one of the state's own transitions (which always
  take precedence); it settles what it has pending (a learner updates its last decision);
- ``finished``, ``leaf()``, ``state_path``: as every :class:`~ethogram.missions.fsa.Behaviour`;
- what it records: ``log`` (transitions, as the FSA's) and, for a learner, its per-scenario
  statistics (``stats``: reward, decisions, updates, the decisions themselves);
- what the viewer shows (read-only hooks a recording asks for, :mod:`ethogram.recording`; a
  coordinator without them is recorded with its name as its one state and no trigger lanes):
  ``state_names`` (its agent's state timeline: an FSA's states, a learner's actions),
  ``behaviours()`` (what it can run: assemblages, whose schema vectors are drawn, and sub-FSAs,
  whose graphs are drawn), ``triggers()`` (every trigger it can evaluate, with those of what it
  runs: each gets a lane) and ``active_triggers()`` (those it can evaluate now: a lane ends
  when its trigger leaves this set); each trigger's value on a tick is its ``value_at(stamp)``
  (:class:`ethogram.triggers.Trigger`);
- what it has learned: :class:`Learned` (its learner's ``learned(agent)``), in one shape that
  every output of a session reads (the summary, ``--json``, metrics.csv, q.json, the
  recording): numbers it tracks per scenario, a value per state and action if it keeps such a
  table, and anything else as JSON-ready data; and its warnings (``warnings``), in terms of its
  own options;
- what it exports: :class:`Policy`, its greedy choice as a function of the trigger bits, which
  :mod:`ethogram.learner.export` writes back into the drawn FSA (a coordinator that cannot say
  it that way exports ``None``, and its mission is not exported).

A kind's ``factory`` (a callable, or ``"module:attr"`` loaded on first use, so that naming a
kind never imports the layer that implements it) makes the session-level learner of one
``learn.learners`` entry; that object builds the per-agent coordinators
(:class:`ethogram.learner.learners.QLearning` documents what a session asks of it).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from ethogram.sim.percept import Percept
from ethogram.sim.registry import Registry

__all__ = [
    "COORDINATORS",
    "Coordinator",
    "CoordinatorKind",
    "Learned",
    "Policy",
    "coordinator_kind",
]


class Coordinator(Protocol):
    """The coordinator protocol (see the module docstring)."""

    name: str

    def enter(self, p: Percept) -> None: ...

    def act(self, p: Percept) -> Any: ...

    def exit(self, p: Percept) -> None: ...

    def leaf(self) -> Any: ...

    @property
    def finished(self) -> bool: ...


@dataclass(frozen=True)
class Policy:
    """A coordinator's greedy choice as a function of its trigger bits: ``table[bits]`` is the
    index in ``actions`` (with ``with_action``, ``table[bits * |A| + running]``)."""

    triggers: tuple[str, ...]
    actions: tuple[str, ...]
    table: tuple[int, ...]
    with_action: bool = False


@dataclass(frozen=True)
class Learned:
    """What a learner has learned for one agent, in the shape every output of a session reads.

    A kind fills what it has; nothing here assumes a Q-table:

    - ``states``: the labels of the states its decisions are made in (``Decision.state``
      indexes them; by default the trigger bits, ``"01"``): visits, tries, the recording's log;
    - ``schedules``: numbers it tracks per scenario, by name, in the order shown (a Q-learner:
      ``alpha``, ``epsilon``; a softmax learner: its ``temperature``; a network: its loss):
      metrics.csv columns, the progress line, the recording's schedule plots;
    - ``values``: a value per state and action, row by row in ``states`` order (a Q-table), or
      ``None``: the Table-1 layout, the ``Q[...]`` columns of metrics.csv, ``q`` in q.json and
      ``--json``, the recording's Q plots (all of them absent without values);
    - ``updates``: how often what it learned changed over the session (for the warnings);
    - ``data``: anything else, JSON-ready (a behaviour tree's shape, a bandit's means, a
      network's size): ``learned`` in ``--json`` and q.json, a line per key in the summary.
    """

    states: tuple[str, ...]
    schedules: Mapping[str, float] = field(default_factory=dict)
    values: tuple[tuple[float, ...], ...] | None = None
    updates: int = 0
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CoordinatorKind:
    """A registered kind of coordinator: its ``params`` (the pydantic model of a
    ``learn.learners`` entry, derived from :class:`ethogram.missions.model.LearnerBase`; None
    for a kind no entry names, the FSA) and its ``factory``."""

    name: str
    summary: str
    params: Any
    factory: Callable[..., Any] | str

    def load(self) -> Callable[..., Any]:
        """The factory, imported on first use when given as ``"module:attr"``."""
        f = self.factory
        if callable(f):
            return f
        module, _, attr = f.partition(":")
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj  # type: ignore[no-any-return]


COORDINATORS: Registry[CoordinatorKind] = Registry("coordinator")


def coordinator_kind(
    name: str, params: Any, factory: Callable[..., Any] | str, summary: str | None = None
) -> CoordinatorKind:
    """Register a coordinator kind: a mission's ``learn.learners`` entry with ``use: name`` is
    validated by ``params`` and made by ``factory(spec, seed)`` (see the module docstring)."""
    doc = summary or (getattr(params, "__doc__", None) or "").strip().split("\n")[0]
    return COORDINATORS.register(name, CoordinatorKind(name, doc, params, factory))


coordinator_kind(
    "FSA",
    None,
    "ethogram.missions.fsa:FSA",
    "the hand-drawn finite-state automaton: transitions in rule order, the first true wins",
)
