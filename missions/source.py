"""Reading mission YAML safely, keeping the position of every key and value.

- **Safe**: only the standard scalar, sequence and mapping tags; a Python tag (or any other tag)
  is an error, so a file can never run code.
- **YAML 1.2 scalars**: only ``true``/``false`` are booleans (never ``on``, ``off``, ``yes``,
  ``no``, ``y``, ``n``: a key ``on:`` stays the string ``"on"``); ``1e3`` is a number.
- **Bounded**: files over :data:`MAX_BYTES`, more than :data:`MAX_NODES` nodes after alias
  expansion (an alias bomb) or nesting deeper than :data:`MAX_DEPTH` fail fast with an error.
- **Positions**: :class:`Source` maps each path (``("agents", "mine", "radius")``) to the
  :class:`~ethogram.missions.errors.Origin` of its value and of its key.
- **Overrides**: :func:`apply_override` sets any value by its dotted path (``--set
  world.obstacles.field.coverage=0.15``), parsed with the same rules and remembered as coming from
  the flag.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import yaml
from ethogram.missions.errors import Diagnostic, MissionError, MissionSyntaxError, Origin
from yaml.composer import Composer
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "Source",
    "apply_override",
    "child",
    "load_file",
    "load_text",
]

#: Largest mission file accepted, bytes.
MAX_BYTES = 1 << 20
#: Most nodes a file may expand to, aliases counted at each use.
MAX_NODES = 200_000
#: Deepest nesting accepted.
MAX_DEPTH = 64

Path_ = tuple[str | int, ...]

_STR = "tag:yaml.org,2002:str"
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_BOOL = "tag:yaml.org,2002:bool"
_NULL = "tag:yaml.org,2002:null"
_SEQ = "tag:yaml.org,2002:seq"
_MAP = "tag:yaml.org,2002:map"
_MERGE = "tag:yaml.org,2002:merge"


class _Resolver(BaseResolver):
    """YAML 1.2 core schema resolution (booleans are only true/false)."""

    yaml_implicit_resolvers: ClassVar[dict[str | None, list[tuple[str, re.Pattern[str]]]]] = {}


_Resolver.add_implicit_resolver(
    _BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
_Resolver.add_implicit_resolver(
    _INT, re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789")
)
_Resolver.add_implicit_resolver(
    _FLOAT,
    re.compile(
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)
_Resolver.add_implicit_resolver(_NULL, re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""])
_Resolver.add_implicit_resolver(_MERGE, re.compile(r"^(?:<<)$"), ["<"])


class _Loader(Reader, Scanner, Parser, Composer, _Resolver):
    def __init__(self, stream: str) -> None:
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        Composer.__init__(self)
        _Resolver.__init__(self)


@dataclass
class Source:
    """A parsed mission document with the origin of every value and key."""

    file: str
    data: Any
    values: dict[Path_, Origin] = field(default_factory=dict)
    keys: dict[Path_, Origin] = field(default_factory=dict)

    def origin(self, path: Path_) -> Origin:
        """Where the value at ``path`` (or its nearest existing parent) starts."""
        p = tuple(path)
        while p:
            o = self.values.get(p)
            if o is not None:
                return o
            p = p[:-1]
        return self.values.get((), Origin(self.file, 1, 1))

    def key_origin(self, path: Path_) -> Origin:
        """Where the key of ``path`` is written (falls back to the value's origin)."""
        return self.keys.get(tuple(path)) or self.origin(path)

    def get(self, path: Path_, default: Any = None) -> Any:
        d = self.data
        for part in path:
            found, d = child(d, part)
            if not found:
                return default
        return d


def child(d: Any, part: str | int) -> tuple[bool, Any]:
    """One step down a document: ``(True, value)`` if ``d`` has ``part``, else ``(False, None)``."""
    if isinstance(d, dict) and isinstance(part, str) and part in d:
        return True, d[part]
    if isinstance(d, list) and isinstance(part, int) and 0 <= part < len(d):
        return True, d[part]
    return False, None


class _Builder:
    def __init__(self, file: str, override: str | None = None, col0: int = 0) -> None:
        self.file = file
        self.override = override
        self.col0 = col0
        self.count = 0
        self.values: dict[Path_, Origin] = {}
        self.keys: dict[Path_, Origin] = {}
        self.errors: list[Diagnostic] = []

    def origin(self, node: Node) -> Origin:
        m = node.start_mark
        return Origin(self.file, m.line + 1, m.column + 1 + self.col0, self.override)

    def fail(self, node: Node, path: Path_, msg: str, code: str = "yaml") -> None:
        self.errors.append(Diagnostic(self.origin(node), path, msg, code=code))

    def build(self, node: Node, path: Path_, depth: int) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise _Limit(
                node, f"the document expands to more than {MAX_NODES} nodes (an alias bomb?)"
            )
        if depth > MAX_DEPTH:
            raise _Limit(node, f"nesting deeper than {MAX_DEPTH} levels (a recursive alias?)")
        self.values.setdefault(path, self.origin(node))
        if isinstance(node, ScalarNode):
            return self.scalar(node, path)
        if isinstance(node, SequenceNode):
            if node.tag != _SEQ:
                self.fail(node, path, _tag_message(node.tag))
                return None
            return [self.build(n, (*path, i), depth + 1) for i, n in enumerate(node.value)]
        if isinstance(node, MappingNode):
            if node.tag != _MAP:
                self.fail(node, path, _tag_message(node.tag))
                return None
            return self.mapping(node, path, depth)
        self.fail(node, path, f"unsupported YAML node {type(node).__name__}")
        return None

    def mapping(self, node: MappingNode, path: Path_, depth: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        merged: list[tuple[MappingNode, Path_]] = []
        for knode, vnode in node.value:
            if isinstance(knode, ScalarNode) and knode.tag == _MERGE:
                sources = vnode.value if isinstance(vnode, SequenceNode) else [vnode]
                for src in sources:
                    if not isinstance(src, MappingNode):
                        self.fail(
                            vnode, path, "a merge key '<<' needs a mapping (or a list of them)"
                        )
                    else:
                        merged.append((src, path))
                continue
            if not isinstance(knode, ScalarNode) or knode.tag not in (
                _STR,
                _INT,
                _FLOAT,
                _BOOL,
                _NULL,
            ):
                self.fail(knode, path, "keys must be plain names")
                continue
            key = self.scalar(knode, path)
            if not isinstance(key, str):
                self.fail(
                    knode,
                    path,
                    f"keys must be names (strings), found {key!r} ({_kind(key)}); quote it",
                )
                continue
            kpath = (*path, key)
            if key in out:
                first = self.keys[kpath]
                self.fail(
                    knode,
                    kpath,
                    f"duplicate key '{key}' (first at line {first.line})",
                    code="duplicate-key",
                )
                continue
            self.keys[kpath] = self.origin(knode)
            out[key] = self.build(vnode, kpath, depth + 1)
        for src, p in merged:
            for knode, vnode in src.value:
                key = self.scalar(knode, p) if isinstance(knode, ScalarNode) else None
                if isinstance(key, str) and key not in out:
                    kpath = (*p, key)
                    self.keys[kpath] = self.origin(knode)
                    out[key] = self.build(vnode, kpath, depth + 1)
        return out

    def scalar(self, node: ScalarNode, path: Path_) -> Any:
        tag, v = node.tag, node.value
        if tag == _STR:
            return v
        if tag == _NULL:
            return None
        if tag == _BOOL:
            if v.lower() in ("true", "false"):
                return v.lower() == "true"
            self.fail(node, path, f"'{v}' is not a boolean (use true or false)")
            return None
        if tag == _INT:
            try:
                return int(v, 0) if v[:2] in ("0x", "0o") else int(v)
            except ValueError:
                self.fail(node, path, f"'{v}' is not an integer")
                return None
        if tag == _FLOAT:
            low = v.lower().lstrip("+")
            if low in (".inf", "-.inf"):
                return -math.inf if low.startswith("-") else math.inf
            if low == ".nan":
                return math.nan
            try:
                return float(v)
            except ValueError:
                self.fail(node, path, f"'{v}' is not a number")
                return None
        self.fail(node, path, _tag_message(tag))
        return None


class _Limit(Exception):
    def __init__(self, node: Node, msg: str) -> None:
        self.node = node
        self.msg = msg


def _tag_message(tag: str) -> str:
    short = tag.replace("tag:yaml.org,2002:", "!!")
    return f"the tag '{short}' is not allowed: a mission file holds data only, never code"


def _kind(v: Any) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        type(None): "null",
        str: "a string",
        list: "a list",
        dict: "a mapping",
    }.get(type(v), type(v).__name__)


def load_text(
    text: str, file: str = "<string>", *, override: str | None = None, col0: int = 0
) -> Source:
    """Parse YAML text into a :class:`Source`; raises :class:`MissionSyntaxError`."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise MissionSyntaxError(
            [
                Diagnostic(
                    Origin(file, 1, 1, override),
                    (),
                    f"the file is larger than {MAX_BYTES} bytes",
                    code="limit",
                )
            ]
        )
    b = _Builder(file, override, col0)
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            data: Any = None
        else:
            data = b.build(node, (), 0)
    except _Limit as e:
        raise MissionSyntaxError([Diagnostic(b.origin(e.node), (), e.msg, code="limit")]) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        what = e.problem or str(e)
        if e.context and e.problem:
            what = f"{e.context}, {e.problem}"
        raise MissionSyntaxError(
            [
                Diagnostic(
                    Origin(file, line, col + col0, override),
                    (),
                    f"YAML syntax: {what}",
                    code="yaml",
                )
            ]
        ) from None
    except yaml.YAMLError as e:
        raise MissionSyntaxError(
            [Diagnostic(Origin(file, 1, 1, override), (), f"YAML: {e}", code="yaml")]
        ) from None
    finally:
        loader.dispose()
    if b.errors:
        raise MissionSyntaxError(b.errors)
    return Source(file, data, b.values, b.keys)


def load_file(path: str | Path) -> Source:
    """Read and parse a mission file; raises :class:`MissionError` subclasses."""
    p = Path(path)
    label = str(path)
    try:
        size = p.stat().st_size
    except OSError as e:
        raise MissionSyntaxError(
            [Diagnostic(Origin(label, 0, 0), (), f"cannot read the file: {e.strerror}", code="io")]
        ) from None
    if size > MAX_BYTES:
        raise MissionSyntaxError(
            [
                Diagnostic(
                    Origin(label, 0, 0),
                    (),
                    f"the file is {size} bytes, more than the {MAX_BYTES} accepted",
                    code="limit",
                )
            ]
        )
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise MissionSyntaxError(
            [
                Diagnostic(
                    Origin(label, 0, 0), (), f"the file is not UTF-8 text ({e.reason})", code="io"
                )
            ]
        ) from None
    except OSError as e:
        raise MissionSyntaxError(
            [Diagnostic(Origin(label, 0, 0), (), f"cannot read the file: {e.strerror}", code="io")]
        ) from None
    return load_text(text, label)


_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _split_path(key: str) -> list[str | int] | None:
    parts: list[str | int] = []
    pos = 0
    for m in _PART.finditer(key):
        if m.start() != pos and key[pos : m.start()] != ".":
            return None
        pos = m.end()
        if m.group(2) is not None:
            parts.append(int(m.group(2)))
        else:
            name = m.group(1)
            parts.append(int(name) if name.isdigit() else name)
    if pos != len(key) or not parts:
        return None
    return parts


def apply_override(src: Source, text: str) -> None:
    """Set the value at a dotted path from ``KEY=VALUE`` (the ``--set`` flag).

    Missing mappings along the path are created; list items are addressed by index
    (``agents.mine.start.0`` or ``...start[0]``). The value is YAML, read with the file's rules.
    Raises :class:`MissionError` pointing at the flag when the text does not fit.
    """

    def fail(msg: str, col: int = 1) -> MissionError:
        return MissionError([Diagnostic(Origin("--set", 1, col, text), (), msg, code="override")])

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise fail("expected KEY=VALUE, e.g. world.obstacles.field.coverage=0.15")
    parts = _split_path(key)
    if parts is None:
        raise fail(f"'{key}' is not a dotted path such as world.dt or agents.mine.start.0")
    parsed = load_text(value, "--set", override=text, col0=len(key) + 1)
    node: Any = src.data
    if not isinstance(node, dict):
        raise fail("the mission is not a mapping, so nothing can be set in it")
    path: Path_ = ()
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(str(p) for p in parts[: i + 1])
        if isinstance(node, dict):
            if not isinstance(part, str):
                part = str(part)
            if last:
                node[part] = parsed.data
            else:
                if part not in node or node[part] is None:
                    node[part] = {}
                    src.values[(*path, part)] = Origin("--set", 1, 1, text)
                node = node[part]
        elif isinstance(node, list):
            if not isinstance(part, int):
                raise fail(
                    f"'{here}': the value at '{'.'.join(map(str, parts[:i]))}' is a list; "
                    "address its items by index"
                )
            if not 0 <= part < len(node):
                raise fail(
                    f"'{here}': index {part} is out of range (the list has {len(node)} items)"
                )
            if last:
                node[part] = parsed.data
            else:
                node = node[part]
        else:
            raise fail(
                f"'{here}': the value at '{'.'.join(map(str, parts[:i]))}' is "
                f"{_kind(node)}, not a mapping"
            )
        path = (*path, part)
    # Forget the file's positions below the path, then record the flag's.
    for table in (src.values, src.keys):
        for p in [p for p in table if p[: len(path)] == path]:
            del table[p]
    src.keys[path] = Origin("--set", 1, 1, text)
    for sub, o in parsed.values.items():
        src.values[(*path, *sub)] = o
    for sub, o in parsed.keys.items():
        src.keys[(*path, *sub)] = o
