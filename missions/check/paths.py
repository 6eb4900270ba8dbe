"""What the mission model says about a key path of a document.

The checks and the error rewriting ask the pydantic model, not a copy of it, what a key path
holds: the annotation at the path (:func:`walk`, following the ``use:`` tag of a library entry's
union), the model of a mapping (:func:`model_at`), the bounds of a number (:func:`limits`), the
length of a fixed-length list such as ``[x, y]`` (:func:`fixed_length`) and the references a
field makes to names defined elsewhere (:func:`refs_of`).
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterable
from typing import Annotated, Any

from pydantic import BaseModel

from ethogram.missions.check.report import Path_
from ethogram.missions.model import mission_model
from ethogram.missions.source import child
from ethogram.sim.params import Ref

__all__ = [
    "fixed_length",
    "keys_of",
    "limits",
    "model_at",
    "refs_of",
    "union_args",
    "unwrap",
    "walk",
]


def unwrap(ann: Any) -> Any:
    """``ann`` without its ``Annotated`` layers."""
    while typing.get_origin(ann) is typing.Annotated:
        ann = typing.get_args(ann)[0]
    return ann


def union_args(ann: Any) -> tuple[Any, ...] | None:
    """The members of a union annotation, or ``None`` if ``ann`` is not a union."""
    o = typing.get_origin(ann)
    if o is typing.Union or o is types.UnionType:
        return typing.get_args(ann)
    return None


def _step(ann: Any, part: str | int, data: Any) -> Any:
    """The annotation one step down ``part`` from ``ann`` (``data`` is the value at ``ann``)."""
    ann = unwrap(ann)
    args = union_args(ann)
    if args is not None:
        for a in args:
            a = unwrap(a)
            if isinstance(a, type) and issubclass(a, BaseModel):
                tag = data.get("use") if isinstance(data, dict) else None
                use = a.model_fields.get("use")
                if use is None and tag is None and "schemas" in (data or {}):
                    return _step(a, part, data)
                if use is not None and typing.get_args(use.annotation) == (tag,):
                    return _step(a, part, data)
        for a in args:
            a = unwrap(a)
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


def walk(path: Path_, data: Any, root: type[BaseModel] | None = None) -> tuple[Any, Any]:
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


def fixed_length(path: Path_, data: Any) -> int | None:
    """The number of items of the fixed-length tuple at ``path`` (``[x, y]`` is 2), if it is one."""
    ann = unwrap(walk(path, data)[0])
    args = union_args(ann)
    for a in args if args is not None else (ann,):
        a = unwrap(a)
        if typing.get_origin(a) is tuple:
            items = typing.get_args(a)
            if items and items[-1] is not Ellipsis:
                return len(items)
    return None


def limits(ann: Any) -> dict[str, float]:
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
    args = union_args(ann)
    if not out and args is not None:
        for a in args:
            out = limits(a)
            if out:
                break
    return out


def model_at(path: Path_, data: Any, root: type[BaseModel] | None = None) -> type[BaseModel] | None:
    """The pydantic model describing the mapping at ``path`` of ``data``, if any."""
    ann, d = walk(path, data, root)
    if ann is None:
        return None
    ann = unwrap(ann)
    args = union_args(ann)
    if args is not None:
        for a in args:
            a = unwrap(a)
            if isinstance(a, type) and issubclass(a, BaseModel):
                use = a.model_fields.get("use")
                tag = d.get("use") if isinstance(d, dict) else None
                if use is None or typing.get_args(use.annotation) == (tag,):
                    return a
        return None
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def keys_of(model: type[BaseModel]) -> list[str]:
    """The keys a mapping of ``model`` may hold, as written in a file (aliases)."""
    return [f.alias or n for n, f in model.model_fields.items()]


def refs_of(finfo: Any) -> list[Ref]:
    """The :class:`Ref` markers of a field, wherever they sit in its annotation."""
    out = [m for m in finfo.metadata if isinstance(m, Ref)]

    def visit(ann: Any) -> None:
        if typing.get_origin(ann) is typing.Annotated:
            out.extend(m for m in ann.__metadata__ if isinstance(m, Ref))
            visit(typing.get_args(ann)[0])
            return
        for a in typing.get_args(ann):
            visit(a)

    visit(finfo.annotation)
    return out
