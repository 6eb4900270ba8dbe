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

import bisect
import keyword
import re
import types
import typing
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Annotated, Any

from pydantic import BaseModel, ValidationError

from ethogram.assemblages import ASSEMBLAGES, SCHEMAS
from ethogram.missions.coordinators import COORDINATORS
from ethogram.missions.errors import Diagnostic, Origin, describe
from ethogram.missions.geometry import check_world
from ethogram.missions.guards import DONE, GuardSyntaxError, names, parse_guard
from ethogram.missions.guards import Name as GuardName
from ethogram.missions.model import PRESETS, mission_model
from ethogram.missions.source import Source, child
from ethogram.sim.errors import UserError
from ethogram.sim.params import Ref
from ethogram.sim.registry import did_you_mean
from ethogram.triggers import TRIGGERS

__all__ = ["check", "describe", "model_at", "refs_of"]

Path_ = tuple[str | int, ...]
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_UNION_KIND = {
    "triggers": "trigger",
    "assemblages": "assemblage",
    "schemas": "motor schema",
    "learners": "kind of learner",
}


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
                # pydantic moves a field's own constraints (ge, le...) to its metadata.
                return Annotated[(f.annotation, *f.metadata)] if f.metadata else f.annotation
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


def _walk(path: Path_, data: Any, root: type[BaseModel] | None = None) -> tuple[Any, Any]:
    """The annotation describing the value at ``path`` of ``data`` (``None`` if none does), and
    that value (``None`` if absent)."""
    ann: Any = root or mission_model()
    d = data
    for part in path:
        ann = _step(ann, part, d)
        if ann is None:
            return None, None
        d = child(d, part)[1]
    return ann, d


def _fixed_length(path: Path_, data: Any) -> int | None:
    """The number of items of the fixed-length tuple at ``path`` (``[x, y]`` is 2), if it is one."""
    ann = _unwrap(_walk(path, data)[0])
    args = _union_args(ann)
    for a in args if args is not None else (ann,):
        a = _unwrap(a)
        if typing.get_origin(a) is tuple:
            items = typing.get_args(a)
            if items and items[-1] is not Ellipsis:
                return len(items)
    return None


def _limits(ann: Any) -> dict[str, float]:
    """The numeric bounds (``ge``, ``gt``, ``le``, ``lt``) an annotation carries, anywhere in its
    ``Annotated`` metadata (a union's first bounded member's)."""
    out: dict[str, float] = {}

    def collect(meta: Iterable[Any]) -> None:
        for m in meta:
            for k in ("ge", "gt", "le", "lt"):
                v = getattr(m, k, None)
                if isinstance(v, (int, float)) and k not in out:
                    out[k] = v
            inner = getattr(m, "metadata", None)
            if isinstance(inner, list):
                collect(inner)

    while typing.get_origin(ann) is Annotated:
        collect(ann.__metadata__)
        ann = typing.get_args(ann)[0]
    args = _union_args(ann)
    if not out and args is not None:
        for a in args:
            out = _limits(a)
            if out:
                break
    return out


def _too_big(path: Path_, data: Any, v: int) -> str | None:
    """For an integer too large for a number (``10**400`` where a float goes): the bound it
    breaks, as pydantic words a bound (``<= 1.0``), or ``None`` when the field has none."""
    lim = _limits(_walk(path, data)[0])
    for key, sym in (("le", "<="), ("lt", "<")) if v > 0 else (("ge", ">="), ("gt", ">")):
        if key in lim:
            return f"{sym} {float(lim[key])!r}"
    return None


def model_at(path: Path_, data: Any, root: type[BaseModel] | None = None) -> type[BaseModel] | None:
    """The pydantic model describing the mapping at ``path`` of ``data``, if any."""
    ann, d = _walk(path, data, root)
    if ann is None:
        return None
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


def _data_path(loc: tuple[Any, ...], data: Any, keep_last: bool = False) -> Path_:
    """``loc`` without pydantic's union labels (a tag or a type name, not part of the document);
    with ``keep_last`` the last part is kept even when absent (a missing or an unknown key)."""
    out: list[str | int] = []
    d = data
    for i, part in enumerate(loc):
        found, sub = child(d, part)
        if found:
            out.append(part)
            d = sub
        elif keep_last and i == len(loc) - 1:
            out.append(part)
    return tuple(out)


