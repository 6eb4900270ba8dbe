"""The guard checks: every guard (a transition's ``if``, a state's ``end``, a reward's ``if``)
parses, and names only triggers the mission defines.

- A syntax error is reported at the character where the guard goes wrong, in the file as
  written (:class:`GuardLocator` maps a column of the parsed string back to the text).
- ``DONE`` is allowed only in a state that runs a sub-FSA.
- Each unknown trigger is reported once per guard, at its first place, with a did-you-mean.
- In an FSA's transition, a debounced trigger under ``not`` is a warning: the negation holds
  for the first ticks of every debounce window, so the FSA flips back and forth.
"""

from __future__ import annotations

import bisect
import re
from typing import Any

from ethogram.missions.check.names import Names, Used, library_hint
from ethogram.missions.check.report import Path_, Report
from ethogram.missions.errors import Origin
from ethogram.missions.guards import DONE, GuardSyntaxError, names, parse_guard
from ethogram.missions.guards import Name as GuardName
from ethogram.missions.source import Source

__all__ = ["GuardLocator", "check_guard"]

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_guard(
    report: Report,
    value: Any,
    path: Path_,
    nm: Names,
    used: Used,
    *,
    done_ok: bool = False,
    transition: bool = False,
) -> None:
    """Parse a guard and check its trigger names (``DONE`` only where a sub-FSA runs); in an
    FSA's ``transition``, warn of a debounced trigger under ``not``."""
    src = report.src
    try:
        guard = parse_guard(value, path)
    except GuardSyntaxError as e:
        report.at(e.path, str(e), code="guard", origin=GuardLocator(src, e.path).origin(e.col))
        return
    locators: dict[Path_, GuardLocator] = {}
    reported: set[Any] = set()  # each problem once per guard, at its first place

    def where(n: GuardName) -> Origin:
        loc = locators.get(n.path)
        if loc is None:
            loc = locators[n.path] = GuardLocator(src, n.path)
        return loc.origin(n.col)

    for n in names(guard):
        if n.name == DONE:
            if not done_ok and DONE not in reported:
                reported.add(DONE)
                report.at(
                    n.path,
                    f"'{DONE}' is true when the state's sub-FSA "
                    "has finished, but this state runs no sub-FSA",
                    code="guard",
                    origin=where(n),
                )
            continue
        used.triggers.add(n.name)
        if n.name not in nm.triggers and "trigger" not in nm.bad and n.name not in reported:
            reported.add(n.name)
            report.unknown(
                n.path,
                "trigger",
                n.name,
                nm.triggers,
                otherwise=library_hint("triggers", n.name),
                origin=where(n),
            )
    if not transition:
        return
    for n in _negated(guard):
        k = _debounce_of(src.data, n.name)
        if k > 1 and ("not", n.name) not in reported:
            reported.add(("not", n.name))
            report.at(
                n.path,
                f"'{n.name}' is debounced ({k} ticks) but used under 'not': the negation "
                f"holds for the first {k - 1} ticks of every debounce window, so the "
                "transition fires while the condition still holds and the FSA flips back "
                "and forth; use a trigger for the opposite condition, with its own "
                "debounce",
                severity="warning",
                code="debounce",
                origin=where(n),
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
    """The ``debounce`` (ticks) of the trigger ``name`` as declared, 1 if none."""
    triggers = data.get("triggers")
    decl = triggers.get(name) if isinstance(triggers, dict) else None
    k = decl.get("debounce") if isinstance(decl, dict) else None
    return k if isinstance(k, int) and not isinstance(k, bool) else 1


def _occurrences(token: str, text: str) -> list[int]:
    """Where ``token`` starts in ``text``: as a whole word if it is a name."""
    if _WORD.fullmatch(token):
        pattern = rf"(?<![A-Za-z0-9_]){re.escape(token)}(?![A-Za-z0-9_])"
    else:
        pattern = re.escape(token)
    return [m.start() for m in re.finditer(pattern, text)]


class GuardLocator:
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
        """Where character ``col`` of the guard string is written."""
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
