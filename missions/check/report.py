"""The diagnostics one check of a mission finds, and where in the file each one is placed.

Every check says only what is wrong and where, by key path; :class:`Report` finds the position
(``file:line:col``, or the ``--set`` flag that gave the value) in the
:class:`~ethogram.missions.source.Source` and keeps the diagnostics in the order they are found.
"""

from __future__ import annotations

from typing import Literal

from ethogram.missions.errors import Diagnostic, Origin
from ethogram.missions.source import Path_, Source
from ethogram.sim.registry import did_you_mean

__all__ = ["Path_", "Report"]


class Report:
    """The diagnostics found in ``src`` so far, in the order found (``diagnostics``)."""

    __slots__ = ("diagnostics", "src")

    def __init__(self, src: Source) -> None:
        self.src = src
        self.diagnostics: list[Diagnostic] = []

    def at(
        self,
        path: Path_,
        message: str,
        *,
        code: str = "invalid",
        severity: Literal["error", "warning"] = "error",
        origin: Origin | None = None,
    ) -> None:
        """Report ``message`` about the value at ``path``, placed at the value (or at
        ``origin``, where the problem is written elsewhere: a name inside a guard, say)."""
        where = self.src.origin(path) if origin is None else origin
        self.diagnostics.append(Diagnostic(where, path, message, severity, code))

    def at_key(
        self,
        path: Path_,
        message: str,
        *,
        code: str = "invalid",
        severity: Literal["error", "warning"] = "error",
    ) -> None:
        """Report ``message`` about the entry at ``path`` as a whole, placed at its key
        (``WAIT:`` of a state, not the state's first line)."""
        self.at(path, message, code=code, severity=severity, origin=self.src.key_origin(path))

    def unknown(
        self,
        path: Path_,
        kind: str,
        name: str,
        known: list[str],
        *,
        otherwise: str = "",
        code: str = "unknown-name",
        origin: Origin | None = None,
    ) -> None:
        """Report that ``name`` at ``path`` is no ``kind`` (``trigger``, ``agent``...) the
        mission defines: ``unknown trigger 'NEAR'; did you mean 'NEAR_'?`` from the ``known``
        names, or ``otherwise`` when none is close."""
        hint = did_you_mean(name, known) or otherwise
        self.at(path, f"unknown {kind} '{name}'{hint}", code=code, origin=origin)

    def has_errors(self) -> bool:
        """Whether any diagnostic so far is an error (not a warning)."""
        return any(d.severity == "error" for d in self.diagnostics)
