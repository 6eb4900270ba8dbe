"""What a recorder reads of the agents' behaviours, through the hooks every coordinator
offers the viewer (:mod:`ethogram.missions.coordinators`): the FSAs they run, the triggers they
can evaluate and those the running states use, the assemblages they can run."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def _used_fsas(runtime: Any) -> list[str]:
    """The FSAs the agents run (their own and the sub-FSAs under them), in the mission's order."""
    from ethogram.missions.fsa import FSA

    seen: set[str] = set()

    def walk(b: Any) -> None:
        if isinstance(b, FSA):
            if b.name in seen:
                return
            seen.add(b.name)
            for st in b.states.values():
                walk(st.behaviour)
        else:
            for a in getattr(b, "actions", ()):
                walk(a)

    for c in runtime.controllers:
        walk(c.behaviour)
    return [f for f in runtime.mission.model.fsa if f in seen]


def _sub_fsas(model: Any) -> dict[str, dict[str, str]]:
    """Per FSA of the mission, its states that run a sub-FSA and which."""
    return {
        f: {name: st.run for name, st in spec.states.items() if st.run in model.fsa}
        for f, spec in model.fsa.items()
    }


def _under(subs: dict[str, dict[str, str]], tops: Sequence[str]) -> list[str]:
    """The FSAs ``tops`` and every sub-FSA their states run, at any depth."""
    out: list[str] = []
    todo = list(tops)
    while todo:
        f = todo.pop(0)
        if f not in out:
            out.append(f)
            todo += list(subs.get(f, {}).values())
    return out


def _used_triggers(controller: Any) -> dict[str, Any]:
    """The controller's named triggers that its behaviour (FSA, sub-FSAs, Q coordinator) uses."""
    seen = _trigger_ids(controller.behaviour)
    return {n: t for n, t in controller.triggers.items() if id(t) in seen}


def _active_triggers(controller: Any) -> set[int]:
    """The ids of the triggers the active states use: the guards (and ``end`` guards) of the
    active state at each level of the FSA, and everything a learner choosing there can
    evaluate (its state's triggers and reward guards, its actions'). The other triggers are not
    evaluated until a state that uses them is entered (MissionLab's demand-driven rule)."""
    from ethogram.missions.fsa import FSA

    b = controller.behaviour
    ids: set[int] = set()
    while isinstance(b, FSA) and b.current is not None:
        st = b.current
        guards = [g for g, _, _ in st.transitions]
        if st.end is not None:
            guards.append(st.end)
        ids |= _trigger_ids(*guards)
        b = st.behaviour
    if not isinstance(b, FSA):
        ids |= _trigger_ids(b)
    return ids


def _trigger_ids(*roots: Any) -> set[int]:
    """The ids of the triggers under ``roots`` (triggers, FSAs, Q coordinators; an assemblage
    holds none): each trigger and the triggers it combines, every guard of an FSA's states and
    sub-FSAs, everything a Q coordinator evaluates."""
    from ethogram.missions.fsa import FSA
    from ethogram.triggers import Trigger

    seen: set[int] = set()

    def triggers_of(t: Any) -> None:
        if id(t) in seen:
            return
        seen.add(id(t))
        for ch in t.children():
            triggers_of(ch)

    def walk(b: Any) -> None:
        if isinstance(b, Trigger):
            triggers_of(b)
        elif isinstance(b, FSA):
            for st in b.states.values():
                for guard, _, _ in st.transitions:
                    triggers_of(guard)
                if st.end is not None:
                    triggers_of(st.end)
                walk(st.behaviour)
        elif hasattr(b, "vector"):  # a Q coordinator
            for t in b.vector.triggers:
                triggers_of(t)
            for term in b.reward.terms:
                if term.guard is not None:
                    triggers_of(term.guard)
            for a in b.actions:
                walk(a)

    for root in roots:
        walk(root)
    return seen


def _assemblages(behaviour: Any) -> list[Any]:
    """Every assemblage under a behaviour (an FSA's states, sub-FSAs, a Q coordinator's
    actions), once each."""
    from ethogram.assemblages import Assemblage
    from ethogram.missions.fsa import FSA

    if isinstance(behaviour, Assemblage):
        return [behaviour]
    if isinstance(behaviour, FSA):
        parts = [st.behaviour for st in behaviour.states.values()]
    else:
        parts = list(getattr(behaviour, "actions", ()))
    found = {id(a): a for part in parts for a in _assemblages(part)}
    return list(found.values())
