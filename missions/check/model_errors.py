"""pydantic's validation errors, rewritten as the mission's diagnostics.

Each error of the mission model becomes "expected X, found Y" at the ``file:line:col`` of the
value (a missing key at its mapping, an unknown key at the key itself), with pydantic's union
labels taken out of the path, did-you-mean suggestions for unknown keys and library names, the
field's description for a missing key, and integers named as integers. Two errors that say the
same thing at the same path are reported once.
"""

from __future__ import annotations

import re
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from ethogram.assemblages import ASSEMBLAGES, SCHEMAS
from ethogram.missions.check.paths import fixed_length, keys_of, limits, model_at, unwrap, walk
from ethogram.missions.check.report import Path_
from ethogram.missions.coordinators import COORDINATORS
from ethogram.missions.errors import Diagnostic, Origin, describe
from ethogram.missions.source import Source, child
from ethogram.sim.registry import did_you_mean
from ethogram.triggers import TRIGGERS

__all__ = ["from_pydantic"]

#: The kind of library entry each union of the model chooses by ``use:``, by its container.
_UNION_KIND = {
    "triggers": "trigger",
    "assemblages": "assemblage",
    "schemas": "motor schema",
    "learners": "kind of learner",
}

#: What a pydantic error type expected, in the messages' words.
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

_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def from_pydantic(src: Source, err: ValidationError) -> list[Diagnostic]:
    """The diagnostics of ``err`` (the model's validation of ``src.data``), in pydantic's order,
    each (path, message) once."""
    out: list[Diagnostic] = []
    seen: set[tuple[Path_, str]] = set()
    for e in err.errors(include_url=False):
        d = _rewrite(src, e)
        if d is None:
            continue
        k = (d.path, d.message)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out


def _items(n: int | None, found: str) -> str:
    """``expected 2 items, found ...`` for a fixed-length list of ``n`` (unknown: "more")."""
    if n is None:
        return f"expected more items, found {found}"
    return f"expected {n} item{'s' if n != 1 else ''}, found {found}"


def _rewrite(src: Source, e: ErrorDetails) -> Diagnostic | None:
    """One pydantic error ``e`` as a diagnostic (``None`` where another error says it all)."""
    typ = e["type"]
    inp = e.get("input")
    loc = tuple(e["loc"])
    if typ == "string_type" and isinstance(inp, dict) and loc[-2:-1] == ("run",):
        return None  # run: a name or {learn: NAME}; given a mapping, the mapping's errors tell
    path = _data_path(loc, src.data, typ in ("missing", "extra_forbidden"))
    ctx = e.get("ctx") or {}
    origin = src.origin(path)
    if typ == "missing" and path and isinstance(path[-1], int):
        # A list too short for a fixed-length tuple: [50] for [x, y].
        parent = path[:-1]
        n = fixed_length(parent, src.data)
        return Diagnostic(src.origin(parent), parent, _items(n, describe(src.get(parent))))
    if typ == "missing":
        key = str(path[-1])
        parent = path[:-1]
        what = _field_doc(model_at(parent, src.data), key)
        return Diagnostic(
            _mapping_origin(src, parent),
            parent,
            f"missing required key '{key}'{what}",
            code="missing",
        )
    if typ == "too_long" and (n := fixed_length(path, src.data)) is not None:
        return Diagnostic(origin, path, _items(n, describe(inp)))
    if typ == "extra_forbidden":
        key = str(path[-1])
        return Diagnostic(
            src.key_origin(path), path[:-1], _unknown_key(key, path[:-1], src), code="unknown-key"
        )
    if typ in ("union_tag_invalid", "union_tag_not_found"):
        return _union_tag(src, typ, path, origin, inp, ctx)
    if (
        typ == "float_type"
        and isinstance(inp, int)
        and not isinstance(inp, bool)
        and (bound := _too_big(path, src.data, inp)) is not None
    ):
        return Diagnostic(origin, path, f"expected a number {bound}, found {describe(inp)}")
    msg = _message(typ, e["msg"], ctx, inp)
    if typ in _BOUNDS and unwrap(walk(path, src.data)[0]) is int:
        msg = msg.replace("expected a number", "expected an integer", 1)
    return Diagnostic(origin, path, msg)


def _unknown_key(key: str, parent: Path_, src: Source) -> str:
    """The message for ``key``, unknown in the mapping at ``parent``: a did-you-mean, else the
    one prefixed parameter it may mean (``aim`` for ``intercept_aim``), else the keys allowed."""
    model = model_at(parent, src.data)
    allowed = keys_of(model) if model is not None else []
    hint = did_you_mean(key, allowed)
    if not hint:  # a member parameter without its prefix: aim for intercept_aim
        prefixed = [a for a in allowed if a.endswith(f"_{key}")]
        hint = f"; did you mean '{prefixed[0]}'?" if len(prefixed) == 1 else ""
    if not hint and allowed:
        use = src.get(parent)
        use = use.get("use") if isinstance(use, dict) else None
        if len(allowed) <= 12 or not isinstance(use, str):
            hint = "; expected one of: " + ", ".join(allowed)
        else:  # a library entry with many parameters: where they are explained
            hint = f"; `ethogram reference` lists the {len(allowed)} keys of {use}"
    return f"unknown key '{key}'{hint}"


def _union_tag(
    src: Source, typ: str, path: Path_, origin: Origin, inp: Any, ctx: dict[str, Any]
) -> Diagnostic:
    """A library entry whose ``use:`` names nothing known, is not a name, or is missing."""
    kind = _UNION_KIND.get(str(_container(path)), "entry")
    options = _options(kind)
    use = (*path, "use")
    if typ == "union_tag_invalid":
        tag = ctx.get("tag", "")
        tag = tag.strip("'")
        known = f" (known: {', '.join(options)})" if kind == "kind of learner" else ""
        return Diagnostic(
            src.origin(use),
            use,
            f"unknown {kind} '{tag}'" + (did_you_mean(tag, options) or known),
            code="unknown-name",
        )
    if isinstance(inp, dict) and "use" in inp:
        return Diagnostic(
            src.origin(use), use, f"expected the name of a {kind}, found {describe(inp['use'])}"
        )
    if isinstance(inp, dict):
        extra = " or 'schemas' (a list of motor schemas)" if kind == "assemblage" else ""
        return Diagnostic(
            origin,
            path,
            f"missing key 'use' (which {kind}: {', '.join(options)}){extra}",
            code="missing",
        )
    return Diagnostic(
        origin, path, f"expected a mapping with 'use: <{kind}>', found {describe(inp)}"
    )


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


def _too_big(path: Path_, data: Any, v: int) -> str | None:
    """For an integer too large for a number (``10**400`` where a float goes): the bound it
    breaks, as pydantic words a bound (``<= 1.0``), or ``None`` when the field has none."""
    lim = limits(walk(path, data)[0])
    for key, sym in (("le", "<="), ("lt", "<")) if v > 0 else (("ge", ">="), ("gt", ">")):
        if key in lim:
            return f"{sym} {float(lim[key])!r}"
    return None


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
    """The names a ``use:`` of ``kind`` may give."""
    if kind == "kind of learner":
        return [n for n, k in COORDINATORS.items() if k.params is not None]
    reg = {"trigger": TRIGGERS, "assemblage": ASSEMBLAGES, "motor schema": SCHEMAS}.get(kind)
    return reg.names() if reg is not None else []


def _field_doc(model: type[BaseModel] | None, key: str) -> str:
    """`` (what the field is, its unit)`` for ``key`` of ``model``, or ``""``."""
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
    """The "expected X, found Y" of every other error type."""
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