def _from_pydantic(src: Source, err: ValidationError) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    seen: set[tuple[Path_, str]] = set()
    for e in err.errors(include_url=False):
        typ = e["type"]
        inp = e.get("input")
        loc = tuple(e["loc"])
        if typ == "string_type" and isinstance(inp, dict) and loc[-2:-1] == ("run",):
            continue  # run: a name or {learn: NAME}; given a mapping, the mapping's errors tell
        path = _data_path(tuple(e["loc"]), src.data, typ in ("missing", "extra_forbidden"))
        ctx = e.get("ctx") or {}
        origin = src.origin(path)
        if typ == "missing" and path and isinstance(path[-1], int):
            # A list too short for a fixed-length tuple: [50] for [x, y].
            parent = path[:-1]
            n = _fixed_length(parent, src.data)
            found = describe(src.get(parent))
            d = Diagnostic(
                src.origin(parent),
                parent,
                f"expected {n} item{'s' if n != 1 else ''}, found {found}"
                if n is not None
                else f"expected more items, found {found}",
            )
        elif typ == "missing":
            key = str(path[-1])
            parent = path[:-1]
            model = model_at(parent, src.data)
            what = _field_doc(model, key)
            d = Diagnostic(
                _mapping_origin(src, parent),
                parent,
                f"missing required key '{key}'{what}",
                code="missing",
            )
        elif typ == "too_long" and (n := _fixed_length(path, src.data)) is not None:
            found = describe(inp)
            d = Diagnostic(origin, path, f"expected {n} item{'s' if n != 1 else ''}, found {found}")
        elif typ == "extra_forbidden":
            key = str(path[-1])
            parent = path[:-1]
            model = model_at(parent, src.data)
            allowed = _keys_of(model) if model is not None else []
            hint = did_you_mean(key, allowed)
            if not hint:  # a member parameter without its prefix: aim for intercept_aim
                prefixed = [a for a in allowed if a.endswith(f"_{key}")]
                hint = f"; did you mean '{prefixed[0]}'?" if len(prefixed) == 1 else ""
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
                    f"unknown {kind} '{tag}'"
                    + (
                        did_you_mean(tag, options)
                        or (f" (known: {', '.join(options)})" if kind == "kind of learner" else "")
                    ),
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
        elif (
            typ == "float_type"
            and isinstance(inp, int)
            and not isinstance(inp, bool)
            and (bound := _too_big(path, src.data, inp)) is not None
        ):
            d = Diagnostic(origin, path, f"expected a number {bound}, found {describe(inp)}")
        else:
            msg = _message(typ, e["msg"], ctx, inp)
            if typ in _BOUNDS and _unwrap(_walk(path, src.data)[0]) is int:
                msg = msg.replace("expected a number", "expected an integer", 1)
            d = Diagnostic(origin, path, msg)
        k = (d.path, d.message)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out


def _mapping_origin(src: Source, path: Path_) -> Origin:
    """Where to report something about the mapping at ``path`` as a whole: its key when the
    mapping is a block below it (``mine:``, not the mapping's first child), else the mapping
    itself (``{`` of a flow mapping on the key's line, or a list item)."""
    o, k = src.origin(path), src.key_origin(path)
    if k.override is None and o.override is None and k.file == o.file and k.line < o.line:
        return k
    return o


def _container(path: Path_) -> str | int | None:
    """For ``("triggers", "NEAR")`` the container ``triggers``; for members, ``schemas``."""
    return path[-2] if len(path) >= 2 else None


def _options(kind: str) -> list[str]:
    if kind == "kind of learner":
        return [n for n, k in COORDINATORS.items() if k.params is not None]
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


