"""Checking a mission: the model's type errors and the mission's names and graph, in one pass.

:func:`check` turns a :class:`~ethogram.missions.source.Source` into a validated model and the
list of every diagnostic: pydantic's errors rewritten as "expected X, found Y" at the right
``file:line:col`` with did-you-mean suggestions, then the checks no type can express: every name
refers to something that exists (agents, classes, places, roads, triggers, assemblages, FSAs),
every guard parses, and each FSA is a sound graph (its start and targets exist, every state is
reachable, every non-final state has a way out, no FSA contains itself).

The name and graph checks read the raw document, so they run even where the types are wrong and
one pass reports everything.
"""

from __future__ import annotations

import keyword
import re
import types
import typing
from collections.abc import Iterable
from typing import Any

from ethogram.assemblages import ASSEMBLAGES, SCHEMAS
from ethogram.missions.errors import Diagnostic, Origin
from ethogram.missions.guards import DONE, GuardSyntaxError, names, parse_guard
from ethogram.missions.model import mission_model
from ethogram.missions.source import Source, child
from ethogram.sim.obstacles import CoverageError, fill_region
from ethogram.sim.params import Ref
from ethogram.sim.registry import did_you_mean
from ethogram.triggers import TRIGGERS
from pydantic import BaseModel, ValidationError

__all__ = ["check", "describe", "model_at", "refs_of"]

Path_ = tuple[str | int, ...]
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_UNION_KIND = {"triggers": "trigger", "assemblages": "assemblage", "schemas": "motor schema"}


