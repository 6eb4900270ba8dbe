"""Diagnostics and the mission exception hierarchy.

Every problem found in a mission file is a :class:`Diagnostic`, printed as

    file:line:col: error: path: what was expected, what was found

A broken mission never becomes a runnable object: loading collects every diagnostic in one pass
and raises one :class:`MissionError` (or a subclass saying which stage failed) carrying them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "Diagnostic",
    "MissionError",
    "MissionNotFound",
    "MissionSchemaError",
    "MissionSyntaxError",
    "Origin",
    "format_path",
]


@dataclass(frozen=True, slots=True)
class Origin:
    """Where a value came from: a file position (1-based line and column; line 0 for the file as a
    whole) or a ``--set`` flag."""

    file: str
    line: int
    col: int
    override: str | None = None  # the full ``KEY=VALUE`` text when the value came from --set

    def __str__(self) -> str:
        if self.override is not None:
            return f"--set {self.override}"
        if self.line <= 0:  # about the file as a whole (cannot read it, no such mission)
            return self.file
        return f"{self.file}:{self.line}:{self.col}"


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
        return f"{self.origin}: {self.severity}: {where}{self.message}"

    def sort_key(self) -> tuple[int, str, int, int, str]:
        o = self.origin
        return (1 if o.override else 0, o.file, o.line, o.col, self.message)


class MissionError(Exception):
    """A mission that cannot be used; ``diagnostics`` holds every problem found, in file order."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = sorted(diagnostics, key=Diagnostic.sort_key)
        super().__init__(str(self))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity == "error"]

    def __str__(self) -> str:
        return "\n".join(str(d) for d in self.diagnostics)


class MissionNotFound(MissionError):
    """No such file, and no bundled mission of that name."""


class MissionSyntaxError(MissionError):
    """The file is not YAML we accept (syntax, tags, duplicate keys, limits)."""


class MissionSchemaError(MissionError):
    """The YAML is well formed but the mission is not: types, keys, names, the FSA graph."""
