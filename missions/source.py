"""Reading mission YAML safely, keeping the position of every key and value.

- **Safe**: only the standard scalar, sequence and mapping tags; a Python tag (or any other tag)
  is an error, so a file can never run code.
- **YAML 1.2 scalars**: only ``true``/``false`` are booleans (never ``on``, ``off``, ``yes``,
  ``no``, ``y``, ``n``: a key ``on:`` stays the string ``"on"``); ``1e3`` is a number.
- **Bounded**: files over :data:`MAX_BYTES`, more than :data:`MAX_NODES` nodes after alias
  expansion (an alias bomb) or nesting deeper than :data:`MAX_DEPTH` fail fast with an error.
  Both limits are checked while the YAML is composed, so a huge list or a deep nesting stops
  early (and never reaches Python's recursion limit); libyaml parses when pyyaml has it, and
  pyyaml's own parser reports any syntax error (its messages are the ones documented).
- **Positions**: :class:`Source` maps each path (``("agents", "mine", "radius")``) to the
  :class:`~ethogram.missions.errors.Origin` of its value and of its key, and each scalar to
  its span in the text (to point inside a value, such as at one name of a guard).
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
from yaml.composer import Composer
from yaml.error import Mark
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader, ReaderError
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

from ethogram.missions.errors import Diagnostic, MissionError, MissionSyntaxError, Origin
from ethogram.sim.errors import UserError

try:  # libyaml's parser: the same events as pyyaml's, ten times faster
    from yaml._yaml import CParser as _CParser
except ImportError:  # pragma: no cover - pyyaml built without libyaml
    _CParser = None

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
MAX_NODES = 50_000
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


class _Limit(UserError):
    def __init__(self, mark: Mark, msg: str) -> None:
        self.mark = mark
        self.msg = msg


def _too_many() -> str:
    return f"the document expands to more than {MAX_NODES} nodes (an alias bomb?)"


def _too_deep() -> str:
    return f"nesting deeper than {MAX_DEPTH} levels (a recursive alias?)"


class _LimitedComposer(Composer):
    """pyyaml's composer with the node and depth limits checked as each node starts.

    It counts the nodes written (the builder counts aliases again at each use) and stops at
    :data:`MAX_DEPTH`, long before its recursion could reach Python's limit.
    """

    def __init__(self) -> None:
        super().__init__()
        self._nodes = 0
        self._depth = -1  # the root is at depth 0

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        if not (index is None and isinstance(parent, MappingNode)):  # a key is not a node
            self._nodes += 1
            if self._nodes > MAX_NODES:
                raise _Limit(self.peek_event().start_mark, _too_many())
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Limit(self.peek_event().start_mark, _too_deep())
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _Loader(Reader, Scanner, Parser, _LimitedComposer, _Resolver):
    """pyyaml's pure-Python loader (its error messages are the ones reported)."""

    def __init__(self, stream: str) -> None:
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        _LimitedComposer.__init__(self)
        _Resolver.__init__(self)


if _CParser is not None:

    class _FastLoader(_LimitedComposer, _CParser, _Resolver):  # type: ignore[misc, valid-type]
        """libyaml's scanner and parser under the same composer and resolver."""

        def __init__(self, stream: str) -> None:
            _CParser.__init__(self, stream)
            _LimitedComposer.__init__(self)
            _Resolver.__init__(self)

else:  # pragma: no cover
    _FastLoader = None  # type: ignore[assignment, misc]


def _compose(text: str) -> tuple[Node | None, int]:
    """The root node of ``text`` and the offset of its marks' indices in ``text`` (1 when a
    byte order mark was left out of libyaml's input).

    libyaml composes when available; on any YAML error the text is read again by pyyaml, so
    syntax errors read the same with or without libyaml."""
    if _FastLoader is not None:
        bom = 1 if text.startswith("\ufeff") else 0
        try:
            fast = _FastLoader(text[bom:])
        except (yaml.YAMLError, UnicodeError, ValueError):
            fast = None
        if fast is not None:
            try:
                return fast.get_single_node(), bom
            except (yaml.YAMLError, UnicodeError, ValueError):
                pass
            finally:
                fast.dispose()
    loader = _Loader(text)
    try:
        return loader.get_single_node(), 0
    finally:
        loader.dispose()


