"""The mission file reference, generated from the models the loader validates with.

docs/missions.md holds hand-written prose and, between ``<!-- BEGIN GENERATED: name -->`` and
``<!-- END GENERATED: name -->`` markers, tables this module writes from the pydantic models and
the registries, so the reference cannot drift from the code (a test checks it is current).

    python -m ethogram.reference docs/missions.md          # rewrite the generated sections
    python -m ethogram.reference --check docs/missions.md  # exit 1 if they are stale
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import BaseModel

__all__ = ["generated_sections", "model_table", "update"]


def _type(s: dict[str, Any]) -> str:
    if "anyOf" in s:
        parts = [_type(x) for x in s["anyOf"] if x.get("type") != "null"]
        t = " or ".join(dict.fromkeys(parts))
        return t
    if "const" in s:
        return f"`{s['const']}`"
    if "enum" in s:
        return "one of " + ", ".join(f"`{v}`" for v in s["enum"])
    if "$ref" in s:
        name = s["$ref"].rsplit("/", 1)[-1]
        return _REF_NAMES.get(name, f"mapping ({name})")
    t = s.get("type")
    if t == "number":
        return "number"
    if t == "integer":
        return "integer"
    if t == "boolean":
        return "boolean"
    if t == "string":
        return "name" if s.get("minLength") else "string"
    if t == "array":
        if "prefixItems" in s:
            items = s["prefixItems"]
            if len(items) == 2 and all(_type(i) == "number" for i in items):
                return "[x, y]"
            return "[" + ", ".join(_type(i) for i in items) + "]"
        inner = _type(s.get("items", {})) if s.get("items") else "value"
        n = s.get("minItems")
        return f"list of {inner}" + (f" (at least {n})" if n else "")
    if t == "object":
        if "additionalProperties" in s and isinstance(s["additionalProperties"], dict):
            return f"mapping of name to {_type(s['additionalProperties'])}"
        return "mapping"
    if "oneOf" in s:
        return "one of the entries below"
    return "see below" if not s else "value"


_REF_NAMES: dict[str, str] = {}


def _number(x: float) -> str:
    """A bound as the docs write it: ``0.001``, ``1,000``, ``10^12``, ``2^63 - 1``."""
    if x == 2**63 - 1:
        return "2^63 - 1"
    if float(x).is_integer():
        n = int(x)
        if abs(n) >= 10**9 and str(abs(n)).rstrip("0") == "1":
            return f"{'-' if n < 0 else ''}10^{len(str(abs(n))) - 1}"
        return f"{n:,}"
    return f"{x:g}"


def _bounds(s: dict[str, Any]) -> str:
    lo, hi = s.get("minimum"), s.get("maximum")
    if lo is not None and hi is not None and not {"exclusiveMinimum", "exclusiveMaximum"} & set(s):
        out = [f"{_number(lo)} to {_number(hi)}"]
    else:
        out = []
        for key, sym in (
            ("exclusiveMinimum", ">"),
            ("minimum", ">="),
            ("exclusiveMaximum", "<"),
            ("maximum", "<="),
        ):
            if key in s:
                out.append(f"{sym} {_number(s[key])}")
    for sub in s.get("anyOf", []):
        b = _bounds(sub)
        if b:
            out.append(b)
    items = s.get("prefixItems", [])
    if items and all(i.get("type") in ("number", "integer") for i in items):
        each = {_bounds(i) for i in items}
        if len(each) == 1 and (b := each.pop()):
            out.append(f"each {b}")
    return ", ".join(out)


def _default(prop: dict[str, Any], required: bool) -> str:
    if required:
        return "required"
    if "default" not in prop:
        return ""
    d = prop["default"]
    if d is None:
        return "none"
    if d in ({}, [], ""):
        return "empty"
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, (list, tuple)):
        return "[" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in d) + "]"
    if isinstance(d, float):
        return f"{d:g}"
    if isinstance(d, dict):
        return "see below"
    return f"`{d}`" if isinstance(d, str) else str(d)


def model_table(model: type[BaseModel], skip: tuple[str, ...] = ()) -> str:
    """A Markdown table of a model's keys: key, type, unit, default, meaning."""
    schema = model.model_json_schema(by_alias=True)
    props: dict[str, Any] = schema.get("properties", {})
    required = set(schema.get("required", []))
    rows = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for key, prop in props.items():
        if key in skip:
            continue
        typ = _type(prop)
        b = _bounds(prop)
        if b:
            typ += f" ({b})"
        unit = prop.get("unit", "")
        if not unit:
            for sub in prop.get("anyOf", []):
                unit = unit or sub.get("unit", "")
        desc = (prop.get("description") or "").replace("|", "\\|")
        rows.append(f"| `{key}` | {typ} | {unit} | {_default(prop, key in required)} | {desc} |")
    return "\n".join(rows)