_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def _message(typ: str, msg: str, ctx: dict[str, Any], inp: Any) -> str:
    found = describe(inp)
    if typ in _EXPECT:
        return f"expected {_EXPECT[typ]}, found {found}"
    if typ in _BOUNDS:
        limit = next(iter(ctx.values()), "")
        return f"expected a number {_BOUNDS[typ]} {limit}, found {found}"
    if typ in ("too_short", "string_too_short"):
        n = ctx.get("min_length")
        if isinstance(inp, str):
            if n == 1:
                return "expected a non-empty string, found ''"
            return f"expected at least {n} characters, found {found}"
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
        if isinstance(inp, dict) or "found" in text:  # a model's own check says it all
            return text
        return f"{text}, found {found}"
    if typ in ("location",):
        return f"{msg}, found {found}"
    return f"{msg[0].lower() + msg[1:] if msg else 'invalid'}, found {found}"


# -- names and graph ------------------------------------------------------------------------------
class _Names:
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


class _Malformed(UserError):
    """A section of the document that should be a mapping and is not."""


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
                out.append(
                    Diagnostic(
                        src.origin((*path, key)),
                        (*path, key),
                        f"unknown {word} '{v}'{did_you_mean(v, options) or extra}",
                        code="unknown-name",
                    )
                )
        sub = _unwrap(f.annotation)
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            _check_refs(src, sub, v, (*path, key), nm, out)


def _check_names(src: Source, nm: _Names, out: list[Diagnostic]) -> None:
    data = src.data
    for t in nm.triggers:
        if (
            not _IDENT.match(t)
            or keyword.iskeyword(t)
            or t.lower() in ("not", "and", "or")  # NOT would read as a misspelt keyword
            or t == DONE
        ):
            out.append(
                Diagnostic(
                    src.key_origin(("triggers", t)),
                    ("triggers", t),
                    f"'{t}' cannot name a trigger: use letters, digits and _, "
                    f"not starting with a digit, and not not/and/or/{DONE}",
                    code="bad-name",
                )
            )
    root = mission_model(data)  # the document's own: the library entries it names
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
    if isinstance(data.get("learn"), dict):
        _check_refs(src, model_at(("learn",), data, root), data["learn"], ("learn",), nm, out)
        # the entries of learn.learners are checked with their learner (_check_learn)
    world = data.get("world")
    if isinstance(world, dict) and isinstance(world.get("objects"), dict):
        for name, g in world["objects"].items():
            p = ("world", "objects", name)
            _check_refs(src, model_at(p, data, root), g, p, nm, out)
    end = data.get("end")
    if isinstance(end, dict) and isinstance(end.get("destroyed"), list) and "agent" not in nm.bad:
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


@dataclass
class _Used:
    """What the FSAs and the learn block refer to (for the "never used" warnings)."""

    triggers: set[str] = field(default_factory=set)
    assemblages: set[str] = field(default_factory=set)
    fsas: set[str] = field(default_factory=set)


def _check_guard(
    src: Source,
    value: Any,
    path: Path_,
    nm: _Names,
    out: list[Diagnostic],
    used: _Used,
    *,
    done_ok: bool = False,
    transition: bool = False,
) -> None:
    """Parse a guard and check its trigger names (``DONE`` only where a sub-FSA runs); in an
    FSA's ``transition``, warn of a debounced trigger under ``not``."""
    try:
        guard = parse_guard(value, path)
    except GuardSyntaxError as e:
        out.append(Diagnostic(_guard_origin(src, e.path, e.col), e.path, str(e), code="guard"))
        return
    locators: dict[Path_, _GuardLocator] = {}
    reported: set[Any] = set()  # each problem once per guard, at its first place

    def where(n: GuardName) -> Origin:
        loc = locators.get(n.path)
        if loc is None:
            loc = locators[n.path] = _GuardLocator(src, n.path)
        return loc.origin(n.col)

    for n in names(guard):
        if n.name == DONE:
            if not done_ok and DONE not in reported:
                reported.add(DONE)
                out.append(
                    Diagnostic(
                        where(n),
                        n.path,
                        f"'{DONE}' is true when the state's sub-FSA "
                        "has finished, but this state runs no sub-FSA",
                        code="guard",
                    )
                )
            continue
        used.triggers.add(n.name)
        if n.name not in nm.triggers and "trigger" not in nm.bad and n.name not in reported:
            reported.add(n.name)
            out.append(
                Diagnostic(
                    where(n),
                    n.path,
                    f"unknown trigger '{n.name}'{did_you_mean(n.name, nm.triggers)}",
                    code="unknown-name",
                )
            )
    if not transition:
        return
    for n in _negated(guard):
        k = _debounce_of(src.data, n.name)
        if k > 1 and ("not", n.name) not in reported:
            reported.add(("not", n.name))
            out.append(
                Diagnostic(
                    where(n),
                    n.path,
                    f"'{n.name}' is debounced ({k} ticks) but used under 'not': the negation "
                    f"holds for the first {k - 1} ticks of every debounce window, so the "
                    "transition fires while the condition still holds and the FSA flips back "
                    "and forth; use a trigger for the opposite condition, with its own "
                    "debounce",
                    severity="warning",
                    code="debounce",
                )
            )


