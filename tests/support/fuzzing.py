"""Mutation fuzzing of mission files: Hypothesis strategies and the probe that judges a mutant.

A *mutant* is one of the seed missions (every bundled mission, and every complete example
mission in docs/) changed the ways users and tools break files: keys deleted, values retyped,
numbers set to 0, -1, 1e308, 1e-320, nan, inf, 10**400 and other extremes, names swapped for
unknown (or other existing) ones, guards mangled (long chains, deep nesting, token soup), lists
shrunk or grown; plus generated ``--set`` overrides and ``--stub`` flags.

:func:`probe` loads and validates a mutant, runs it for a few ticks and, if it has a ``learn``
block, learns for two short scenarios, and says how that ended (:class:`Outcome`): ``ok``,
``bad_input`` (a :class:`MissionError` whose every line reads ``file:line:col: error: ...``, the
documented bad-input error), or a failure: ``crashed`` (any other exception), ``bad_message``
(a MissionError printed in another shape), ``non_finite`` (the run stopped on a non-finite
value), ``hung`` (over the time bound). The campaign runner (benchmarks/fuzz.py) adds
``native_crash`` for a worker process killed by a signal.

tests/missions/test_fuzz.py runs a quick profile of these strategies in the normal suite.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import math
import os
import re
import signal
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from hypothesis import strategies as st
from hypothesis.configuration import set_hypothesis_home_dir

# Hypothesis keeps a cache in ./.hypothesis: keep it out of the source tree.
if not os.environ.get("HYPOTHESIS_STORAGE_DIRECTORY"):
    set_hypothesis_home_dir(tempfile.mkdtemp(prefix="ethogram-hypothesis-"))

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

Path_ = tuple[str | int, ...]

#: Numbers a mutation puts where a number (or anything) was.
EXTREMES: tuple[Any, ...] = (
    0,
    -1,
    0.0,
    -0.5,
    1e308,
    -1e308,
    1e-320,
    -1e-320,
    math.nan,
    math.inf,
    -math.inf,
    10**400,
    -(10**400),
    2**63,
    2**64 + 1,
    1e6,
    10**6,
    10**9,
    1e12,
    1e-9,
    1e-300,
    3,
    0.5,
)
#: Values of the wrong type.
ODD: tuple[Any, ...] = (
    "far",
    "",
    " ",
    "NEAR and",
    [],
    [1],
    [1, 2, 3],
    [[1, 2], [3, 4]],
    [[0, 0], [0, 0], [0, 0]],
    {},
    {"x": 1},
    {"use": 1},
    True,
    False,
    None,
    "x" * 300,
    "on",
    "1e3",
)
UNKNOWN_NAMES = (
    "NOPE",
    "zz",
    "Nera",
    "tank2",
    "x.y",
    "cans.99",
    "cans.-1",
    "cans.01",
    "not",
    "DONE",
)
#: ``--set`` values, as written on the command line (YAML text).
OVERRIDE_VALUES = (
    "0",
    "-1",
    "1e308",
    "1e-320",
    ".nan",
    ".inf",
    "-.inf",
    "1" + "0" * 400,
    "true",
    "null",
    "[1, 2]",
    "[1e308, 1e308]",
    "[[0, 0], [1e-320, 1e-320], [0, 1e-320]]",
    "{a: 1}",
    "'quoted'",
    "far",
    "line1\nline2",
    "NEAR\nand NEAR",
    "[",
    "a: b: c",
    "NEAR and",
    "!!python/object/apply:os.system [ls]",
    "&a [*a]",
    "*x",
    "x" * 200,
    "",
    "\t",
    "\x00",
    "0.6",
    "1000000",
    "100000",
)
GARBAGE_KEYS = (
    "",
    ".",
    "..",
    "a..b",
    "[0]",
    "agents.[0]",
    "world.size[9]",
    "=",
    "x=y",
    "a.b.c.d.e",
)


# -- the seed corpus ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Seed:
    """A seed mission: its label, its text and its data (as ethogram's YAML reader gives it)."""

    label: str
    text: str
    data: Any


def _doc_blocks() -> Iterator[tuple[str, str]]:
    fence = re.compile(r"```yaml\n(.*?)```", re.S)
    for page in sorted(DOCS.glob("*.md")):
        for i, m in enumerate(fence.finditer(page.read_text(encoding="utf-8"))):
            yield f"docs/{page.name}#{i}", m.group(1)
    for f in sorted(DOCS.glob("*.yaml")):
        yield f"docs/{f.name}", f.read_text(encoding="utf-8")


def seeds() -> list[Seed]:
    """Every bundled mission and every complete example mission in docs/ (those that validate)."""
    from ethogram.missions.errors import MissionError
    from ethogram.missions.loader import bundled, bundled_path, loads

    out = []
    texts = [(f"missions/{n}.yaml", bundled_path(n).read_text()) for n in bundled()]
    texts += list(_doc_blocks())
    for label, text in texts:
        try:
            m = loads(text, label)
        except MissionError:
            continue  # a fragment (a guard, a block), not a whole mission
        out.append(Seed(label, text, m.source.data))
    return out


# -- paths in a document --------------------------------------------------------------------------
def paths(doc: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every path of ``doc`` (its own, then its children's, depth first)."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths(v, (*prefix, i))
    return out


def get(doc: Any, path: Path_) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def put(doc: Any, path: Path_, value: Any) -> Any:
    """``doc`` with the value at ``path`` replaced (the root itself when ``path`` is empty)."""
    if not path:
        return value
    get(doc, path[:-1])[path[-1]] = value
    return doc


def delete(doc: Any, path: Path_) -> Any:
    if not path:
        return None
    parent = get(doc, path[:-1])
    del parent[path[-1]]
    return doc


def names_in(doc: Any) -> list[str]:
    """Names the document defines (agents, triggers, assemblages, FSAs, states, places...)."""
    out: list[str] = []
    if not isinstance(doc, dict):
        return out

    def keys(*path: str) -> list[str]:
        d: Any = doc
        for p in path:
            d = d.get(p) if isinstance(d, dict) else None
        return [k for k in d if isinstance(k, str)] if isinstance(d, dict) else []

    for section in ("agents", "triggers", "assemblages", "fsa"):
        out += keys(section)
    for section in ("places", "roads", "objects"):
        out += keys("world", section)
    for fsa in keys("fsa"):
        out += keys("fsa", fsa, "states")
    return out


def _dotted(path: Path_, brackets: bool) -> str:
    s = ""
    for p in path:
        if isinstance(p, int):
            s += f"[{p}]" if brackets else f".{p}"
        else:
            s += ("." if s else "") + p
    return s


# -- strategies -----------------------------------------------------------------------------------
def guards(names: list[str]) -> st.SearchStrategy[Any]:
    """Guards as users and tools mangle them: long chains, deep nesting, many ``not``, unbalanced
    parentheses, token soup, mapping forms; over ``names`` and unknown ones."""
    return _guards(tuple(names))


@functools.lru_cache(maxsize=64)
def _guards(names: tuple[str, ...]) -> st.SearchStrategy[Any]:
    pool = [*names, "DONE", "NOPE", "NEAR"]
    name = st.sampled_from(pool)
    big = st.one_of(st.integers(0, 20), st.integers(0, 6000))
    tokens = st.sampled_from([*pool, "not", "and", "or", "(", ")", "NOT", "&&", "||", "1X", "!"])

    @st.composite
    def chain(draw: st.DrawFn) -> str:
        op = draw(st.sampled_from([" and ", " or ", " and not ", " "]))
        return op.join([draw(name)] * (draw(big) + 1))

    @st.composite
    def nots(draw: st.DrawFn) -> str:
        return "not " * draw(big) + draw(name)

    @st.composite
    def parens(draw: st.DrawFn) -> str:
        n = draw(big)
        extra = draw(st.sampled_from([0, 0, 1, -1]))
        return "(" * n + draw(name) + ")" * max(0, n + extra)

    @st.composite
    def mapping(draw: st.DrawFn) -> Any:
        g: Any = draw(name)
        for _ in range(draw(st.integers(0, 80))):
            op = draw(st.sampled_from(["not", "and", "or"]))
            g = {op: g} if op == "not" else {op: [g] * draw(st.integers(0, 3))}
        return g

    expr = st.recursive(
        name,
        lambda inner: st.one_of(
            st.builds(lambda a: f"not {a}", inner),
            st.builds(lambda a, b: f"({a} and {b})", inner, inner),
            st.builds(lambda a, b: f"{a} or {b}", inner, inner),
        ),
        max_leaves=30,
    )
    soup = st.lists(tokens, max_size=40).map(" ".join)
    return st.one_of(chain(), nots(), parens(), mapping(), expr, soup)


@st.composite
def overrides(draw: st.DrawFn, doc: Any) -> str:
    """A ``--set KEY=VALUE`` text: an existing path (or a new key below one), or a garbage key."""
    ps = [p for p in paths(doc) if p]
    kind = draw(st.sampled_from(["path", "path", "path", "new", "garbage"]))
    if kind == "garbage" or not ps:
        key = draw(st.sampled_from(GARBAGE_KEYS))
    else:
        p = draw(st.sampled_from(ps))
        if kind == "new":
            p = (*p, draw(st.sampled_from(["extra", "x", 0, 5, "use"])))
        key = _dotted(p, draw(st.booleans()))
    legal = _legal_extremes(doc, p) if kind == "path" and ps else []
    if legal and draw(st.booleans()):
        return f"{key}={draw(st.sampled_from(legal))!r}"
    value = draw(
        st.one_of(
            st.sampled_from(OVERRIDE_VALUES),
            guards(names_in(doc)).filter(lambda g: isinstance(g, str) and len(g) < 20000),
            st.text(max_size=20),
        )
    )
    return f"{key}={value}"


@st.composite
def stubs(draw: st.DrawFn, doc: Any) -> str:
    """A ``--stub NAME=VALUE`` text."""
    pool = [*names_in(doc), "NOPE"]
    value = draw(
        st.sampled_from(
            ["true", "false", "0:false,10:true", "10:true,0:false", "Stop", "Nope", "", "1e400:x"]
        )
    )
    return f"{draw(st.sampled_from(pool))}={value}"


@dataclass(frozen=True)
class Mutant:
    """A mission text with the command-line flags to load it with."""

    seed: str
    text: str
    overrides: tuple[str, ...] = ()
    stubs: tuple[str, ...] = ()
    mutations: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "mutations": list(self.mutations),
            "overrides": list(self.overrides),
            "stubs": list(self.stubs),
            "text": self.text,
        }


def _legal_extremes(doc: Any, path: Path_) -> list[Any]:
    """The extremes the model allows at ``path`` (its bounds, just inside them, and between):
    valid values the physics and the geometry must still honour."""
    from ethogram.missions.check import paths

    try:
        ann = paths.walk(path, doc)[0]
    except Exception:
        return []
    lim = paths.limits(ann) if ann is not None else {}
    if not lim:
        return []
    is_int = paths.unwrap(ann) is int
    out: list[Any] = []
    lo = lim.get("ge", lim.get("gt"))
    hi = lim.get("le", lim.get("lt"))
    if "ge" in lim:
        out.append(lim["ge"])
    if "gt" in lim:
        out.append(lim["gt"] + 1 if is_int else math.nextafter(lim["gt"], math.inf))
    if "le" in lim:
        out.append(lim["le"])
    if "lt" in lim:
        out.append(lim["lt"] - 1 if is_int else math.nextafter(lim["lt"], -math.inf))
    if lo is not None and hi is not None:
        out += [(lo + hi) / 2, lo + (hi - lo) * 1e-3, hi - (hi - lo) * 1e-3]
    if is_int:
        out = [int(v) for v in out]
    return out


OPS = (
    "delete",
    "number",
    "number",
    "retype",
    "rename",
    "rename_key",
    "guard",
    "shrink",
    "grow",
    "scale",
    "legal",
    "legal",
    "legal",
    "body",
)


def _mutate(draw: st.DrawFn, doc: Any) -> tuple[Any, str]:
    ps = paths(doc)
    path = draw(st.sampled_from(ps))
    op = draw(st.sampled_from(OPS))
    names = names_in(doc)
    value = get(doc, path)
    where = _dotted(path, True) or "<root>"
    if op == "guard":
        guard_paths = [p for p in ps if p and p[-1] == "if"]
        if guard_paths and draw(st.integers(0, 3)):
            path = draw(st.sampled_from(guard_paths))
            where = _dotted(path, True)
        g = draw(guards(names))
        return put(doc, path, g), f"guard {where}"
    if op == "delete":
        return delete(doc, path), f"delete {where}"
    if op == "number":
        return put(doc, path, draw(st.sampled_from(EXTREMES))), f"number {where}"
    if op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
        k = draw(st.integers(-12, 12))
        new = value * 10**k if isinstance(value, int) and k >= 0 else value * 10.0**k
        return put(doc, path, new), f"scale {where} 1e{k}"
    if op == "legal":
        numeric = [
            p
            for p in ps
            if isinstance(get(doc, p), (int, float)) and not isinstance(get(doc, p), bool)
        ]
        if numeric:
            path = draw(st.sampled_from(numeric))
            choices = _legal_extremes(doc, path)
            if choices:
                return put(doc, path, draw(st.sampled_from(choices))), f"legal {_dotted(path, 1)}"
    if op == "body" and isinstance(doc, dict):
        return _body(draw, doc)
    if op == "retype":
        return put(doc, path, copy.deepcopy(draw(st.sampled_from(ODD)))), f"retype {where}"
    if op == "rename" and isinstance(value, str):
        pool = list(UNKNOWN_NAMES) + names
        return put(doc, path, draw(st.sampled_from(pool))), f"rename {where}"
    if op == "rename_key" and path and isinstance(path[-1], str):
        parent = get(doc, path[:-1])
        new_key = draw(st.sampled_from([*UNKNOWN_NAMES, *names, "on", "y", "extra"]))
        if new_key not in parent:
            items = [(new_key if k == path[-1] else k, v) for k, v in parent.items()]
            parent.clear()
            parent.update(items)
            return doc, f"rename key {where}"
    if op == "shrink" and isinstance(value, list) and value:
        n = draw(st.integers(0, len(value) - 1))
        return put(doc, path, value[:n]), f"shrink {where} to {n}"
    if op == "grow" and isinstance(value, list) and value:
        k = draw(st.sampled_from([2, 3, 10, 100]))
        return put(doc, path, [copy.deepcopy(v) for v in value] * k), f"grow {where} x{k}"
    return put(doc, path, draw(st.sampled_from(EXTREMES))), f"number {where}"


def _body(draw: st.DrawFn, doc: dict[str, Any]) -> tuple[Any, str]:
    """The same mission on another body: the IR-SIM world, and/or one agent on a differential
    base (sometimes with extreme turn rate or acceleration)."""
    what = draw(st.sampled_from(["irsim", "differential", "both"]))
    done = []
    world = doc.get("world")
    if what != "differential" and isinstance(world, dict):
        world["backend"] = "irsim"
        done.append("world.backend=irsim")
    agents = doc.get("agents")
    if what != "irsim" and isinstance(agents, dict) and agents:
        name = draw(st.sampled_from(sorted(map(str, agents))))
        agent = agents.get(name)
        if isinstance(agent, dict):
            agent["drive"] = "differential"
            done.append(f"agents.{name}.drive=differential")
            for key in ("turn_rate", "acceleration"):
                if draw(st.integers(0, 2)) == 0:
                    agent[key] = draw(st.sampled_from(EXTREMES))
                    done.append(f"agents.{name}.{key}={agent[key]!r}")
    return doc, "body " + (", ".join(done) or "unchanged")


@st.composite
def mutants(draw: st.DrawFn, corpus: list[Seed]) -> Mutant:
    """A seed mission with one to three mutations of the file, or up to two ``--set`` flags, or
    both; sometimes a ``--stub``."""
    seed = draw(st.sampled_from(corpus))
    doc = copy.deepcopy(seed.data)
    done = []
    where = draw(st.sampled_from(["file", "file", "flags", "both"]))
    if where != "flags":
        for _ in range(draw(st.sampled_from([1, 1, 1, 2, 3]))):
            doc, what = _mutate(draw, doc)
            done.append(what)
            if not isinstance(doc, (dict, list)):
                break
    sets: tuple[str, ...] = ()
    if where != "file" and isinstance(doc, dict):
        sets = tuple(draw(st.lists(overrides(doc), min_size=1, max_size=2)))
    stub = tuple(draw(st.lists(stubs(doc), max_size=1))) if draw(st.integers(0, 5)) == 0 else ()
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=120)
    return Mutant(seed.label, text, sets, stub, tuple(done))


# -- judging a mutant -----------------------------------------------------------------------------
#: Ticks of the short run and of each learning scenario.
RUN_TICKS = 60
LEARN_TICKS = 40
LEARN_SCENARIOS = 2

_LINE = re.compile(
    r"^(?:"
    r"\S[^\n]*?:\d+:\d+: (?:error|warning): "  # file:line:col
    r"|--(?:set|stub) [^\n]*: (?:error|warning): "  # a flag
    r"|[^\n:]+: (?:error|warning): "  # a file as a whole
    r")"
)


@dataclass(frozen=True)
class Outcome:
    """How a mutant ended: ``kind``, the ``stage`` (load, run, learn) and a short ``detail``."""

    kind: str
    stage: str = ""
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        return self.kind not in ("ok", "bad_input")


class Hung(Exception):
    """The time bound of one probe ran out."""


@contextlib.contextmanager
def time_bound(seconds: float) -> Iterator[None]:
    """Raise :class:`Hung` in the main thread after ``seconds`` (SIGALRM; it catches hangs in
    Python code, which is where every input-dependent loop is). A timer already set (such as
    pytest-timeout's) is put back afterwards, less the time spent."""

    def fire(signum: int, frame: Any) -> None:
        raise Hung(f"over {seconds:g} s")

    outer, _ = signal.getitimer(signal.ITIMER_REAL)
    t0 = time.monotonic()
    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds if not outer else min(seconds, outer))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(0.001, outer - (time.monotonic() - t0)))


