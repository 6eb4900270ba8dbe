"""Transition guards: trigger names combined with ``not``, ``and`` and ``or``.

A guard is written either as an expression string (``NEAR``, ``not CAN_INTERCEPT``,
``DETECTED and (NEAR or TIMEOUT)``; ``not`` binds tightest, then ``and``, then ``or``) or as a
mapping (``{not: G}``, ``{and: [G, ...]}``, ``{or: [G, ...]}``), and the two forms nest.

The reserved name ``DONE`` is true when the sub-FSA the state runs has reached a final state.
The keywords are lowercase; ``NOT``, ``And`` and the like are errors, never trigger names.

A guard nests at most :data:`MAX_DEPTH` levels (parentheses, ``not`` and mapping levels
together) and names at most :data:`MAX_NAMES` triggers; beyond either it is an error at the
token where the limit is crossed, so no guard can exhaust the parser's or the evaluator's stack.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from ethogram.missions.errors import describe
from ethogram.sim.errors import UserError

__all__ = [
    "DONE",
    "MAX_DEPTH",
    "MAX_NAMES",
    "GuardSyntaxError",
    "Name",
    "Node",
    "Op",
    "names",
    "parse_guard",
    "render",
]

#: The reserved guard name: the state's sub-FSA is in a final state.
DONE = "DONE"
#: Deepest nesting of a guard: parentheses, ``not`` and mapping levels together.
MAX_DEPTH = 32
#: Most trigger names in one guard.
MAX_NAMES = 10_000

_KEYWORDS = {"not", "and", "or"}
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<punct>[()])|(?P<bad>\S))")


@dataclass(frozen=True, slots=True)
class Name:
    """A trigger name; ``path`` and ``col`` say where it is written (col 0-based in a string)."""

    name: str
    path: tuple[str | int, ...]
    col: int = 0


@dataclass(frozen=True, slots=True)
class Op:
    """``not`` (one item), ``and`` or ``or``."""

    op: str
    items: tuple[Node, ...]


Node = Name | Op


class GuardSyntaxError(UserError, ValueError):
    """A guard that does not parse; ``path`` and ``col`` locate the problem."""

    def __init__(self, message: str, path: tuple[str | int, ...], col: int = 0) -> None:
        super().__init__(message)
        self.path = path
        self.col = col


def parse_guard(value: Any, path: tuple[str | int, ...] = ()) -> Node:
    """Parse a guard written as a string or a mapping; raises :class:`GuardSyntaxError`."""
    return _parse(value, path, 0, [0])


def _too_deep(path: tuple[str | int, ...], col: int = 0) -> GuardSyntaxError:
    return GuardSyntaxError(
        f"the guard nests deeper than {MAX_DEPTH} levels (parentheses, 'not' and "
        "not/and/or mappings together); write it flatter",
        path,
        col,
    )


def _too_many(path: tuple[str | int, ...], col: int = 0) -> GuardSyntaxError:
    return GuardSyntaxError(
        f"the guard names more than {MAX_NAMES} triggers; split the transition in several",
        path,
        col,
    )


def _parse(value: Any, path: tuple[str | int, ...], depth: int, count: list[int]) -> Node:
    """``value`` at nesting ``depth``; ``count`` holds the names seen so far in the guard."""
    if depth > MAX_DEPTH:
        raise _too_deep(path)
    if isinstance(value, str):
        return _Parser(value, path, depth, count).parse()
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in _KEYWORDS:
            keys = ", ".join(repr(k) for k in value) or "nothing"
            raise GuardSyntaxError(
                f"expected a guard mapping with exactly one of 'not', 'and', 'or', found {keys}",
                path,
            )
        op, arg = next(iter(value.items()))
        sub = (*path, op)
        if op == "not":
            return Op("not", (_parse(arg, sub, depth + 1, count),))
        if not isinstance(arg, list) or not arg:
            raise GuardSyntaxError(f"'{op}' needs a non-empty list of guards", sub)
        return Op(op, tuple(_parse(g, (*sub, i), depth + 1, count) for i, g in enumerate(arg)))
    raise GuardSyntaxError(
        f"expected a guard (a trigger name or expression, or a not/and/or mapping), "
        f"found {describe(value)}",
        path,
    )


class _Parser:
    """Recursive descent over the tokens; its recursion is bounded by :data:`MAX_DEPTH`."""

    def __init__(
        self, text: str, path: tuple[str | int, ...], depth: int = 0, count: list[int] | None = None
    ) -> None:
        self.text = text
        self.path = path
        self.depth = depth
        self.count = count if count is not None else [0]
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        for m in _TOKEN.finditer(text):
            if m.group("bad") is not None:
                raise GuardSyntaxError(
                    f"unexpected character '{m.group('bad')}' in the guard '{text}' "
                    "(use trigger names, not, and, or and parentheses)",
                    path,
                    m.start("bad"),
                )
            kind = "name" if m.group("name") is not None else "punct"
            start = m.start(kind)
            word = m.group(kind)
            if kind == "name" and word not in _KEYWORDS and word.lower() in _KEYWORDS:
                raise GuardSyntaxError(
                    f"'{word}' is not a trigger; guard keywords are lowercase: "
                    f"did you mean '{word.lower()}'?",
                    path,
                    start,
                )
            self.tokens.append((kind, m.group(kind), start))
            pos = m.end()
        del pos
        self.i = 0

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def fail(self, expected: str) -> GuardSyntaxError:
        tok = self.peek()
        found = f"'{tok[1]}'" if tok else "the end"
        col = tok[2] if tok else len(self.text)
        return GuardSyntaxError(
            f"expected {expected} in the guard '{self.text}', found {found}", self.path, col
        )

    def parse(self) -> Node:
        if not self.tokens:
            raise GuardSyntaxError("the guard is empty", self.path)
        node = self.parse_or()
        if self.peek() is not None:
            raise self.fail("'and', 'or' or the end")
        return node

    def parse_or(self) -> Node:
        items = [self.parse_and()]
        while (t := self.peek()) is not None and t[1] == "or":
            self.i += 1
            items.append(self.parse_and())
        return items[0] if len(items) == 1 else Op("or", tuple(items))

    def parse_and(self) -> Node:
        items = [self.parse_not()]
        while (t := self.peek()) is not None and t[1] == "and":
            self.i += 1
            items.append(self.parse_not())
        return items[0] if len(items) == 1 else Op("and", tuple(items))

    def parse_not(self) -> Node:
        t = self.peek()
        if t is not None and t[1] == "not":
            nots = 0
            while (t := self.peek()) is not None and t[1] == "not":
                if self.depth + nots >= MAX_DEPTH:
                    raise _too_deep(self.path, t[2])
                nots += 1
                self.i += 1
            self.depth += nots
            node = self.parse_atom()
            self.depth -= nots
            for _ in range(nots):
                node = Op("not", (node,))
            return node
        return self.parse_atom()

    def parse_atom(self) -> Node:
        t = self.peek()
        if t is None:
            raise self.fail("a trigger name")
        kind, text, col = t
        if kind == "punct" and text == "(":
            if self.depth >= MAX_DEPTH:
                raise _too_deep(self.path, col)
            self.i += 1
            self.depth += 1
            node = self.parse_or()
            self.depth -= 1
            t = self.peek()
            if t is None or t[1] != ")":
                raise self.fail("')'")
            self.i += 1
            return node
        if kind == "name" and text not in _KEYWORDS:
            self.i += 1
            self.count[0] += 1
            if self.count[0] > MAX_NAMES:
                raise _too_many(self.path, col)
            return Name(text, self.path, col)
        raise self.fail("a trigger name")


def names(node: Node) -> list[Name]:
    """Every trigger name in the guard, in order."""
    if isinstance(node, Name):
        return [node]
    out: list[Name] = []
    for it in node.items:
        out += names(it)
    return out


def render(node: Node) -> str:
    """The guard as an expression string, parenthesised only where needed."""
    return _render(node, 0)


_PREC = {"or": 1, "and": 2, "not": 3}


def _render(node: Node, outer: int) -> str:
    if isinstance(node, Name):
        return node.name
    if node.op != "not" and len(node.items) == 1:  # {and: [G]} is G
        return _render(node.items[0], outer)
    prec = _PREC[node.op]
    if node.op == "not":
        s = "not " + _render(node.items[0], prec)
    else:
        s = f" {node.op} ".join(_render(it, prec) for it in node.items)
    return f"({s})" if prec < outer else s