def _negated(node: Any) -> list[GuardName]:
    """The names of a parsed guard under an odd number of ``not``."""
    out: list[GuardName] = []
    todo = [(node, False)]
    while todo:
        n, neg = todo.pop()
        if isinstance(n, GuardName):
            if neg:
                out.append(n)
        else:
            flip = n.op == "not"
            todo.extend((it, neg != flip) for it in reversed(n.items))
    return out


def _debounce_of(data: dict[str, Any], name: str) -> int:
    triggers = data.get("triggers")
    decl = triggers.get(name) if isinstance(triggers, dict) else None
    k = decl.get("debounce") if isinstance(decl, dict) else None
    return k if isinstance(k, int) and not isinstance(k, bool) else 1


def _check_fsas(src: Source, nm: _Names, out: list[Diagnostic], used: _Used) -> None:
    fsas = src.data.get("fsa")
    if not isinstance(fsas, dict):
        return
    runs_fsa: dict[str, set[str]] = {}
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
        # A state or a 'go' of the wrong type hides its edges: the type error is reported, and
        # "unreachable" or "no way out" would only be its echoes.
        graph_known = True
        runs_fsa[fname] = set()
        for sname, st in states.items():
            sp = (*base, "states", sname)
            if not isinstance(st, dict):
                graph_known = False
                continue
            run = st.get("run")
            sub_fsa = False
            if isinstance(run, dict) and isinstance(run.get("learn"), str) and "go" not in st:
                out.append(
                    Diagnostic(
                        src.key_origin(sp),
                        sp,
                        "a state that hands its choice to a learner needs a way out (go): the "
                        "learner chooses what runs, the state's transitions leave it",
                        code="graph",
                    )
                )
            if isinstance(run, str) and not {"assemblage", "fsa"} & nm.bad:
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
                    used.assemblages.add(run)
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
            go_known = "go" not in st or isinstance(st["go"], list)
            graph_known = graph_known and go_known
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
            if "end" in st:
                _check_guard(src, st["end"], (*sp, "end"), nm, out, used, done_ok=sub_fsa)
            ends = "end" in st
            if (
                not final
                and not go
                and not ends
                and go_known
                and isinstance(st.get("final", False), bool)
            ):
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
                _check_guard(
                    src, tr["if"], (*tp, "if"), nm, out, used, done_ok=sub_fsa, transition=True
                )
        if isinstance(start, str) and start in states and graph_known:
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
    for deps in runs_fsa.values():
        used.fsas |= deps


def _check_unused(src: Source, nm: _Names, out: list[Diagnostic], used: _Used) -> None:
    agents = src.data.get("agents") if isinstance(src.data.get("agents"), dict) else {}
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
                out.append(
                    Diagnostic(
                        src.key_origin((section, n)),
                        (section, n),
                        f"the {what} is never used",
                        severity="warning",
                        code="unused",
                    )
                )