def _entry_docs(
    names: list[str],
    get: Callable[[str], Any],
    heading: str,
    skip: tuple[str, ...] = (),
    source: Callable[[str], str] | None = None,
) -> str:
    out = []
    for name in names:
        e = get(name)
        out.append(f"{heading} `{name}`\n")
        origin = source(name) if source is not None else "ethogram"
        if origin != "ethogram":
            out.append(f"*From {origin}.*\n")
        out.append(e.doc.strip() + "\n")
        table = model_table(e.params, skip)
        if table.count("\n") > 1:
            out.append(table + "\n")
        else:
            out.append("No parameters.\n")
    return "\n".join(out)


def generated_sections() -> dict[str, str]:
    """Every generated section of docs/missions.md by name."""
    from ethogram.assemblages import ASSEMBLAGES, SCHEMAS, Effects
    from ethogram.missions import model as mm
    from ethogram.triggers import TRIGGERS

    _REF_NAMES.update(
        {
            "SensorModel": "mapping (sensor)",
            "FieldModel": "mapping (field)",
            "ObstaclesModel": "mapping (obstacles)",
            "WorldModel": "mapping (world)",
            "EndModel": "mapping (end)",
            "RoadModel": "mapping (road)",
            "ObjectsModel": "mapping (objects)",
            "AgentModel": "mapping (agent)",
            "FSAModel": "mapping (FSA)",
            "StateModel": "mapping (state)",
            "TransitionModel": "mapping (transition)",
            "DiscModel": "mapping (disc)",
            "LearnModel": "mapping (learn)",
            "RewardItem": "mapping (reward term)",
            "LearnRef": "mapping {learn: NAME}",
        }
    )
    effects = tuple(Effects.model_fields)
    return {
        "mission": model_table(mm.MissionBase),
        "world": model_table(mm.WorldModel),
        "obstacles": model_table(mm.ObstaclesModel),
        "field": model_table(mm.FieldModel),
        "disc": model_table(mm.DiscModel),
        "road": model_table(mm.RoadModel),
        "objects": model_table(mm.ObjectsModel),
        "agent": model_table(mm.AgentModel),
        "sensor": model_table(mm.SensorModel),
        "fsa": model_table(mm.FSAModel),
        "state": model_table(mm.StateModel),
        "transition": model_table(mm.TransitionModel),
        "end": model_table(mm.EndModel),
        "learn": model_table(mm.LearnModel),
        "learner": model_table(mm.LearnerBase),
        "reward": model_table(mm.RewardItem),
        "effects": model_table(Effects),
        "triggers": _entry_docs(TRIGGERS.names(), TRIGGERS.get, "####"),
        "schemas": _entry_docs(SCHEMAS.names(), SCHEMAS.get, "####"),
        "assemblages": _entry_docs(ASSEMBLAGES.names(), ASSEMBLAGES.get, "####", effects),
    }


