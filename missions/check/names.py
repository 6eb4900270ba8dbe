"""The name checks: every name a mission uses refers to something it defines, and every name it
defines is used.

- :class:`Names` reads what the raw document defines: agents, agent and object classes, object
  groups (their objects are ``<group>.<i>``), places, roads, triggers, assemblages and FSAs.
- :func:`check_names`: trigger names that a guard can spell (an identifier, not ``not``,
  ``and``, ``or`` or ``DONE``), and every field marked with a :class:`~ethogram.sim.params.Ref`
  (a target, a class, a place, a road...) in the library entries, the agents, the learn block
  and the object groups, plus ``end.destroyed``: an error with a did-you-mean for each unknown.
- :func:`check_unused`: a warning for each trigger, assemblage or FSA nothing uses (what the
  FSAs and the learn block use is gathered in :class:`Used` as they are checked).
"""

from __future__ import annotations

import keyword
import re
from typing import Any

from pydantic import BaseModel

from ethogram.missions.check.paths import model_at, refs_of, unwrap
from ethogram.missions.check.report import Path_, Report
from ethogram.missions.guards import DONE
from ethogram.missions.model import mission_model
from ethogram.sim.errors import UserError

__all__ = ["Names", "Used", "check_names", "check_refs", "check_unused", "library_hint"]

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class Names:
    """The names a mission defines, read from the raw document.

    ``bad`` holds the kinds of name whose defining section is malformed (``agents:`` written as
    a list, say): references to them are not checked, since the type error already says it all
    and every reference would be reported as unknown.
    """

    #: Most object names (``cans.0``...) offered as suggestions, per group.
    MAX_SUGGESTED_OBJECTS = 100

    def __init__(self, data: dict[str, Any]) -> None:
        self.bad: set[str] = set()

        def section(*path: str) -> dict[str, Any]:
            d: Any = data
            for p in path:
                d = d.get(p) if isinstance(d, dict) else None
                if d is None:
                    return {}
                if not isinstance(d, dict):
                    raise _Malformed
            return d

        def keys(kinds: tuple[str, ...], *path: str) -> list[str]:
            try:
                return list(section(*path))
            except _Malformed:
                self.bad.update(kinds)
                return []

        self.agents = keys(("agent", "target", "class"), "agents")
        self.triggers = keys(("trigger",), "triggers")
        self.assemblages = keys(("assemblage",), "assemblages")
        self.fsas = keys(("fsa",), "fsa")
        self.places = keys(("place",), "world", "places")
        self.roads = keys(("road",), "world", "roads")
        classes = []
        agents = data.get("agents") if isinstance(data.get("agents"), dict) else {}
        for name, a in agents.items():
            c = a.get("class") if isinstance(a, dict) else None
            classes.append(c if isinstance(c, str) else name)
        try:
            objects = section("world", "objects")
        except _Malformed:
            self.bad.update(("class", "target"))
            objects = {}
        self.object_classes = []
        #: How many objects each group has (objects are named ``<group>.<i>``).
        self.object_counts: dict[str, int] = {}
        for gname, g in objects.items():
            if not isinstance(g, dict):
                self.bad.update(("class", "target"))
                continue
            if isinstance(g.get("class"), str):
                self.object_classes.append(g["class"])
            else:
                self.bad.add("class")
            at, count = g.get("at"), g.get("count")
            if isinstance(at, list):
                self.object_counts[gname] = len(at)
            elif isinstance(count, int) and not isinstance(count, bool):
                self.object_counts[gname] = max(count, 0)
            else:
                self.bad.add("target")
        self.classes = classes + self.object_classes

    def objects(self) -> list[str]:
        """Object names for suggestions (the first few of each group)."""
        return [
            f"{g}.{i}"
            for g, n in self.object_counts.items()
            for i in range(min(n, self.MAX_SUGGESTED_OBJECTS))
        ]

    def is_object(self, name: str) -> bool:
        """Whether ``name`` is ``<group>.<i>`` for an object group and ``0 <= i < count``."""
        group, dot, index = name.rpartition(".")
        if not dot or not index.isdigit() or (len(index) > 1 and index[0] == "0"):
            return False
        return int(index) < self.object_counts.get(group, 0)

    def known(self, kind: str, name: str) -> bool:
        """Whether ``name`` is defined as a ``kind`` (a target may also be an object)."""
        return name in self.of(kind) or (kind == "target" and self.is_object(name))

    def of(self, kind: str) -> list[str]:
        """The names defined as a ``kind`` (``agent``, ``trigger``, ``place``...)."""
        return {
            "agent": self.agents,
            "target": self.agents,
            "place": self.places,
            "road": self.roads,
            "class": self.classes,
            "fsa": self.fsas,
            "trigger": self.triggers,
            "assemblage": self.assemblages,
        }[kind]


def library_hint(section: str, name: str) -> str:
    """The hint for a name a mission uses without declaring it that is a library entry's kind
    (``run: Wander``, ``if: Near``): declare one under ``section`` (``assemblages`` or
    ``triggers``) with ``use: NAME``. Empty when ``name`` is no library entry."""
    if section == "assemblages":
        from ethogram.assemblages import ASSEMBLAGES as registry
    else:
        from ethogram.triggers import TRIGGERS as registry
    if name not in registry.names():
        return ""
    kind = section[:-1]
    return (
        f"; '{name}' is a library {kind}: declare one under '{section}' with 'use: {name}' "
        f"(for example {section}: {{{name.upper()}: {{use: {name}}}}}) and use its name here"
    )