def _check_learn(src: Source, nm: _Names, out: list[Diagnostic], used: _Used) -> None:
    """The learn block: its one learner, or its learners by name (and who they choose for)."""
    learn = src.data.get("learn")
    if not isinstance(learn, dict):
        return
    single = [k for k in ("agent", "triggers", "actions", "reward") if k in learn]
    learners = learn.get("learners")
    if learners is not None and single:
        p = ("learn", single[0])
        out.append(
            Diagnostic(
                src.key_origin(p),
                p,
                "learn holds either one learner (agent, triggers, actions, reward) or several "
                "by name (learners), not both: move these keys into an entry of learners",
                code="learn",
            )
        )
    elif learners is None:
        missing = [k for k in ("agent", "triggers", "actions", "reward") if k not in learn]
        if missing:
            out.append(
                Diagnostic(
                    src.key_origin(("learn",)),
                    ("learn",),
                    f"learn needs {', '.join(missing)} (one learner), or learners (several "
                    "by name)",
                    code="missing",
                )
            )
        _check_learner(src, nm, out, used, learn, ("learn",))
    if isinstance(learners, dict):
        for name, entry in learners.items():
            if isinstance(entry, dict):
                base = ("learn", "learners", name)
                model = model_at(base, src.data, mission_model(src.data))
                _check_refs(src, model, entry, base, nm, out)
                _check_team(src, nm, out, entry, base)
                _check_learner(src, nm, out, used, entry, base)
    _check_learned_states(src, nm, out)


def _check_team(
    src: Source, nm: _Names, out: list[Diagnostic], entry: dict[str, Any], base: Path_
) -> None:
    """A learner's agent or agents: one of the two, each known, none twice, and no state
    trigger of the learner that targets one of them (it would sense itself)."""
    agent, agents = entry.get("agent"), entry.get("agents")
    if (agent is None) == (agents is None):
        out.append(
            Diagnostic(
                src.key_origin(base),
                base,
                "a learner needs agent (one agent) or agents (a team), not "
                + ("both" if agent is not None else "neither"),
                code="learn",
            )
        )
    team = [agent] if isinstance(agent, str) else []
    if isinstance(agents, list):
        for i, a in enumerate(agents):
            if not isinstance(a, str):
                continue
            p = (*base, "agents", i)
            if a in team:
                out.append(
                    Diagnostic(
                        src.origin(p), p, f"the agent '{a}' is listed twice", code="duplicate"
                    )
                )
            elif a not in nm.agents and "agent" not in nm.bad:
                out.append(
                    Diagnostic(
                        src.origin(p),
                        p,
                        f"unknown agent '{a}'{did_you_mean(a, nm.agents)}",
                        code="unknown-name",
                    )
                )
            team.append(a)
    decls = src.data.get("triggers") if isinstance(src.data.get("triggers"), dict) else {}
    trig = entry.get("triggers") if isinstance(entry.get("triggers"), list) else []
    for i, t in enumerate(trig):
        d = decls.get(t) if isinstance(t, str) else None
        target = d.get("target") if isinstance(d, dict) else None
        if isinstance(target, str) and target in team:
            p = (*base, "triggers", i)
            out.append(
                Diagnostic(
                    src.origin(p),
                    p,
                    f"the trigger '{t}' senses agent '{target}', which is one of this learner's "
                    f"agents: for '{target}' it would sense itself (give the trigger a class, "
                    "or a learner of its own)",
                    code="learn",
                )
            )