def site(e: BaseException) -> str:
    """``Type: message @ file:line`` of the innermost ethogram frame of an exception."""
    frames = traceback.extract_tb(e.__traceback__)
    ours = [f for f in frames if "/ethogram/" in f.filename or "/wt/" in f.filename]
    f = (ours or frames or [None])[-1]
    where = f" @ {Path(f.filename).name}:{f.lineno} ({f.name})" if f is not None else ""
    msg = str(e).splitlines()[0][:160] if str(e) else ""
    return f"{type(e).__name__}: {msg}{where}"


def message_problems(err: Exception) -> list[str]:
    """Lines of a MissionError's text that are not ``place: error|warning: ...`` diagnostics."""
    text = str(err)
    if not text.strip():
        return ["an empty message"]
    return [line for line in text.split("\n") if not _LINE.match(line)]


def _finite_result(result: Any) -> str | None:
    for name, a in result.agents.items():
        vals = (*a.position, a.distance)
        if not all(math.isfinite(v) for v in vals):
            return f"agent {name}: position {a.position}, distance {a.distance}"
    return None


def probe(m: Mutant, bound: float = 60.0) -> Outcome:
    """Load, validate, run and (with a learn block) learn ``m``; how it ended (see the module
    docstring). ``bound`` (s) is the time bound of the whole probe."""
    from ethogram.learner.session import Session
    from ethogram.missions.errors import MissionError
    from ethogram.missions.loader import loads
    from ethogram.missions.runtime import Runtime
    from ethogram.sim.world import SimulationDiverged

    t0 = time.perf_counter()
    stage = "load"

    def done(kind: str, detail: str = "") -> Outcome:
        return Outcome(kind, stage, detail, time.perf_counter() - t0)

    try:
        with time_bound(bound):
            try:
                mission = loads(m.text, "mutant.yaml", m.overrides, m.stubs)
            except MissionError as e:
                bad = message_problems(e)
                if bad or not e.errors:
                    return done("bad_message", repr(bad[:2]) if bad else "no errors")
                return done("bad_input", str(e.errors[0])[:200])
            for w in mission.warnings:
                if not _LINE.match(str(w)) or "\n" in str(w):
                    return done("bad_message", repr(str(w))[:200])
            stage = "run"
            try:
                rt = Runtime(mission)
                result = rt.run(ticks=min(RUN_TICKS, mission.model.ticks))
            except MissionError as e:
                return done("bad_input" if not message_problems(e) else "bad_message", str(e)[:200])
            bad_value = _finite_result(result)
            if bad_value:
                return done("non_finite", bad_value)
            if mission.model.learn is not None:
                stage = "learn"
                try:
                    s = Session(
                        mission,
                        scenarios=LEARN_SCENARIOS,
                        ticks=min(LEARN_TICKS, mission.model.learn.ticks),
                        evaluate=min(LEARN_SCENARIOS, mission.model.learn.evaluate),
                    )
                    s.run()
                except MissionError as e:  # a world of another seed that cannot be built
                    kind = "bad_input" if not message_problems(e) else "bad_message"
                    return done(kind, str(e)[:200])
            return done("ok")
    except Hung as e:
        return done("hung", str(e))
    except SimulationDiverged as e:
        return done("non_finite", str(e)[:200])
    except RecursionError as e:
        return done("crashed", site(e))
    except Exception as e:
        return done("crashed", site(e))