@dataclass
class Source:
    """A parsed mission document with the origin of every value and key."""

    file: str
    data: Any
    values: dict[Path_, Origin] = field(default_factory=dict)
    keys: dict[Path_, Origin] = field(default_factory=dict)
    #: The text as read (before any override), so a session can store and reload its mission.
    text: str = ""
    #: For each scalar written in ``text``: its ``(start, end)`` character indices, quotes
    #: included (values set by ``--set`` have none).
    spans: dict[Path_, tuple[int, int]] = field(default_factory=dict)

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

    def raw(self, path: Path_) -> tuple[str, int] | None:
        """The scalar at ``path`` as written in the text, and its start index; ``None`` when it
        has no span (not a scalar, or set by ``--set``)."""
        span = self.spans.get(tuple(path))
        if span is None:
            return None
        return self.text[span[0] : span[1]], span[0]

    def position(self, path: Path_, index: int) -> Origin:
        """The origin of character ``index`` of the text, inside the scalar at ``path``: counted
        from where the scalar starts, so lines and columns agree with the YAML reader's."""
        o = self.origin(path)
        span = self.spans.get(tuple(path))
        if span is None or o.override is not None or not span[0] <= index <= span[1]:
            return o
        chunk = self.text[span[0] : index]
        last = max(chunk.rfind(c) for c in "\n\r\x85\u2028\u2029")
        if last < 0:
            return Origin(o.file, o.line, o.col + len(chunk), o.override, o.seq)
        lines = len(_BREAK.findall(chunk))
        return Origin(o.file, o.line + lines, len(chunk) - last, o.override, o.seq)

    def get(self, path: Path_, default: Any = None) -> Any:
        d = self.data
        for part in path:
            found, d = child(d, part)
            if not found:
                return default
        return d


_BREAK = re.compile("\r\n|[\n\r\x85\u2028\u2029]")


def child(d: Any, part: str | int) -> tuple[bool, Any]:
    """One step down a document: ``(True, value)`` if ``d`` has ``part``, else ``(False, None)``."""
    if isinstance(d, dict) and isinstance(part, str) and part in d:
        return True, d[part]
    if isinstance(d, list) and isinstance(part, int) and 0 <= part < len(d):
        return True, d[part]
    return False, None


class _Builder:
    def __init__(
        self, file: str, override: str | None = None, col0: int = 0, seq: int = 0, offset: int = 0
    ) -> None:
        self.file = file
        self.override = override
        self.col0 = col0
        self.seq = seq
        self.offset = offset
        self.count = 0
        self.values: dict[Path_, Origin] = {}
        self.keys: dict[Path_, Origin] = {}
        self.spans: dict[Path_, tuple[int, int]] = {}
        self.errors: list[Diagnostic] = []

    def at(self, m: Mark) -> Origin:
        return Origin(self.file, m.line + 1, m.column + 1 + self.col0, self.override, self.seq)

    def origin(self, node: Node) -> Origin:
        return self.at(node.start_mark)

    def fail(self, node: Node, path: Path_, msg: str, code: str = "yaml") -> None:
        self.errors.append(Diagnostic(self.origin(node), path, msg, code=code))

    def build(self, node: Node, path: Path_, depth: int) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise _Limit(node.start_mark, _too_many())
        if depth > MAX_DEPTH:
            raise _Limit(node.start_mark, _too_deep())
        self.values.setdefault(path, self.origin(node))
        if isinstance(node, ScalarNode):
            if path not in self.spans:
                off = self.offset
                self.spans[path] = (node.start_mark.index + off, node.end_mark.index + off)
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


def _line_col(text: str, index: int) -> tuple[int, int]:
    """1-based line and column of character ``index`` of ``text`` (YAML's line breaks)."""
    head = text[:index]
    lines = _BREAK.findall(head)
    last = max(head.rfind(c) for c in "\n\r\x85\u2028\u2029")
    col = index - last if last >= 0 else index + 1 - (1 if head.startswith("\ufeff") else 0)
    return len(lines) + 1, col