def _check_learned_states(src: Source, nm: _Names, out: list[Diagnostic]) -> None:
    """States that hand their choice to a learner: the learner exists, every agent that runs
    the state is one of its agents, and every agent of a learner that states name runs one."""
    data = src.data
    fsas = data.get("fsa") if isinstance(data.get("fsa"), dict) else {}
    learn = data.get("learn") if isinstance(data.get("learn"), dict) else {}
    entries = learn.get("learners")
    if isinstance(entries, dict):
        teams = {}
        for name, e in entries.items():
            if isinstance(e, dict):
                a = e.get("agents") if e.get("agents") is not None else [e.get("agent")]
                teams[name] = (
                    list(dict.fromkeys(x for x in a if isinstance(x, str)))  # once each
                    if isinstance(a, list)
                    else []
                )
    elif isinstance(learn.get("agent"), str):
        teams = {learn["agent"]: [learn["agent"]]}
    else:
        teams = {}

    def actions_of(name: str) -> list[str]:
        e = entries.get(name) if isinstance(entries, dict) else learn
        acts = e.get("actions") if isinstance(e, dict) else None
        return [a for a in acts if isinstance(a, str)] if isinstance(acts, list) else []

    # Which FSAs each agent can run: its own and what runs under it (the learned states'
    # actions included); an agent a learner drives whole runs that learner's actions.
    referenced: dict[str, list[Path_]] = {}

    def states_of(f: Any) -> dict[str, Any]:
        states = f.get("states") if isinstance(f, dict) else None
        return states if isinstance(states, dict) else {}

    for fname, f in fsas.items():
        for sname, st in states_of(f).items():
            run = st.get("run") if isinstance(st, dict) else None
            if isinstance(run, dict) and isinstance(run.get("learn"), str):
                referenced.setdefault(run["learn"], []).append(
                    ("fsa", fname, "states", sname, "run", "learn")
                )

    def reach(roots: list[str]) -> tuple[set[str], set[str]]:
        seen_f: set[str] = set()
        seen_l: set[str] = set()
        todo = list(roots)
        while todo:
            x = todo.pop()
            if x in fsas and x not in seen_f:
                seen_f.add(x)
                for st in states_of(fsas[x]).values():
                    run = st.get("run") if isinstance(st, dict) else None
                    if isinstance(run, str):
                        todo.append(run)
                    elif (
                        isinstance(run, dict)
                        and isinstance(run.get("learn"), str)
                        and run["learn"] not in seen_l
                    ):
                        seen_l.add(run["learn"])
                        todo += actions_of(run["learn"])
        return seen_f, seen_l

    agents = data.get("agents") if isinstance(data.get("agents"), dict) else {}
    whole = {a: n for n, team in teams.items() if n not in referenced for a in team}
    runs: dict[str, set[str]] = {}
    uses: dict[str, set[str]] = {}
    for a, decl in agents.items():
        root = (
            actions_of(whole[a])
            if a in whole
            else [decl.get("fsa")]
            if isinstance(decl, dict)
            else []
        )
        runs[a], uses[a] = reach([r for r in root if isinstance(r, str)])
    for name, paths in referenced.items():
        for p in paths:
            if name not in teams:
                if "fsa" not in nm.bad:
                    out.append(
                        Diagnostic(
                            src.origin(p),
                            p,
                            f"unknown learner '{name}'{did_you_mean(name, list(teams))}",
                            code="unknown-name",
                        )
                    )
                continue
            fname = p[1]
            strangers = [a for a in agents if fname in runs.get(a, ()) and a not in teams[name]]
            if strangers:
                out.append(
                    Diagnostic(
                        src.origin(p),
                        p,
                        f"agent {', '.join(strangers)} runs this state, but learner '{name}' "
                        f"learns for {', '.join(teams[name]) or 'no agent'}: a state hands its "
                        "choice only to a learner of every agent that runs it",
                        code="learn",
                    )
                )
            if name in actions_of(name) or fname in reach(actions_of(name))[0]:
                out.append(
                    Diagnostic(
                        src.origin(p),
                        p,
                        f"learner '{name}' chooses among actions that run this state itself",
                        code="graph",
                    )
                )
        for a in teams.get(name, []):
            if a in agents and name not in uses.get(a, set()):
                base = ("learn", "learners", name) if isinstance(entries, dict) else ("learn",)
                out.append(
                    Diagnostic(
                        src.key_origin(base),
                        base,
                        f"learner '{name}' chooses in states of FSA "
                        f"{', '.join(sorted({q[1] for q in paths}))}, "
                        f"but its agent '{a}' never runs one: a learner that states name chooses "
                        "only there",
                        code="learn",
                    )
                )
    drivers: dict[str, list[str]] = {}
    for n, team in teams.items():
        if n not in referenced:
            for a in team:
                drivers.setdefault(a, []).append(n)
    for a, ns in drivers.items():
        if len(ns) > 1:
            base = ("learn", "learners", ns[1])
            out.append(
                Diagnostic(
                    src.key_origin(base),
                    base,
                    f"agent '{a}' is driven whole by learners {', '.join(ns)}: one at most "
                    "(or hand each a state with run: {learn: NAME})",
                    code="learn",
                )
            )


