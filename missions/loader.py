"""Finding and loading missions: a file path or the name of a bundled mission.

``load("intercept")`` finds the packaged ``missions/intercept.yaml``; ``load("my.yaml")`` reads a
file. Overrides (``--set KEY=VALUE``) are applied before validation, so they are checked like
the file itself. A mission that does not validate raises :class:`MissionError` with every problem.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ethogram.missions.bundled import bundled, bundled_path
from ethogram.missions.check import check
from ethogram.missions.errors import (
    Diagnostic,
    MissionError,
    MissionNotFound,
    MissionSchemaError,
    Origin,
)
from ethogram.missions.source import Source, apply_override, load_file, load_text
from ethogram.missions.stubs import stub_override
from ethogram.sim.registry import did_you_mean

__all__ = ["Mission", "bundled", "bundled_path", "load", "load_source", "loads", "resolve"]


@dataclass(frozen=True)
class Mission:
    """A validated mission: its model (see :mod:`ethogram.missions.model`), where it came from,
    the overrides applied and any warnings."""

    model: Any
    source: Source
    path: str
    overrides: tuple[str, ...] = ()
    warnings: tuple[Diagnostic, ...] = field(default=())

    @property
    def name(self) -> str:
        return str(self.model.mission)

    def replace(self, overrides: Iterable[str], stubs: Iterable[str] = ()) -> Mission:
        """This mission with more overrides (and stubs) applied (re-read from its text,
        re-validated)."""
        src = load_text(self.source.text, self.source.file)
        return load_source(src, self.path, (*self.overrides, *overrides), stubs)


def resolve(name_or_path: str | Path) -> Path:
    """The file for a path or a bundled mission's name; raises :class:`MissionNotFound`."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    if (
        isinstance(name_or_path, str)
        and "/" not in name_or_path
        and not name_or_path.endswith((".yaml", ".yml"))
    ):
        b = bundled_path(name_or_path)
        if b is not None:
            return b
    names = bundled()
    hint = did_you_mean(str(name_or_path), names) if not p.suffix else ""
    if p.exists():
        msg = f"'{name_or_path}' is not a file"
    else:
        msg = (
            f"no such file, and no bundled mission called '{name_or_path}'{hint} "
            f"(bundled: {', '.join(names)})"
        )
    raise MissionNotFound([Diagnostic(Origin(str(name_or_path), 0, 0), (), msg, code="io")])


def load_source(
    src: Source, path: str, overrides: Iterable[str] = (), stubs: Iterable[str] = ()
) -> Mission:
    """Apply overrides, then stubs (see :mod:`ethogram.missions.stubs`), to a parsed document
    and validate it. The mission's ``overrides`` include the stubs, as the overrides they are."""
    overrides = tuple(overrides)
    problems: list[Diagnostic] = []
    for i, o in enumerate(overrides):
        try:
            apply_override(src, o, seq=i)
        except MissionError as e:
            problems += e.diagnostics
    stubbed = []
    for i, text in enumerate(stubs, start=len(overrides)):
        try:
            o = stub_override(src.data, text, seq=i)
            apply_override(src, o, seq=i, flag="--stub", shown=text)
            stubbed.append(o)
        except MissionError as e:
            problems += e.diagnostics
    overrides = (*overrides, *stubbed)
    if problems:
        raise MissionError(problems)
    model, diags = check(src)
    if model is None:
        raise MissionSchemaError(diags)
    return Mission(model, src, path, overrides, tuple(d for d in diags if d.severity == "warning"))


def load(
    name_or_path: str | Path, overrides: Iterable[str] = (), stubs: Iterable[str] = ()
) -> Mission:
    """Load and validate a mission file or a bundled mission by name."""
    path = resolve(name_or_path)
    return load_source(load_file(path), str(path), overrides, stubs)


def loads(
    text: str, name: str = "<string>", overrides: Iterable[str] = (), stubs: Iterable[str] = ()
) -> Mission:
    """Load and validate a mission from YAML text."""
    return load_source(load_text(text, name), name, overrides, stubs)