def _origin(reg: Any, name: str) -> str:
    origin = reg.source(name)
    return "" if origin == "ethogram" else f"*From {origin}.*\n"


def _coordinator_docs() -> str:
    """Every coordinator kind: what it is and the keys of its ``learn.learners`` entry."""
    import ethogram.missions.model  # noqa: F401  (registers QLearning)
    from ethogram.missions.coordinators import COORDINATORS

    out = [
        "A `learn.learners` entry names its kind with `use:` (default `QLearning`); the FSA "
        "is the hand-drawn coordinator every agent runs otherwise.\n"
    ]
    for name in COORDINATORS.names():
        kind = COORDINATORS.get(name)
        out.append(f"### `{name}`\n")
        if o := _origin(COORDINATORS, name):
            out.append(o)
        summary = kind.summary.strip().rstrip(".")
        out.append(summary[:1].upper() + summary[1:] + ".\n")
        if kind.params is None:
            out.append("Drawn in `fsa:`; no `learn.learners` entry.\n")
            continue
        out.append(f"Keys of an entry with `use: {name}`:\n")
        out.append(model_table(kind.params) + "\n")
    return "\n".join(out)


def _world_docs() -> str:
    """Every world backend: what it is, what it needs, and whether it can run here."""
    from ethogram.sim.port import WORLDS

    out = [
        "`world.backend` names the world a mission runs in (default `pymunk`; docs/robots.md).\n",
        "| backend | what it is | needs | here |",
        "|---|---|---|---|",
    ]
    for name in WORLDS.names():
        w = WORLDS.get(name)
        origin = WORLDS.source(name)
        what = w.summary + ("" if origin == "ethogram" else f" (from {origin})")
        needs = "nothing (core)" if w.requires is None else f"`{w.install or w.requires}`"
        why = w.missing() if w.requires is not None else None
        here = "available" if why is None else "not available: " + why.split(", which ", 1)[-1]
        out.append(f"| `{name}` | {what} | {needs} | {here} |")
    return "\n".join(out) + "\n"


def library_reference() -> str:
    """Every motor schema, trigger, assemblage, coordinator kind and world backend registered
    now, plugins' included (with their source), as Markdown: what ``ethogram reference``
    prints."""
    from ethogram.assemblages import ASSEMBLAGES, SCHEMAS, Effects
    from ethogram.triggers import TRIGGERS

    parts = ["# The library\n"]
    for title, reg, skip in (
        ("Triggers", TRIGGERS, ()),
        ("Motor schemas", SCHEMAS, ()),
        ("Assemblages", ASSEMBLAGES, tuple(Effects.model_fields)),
    ):
        parts.append(f"## {title}\n")
        parts.append(_entry_docs(reg.names(), reg.get, "###", skip, reg.source))
    parts.append("## Coordinators\n")
    parts.append(_coordinator_docs())
    parts.append("## World backends\n")
    parts.append(_world_docs())
    return "\n".join(parts)


_BLOCK = re.compile(
    r"(<!-- BEGIN GENERATED: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)"
    r"(<!-- END GENERATED: (?P=name) -->)",
    re.S,
)


def update(text: str) -> str:
    """``text`` with every generated section rewritten."""
    sections = generated_sections()

    def sub(m: re.Match[str]) -> str:
        name = m.group("name")
        if name not in sections:
            raise KeyError(f"unknown generated section '{name}'")
        return f"{m.group(1)}\n{sections[name].strip()}\n\n{m.group(4)}"

    return _BLOCK.sub(sub, text)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    files = [a for a in args if a != "--check"] or ["docs/missions.md"]
    stale = False
    for f in files:
        p = Path(f)
        old = p.read_text()
        new = update(old)
        if new != old:
            stale = True
            if not check:
                p.write_text(new)
                print(f"updated {f}")
        elif not check:
            print(f"{f} is current")
    if check and stale:
        print("docs are stale: run python -m ethogram.reference " + " ".join(files))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