def _check_learner(
    src: Source,
    nm: _Names,
    out: list[Diagnostic],
    used: _Used,
    learn: dict[str, Any],
    base: Path_,
) -> None:
    """One learner's names: state triggers, actions, reward guards, policies."""
    trig = learn.get("triggers")
    if isinstance(trig, list):
        seen: set[str] = set()
        for i, t in enumerate(trig):
            if not isinstance(t, str):
                continue
            p = (*base, "triggers", i)
            used.triggers.add(t)
            if t in seen:
                out.append(
                    Diagnostic(
                        src.origin(p), p, f"the trigger '{t}' is listed twice", code="duplicate"
                    )
                )
            seen.add(t)
            if t not in nm.triggers and "trigger" not in nm.bad:
                out.append(
                    Diagnostic(
                        src.origin(p),
                        p,
                        f"unknown trigger '{t}'{did_you_mean(t, nm.triggers)}",
                        code="unknown-name",
                    )
                )
    acts = learn.get("actions")
    actions: list[str] = []
    if isinstance(acts, list):
        for i, a in enumerate(acts):
            if not isinstance(a, str):
                continue
            p = (*base, "actions", i)
            if a in actions:
                out.append(
                    Diagnostic(
                        src.origin(p), p, f"the action '{a}' is listed twice", code="duplicate"
                    )
                )
            if a in nm.assemblages:
                used.assemblages.add(a)
                actions.append(a)
            elif a in nm.fsas:
                used.fsas.add(a)
                actions.append(a)
            elif not {"assemblage", "fsa"} & nm.bad:
                out.append(
                    Diagnostic(
                        src.origin(p),
                        p,
                        f"unknown assemblage or FSA '{a}'"
                        f"{did_you_mean(a, nm.assemblages + nm.fsas)}",
                        code="unknown-name",
                    )
                )
    # Names below are checked against the actions that exist, so one misspelt action does not
    # turn every correct use of another into an error.
    listed = [a for a in acts if isinstance(a, str)] if isinstance(acts, list) else []
    if len(actions) < len(listed):  # an unknown action was reported: its uses would only echo it
        listed = []
    reward = learn.get("reward")
    if isinstance(reward, list):
        for i, item in enumerate(reward):
            if not isinstance(item, dict):
                continue
            p = (*base, "reward", i)
            a = item.get("action")
            if isinstance(a, str) and listed and a not in listed:
                out.append(
                    Diagnostic(
                        src.origin((*p, "action")),
                        (*p, "action"),
                        f"'{a}' is not one of {_dotted(base)}.actions{did_you_mean(a, actions)}",
                        code="unknown-name",
                    )
                )
            if item.get("if") is not None:
                _check_guard(src, item["if"], (*p, "if"), nm, out, used)
    preset = learn.get("preset", "paper")
    given = {**PRESETS.get(preset if isinstance(preset, str) else "", {}), **learn}
    if given.get("decide") == "on_change_or_timeout" and given.get("action_timeout") is None:
        p = (*base, "decide")
        out.append(
            Diagnostic(
                src.origin(p),
                p,
                "on_change_or_timeout needs action_timeout (ticks after which to decide again)",
                code="missing",
            )
        )
    _check_table_size(src, learn, out, base)
    q = learn.get("q_init")
    if (
        isinstance(q, list)
        and len(q) == 2
        and all(isinstance(v, (int, float)) for v in q)
        and q[0] > q[1]
    ):
        p = (*base, "q_init")
        out.append(
            Diagnostic(
                src.origin(p),
                p,
                f"expected [low, high] with low <= high, found {describe(q)}",
                code="invalid",
            )
        )
    pol = learn.get("policies")
    k = len(trig) if isinstance(trig, list) else 0
    if isinstance(pol, dict) and k:
        for pname, table in pol.items():
            if not isinstance(table, dict):
                continue
            for state, act in table.items():
                p = (*base, "policies", pname, state)
                if len(state) != k or set(state) - {"0", "1"}:
                    out.append(
                        Diagnostic(
                            src.key_origin(p),
                            p,
                            f"expected a state of {k} bits such as '{'0' * k}', found '{state}'",
                            code="invalid",
                        )
                    )
                if isinstance(act, str) and listed and act not in listed:
                    out.append(
                        Diagnostic(
                            src.origin(p),
                            p,
                            f"'{act}' is not one of {_dotted(base)}.actions"
                            f"{did_you_mean(act, actions)}",
                            code="unknown-name",
                        )
                    )


#: Most values a Q-table may hold (2^16 states of 16 triggers with 4 actions): a session keeps
#: a copy of the table per scenario for its metrics.
MAX_Q_VALUES = 1 << 18