class _Malformed(UserError):
    """A section of the document that should be a mapping and is not."""


class Used:
    """What the FSAs and the learn block refer to (for the "never used" warnings).

    A plain class, not a dataclass: the dataclass's generated methods are compiled when the
    module is imported, which cost the validator's import about a millisecond."""

    __slots__ = ("assemblages", "fsas", "triggers")

    def __init__(self) -> None:
        self.triggers: set[str] = set()
        self.assemblages: set[str] = set()
        self.fsas: set[str] = set()


_KIND_WORD = {
    "target": "agent",
    "class": "class",
    "place": "place",
    "road": "road",
    "fsa": "FSA",
    "agent": "agent",
    "trigger": "trigger",
}


def check_refs(
    report: Report, model: type[BaseModel] | None, value: Any, path: Path_, nm: Names
) -> None:
    """Check every Ref-marked field of ``value`` (a mapping validated by ``model``) and of the
    mappings below it: the name it holds is defined."""
    if model is None or not isinstance(value, dict):
        return
    for name, f in model.model_fields.items():
        key = f.alias or name
        if key not in value:
            continue
        v = value[key]
        for ref in refs_of(f):
            if isinstance(v, str) and ref.kind not in nm.bad and not nm.known(ref.kind, v):
                options = nm.of(ref.kind)
                word = _KIND_WORD[ref.kind]
                extra = ""
                if ref.kind == "class":
                    extra = " (classes are agent classes and object classes)"
                elif ref.kind == "target" and nm.object_counts:
                    options = options + nm.objects()
                    word = "agent or object"
                    extra = " (objects are named <group>.<i>, counting from 0)"
                report.unknown((*path, key), word, v, options, otherwise=extra)
        sub = unwrap(f.annotation)
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            check_refs(report, sub, v, (*path, key), nm)


def check_names(report: Report, nm: Names) -> None:
    """Trigger names a guard can spell, and the references of every section but the FSAs and
    the learners (checked with them)."""
    data = report.src.data
    for t in nm.triggers:
        if (
            not _IDENT.match(t)
            or keyword.iskeyword(t)
            or t.lower() in ("not", "and", "or")  # NOT would read as a misspelt keyword
            or t == DONE
        ):
            report.at_key(
                ("triggers", t),
                f"'{t}' cannot name a trigger: use letters, digits and _, "
                f"not starting with a digit, and not not/and/or/{DONE}",
                code="bad-name",
            )
    root = mission_model(data)  # the document's own: the library entries it names
    # Library entries and every other mapping with references.
    for section in ("triggers", "assemblages"):
        entries = data.get(section)
        if not isinstance(entries, dict):
            continue
        for name, decl in entries.items():
            path = (section, name)
            check_refs(report, model_at(path, data, root), decl, path, nm)
            if section == "assemblages" and isinstance(decl, dict):
                members = decl.get("schemas")
                if isinstance(members, list):
                    for i, m in enumerate(members):
                        mp = (*path, "schemas", i)
                        check_refs(report, model_at(mp, data, root), m, mp, nm)
    agents = data.get("agents")
    if isinstance(agents, dict):
        for name, a in agents.items():
            check_refs(report, model_at(("agents", name), data, root), a, ("agents", name), nm)
    if isinstance(data.get("learn"), dict):
        check_refs(report, model_at(("learn",), data, root), data["learn"], ("learn",), nm)
        # the entries of learn.learners are checked with their learner (check_learn)
    world = data.get("world")
    if isinstance(world, dict) and isinstance(world.get("objects"), dict):
        for name, g in world["objects"].items():
            p = ("world", "objects", name)
            check_refs(report, model_at(p, data, root), g, p, nm)
    end = data.get("end")
    if isinstance(end, dict) and isinstance(end.get("destroyed"), list) and "agent" not in nm.bad:
        for i, a in enumerate(end["destroyed"]):
            if isinstance(a, str) and a not in nm.agents:
                report.unknown(("end", "destroyed", i), "agent", a, nm.agents)


def check_unused(report: Report, nm: Names, used: Used) -> None:
    """A warning for each trigger, assemblage and FSA that nothing uses (an agent's FSA is
    used by the agent)."""
    data = report.src.data
    agents = data.get("agents") if isinstance(data.get("agents"), dict) else {}
    used.fsas |= {
        a["fsa"] for a in agents.values() if isinstance(a, dict) and isinstance(a.get("fsa"), str)
    }
    for section, names_, seen, what in (
        ("triggers", nm.triggers, used.triggers, "trigger"),
        ("assemblages", nm.assemblages, used.assemblages, "assemblage"),
        ("fsa", nm.fsas, used.fsas, "FSA"),
    ):
        for n in names_:
            if n not in seen:
                report.at_key(
                    (section, n), f"the {what} is never used", severity="warning", code="unused"
                )