# -- describing values ----------------------------------------------------------------------------
def describe(v: Any) -> str:
    """A short description of a found value for messages: ``'far' (a string)``, ``-1``..."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f"'{v}' (a string)" if len(v) <= 40 else f"'{v[:37]}...' (a string)"
    if isinstance(v, (int, float)):
        return repr(v) if not isinstance(v, float) or v == v else "nan"
    if isinstance(v, list):
        return f"a list of {len(v)}" if len(v) > 4 else f"{_short(v)} (a list of {len(v)})"
    if isinstance(v, dict):
        return "a mapping" if v else "an empty mapping"
    return type(v).__name__


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


# -- the model at a path --------------------------------------------------------------------------
def _unwrap(ann: Any) -> Any:
    while typing.get_origin(ann) is typing.Annotated:
        ann = typing.get_args(ann)[0]
    return ann


def _union_args(ann: Any) -> tuple[Any, ...] | None:
    o = typing.get_origin(ann)
    if o is typing.Union or o is types.UnionType:
        return typing.get_args(ann)
    return None


def _step(ann: Any, part: str | int, data: Any) -> Any:
    """The annotation one step down ``part`` from ``ann`` (``data`` is the value at ``ann``)."""
    ann = _unwrap(ann)
    args = _union_args(ann)
    if args is not None:
        for a in args:
            a = _unwrap(a)
            if isinstance(a, type) and issubclass(a, BaseModel):
                tag = data.get("use") if isinstance(data, dict) else None
                use = a.model_fields.get("use")
                if use is None and tag is None and "schemas" in (data or {}):
                    return _step(a, part, data)
                if use is not None and typing.get_args(use.annotation) == (tag,):
                    return _step(a, part, data)
        for a in args:
            a = _unwrap(a)
            if a is not type(None):
                r = _step(a, part, data)
                if r is not None:
                    return r
        return None
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        for name, f in ann.model_fields.items():
            if part in (name, f.alias):
                return f.annotation
        return None
    o = typing.get_origin(ann)
    if o is dict:
        return typing.get_args(ann)[1]
    if o in (list, tuple):
        a = typing.get_args(ann)
        if o is tuple and isinstance(part, int) and a and a[-1] is not Ellipsis:
            return a[part] if part < len(a) else None
        return a[0] if a else None
    return None


def model_at(path: Path_, data: Any, root: type[BaseModel] | None = None) -> type[BaseModel] | None:
    """The pydantic model describing the mapping at ``path`` of ``data``, if any."""
    ann: Any = root or mission_model()
    d = data
    for part in path:
        ann = _step(ann, part, d)
        if ann is None:
            return None
        d = (
            d.get(part)
            if isinstance(d, dict)
            else (
                d[part] if isinstance(d, list) and isinstance(part, int) and part < len(d) else None
            )
        )
    ann = _unwrap(ann)
    args = _union_args(ann)
    if args is not None:
        for a in args:
            a = _unwrap(a)
            if isinstance(a, type) and issubclass(a, BaseModel):
                use = a.model_fields.get("use")
                tag = d.get("use") if isinstance(d, dict) else None
                if use is None or typing.get_args(use.annotation) == (tag,):
                    return a
        return None
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def _keys_of(model: type[BaseModel]) -> list[str]:
    return [f.alias or n for n, f in model.model_fields.items()]


def refs_of(finfo: Any) -> list[Ref]:
    """The :class:`Ref` markers of a field, wherever they sit in its annotation."""
    out = [m for m in finfo.metadata if isinstance(m, Ref)]

    def walk(ann: Any) -> None:
        if typing.get_origin(ann) is typing.Annotated:
            out.extend(m for m in ann.__metadata__ if isinstance(m, Ref))
            walk(typing.get_args(ann)[0])
            return
        for a in typing.get_args(ann):
            walk(a)

    walk(finfo.annotation)
    return out


# -- pydantic errors ------------------------------------------------------------------------------
_EXPECT = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "string_type": "a string",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "finite_number": "a finite number",
    "none_required": "null",
}


def _data_path(loc: tuple[Any, ...], data: Any) -> Path_:
    """``loc`` without pydantic's union labels (a tag or a type name, not part of the document);
    the last part is kept even when absent (a missing key)."""
    out: list[str | int] = []
    d = data
    for i, part in enumerate(loc):
        found, sub = child(d, part)
        if found:
            out.append(part)
            d = sub
        elif i == len(loc) - 1:
            out.append(part)
    return tuple(out)


def _from_pydantic(src: Source, err: ValidationError) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    seen: set[tuple[Path_, str]] = set()
    for e in err.errors(include_url=False):
        path = _data_path(tuple(e["loc"]), src.data)
        typ = e["type"]
        inp = e.get("input")
        ctx = e.get("ctx") or {}
        origin = src.origin(path)
        if typ == "missing":
            key = str(path[-1])
            parent = path[:-1]
            model = model_at(parent, src.data)
            what = _field_doc(model, key)
            d = Diagnostic(
                src.origin(parent), parent, f"missing required key '{key}'{what}", code="missing"
            )
        elif typ == "extra_forbidden":
            key = str(path[-1])
            parent = path[:-1]
            model = model_at(parent, src.data)
            allowed = _keys_of(model) if model is not None else []
            hint = did_you_mean(key, allowed)
            if not hint and allowed and len(allowed) <= 12:
                hint = "; expected one of: " + ", ".join(allowed)
            d = Diagnostic(
                src.key_origin(path), parent, f"unknown key '{key}'{hint}", code="unknown-key"
            )
        elif typ in ("union_tag_invalid", "union_tag_not_found"):
            kind = _UNION_KIND.get(str(_container(path)), "entry")
            options = _options(kind)
            if typ == "union_tag_invalid":
                tag = ctx.get("tag", "")
                tag = tag.strip("'")
                d = Diagnostic(
                    src.origin((*path, "use")),
                    (*path, "use"),
                    f"unknown {kind} '{tag}'{did_you_mean(tag, options)}",
                    code="unknown-name",
                )
            elif isinstance(inp, dict) and "use" in inp:
                d = Diagnostic(
                    src.origin((*path, "use")),
                    (*path, "use"),
                    f"expected the name of a {kind}, found {describe(inp['use'])}",
                )
            elif isinstance(inp, dict):
                extra = " or 'schemas' (a list of motor schemas)" if kind == "assemblage" else ""
                d = Diagnostic(
                    origin,
                    path,
                    f"missing key 'use' (which {kind}: {', '.join(options)}){extra}",
                    code="missing",
                )
            else:
                d = Diagnostic(
                    origin, path, f"expected a mapping with 'use: <{kind}>', found {describe(inp)}"
                )
        else:
            d = Diagnostic(origin, path, _message(typ, e["msg"], ctx, inp))
        k = (d.path, d.message)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out


def _container(path: Path_) -> str | int | None:
    """For ``("triggers", "NEAR")`` the container ``triggers``; for members, ``schemas``."""
    return path[-2] if len(path) >= 2 else None


def _options(kind: str) -> list[str]:
    reg = {"trigger": TRIGGERS, "assemblage": ASSEMBLAGES, "motor schema": SCHEMAS}.get(kind)
    return reg.names() if reg is not None else []


def _field_doc(model: type[BaseModel] | None, key: str) -> str:
    if model is None:
        return ""
    for name, f in model.model_fields.items():
        if key in (name, f.alias) and f.description:
            unit = (
                (f.json_schema_extra or {}).get("unit")
                if isinstance(f.json_schema_extra, dict)
                else None
            )
            return f" ({f.description}{', ' + str(unit) if unit else ''})"
    return ""


def _message(typ: str, msg: str, ctx: dict[str, Any], inp: Any) -> str:
    found = describe(inp)
    if typ in _EXPECT:
        return f"expected {_EXPECT[typ]}, found {found}"
    bounds = {
        "greater_than": ">",
        "greater_than_equal": ">=",
        "less_than": "<",
        "less_than_equal": "<=",
    }
    if typ in bounds:
        limit = next(iter(ctx.values()), "")
        return f"expected a number {bounds[typ]} {limit}, found {found}"
    if typ == "too_short":
        n = ctx.get("min_length")
        if isinstance(inp, str):
            return "expected a non-empty string, found ''"
        return f"expected at least {n} item{'s' if n != 1 else ''}, found {found}"
    if typ == "too_long":
        n = ctx.get("max_length")
        return f"expected at most {n} item{'s' if n != 1 else ''}, found {found}"
    if typ == "literal_error":
        expected = ctx.get("expected", "")
        options = re.findall(r"'([^']*)'", str(expected))
        hint = did_you_mean(str(inp), options) if isinstance(inp, str) else ""
        return f"expected one of {expected}, found {found}{hint}"
    if typ == "value_error":
        text = str(ctx.get("error", msg))
        return f"{text}, found {found}" if "found" not in text else text
    if typ in ("location",):
        return f"{msg}, found {found}"
    return f"{msg[0].lower() + msg[1:] if msg else 'invalid'}, found {found}"


# -- names and graph ------------------------------------------------------------------------------
class _Names:
    """The names a mission defines, read from the raw document."""

    def __init__(self, data: dict[str, Any]) -> None:
        def keys(*path: str) -> list[str]:
            d: Any = data
            for p in path:
                d = d.get(p) if isinstance(d, dict) else None
            return [k for k in d] if isinstance(d, dict) else []

        self.agents = keys("agents")
        self.triggers = keys("triggers")
        self.assemblages = keys("assemblages")
        self.fsas = keys("fsa")
        self.places = keys("world", "places")
        self.roads = keys("world", "roads")
        classes = []
        agents = data.get("agents") if isinstance(data.get("agents"), dict) else {}
        for name, a in agents.items():
            c = a.get("class") if isinstance(a, dict) else None
            classes.append(c if isinstance(c, str) else name)
        objects = (
            (data.get("world") or {}).get("objects")
            if isinstance(data.get("world"), dict)
            else None
        )
        self.object_classes = []
        if isinstance(objects, dict):
            for g in objects.values():
                if isinstance(g, dict) and isinstance(g.get("class"), str):
                    self.object_classes.append(g["class"])
        self.classes = classes + self.object_classes

    def of(self, kind: str) -> list[str]:
        return {
            "agent": self.agents,
            "target": self.agents,
            "place": self.places,
            "road": self.roads,
            "class": self.classes,
            "fsa": self.fsas,
            "trigger": self.triggers,
        }[kind]


_KIND_WORD = {
    "target": "agent",
    "class": "class",
    "place": "place",
    "road": "road",
    "fsa": "FSA",
    "agent": "agent",
    "trigger": "trigger",
}


def _check_refs(
    src: Source,
    model: type[BaseModel] | None,
    value: Any,
    path: Path_,
    nm: _Names,
    out: list[Diagnostic],
) -> None:
    """Check every Ref-marked field of ``value`` (a mapping validated by ``model``)."""
    if model is None or not isinstance(value, dict):
        return
    for name, f in model.model_fields.items():
        key = f.alias or name
        if key not in value:
            continue
        v = value[key]
        for ref in refs_of(f):
            if isinstance(v, str):
                options = nm.of(ref.kind)
                if v not in options:
                    extra = ""
                    if ref.kind == "class":
                        extra = " (classes are agent classes and object classes)"
                    out.append(
                        Diagnostic(
                            src.origin((*path, key)),
                            (*path, key),
                            f"unknown {_KIND_WORD[ref.kind]} '{v}'"
                            f"{did_you_mean(v, options) or extra}",
                            code="unknown-name",
                        )
                    )
        sub = _unwrap(f.annotation)
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            _check_refs(src, sub, v, (*path, key), nm, out)


def _check_names(src: Source, nm: _Names, out: list[Diagnostic]) -> None:
    data = src.data
    for t in nm.triggers:
        if not _IDENT.match(t) or keyword.iskeyword(t) or t in ("not", "and", "or", DONE):
            out.append(
                Diagnostic(
                    src.key_origin(("triggers", t)),
                    ("triggers", t),
                    f"'{t}' cannot name a trigger: use letters, digits and _, "
                    f"not starting with a digit, and not not/and/or/{DONE}",
                    code="bad-name",
                )
            )
    root = mission_model()
    # Library entries and every other mapping with references.
    for section in ("triggers", "assemblages"):
        entries = data.get(section)
        if not isinstance(entries, dict):
            continue
        for name, decl in entries.items():
            path = (section, name)
            _check_refs(src, model_at(path, data, root), decl, path, nm, out)
            if section == "assemblages" and isinstance(decl, dict):
                members = decl.get("schemas")
                if isinstance(members, list):
                    for i, m in enumerate(members):
                        mp = (*path, "schemas", i)
                        _check_refs(src, model_at(mp, data, root), m, mp, nm, out)
    agents = data.get("agents")
    if isinstance(agents, dict):
        for name, a in agents.items():
            _check_refs(src, model_at(("agents", name), data, root), a, ("agents", name), nm, out)
    world = data.get("world")
    if isinstance(world, dict) and isinstance(world.get("objects"), dict):
        for name, g in world["objects"].items():
            p = ("world", "objects", name)
            _check_refs(src, model_at(p, data, root), g, p, nm, out)
    end = data.get("end")
    if isinstance(end, dict) and isinstance(end.get("destroyed"), list):
        for i, a in enumerate(end["destroyed"]):
            if isinstance(a, str) and a not in nm.agents:
                out.append(
                    Diagnostic(
                        src.origin(("end", "destroyed", i)),
                        ("end", "destroyed", i),
                        f"unknown agent '{a}'{did_you_mean(a, nm.agents)}",
                        code="unknown-name",
                    )
                )


def _check_fsas(src: Source, nm: _Names, out: list[Diagnostic]) -> None:
    fsas = src.data.get("fsa")
    if not isinstance(fsas, dict):
        return
    runs_fsa: dict[str, set[str]] = {}
    used_triggers: set[str] = set()
    used_assemblages: set[str] = set()
    for fname, fsa in fsas.items():
        base = ("fsa", fname)
        if not isinstance(fsa, dict):
            continue
        states = fsa.get("states") if isinstance(fsa.get("states"), dict) else {}
        state_names = list(states)
        start = fsa.get("start")
        if isinstance(start, str) and states and start not in states:
            out.append(
                Diagnostic(
                    src.origin((*base, "start")),
                    (*base, "start"),
                    f"unknown start state '{start}'{did_you_mean(start, state_names)}",
                    code="graph",
                )
            )
        edges: dict[str, list[str]] = {s: [] for s in state_names}
        runs_fsa[fname] = set()
        for sname, st in states.items():
            sp = (*base, "states", sname)
            if not isinstance(st, dict):
                continue
            run = st.get("run")
            sub_fsa = False
            if isinstance(run, str):
                in_a, in_f = run in nm.assemblages, run in nm.fsas
                if in_a and in_f:
                    out.append(
                        Diagnostic(
                            src.origin((*sp, "run")),
                            (*sp, "run"),
                            f"'{run}' is both an assemblage and an FSA; rename one",
                            code="ambiguous",
                        )
                    )
                elif in_f:
                    sub_fsa = True
                    runs_fsa[fname].add(run)
                elif in_a:
                    used_assemblages.add(run)
                else:
                    options = nm.assemblages + nm.fsas
                    out.append(
                        Diagnostic(
                            src.origin((*sp, "run")),
                            (*sp, "run"),
                            f"unknown assemblage or FSA '{run}'{did_you_mean(run, options)}",
                            code="unknown-name",
                        )
                    )
            go = st.get("go") if isinstance(st.get("go"), list) else []
            final = st.get("final") is True
            if final and go:
                out.append(
                    Diagnostic(
                        src.origin((*sp, "go")),
                        (*sp, "go"),
                        "a final state has no transitions; remove 'go' or 'final'",
                        code="graph",
                    )
                )
            if not final and not go:
                has_go = "go" in st
                out.append(
                    Diagnostic(
                        src.origin((*sp, "go")) if has_go else src.key_origin(sp),
                        sp,
                        "the state has no way out: give it transitions ('go') "
                        "or mark it 'final: true'",
                        code="graph",
                    )
                )
            for i, tr in enumerate(go):
                tp = (*sp, "go", i)
                if not isinstance(tr, dict):
                    continue
                to = tr.get("to")
                if isinstance(to, str):
                    if to in states:
                        edges[sname].append(to)
                    else:
                        out.append(
                            Diagnostic(
                                src.origin((*tp, "to")),
                                (*tp, "to"),
                                f"unknown target state '{to}'{did_you_mean(to, state_names)}",
                                code="graph",
                            )
                        )
                if "if" not in tr:
                    continue
                gpath = (*tp, "if")
                try:
                    guard = parse_guard(tr["if"], gpath)
                except GuardSyntaxError as e:
                    out.append(
                        Diagnostic(_shift(src.origin(e.path), e.col), e.path, str(e), code="guard")
                    )
                    continue
                for n in names(guard):
                    if n.name == DONE:
                        if not sub_fsa:
                            out.append(
                                Diagnostic(
                                    _shift(src.origin(n.path), n.col),
                                    n.path,
                                    f"'{DONE}' is true when the state's sub-FSA "
                                    "has finished, but this state runs no sub-FSA",
                                    code="guard",
                                )
                            )
                        continue
                    used_triggers.add(n.name)
                    if n.name not in nm.triggers:
                        out.append(
                            Diagnostic(
                                _shift(src.origin(n.path), n.col),
                                n.path,
                                f"unknown trigger '{n.name}'{did_you_mean(n.name, nm.triggers)}",
                                code="unknown-name",
                            )
                        )
        if isinstance(start, str) and start in states:
            seen = {start}
            todo = [start]
            while todo:
                for nxt in edges[todo.pop()]:
                    if nxt not in seen:
                        seen.add(nxt)
                        todo.append(nxt)
            for sname in state_names:
                if sname not in seen:
                    out.append(
                        Diagnostic(
                            src.key_origin((*base, "states", sname)),
                            (*base, "states", sname),
                            f"the state is unreachable from the start state '{start}'",
                            code="graph",
                        )
                    )
    # An FSA may not run itself, directly or through others.
    for fname in runs_fsa:
        cycle = _find_cycle(fname, runs_fsa)
        if cycle:
            out.append(
                Diagnostic(
                    src.key_origin(("fsa", fname)),
                    ("fsa", fname),
                    "the FSA runs itself: " + " -> ".join(cycle),
                    code="graph",
                )
            )
    for t in nm.triggers:
        if t not in used_triggers:
            out.append(
                Diagnostic(
                    src.key_origin(("triggers", t)),
                    ("triggers", t),
                    "the trigger is never used",
                    severity="warning",
                    code="unused",
                )
            )
    for a in nm.assemblages:
        if a not in used_assemblages:
            out.append(
                Diagnostic(
                    src.key_origin(("assemblages", a)),
                    ("assemblages", a),
                    "the assemblage is never used",
                    severity="warning",
                    code="unused",
                )
            )
    agents = src.data.get("agents") if isinstance(src.data.get("agents"), dict) else {}
    used_fsas = {a.get("fsa") for a in agents.values() if isinstance(a, dict)}
    for deps in runs_fsa.values():
        used_fsas |= deps
    for f in nm.fsas:
        if f not in used_fsas:
            out.append(
                Diagnostic(
                    src.key_origin(("fsa", f)),
                    ("fsa", f),
                    "the FSA is never used",
                    severity="warning",
                    code="unused",
                )
            )


def _find_cycle(start: str, graph: dict[str, set[str]]) -> list[str] | None:
    stack = [(start, [start])]
    while stack:
        node, path = stack.pop()
        for nxt in sorted(graph.get(node, ())):
            if nxt == start:
                return [*path, nxt]
            if nxt not in path:
                stack.append((nxt, [*path, nxt]))
    return None


def _shift(o: Origin, col: int) -> Origin:
    """Move an origin ``col`` characters right, into a guard string (past a quote if any)."""
    if o.override is not None or col == 0:
        return o
    return Origin(o.file, o.line, o.col + col, o.override)


def _check_world(src: Source, model: BaseModel | None, out: list[Diagnostic]) -> None:
    """Geometric sanity: starts inside the world, fields fillable."""
    if model is None:
        return
    w, h = model.world.size
    for name, a in model.agents.items():
        x, y = a.start
        if not (0 <= x <= w and 0 <= y <= h):
            out.append(
                Diagnostic(
                    src.origin(("agents", name, "start")),
                    ("agents", name, "start"),
                    f"the start ({x:g}, {y:g}) is outside the world [0, {w:g}] x [0, {h:g}]",
                    code="geometry",
                )
            )
    for name, p in model.world.places.items():
        if not (0 <= p[0] <= w and 0 <= p[1] <= h):
            out.append(
                Diagnostic(
                    src.origin(("world", "places", name)),
                    ("world", "places", name),
                    f"the place ({p[0]:g}, {p[1]:g}) is outside the world",
                    severity="warning",
                    code="geometry",
                )
            )
    f = model.world.obstacles.field
    if f is not None and f.coverage > 0:
        (x0, y0), (x1, y1) = f.region
        fp = ("world", "obstacles", "field")
        if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
            out.append(
                Diagnostic(
                    src.origin((*fp, "region")),
                    (*fp, "region"),
                    "the field's region reaches outside the world",
                    code="geometry",
                )
            )
        from ethogram.sim import rng

        keep = [(a.start[0], a.start[1], a.radius + 0.5) for a in model.agents.values()]
        try:
            fill_region(
                rng.stream(f.seed if f.seed is not None else model.seed, "field", "field"),
                (x0, y0, x1, y1),
                f.coverage,
                f.radius,
                gap=f.gap,
                keep_clear=keep,
            )
        except CoverageError as e:
            out.append(
                Diagnostic(
                    src.origin((*fp, "coverage")), (*fp, "coverage"), str(e), code="coverage"
                )
            )


def check(src: Source) -> tuple[BaseModel | None, list[Diagnostic]]:
    """Validate a parsed mission: the model instance (``None`` if invalid) and all diagnostics."""
    out: list[Diagnostic] = []
    data = src.data
    if not isinstance(data, dict):
        out.append(
            Diagnostic(
                src.origin(()),
                (),
                f"expected a mission (a mapping with mission, world, agents, fsa), "
                f"found {describe(data)}",
                code="type",
            )
        )
        return None, out
    model_cls = mission_model()
    model: BaseModel | None
    try:
        model = model_cls.model_validate(data)
    except ValidationError as e:
        model = None
        out += _from_pydantic(src, e)
    nm = _Names(data)
    _check_names(src, nm, out)
    _check_fsas(src, nm, out)
    if not any(d.severity == "error" for d in out):
        _check_world(src, model, out)
    errors = [d for d in out if d.severity == "error"]
    return (model if not errors else None), _dedupe(out)


def _dedupe(ds: Iterable[Diagnostic]) -> list[Diagnostic]:
    seen: set[tuple[Any, ...]] = set()
    out = []
    for d in ds:
        k = (d.origin, d.path, d.message)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out