def _check_table_size(
    src: Source, learn: dict[str, Any], out: list[Diagnostic], base: Path_ = ("learn",)
) -> None:
    trig, acts = learn.get("triggers"), learn.get("actions")
    if not (isinstance(trig, list) and isinstance(acts, list) and trig and acts):
        return
    k, n = len(trig), len(acts)
    with_action = learn.get("state") == "bits_and_action"
    if k > 16:  # the model reports the list as too long
        return
    values = 2**k * n * (n if with_action else 1)
    if values > MAX_Q_VALUES:
        states = f"2^{k} x {n}" if with_action else f"2^{k}"
        p = (*base, "triggers")
        out.append(
            Diagnostic(
                src.origin(p),
                p,
                f"the Q-table would hold {states} states x {n} actions = {values:,} values, "
                f"more than the {MAX_Q_VALUES:,} a session may hold: learn over fewer triggers "
                "or actions",
                code="limit",
            )
        )


def _dotted(path: Path_) -> str:
    return ".".join(str(p) for p in path)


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


_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _occurrences(token: str, text: str) -> list[int]:
    """Where ``token`` starts in ``text``: as a whole word if it is a name."""
    if _WORD.fullmatch(token):
        pattern = rf"(?<![A-Za-z0-9_]){re.escape(token)}(?![A-Za-z0-9_])"
    else:
        pattern = re.escape(token)
    return [m.start() for m in re.finditer(pattern, text)]


def _guard_origin(src: Source, path: Path_, col: int) -> Origin:
    """Where character ``col`` of the guard string at ``path`` is written in the file (see
    :class:`_GuardLocator`)."""
    return _GuardLocator(src, path).origin(col)


class _GuardLocator:
    """Finds where characters of the guard string at ``path`` are written in the file.

    The string as parsed may differ from the text (quotes, a guard folded over several lines),
    so the token at ``col`` is found in the scalar's text: its k-th occurrence there, k being
    how often it occurs before ``col`` in the string. Without a span (a ``--set`` value) the
    scalar's own origin is returned. Occurrences are searched once per token, so locating every
    name of a long guard costs one pass per distinct name, not one per name.
    """

    def __init__(self, src: Source, path: Path_) -> None:
        self.src = src
        self.path = path
        self.o = src.origin(path)
        value = src.get(path)
        raw = src.raw(path)
        self.value = value if isinstance(value, str) else ""
        self.raw = raw
        self.plain = (
            not isinstance(value, str) or raw is None or self.o.override is not None
        ) or not value.strip()
        self._occ: dict[str, tuple[list[int], list[int]]] = {}

    def origin(self, col: int) -> Origin:
        o, value, src, path = self.o, self.value, self.src, self.path
        if self.plain or self.raw is None:
            return o
        text, start = self.raw
        quoted = text[:1] in ("'", '"')
        if col >= len(value):  # the end of the guard: the closing quote, or just past the text
            return src.position(path, start + len(text) - (1 if quoted and len(text) > 1 else 0))
        m = _WORD.match(value, col)
        token = m.group() if m else value[col]
        occ = self._occ.get(token)
        if occ is None:
            occ = self._occ[token] = (_occurrences(token, value), _occurrences(token, text))
        k = bisect.bisect_left(occ[0], col)
        found = occ[1]
        if k < len(found):
            return src.position(path, start + found[k])
        # Not found as written (escapes in a double-quoted string): count from the start.
        return Origin(o.file, o.line, o.col + col + (1 if quoted else 0), o.override, o.seq)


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
    model_cls = mission_model(data)
    model: BaseModel | None
    try:
        model = model_cls.model_validate(data)
    except ValidationError as e:
        model = None
        out += _from_pydantic(src, e)
    nm = _Names(data)
    used = _Used()
    _check_names(src, nm, out)
    _check_fsas(src, nm, out, used)
    _check_learn(src, nm, out, used)
    _check_unused(src, nm, out, used)
    if model is not None and not any(d.severity == "error" for d in out):
        check_world(src, model, out)
    errors = [d for d in out if d.severity == "error"]
    if errors:  # "never used" is most often a consequence of an error: keep the report short
        out = [d for d in out if d.code != "unused"]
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
