"""What a recorder reads of the agents' behaviours, through the read-only hooks a coordinator
offers the viewer (:mod:`ethogram.missions.coordinators`: ``behaviours()``, ``triggers()``,
``active_triggers()``, ``state_names``; a trigger's ``value_at``): the FSAs they run, the
triggers they can evaluate and those the running states use, the assemblages they can run. A
plugin's coordinator that offers the hooks is recorded as the built-in ones are."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any


def _behaviours(b: Any) -> list[Any]:
    """What a behaviour can run (its ``behaviours()``; an assemblage runs nothing else)."""
    hook = getattr(b, "behaviours", None)
    return list(hook()) if callable(hook) else []


def state_names(b: Any) -> list[str]:
    """The states of an agent's state timeline: an FSA's states, a learner's actions (its
    ``state_names``), or the behaviour's name."""
    names = getattr(b, "state_names", None)
    return list(names) if names is not None else [b.name]


def used_fsas(runtime: Any) -> list[str]:
    """The FSAs the agents run (their own and the sub-FSAs under them), in the mission's order."""
    from ethogram.missions.fsa import FSA

    seen: set[str] = set()

    def walk(b: Any) -> None:
        if isinstance(b, FSA):
            if b.name in seen:
                return
            seen.add(b.name)
        for part in _behaviours(b):
            walk(part)

    for c in runtime.controllers:
        walk(c.behaviour)
    return [f for f in runtime.mission.model.fsa if f in seen]


def sub_fsas(model: Any) -> dict[str, dict[str, str]]:
    """Per FSA of the mission, its states that run a sub-FSA and which."""
    return {
        f: {name: st.run for name, st in spec.states.items() if st.run in model.fsa}
        for f, spec in model.fsa.items()
    }


def fsas_under(subs: dict[str, dict[str, str]], tops: Sequence[str]) -> list[str]:
    """The FSAs ``tops`` and every sub-FSA their states run, at any depth."""
    out: list[str] = []
    todo = list(tops)
    while todo:
        f = todo.pop(0)
        if f not in out:
            out.append(f)
            todo += list(subs.get(f, {}).values())
    return out


def used_triggers(controller: Any) -> dict[str, Any]:
    """The controller's named triggers that its behaviour (FSA, sub-FSAs, learner) can
    evaluate."""
    from ethogram.missions.fsa import triggers_of

    seen = _trigger_ids(triggers_of(controller.behaviour))
    return {n: t for n, t in controller.triggers.items() if id(t) in seen}


def active_trigger_ids(controller: Any) -> set[int]:
    """The ids of the triggers the active states use (the behaviour's ``active_triggers()``:
    the guards and ``end`` guards of the active state at each level of the FSA, and everything
    a learner choosing there can evaluate). The other triggers are not evaluated until a state
    that uses them is entered (MissionLab's demand-driven rule)."""
    from ethogram.missions.fsa import active_triggers_of

    return _trigger_ids(active_triggers_of(controller.behaviour))


def _trigger_ids(triggers: Iterable[Any]) -> set[int]:
    """The ids of ``triggers`` and of the triggers each combines (``children()``)."""
    seen: set[int] = set()
    todo = list(triggers)
    while todo:
        t = todo.pop()
        if id(t) not in seen:
            seen.add(id(t))
            todo += t.children()
    return seen


def assemblages_under(behaviour: Any) -> list[Any]:
    """Every assemblage under a behaviour (an FSA's states, sub-FSAs, a learner's actions),
    once each, in the order they are first found."""
    from ethogram.assemblages import Assemblage

    def walk(b: Any) -> Iterator[Any]:
        if isinstance(b, Assemblage):
            yield b
        else:
            for part in _behaviours(b):
                yield from walk(part)

    return list({id(a): a for a in walk(behaviour)}.values())
