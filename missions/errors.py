"""Diagnostics and the mission exception hierarchy.

Every problem found in a mission file is a :class:`Diagnostic`, printed as

    file:line:col: error: path: what was expected, what was found

A broken mission never becomes a runnable object: loading collects every diagnostic in one pass
and raises one :class:`MissionError` (or a subclass saying which stage failed) carrying them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from ethogram.sim.errors import UserError, one_line

__all__ = [
    "Diagnostic",
    "MissionError",
    "MissionNotFound",
    "MissionSchemaError",
    "MissionSyntaxError",
    "Origin",
    "describe",
    "format_path",
    "one_line",
]


@dataclass(frozen=True, slots=True)
class Origin:
    """Where a value came from: a file position (1-based line and column; line 0 for the file as a
    whole) or a ``--set`` flag."""

    file: str  # the file, or the flag (``--set``, ``--stub``) a value came from
    line: int
    col: int
    override: str | None = None  # the flag's full text (``KEY=VALUE``) when a flag gave the value
    #: Which flag, counting from 0 in command-line order (diagnostics sort by it).
    seq: int = 0

    def __str__(self) -> str:
        if self.override is not None:
            return f"{self.file} {one_line(self.override, 160)}"
        file = one_line(self.file)  # a file name may hold a line break
        if self.line <= 0:  # about the file as a whole (cannot read it, no such mission)
            return file
        return f"{file}:{self.line}:{self.col}"


def describe(v: Any) -> str:
    """A short description of a found value for messages: ``'far' (a string)``, ``-1``, ``true``,
    ``null`` (YAML's spelling, never Python's)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f"'{v}' (a string)" if len(v) <= 40 else f"'{v[:37]}...' (a string)"
    if isinstance(v, int):
        digits = str(abs(v))
        if len(digits) > 20:  # 10**400: its order of magnitude, not 401 digits
            sign = "-" if v < 0 else ""
            return f"{sign}{digits[0]}.{digits[1:4]}e+{len(digits) - 1}"
        return repr(v)
    if isinstance(v, float):
        return repr(v) if v == v else "nan"
    if isinstance(v, list):
        return f"a list of {len(v)}" if len(v) > 4 else f"{_short(v)} (a list of {len(v)})"
    if isinstance(v, dict):
        return "a mapping" if v else "an empty mapping"
    return type(v).__name__


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def format_path(path: tuple[str | int, ...]) -> str:
    """``("fsa", "hunt", "states", "WAIT", "go", 0, "if")`` as ``fsa.hunt.states.WAIT.go[0].if``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + part
    return out


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One problem (or warning) in a mission file."""

    origin: Origin
    path: tuple[str | int, ...]
    message: str
    severity: Literal["error", "warning"] = "error"
    code: str = "invalid"

    def __str__(self) -> str:
        where = f"{format_path(self.path)}: " if self.path else ""
        return f"{self.origin}: {self.severity}: {one_line(where + self.message)}"

    def sort_key(self) -> tuple[int, int, str, int, int, str]:
        """File diagnostics in file order, then those of ``--set`` flags in command-line order."""
        o = self.origin
        return (1 if o.override else 0, o.seq, o.file, o.line, o.col, self.message)


class MissionError(UserError):
    """A mission that cannot be used; ``diagnostics`` holds every problem found, in file order,
    each ``file:line:col: error: path: message`` (exit code 2)."""

    located: ClassVar[bool] = True

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = sorted(diagnostics, key=Diagnostic.sort_key)
        super().__init__(str(self))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity == "error"]

    def __str__(self) -> str:
        return "\n".join(str(d) for d in self.diagnostics)

    def lines(self) -> list[str]:
        """Every diagnostic, one a line (each names its own place)."""
        return [str(d) for d in self.diagnostics]


class MissionNotFound(MissionError):
    """No such file, and no bundled mission of that name."""


class MissionSyntaxError(MissionError):
    """The file is not YAML we accept (syntax, tags, duplicate keys, limits)."""


class MissionSchemaError(MissionError):
    """The YAML is well formed but the mission is not: types, keys, names, the FSA graph."""
