"""The FSA coordinator: runs an agent's automaton as drawn.

Semantics (MissionLab's, without its one-cycle lag):

- Each tick, the active state's transitions are checked in rule order; the first whose guard
  holds fires, and the state it leads to runs *this* tick. At most one transition per tick and FSA
  level, so a one-shot state (PickUp) always runs once.
- Only the active state's triggers and assemblage are computed (demand-driven). When a state's
  guards include a stateful trigger (a timer or a filter), all its guards are evaluated every tick
  so that trigger sees each tick; otherwise evaluation stops at the first true guard.
- Entering a state resets its stateful triggers ("Wait 5 s" counts from the entry) and fires its
  assemblage's effects.
- A state may run a sub-FSA: the parent's transitions are checked first, then the sub-FSA's.
  The guard ``DONE`` is true once the sub-FSA is in a final state.
- The FSA has finished when it is in a final state; the state's assemblage (Stop by default) goes
  on running.
- A state may hand its choice to a learner (``run: {learn: NAME}``): the learner, a coordinator
  (:mod:`ethogram.missions.coordinators`), picks what runs while the state is active. The
  state's own transitions are checked first each tick, as every state's; when one fires the
  learner is told (``exit``) before the next state is entered. Leaving a state whose behaviour
  is a sub-FSA tells the sub-FSA's active state in turn.
- A state with an ``end`` guard ends the run (the world's ``end_scenario`` effect) on a tick it
  runs while the guard holds, checked after its behaviour acted: the same tick, and the same
  order, in which a Q coordinator's reward with ``end: true`` ends a scenario.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, Protocol

from ethogram.assemblages import Vector
from ethogram.sim.percept import Percept
from ethogram.triggers import Trigger

__all__ = [
    "FSA",
    "Behaviour",
    "State",
    "SubDone",
    "Transition",
    "active_triggers_of",
    "triggers_of",
]


class Behaviour(Protocol):
    """What a state (or a Q coordinator's action) runs: an assemblage or a sub-FSA."""

    name: str

    def enter(self, p: Percept) -> None: ...

    def act(self, p: Percept) -> Vector: ...

    def leaf(self) -> Any: ...

    @property
    def finished(self) -> bool: ...


#: A logged transition: (tick, from state path, to state path, guard label).
Transition = tuple[int, str, str, str]


class State:
    """One state of a built FSA."""

    __slots__ = (
        "_guards",
        "behaviour",
        "end",
        "end_label",
        "eval_all",
        "exits",
        "final",
        "name",
        "resets",
        "transitions",
    )

    def __init__(self, name: str, behaviour: Behaviour, final: bool) -> None:
        self.name = name
        self.behaviour = behaviour
        self.final = final
        #: Whether leaving the state must tell its behaviour (a learner, or a sub-FSA).
        self.exits = hasattr(behaviour, "exit")
        self.transitions: tuple[tuple[Trigger, State, str], ...] = ()
        #: The transitions as the tick reads them: ``(guard, cached, target, label)``, ``cached``
        #: when the guard caches its calls as :class:`Trigger` does (so :meth:`FSA.act` reads
        #: its cache, or evaluates it, without the frame of its ``check``).
        self._guards: tuple[tuple[Trigger, bool, State, str], ...] = ()
        self.eval_all = False
        self.resets: tuple[Trigger, ...] = ()
        #: The guard that ends the run while this state runs (None: none), and its text.
        self.end: Trigger | None = None
        self.end_label = ""

    def set_transitions(
        self,
        transitions: Sequence[tuple[Trigger, State, str]],
        end: tuple[Trigger, str] | None = None,
    ) -> None:
        self.transitions = tuple(transitions)
        self._guards = tuple(
            (g, type(g).check is Trigger.check, target, label)
            for g, target, label in self.transitions
        )
        stateful = tuple(g for g, _, _ in self.transitions if g.stateful)
        self.eval_all = bool(stateful)
        if end is not None:
            self.end, self.end_label = end
            if self.end.stateful:
                stateful = (*stateful, self.end)
        self.resets = stateful

    def guards(self) -> tuple[Trigger, ...]:
        """Its transitions' guards, in rule order, and its ``end`` guard (if any)."""
        guards = tuple(g for g, _, _ in self.transitions)
        return guards if self.end is None else (*guards, self.end)

    def __repr__(self) -> str:
        return f"State({self.name!r})"


class FSA:
    """A built FSA for one agent (itself a :class:`Behaviour`, so it can be a sub-FSA)."""

    __slots__ = ("current", "finished", "log", "name", "prefix", "start", "states")

    def __init__(self, name: str, prefix: str, log: list[Transition]) -> None:
        self.name = name
        self.prefix = prefix
        self.log = log
        self.states: dict[str, State] = {}
        self.start: State | None = None
        self.current: State | None = None
        #: Whether it is in a final state (the tick loop asks every tick: an attribute, kept
        #: with :attr:`current`).
        self.finished = False

    def enter(self, p: Percept) -> None:
        """Start (or restart) at the start state."""
        assert self.start is not None
        self.current = None  # what ran before (another scenario, another visit) is over
        self.finished = False
        self._go(self.start, p)

    def exit(self, p: Percept) -> None:
        """The state running this FSA is left: its active state's behaviour is told."""
        st = self.current
        if st is not None and st.exits:
            st.behaviour.exit(p)  # type: ignore[attr-defined]

    def _go(self, st: State, p: Percept) -> None:
        old = self.current
        if old is not None and old.exits:
            old.behaviour.exit(p)  # type: ignore[attr-defined]
        self.current = st
        self.finished = st.final
        for t in st.resets:
            t.reset(p)
        st.behaviour.enter(p)

    def act(self, p: Percept) -> Vector:
        st = self.current
        assert st is not None
        guards = st._guards
        if guards:
            if st.eval_all:  # every guard, the first that holds fires
                fired: tuple[State, str] | None = None
                for guard, _, target, label in guards:
                    if guard.check(p) and fired is None:
                        fired = (target, label)
                if fired is not None:
                    st = self._fire(st, fired[0], fired[1], p)
            else:
                # each guard as guard.check(p) gives it, Trigger.check's per-tick cache inline
                stamp = p.stamp
                for guard, cached, target, label in guards:
                    if not cached:
                        holds = guard.check(p)
                    elif guard._tick == stamp:
                        holds = guard._value
                    else:
                        holds = guard.evaluate(p)
                        guard._tick = stamp
                        guard._value = holds
                    if holds:
                        st = self._fire(st, target, label, p)
                        break
        v = st.behaviour.act(p)
        if st.end is not None and st.end.check(p):
            p.request(
                "end_scenario", reason=f"state {self.prefix}{st.name} ended it: {st.end_label}"
            )
        return v

    def _fire(self, st: State, target: State, label: str, p: Percept) -> State:
        """Take the transition from ``st`` to ``target`` (guard ``label``): log it, go."""
        self.log.append((p.tick, self.prefix + st.name, self.prefix + target.name, label))
        self._go(target, p)
        return target

    def leaf(self) -> Any:
        """The assemblage running now, through any sub-FSAs."""
        assert self.current is not None
        return self.current.behaviour.leaf()

    @property
    def state_path(self) -> str:
        """The active state, with the sub-FSA's state after a slash: ``FORAGE/WANDER``."""
        st = self.current
        if st is None:
            return ""
        sub = st.behaviour
        if isinstance(sub, FSA) and sub.current is not None:
            return sub.state_path
        return self.prefix + st.name

    # -- what the viewer shows (read-only; see ethogram.missions.coordinators) --------------
    @property
    def state_names(self) -> list[str]:
        """Its states, in the file's order (the lanes of its state timeline)."""
        return list(self.states)

    def behaviours(self) -> list[Behaviour]:
        """What its states run (assemblages, sub-FSAs, learners), in state order."""
        return [st.behaviour for st in self.states.values()]

    def triggers(self) -> Iterator[Trigger]:
        """Every trigger it can evaluate: each state's guards and ``end`` guard, and those of
        what its states run (sub-FSAs, learners)."""
        for st in self.states.values():
            yield from st.guards()
            yield from triggers_of(st.behaviour)

    def active_triggers(self) -> Iterator[Trigger]:
        """The triggers it can evaluate now: the active state's guards and ``end`` guard and
        what the state's behaviour can evaluate now (none before it starts)."""
        st = self.current
        if st is not None:
            yield from st.guards()
            yield from active_triggers_of(st.behaviour)

    def __repr__(self) -> str:
        return f"FSA({self.name!r}, state={self.state_path!r})"


def triggers_of(behaviour: Any) -> Iterable[Trigger]:
    """Every trigger a behaviour can evaluate (its ``triggers()``; an assemblage, or a
    coordinator that does not say, has none)."""
    hook = getattr(behaviour, "triggers", None)
    return hook() if callable(hook) else ()


def active_triggers_of(behaviour: Any) -> Iterable[Trigger]:
    """The triggers a behaviour can evaluate now (its ``active_triggers()``, else none)."""
    hook = getattr(behaviour, "active_triggers", None)
    return hook() if callable(hook) else ()


class SubDone(Trigger):
    """The ``DONE`` guard: true when ``fsa`` (a state's sub-FSA) is in a final state."""

    __slots__ = ("fsa",)

    def __init__(self, fsa: FSA) -> None:
        super().__init__()
        self.fsa = fsa

    def evaluate(self, p: Percept) -> bool:
        return self.fsa.finished