def load_text(
    text: str,
    file: str = "<string>",
    *,
    override: str | None = None,
    col0: int = 0,
    seq: int = 0,
) -> Source:
    """Parse YAML text into a :class:`Source`; raises :class:`MissionSyntaxError`.

    ``override``, ``col0`` and ``seq`` place the text inside a ``--set`` flag (see
    :func:`apply_override`)."""

    def error(line: int, col: int, msg: str, code: str = "yaml") -> MissionSyntaxError:
        o = Origin(file, line, col, override, seq)
        return MissionSyntaxError([Diagnostic(o, (), msg, code=code)])

    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise error(1, 1, f"the file is larger than {MAX_BYTES} bytes", "limit")
    b = _Builder(file, override, col0, seq)
    try:
        node, b.offset = _compose(text)
        data: Any = None if node is None else b.build(node, (), 0)
    except _Limit as e:
        raise MissionSyntaxError([Diagnostic(b.at(e.mark), (), e.msg, code="limit")]) from None
    except RecursionError:  # a safety net: the composer's depth limit comes first
        raise error(1, 1 + col0, _too_deep(), "limit") from None
    except ReaderError as e:  # a character YAML does not allow (a control character...)
        line, col = _line_col(text, e.position)
        what = (
            f"unacceptable character #x{e.character:04x}: {e.reason}"
            if isinstance(e.character, int)
            else f"'{e.encoding}' codec can't decode byte #x{e.character[0]:02x}: {e.reason}"
        )
        raise error(line, col + col0, f"YAML syntax: {what}") from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        what = e.problem or str(e)
        if e.context and e.problem:
            what = f"{e.context}, {e.problem}"
        raise error(line, col + col0, f"YAML syntax: {what}") from None
    except yaml.YAMLError as e:
        raise error(1, 1, f"YAML: {e}") from None
    if b.errors:
        raise MissionSyntaxError(b.errors)
    return Source(file, data, b.values, b.keys, text, b.spans)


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


def _split_path(key: str) -> tuple[list[str | int], list[int]] | None:
    """The parts of a dotted path and where each ends in ``key`` (to echo it as written)."""
    parts: list[str | int] = []
    ends: list[int] = []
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
        ends.append(pos)
    if pos != len(key) or not parts:
        return None
    return parts, ends


def apply_override(
    src: Source, text: str, seq: int = 0, *, flag: str = "--set", shown: str | None = None
) -> None:
    """Set the value at a dotted path from ``KEY=VALUE`` (the ``--set`` flag; ``flag`` and
    ``shown`` name another flag that was translated into this one, for the messages).

    Missing mappings along the path are created; list items are addressed by index
    (``agents.mine.start.0`` or ``...start[0]``). The value is YAML, read with the file's rules.
    ``seq`` is the flag's place on the command line (its diagnostics sort by it).
    Raises :class:`MissionError` pointing at the flag when the text does not fit.
    """
    shown = text if shown is None else shown
    origin = Origin(flag, 1, 1, shown, seq)

    def fail(msg: str, col: int = 1) -> MissionError:
        o = Origin(flag, 1, col, shown, seq)
        return MissionError([Diagnostic(o, (), msg, code="override")])

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise fail("expected KEY=VALUE, e.g. world.obstacles.field.coverage=0.15")
    split = _split_path(key)
    if split is None:
        raise fail(f"'{key}' is not a dotted path such as world.dt or agents.mine.start.0")
    parts, ends = split
    parsed = load_text(value, flag, override=shown, col0=len(key) + 1, seq=seq)
    node: Any = src.data
    if not isinstance(node, dict):
        raise fail("the mission is not a mapping, so nothing can be set in it")
    path: Path_ = ()
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = key[: ends[i]]  # as written: agents.mine.start[0] stays so
        above = key[: ends[i - 1]] if i else ""
        if isinstance(node, dict):
            if not isinstance(part, str):
                part = str(part)
            if last:
                node[part] = parsed.data
            else:
                if part not in node or node[part] is None:
                    node[part] = {}
                    src.values[(*path, part)] = origin
                node = node[part]
        elif isinstance(node, list):
            if not isinstance(part, int):
                raise fail(
                    f"'{here}': the value at '{above}' is a list; address its items by index"
                )
            if not 0 <= part < len(node):
                n = len(node)
                raise fail(
                    f"'{here}': index {part} is out of range "
                    f"(the list has {n} item{'' if n == 1 else 's'})"
                )
            if last:
                node[part] = parsed.data
            else:
                node = node[part]
        else:
            raise fail(f"'{here}': the value at '{above}' is {_kind(node)}, not a mapping")
        path = (*path, part)
    # Forget the file's positions below the path, then record the flag's.
    for table in (src.values, src.keys, src.spans):
        for p in [p for p in table if p[: len(path)] == path]:
            del table[p]
    src.keys[path] = origin
    for sub, o in parsed.values.items():
        src.values[(*path, *sub)] = o
    for sub, o in parsed.keys.items():
        src.keys[(*path, *sub)] = o
