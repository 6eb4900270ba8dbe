"""Named registries for library entries (motor schemas, triggers, assemblages).

It sits in the bottom layer because both ``assemblages`` and ``triggers`` keep one, and neither
may import the other. Gymnasium's registry is the model: entries by name, ``difflib``
suggestions for misspelt names, one exception per failure, and clashes named with both sources.
"""

from __future__ import annotations

import contextlib
import difflib
from collections.abc import Iterable, Iterator
from typing import Generic, TypeVar

from ethogram.sim.errors import UserError

__all__ = [
    "Registry",
    "RegistryClash",
    "UnknownEntry",
    "current_source",
    "did_you_mean",
    "registering_from",
    "suggest",
]

#: Who is registering entries now (a plugin being loaded), innermost last.
_SOURCES: list[str] = []


@contextlib.contextmanager
def registering_from(source: str) -> Iterator[None]:
    """Entries registered inside the block without an explicit source come from ``source``
    (``"plugin 'demo' (ethogram_demo)"``): clash messages and the reference name it."""
    _SOURCES.append(source)
    try:
        yield
    finally:
        _SOURCES.pop()


def current_source() -> str:
    """The source of entries registered now: the plugin being loaded, or ``"ethogram"``."""
    return _SOURCES[-1] if _SOURCES else "ethogram"


T = TypeVar("T")


def suggest(name: str, options: Iterable[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """Close matches for ``name`` among ``options``, best first.

    Matching ignores case (``near`` finds ``Near``); among equally close options the one closer
    in case wins, so with both ``DRIVE`` and ``drive`` defined, ``DRIV`` suggests ``DRIVE``.
    """
    low = name.lower()
    sm = difflib.SequenceMatcher()
    sm.set_seq2(low)
    scored: list[tuple[float, float, str, str]] = []
    for o in dict.fromkeys(options):
        sm.set_seq1(o.lower())
        if sm.real_quick_ratio() >= cutoff and sm.quick_ratio() >= cutoff:
            r = sm.ratio()
            if r >= cutoff:
                exact = difflib.SequenceMatcher(None, o, name).ratio()
                scored.append((r, exact, o.lower(), o))
    scored.sort(reverse=True)
    return [o for *_, o in scored[:n]]


def did_you_mean(name: str, options: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` for the closest option, or ``""``."""
    hits = suggest(name, options, n=1)
    return f"; did you mean '{hits[0]}'?" if hits else ""


class UnknownEntry(UserError, KeyError):
    """A name that no registry entry has."""

    def __init__(self, kind: str, name: str, options: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.options = sorted(options)
        self.suggestions = suggest(name, self.options)
        super().__init__(name)

    def __str__(self) -> str:
        hint = f"; did you mean '{self.suggestions[0]}'?" if self.suggestions else ""
        return f"unknown {self.kind} '{self.name}'{hint}"


class RegistryClash(UserError, ValueError):
    """Two entries with the same name."""


class Registry(Generic[T]):
    """Entries of one kind by name, each with the source that registered it."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}
        self._sources: dict[str, str] = {}

    def register(self, name: str, entry: T, source: str | None = None) -> T:
        """Add ``entry`` as ``name`` (from ``source``, default :func:`current_source`); a second
        entry with the same name is an error naming both."""
        source = source or current_source()
        if name in self._entries:
            raise RegistryClash(
                f"{self.kind} '{name}' from {source} clashes with '{name}' from "
                f"{self._sources[name]}"
            )
        self._entries[name] = entry
        self._sources[name] = source
        return entry

    def unregister(self, name: str) -> None:
        self._entries.pop(name, None)
        self._sources.pop(name, None)

    def get(self, name: str) -> T:
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownEntry(self.kind, name, self._entries) from None

    def source(self, name: str) -> str:
        return self._sources[name]

    def names(self) -> list[str]:
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def items(self) -> list[tuple[str, T]]:
        return list(self._entries.items())
