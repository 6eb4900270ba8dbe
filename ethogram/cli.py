"""The ``ethogram`` command: a thin layer over :mod:`ethogram.api`.

Exit codes: 0 success; 2 bad input (a mission that does not validate, a bad flag, an override
that does not fit); 1 an internal fault (one line; ``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import errno
import functools
import gc
import json
import os
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ethogram import __version__
from ethogram.errors import BadInput, EthogramError
from ethogram.executors import EXECUTORS

__all__ = ["main"]

EXIT_OK, EXIT_FAULT, EXIT_USAGE = 0, 1, 2


class UsageError(BadInput):
    """A bad flag value caught after parsing (exit code 2)."""


def _whole(text: str, lo: int, hi: int, what: str = "a number") -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number, found '{_one_line(text[:40])}'"
        ) from None
    if v < lo:
        raise argparse.ArgumentTypeError(f"expected {what} >= {lo}, found {v}")
    if v > hi:
        raise argparse.ArgumentTypeError(f"expected {what} <= {hi:,}, found {text[:40]}")
    return v


def _positive_int(text: str) -> int:
    return _whole(text, 1, 10**9)


def _ticks(text: str) -> int:
    from ethogram.sim.params import MAX_TICKS

    return _whole(text, 1, MAX_TICKS)


def _scenarios_count(text: str) -> int:
    from ethogram.missions.model import MAX_SCENARIOS

    return _whole(text, 1, MAX_SCENARIOS)


def _port(text: str) -> int:
    return _whole(text, 1, 65535, "a port")


def _seed(text: str) -> int:
    from ethogram.missions.model import MAX_SEED

    return _whole(text, 0, MAX_SEED, "a seed")


def _size(text: str) -> tuple[int, int]:
    w, x, h = text.partition("x")
    if not (x and w.isdigit() and h.isdigit() and int(w) >= 200 and int(h) >= 200):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 1600x900, found '{text}'")
    return int(w), int(h)


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found '{text}'") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, found {v}")
    return v


def _override(text: str) -> str:
    if "=" not in text or text.startswith("="):
        raise argparse.ArgumentTypeError(
            f"expected KEY=VALUE (e.g. world.obstacles.field.coverage=0.15), found '{text}'"
        )
    return text


def _one_line(text: str) -> str:
    """A message about a flag as one line (a value may hold a newline)."""
    from ethogram.missions.errors import one_line

    return one_line(text)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {_one_line(message)}\n")


def _scenarios(text: str) -> str:
    """A ``--record-scenarios`` value, checked (kept as text: a checkpoint stores it)."""
    from ethogram.recording import ScenarioSelection

    try:
        ScenarioSelection.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def _add_set(
    p: argparse.ArgumentParser, help: str = "override a value by its dotted path (repeatable)"
) -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        type=_override,
        metavar="KEY=VALUE",
        help=help,
    )
    p.add_argument(
        "--stub",
        dest="stubs",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="replace a trigger (true, false, or a script TICK:VALUE,... such as "
        "0:false,120:true) or an assemblage (a library assemblage such as Stop) by name, "
        "to test a mission's logic (repeatable)",
    )


def _add_record_args(p: argparse.ArgumentParser, learning: bool = False) -> None:
    where = "learning.rrd in the output folder" if learning else "run.rrd in a new runs/ folder"
    g = p.add_argument_group("recording (rerun)")
    g.add_argument(
        "--record",
        default=None,
        metavar="PATH",
        help=f"write the recording here (default: {where})",
    )
    g.add_argument("--no-record", action="store_true", help="do not record")
    g.add_argument("--view", action="store_true", help="stream live to a rerun viewer window")
    g.add_argument(
        "--serve",
        action="store_true",
        help="serve the web viewer and a gRPC endpoint on localhost; print the URL",
    )
    _add_serving(g)
    if learning:
        g.add_argument(
            "--record-scenarios",
            type=_scenarios,
            default=None,  # first,last; a string default would import the recording module
            metavar="WHICH",
            help="scenarios replayed in full: first, last, every:N, all, none "
            "(comma-separated; default first,last, or the resumed session's)",
        )


def _add_serving(g: Any) -> None:
    """--port and --bind: where --serve (and --view) listen."""
    g.add_argument(
        "--port",
        type=_port,
        default=9876,
        help="gRPC port for --serve and --view (the web viewer uses PORT+1; default 9876)",
    )
    g.add_argument(
        "--bind",
        default="127.0.0.1",
        metavar="ADDR",
        help="the address --serve listens on (default 127.0.0.1: this machine only; 0.0.0.0 "
        "for every interface)",
    )


@functools.cache
def _bundled_names() -> str:
    """The bundled missions' names, from the package's files (without loading the loader)."""
    from ethogram.missions.bundled import bundled

    return ", ".join(bundled())


def _add_mission(p: argparse.ArgumentParser, optional: str | None = None, **kw: Any) -> None:
    """The FILE_OR_NAME positional: a mission file, or a bundled mission's name."""
    what = f"a mission file (.yaml) or a bundled mission's name ({_bundled_names()})"
    if optional is not None:
        kw.update(nargs="?", default=None)
        what += f"; {optional}"
    p.add_argument(kw.pop("dest", "mission"), metavar="FILE_OR_NAME", help=what, **kw)


def _common(after_command: bool) -> argparse.ArgumentParser:
    """The options that may come before or after the command. A subcommand's parser sets every
    option it knows in the namespace, so after the command they default to nothing (SUPPRESS:
    ``--debug`` before the command stays on) and ``--plugin`` goes to ``plugins_after``, which
    main() appends to the ones given before."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS if after_command else False,
        help="show tracebacks of internal errors",
    )
    common.add_argument(
        "--plugin",
        dest="plugins_after" if after_command else "plugins",
        action="append",
        default=argparse.SUPPRESS if after_command else [],
        metavar="MODULE",
        help="import MODULE first: a plugin that adds motor schemas, triggers or assemblages "
        "(repeatable; installed plugins load by themselves)",
    )
    return common


def _parser() -> argparse.ArgumentParser:
    common = _common(after_command=True)  # the subcommands'
    p = _Parser(
        prog="ethogram",
        description="Behaviour-based robot missions: validate, run and draw YAML missions of "
        "motor-schema assemblages and perceptual triggers.",
        epilog="A mission (FILE_OR_NAME) is a file path or the name of a bundled mission "
        f"({_bundled_names()}). Run 'ethogram COMMAND --help' for a command's options. "
        "Without a command, ethogram prints this help and exits with 2 (a usage error, as for "
        "a missing argument).",
        parents=[_common(after_command=False)],
    )
    p.add_argument("--version", action="version", version=f"ethogram {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    v = sub.add_parser(
        "validate",
        parents=[common],
        help="check mission files",
        description="Check mission files; print every problem as "
        "file:line:col: error: path: message.",
    )
    _add_mission(v, dest="missions", nargs="+")
    _add_set(v)
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser(
        "run",
        parents=[common],
        help="run a mission's FSAs as drawn",
        description="Run every agent's FSA as drawn and summarise the run.",
    )
    _add_mission(r)
    r.add_argument(
        "--seed", type=_seed, default=None, help="the run's seed (default: the mission's seed)"
    )
    r.add_argument(
        "--ticks",
        type=_ticks,
        default=None,
        help="tick limit (default: the mission's ticks)",
    )
    _add_set(r)
    r.add_argument("--json", action="store_true", help="print one JSON object instead")
    _add_record_args(r)
    r.set_defaults(func=cmd_run)

    lp = sub.add_parser(
        "learn",
        parents=[common],
        help="learn transitions with a Q-table",
        description="Learn which assemblage the mission's learning agent runs for each trigger "
        "vector, from the reward in its learn: block (Martinson, Stoytchev and Arkin 2002). "
        "With no mission, learns the bundled intercept.",
    )
    _add_mission(lp, optional="without one, the bundled intercept")
    lp.add_argument(
        "--seed", type=_seed, default=None, help="the session's seed (default: the mission's seed)"
    )
    lp.add_argument(
        "--scenarios",
        type=_scenarios_count,
        default=None,
        help="scenarios (default: the learn block's, 200 for intercept)",
    )
    lp.add_argument(
        "--ticks",
        type=_ticks,
        default=None,
        help="tick limit per scenario (default: the learn block's)",
    )
    _add_set(lp)
    lp.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder (default: a new folder under runs/)",
    )
    lp.add_argument(
        "--resume", default=None, metavar="DIR", help="continue the session checkpointed in DIR"
    )
    lp.add_argument(
        "--evaluate",
        type=_count,
        default=None,
        metavar="N",
        help="after learning, run the greedy policy on N fresh scenarios (default: the learn "
        "block's evaluate, 20; 0: none)",
    )
    lp.add_argument(
        "--learner",
        dest="learners",
        action="append",
        default=None,
        metavar="NAME",
        help="learn only this learner (repeatable; default: every learner of the mission); the "
        "others choose greedily by their initial tables and do not learn",
    )
    lp.add_argument("--json", action="store_true", help="print one JSON object instead")
    _add_record_args(lp, learning=True)
    lp.set_defaults(func=cmd_learn)

    vw = sub.add_parser(
        "view",
        parents=[common],
        help="open a recording in the rerun viewer",
        description="Open a recording (.rrd) in the rerun viewer: a window, or with --serve "
        "the web viewer on localhost for machines without a display, or save a screenshot.",
    )
    vw.add_argument(
        "recording",
        metavar="PATH",
        help="a recording (.rrd), or a run's, learning session's or experiment's folder "
        "holding one (run.rrd, learning.rrd, experiment.rrd)",
    )
    vw.add_argument(
        "--serve",
        action="store_true",
        help="serve the web viewer instead of opening a window; print its URL; Ctrl-C stops it",
    )
    _add_serving(vw)
    vw.add_argument(
        "--screenshot",
        default=None,
        metavar="PNG",
        help="save a screenshot of the viewer and quit (a viewer of its own on a free port; "
        "headless under xvfb-run where there is no display)",
    )
    vw.add_argument(
        "--size",
        type=_size,
        default=(1600, 900),
        metavar="WxH",
        help="the viewer's window size for --screenshot, in points (default 1600x900)",
    )
    vw.set_defaults(func=cmd_view)

    ex = sub.add_parser(
        "experiment",
        parents=[common],
        help="learning sessions over a grid of parameters",
        description="Run one learning session per grid cell and trial, on a process pool "
        "(default), serially or on Ray; write results.csv, summary.csv and figures. "
        "'ethogram experiment paper' runs the paper's obstacle-density study.",
        epilog="Example: ethogram experiment intercept "
        "--grid world.obstacles.field.coverage=0,0.1,0.2 --trials 4",
    )
    _add_mission(ex, optional="it needs a learn: block; or 'paper' for the paper's study")
    ex.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="an axis: a dotted key of the mission and its values (repeatable; cells are "
        "every combination)",
    )
    ex.add_argument(
        "--trials", type=_positive_int, default=None, help="sessions per cell (default 8)"
    )
    ex.add_argument(
        "--seed",
        type=_seed,
        default=None,
        help="the experiment's seed; each session's is derived from it, the cell and the "
        "trial (default: the mission's seed)",
    )
    ex.add_argument(
        "--scenarios",
        type=_scenarios_count,
        default=None,
        help="scenarios per session (default: the learn block's)",
    )
    ex.add_argument("--ticks", type=_ticks, default=None, help="tick limit per scenario")
    _add_set(ex, "override a value for every cell (repeatable)")
    ex.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="process",
        help="where sessions run (default: process, a local process pool)",
    )
    ex.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="parallel sessions (default: the CPU count; for ray, the local instance's CPUs)",
    )
    ex.add_argument(
        "--address",
        default=None,
        help="with --executor ray: the cluster to join (default: start a local Ray)",
    )
    ex.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default: a new one under runs/)"
    )
    ex.add_argument(
        "--resume",
        action="store_true",
        help="continue the experiment in --out DIR: run only the sessions not in its results.csv",
    )
    rec = ex.add_mutually_exclusive_group()
    rec.add_argument(
        "--record",
        dest="record",
        action="store_const",
        const=True,
        default=None,
        help="write experiment.rrd, the study's curves for the rerun viewer (the default; "
        "a resume keeps the choice of the experiment it resumes)",
    )
    rec.add_argument(
        "--no-record",
        dest="record",
        action="store_const",
        const=False,
        help="do not write experiment.rrd",
    )
    ex.add_argument("--json", action="store_true", help="print one JSON object instead")
    ex.set_defaults(func=cmd_experiment)

    sc = sub.add_parser(
        "schema",
        parents=[common],
        help="print the JSON Schema of mission files",
        description="Print the JSON Schema (draft 2020-12) of mission files, generated from the "
        "model the loader validates with. Save it and point editors at it with a first line "
        "'# yaml-language-server: $schema=mission.schema.json' (the bundled missions do).",
    )
    sc.add_argument("--out", default=None, metavar="FILE", help="write it to FILE instead")
    sc.set_defaults(func=cmd_schema)

    rf = sub.add_parser(
        "reference",
        parents=[common],
        help="print the library: every trigger, motor schema and assemblage",
        description="Print every trigger, motor schema and assemblage known now (plugins' "
        "included, with where they come from) as Markdown: what each computes, its parameters "
        "with types, units and defaults.",
    )
    rf.set_defaults(func=cmd_reference)

    pl = sub.add_parser(
        "plot",
        parents=[common],
        help="redraw the figures of a learning or experiment folder",
        description="Redraw the figures (PNG) of a learning output folder (reward, policy "
        "changes and Q values per scenario) or an experiment folder (also convergence and "
        "successful intercepts against the grid's numeric axis).",
    )
    pl.add_argument("folder", metavar="DIR")
    pl.set_defaults(func=cmd_plot)

    g = sub.add_parser(
        "graph",
        parents=[common],
        help="print the FSAs as diagrams",
        description="Print each FSA as a Mermaid or Graphviz DOT diagram.",
    )
    _add_mission(g)
    g.add_argument(
        "--format",
        choices=["mermaid", "dot"],
        default="mermaid",
        help="mermaid (stateDiagram-v2) or dot (Graphviz); default mermaid",
    )
    g.add_argument("--fsa", default=None, help="only this FSA (default: every FSA)")
    _add_set(g)
    g.set_defaults(func=cmd_graph)
    return p


class _StartUp:
    """The garbage collector while a command process starts.

    Start-up (the parser, the library's classes and parameter models, the mission's validator
    and model) makes some 60,000 objects that live as long as the process and almost no
    garbage, yet the cyclic collector walks them again and again as they are made, and once
    more at exit when the interpreter tears them down. In the command's own process
    (:func:`main` called without ``argv``: the ``ethogram`` script, ``python -m ethogram``) the
    collector is paused from the start until the start-up is :meth:`over`: then what start-up
    made is frozen (``gc.freeze``: kept out of every later collection, so the process neither
    walks it during the run nor frees it at exit: the system takes the memory back at once)
    and the collector runs again as usual for the command's own work. A caller of ``main(argv)``
    (the tests, a program) keeps its collector as it is."""

    paused = False

    @classmethod
    def pause(cls) -> None:
        gc.disable()
        cls.paused = True

    @classmethod
    @contextlib.contextmanager
    def collecting(cls) -> Iterator[None]:
        """The collector on inside the block: a process forked there (a recording's writer,
        which runs as long as the command) keeps the collector as its parent has it."""
        if not cls.paused:
            yield
            return
        gc.enable()
        try:
            yield
        finally:
            gc.disable()

    @classmethod
    def over(cls) -> None:
        if cls.paused:
            cls.paused = False
            gc.freeze()
            gc.enable()


def _loads_first(args: argparse.Namespace) -> bool:
    """Whether the command's first work is to load its mission (:func:`_load` then ends the
    start-up); any other command's start-up ends once the plugins are loaded."""
    if args.func in (cmd_run, cmd_validate, cmd_graph):
        return True
    return args.func is cmd_learn and args.resume is None


def _load(name: str, overrides: Sequence[str], stubs: Sequence[str] = ()):  # type: ignore[no-untyped-def]
    from ethogram.api import load

    try:
        return load(name, overrides, stubs)
    finally:
        _StartUp.over()


def _print_warnings(m: Any) -> None:
    for w in m.warnings:
        print(w, file=sys.stderr)


def _warning_first(start: Callable[[Any], None]) -> Callable[[Any], None]:
    """``start`` for a resumed session or experiment, whose mission only its checkpoint names:
    its warnings first, as a command that loads the mission itself prints them."""

    def started(work: Any) -> None:
        _print_warnings(work.mission)
        start(work)

    return started


def cmd_validate(args: argparse.Namespace) -> int:
    from ethogram.missions.errors import MissionError
    from ethogram.report import mission_summary

    bad = 0
    for name in args.missions:
        try:
            m = _load(name, args.overrides, args.stubs)
        except MissionError as e:
            bad += 1
            print(e, file=sys.stderr)
            n = len(e.errors)
            print(f"{_one_line(name)}: {n} error{'s' if n != 1 else ''}", file=sys.stderr)
            continue
        _print_warnings(m)
        print(f"{_one_line(str(m.path))}: ok, {mission_summary(m)}")
    if bad and len(args.missions) > 1:
        print(f"{bad} of {len(args.missions)} missions have errors", file=sys.stderr)
    return EXIT_USAGE if bad else EXIT_OK


def _recording(args: argparse.Namespace, default: Any = None) -> Any:
    """The recording flags as an :class:`ethogram.api.Recording`, or ``None`` for none:
    ``--record PATH``, else ``default`` (a path or a function of the mission and the seed;
    ``None``: the API's default), ``--no-record`` no file; ``--view`` and ``--serve`` live."""
    if args.no_record and not (args.view or args.serve):
        return None
    from ethogram.api import Recording

    return Recording(
        path=Path(args.record) if args.record else default,
        file=not args.no_record,
        view=args.view,
        serve=args.serve,
        port=args.port,
        bind=args.bind,
        scenarios=getattr(args, "record_scenarios", None),
        on_ready=_announce_sink if args.serve else None,
    )


def _announce(web_url: str | None, grpc_url: str | None, running: str = "") -> None:
    """Say where the viewer is served, as soon as it is."""
    print(
        f"serving the web viewer at {web_url}\n  (native viewer: rerun {grpc_url}){running}; "
        "press Ctrl-C to stop",
        file=sys.stderr,
        flush=True,
    )


def _announce_sink(sink: Any) -> None:
    if sink.web_url is not None:
        _announce(sink.web_url, sink.url, "; it shows the run as it goes")


def _serve_until_interrupted(rec: Any) -> None:
    """Keep serving a recording made with --serve until Ctrl-C."""
    if rec is None or rec.stream is None:
        return
    import time

    try:  # a Ctrl-C as soon as this is printed stops the serving as one later does
        print(
            "the run is over; still serving it; press Ctrl-C to stop", file=sys.stderr, flush=True
        )
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        rec.stream.close()


def _prestart_writer(args: argparse.Namespace) -> None:
    """A recording is coming: let its writer process import rerun while the mission loads. The
    writer is forked now, during start-up, and a child keeps the collector as its parent had it:
    the collector runs while it forks (see _StartUp.collecting)."""
    if not args.no_record or args.view or args.serve:
        from ethogram.streams import prestart

        with _StartUp.collecting():
            prestart()


def _written(rec: Any) -> str | None:
    return str(rec.written) if rec is not None and rec.written is not None else None


def cmd_run(args: argparse.Namespace) -> int:
    from ethogram.api import run
    from ethogram.report import run_summary

    m = _load(args.mission, args.overrides, args.stubs)
    _print_warnings(m)
    rec = _recording(args, lambda m, seed: _new_out(m.name, seed) / "run.rrd")
    result = run(m, seed=args.seed, ticks=args.ticks, record=rec)
    path = _written(rec)
    if args.json:
        d = result.as_dict()
        d["recording"] = path
        print(json.dumps(d))
    else:
        print(run_summary(result, m.model.world.dt))
        if path is not None:
            print(f"\nrecording: {path}  (open it: ethogram view {path})")
    _serve_until_interrupted(rec)
    return EXIT_OK


def _new_out(mission: str, seed: int) -> Path:
    """A new folder under runs/ named after the mission, the time and the seed."""
    import time

    return _new_folder(Path("runs") / f"{mission}-{time.strftime('%Y%m%d-%H%M%S')}-seed{seed}")


def _new_folder(base: Path) -> Path:
    """Create ``base``, or ``base-2``, ``base-3``...: the first that does not exist, made in one
    step that fails if another process made it first (two commands started in the same second
    never share a folder)."""
    import errno

    from ethogram.learner.files import FileError, make_folder

    out, i = base, 1
    while True:
        try:
            return make_folder(out, exist_ok=False)
        except FileError as e:
            if e.errno != errno.EEXIST:
                raise
        i += 1
        out = base.with_name(f"{base.name}-{i}")


#: The flags that give the API's settings, for the API's messages about them.
_FLAGS = {
    "mission": "FILE_OR_NAME",
    "grid": "--grid",
    "overrides": "--set",
    "stubs": "--stub",
    "seed": "--seed",
    "trials": "--trials",
    "scenarios": "--scenarios",
    "ticks": "--ticks",
    "out": "--out",
    "resume": "--resume",
    "learners": "--learner",
}


def _flag(name: str, value: Any = None) -> str:
    """A setting as the command line spells it: ``--seed``, ``--out DIR``, ``--resume``."""
    flag = _FLAGS.get(name, f"--{name}")
    return flag if value is None or value is True else f"{flag} {value}"


def _as_flags(call: Callable[[], Any]) -> Any:
    """``call()``, its refusals of settings worded with the command line's flags."""
    from ethogram.api import FolderTaken, ResumeConflict

    try:
        return call()
    except (ResumeConflict, FolderTaken) as e:
        raise UsageError(e.describe(_flag)) from None


class _Progress:
    """Progress of a learning session on stderr: a bar on a terminal, else a line per tenth.
    :meth:`start` (the session, before its first scenario) sets it up."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.recent: list[bool] = []
        self.changes = 0
        self.bar: Any = None
        self.session: Any = None
        self.total = self.every = 1

    def start(self, session: Any) -> None:
        self.session = session
        self.total = total = session.scenarios
        self.every = max(1, total // 10)
        if self.tty:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(
                TextColumn("learning"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeRemainingColumn(),
                transient=True,
                console=_stderr_console(),
            )
            self.task = self.bar.add_task("learn", total=total, completed=session.ran, info="")
            self.bar.start()

    def __call__(self, row: Any, session: Any) -> None:
        seats = getattr(session, "seats", ())
        if len(seats) > 1:  # rewarded if any seat was; the rest is the first seat's
            row = copy.copy(row)
            row.rewarded = any(s.rows[-1].rewarded for s in seats)
            row.policy_changes = sum(s.rows[-1].policy_changes for s in seats)
        self.recent = ([*self.recent, bool(row.rewarded)])[-20:]
        self.changes += row.policy_changes
        rate = sum(self.recent) / len(self.recent)
        schedules = "".join(f"{k} {v:.3f}  " for k, v in row.schedules.items())
        info = (
            f"reward rate {rate:.2f} (last {len(self.recent)})  {schedules}"
            f"policy changes {self.changes}"
        )
        if self.bar is not None:
            self.bar.update(self.task, completed=row.scenario, info=info)
        elif row.scenario % self.every == 0 or row.scenario == self.total:
            print(
                f"scenario {row.scenario:>{len(str(self.total))}}/{self.total}  {info}",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _stderr_console() -> Any:
    from rich.console import Console

    return Console(stderr=True)


def _plain_width() -> int | None:
    """The width rich's console would print standard output at, where it would print plain
    text (no styles: not a terminal, nothing in the environment that makes it one, a UTF-8
    stream, not Windows); else ``None``. (rich's ``Console.size``: ``COLUMNS``, else the size
    of the first of stdin, stdout, stderr that is a terminal, else 80.)"""
    env = os.environ
    if (
        sys.platform == "win32"
        or "FORCE_COLOR" in env
        or "TTY_COMPATIBLE" in env
        or sys.stdout.isatty()
        or not (getattr(sys.stdout, "encoding", None) or "utf-8").lower().startswith("utf")
    ):
        return None
    columns = env.get("COLUMNS")
    if columns is not None and columns.isdigit():
        return int(columns) or 80
    for fd in (0, 1, 2):
        try:
            return os.get_terminal_size(fd).columns or 80
        except (AttributeError, ValueError, OSError):
            continue
    return 80


def cmd_learn(args: argparse.Namespace) -> int:
    from ethogram import api
    from ethogram.errors import RecordingError  # not from streams: numpy, for --no-record
    from ethogram.learner.files import FileError
    from ethogram.report import learn_summary, policy_table, policy_text

    progress = _Progress()
    rec = _recording(args)
    options: dict[str, Any] = {
        "scenarios": args.scenarios,
        "progress": progress,
        "record": rec if rec is not None else False,
        "record_scenarios": args.record_scenarios,
        "evaluate": args.evaluate,
        "started": _warning_first(progress.start) if args.resume else progress.start,
    }
    if args.resume is not None:  # the API refuses the settings the checkpoint fixes
        given = {
            "mission": args.mission,
            "seed": args.seed,
            "ticks": args.ticks,
            "overrides": args.overrides,
            "stubs": args.stubs,
            "out": args.out,
            "learners": args.learners,
        }

        def learn() -> Any:
            return api.learn(**given, resume=args.resume, **options)

    else:
        m = _load(args.mission or "intercept", args.overrides, args.stubs)
        _print_warnings(m)
        out = Path(args.out) if args.out is not None else None

        def learn() -> Any:
            return api.learn(
                m,
                seed=args.seed,
                ticks=args.ticks,
                out=out or (lambda m, seed: _new_out(m.name, seed)),
                learners=args.learners,
                **options,
            )

    try:
        res = _as_flags(learn)
    except KeyboardInterrupt:
        progress.close()
        if progress.session is None:
            raise
        print(f"ethogram: interrupted after scenario {len(progress.session.rows)}", file=sys.stderr)
        _tell_what_was_kept(progress.session)
        return 130
    except (FileError, RecordingError) as e:
        progress.close()
        if progress.session is None:  # before the session started: nothing ran
            raise
        print(f"ethogram learn: error: {e}", file=sys.stderr)
        _tell_what_was_kept(progress.session, failure=str(e))
        return EXIT_USAGE
    progress.close()
    path = _written(rec)
    if args.json:
        d = res.as_dict()
        d["recording"] = path
        print(json.dumps(d))
        _serve_until_interrupted(rec)
        return EXIT_OK
    width = _plain_width()
    for seat, more in _listed_seats(res.seats or [res]):
        if len(res.seats) > 1:
            print(f"\nlearner {seat.learner}, agent {seat.agent}")
        text = policy_text(seat, width) if width is not None else None
        if text is not None:
            print(text)
        else:
            from rich.console import Console

            Console().print(policy_table(seat))
        print(learn_summary(seat))
        if more:
            print(
                f"\n... and {more} more agent{'s' if more != 1 else ''} of learner "
                f"{seat.learner} (every agent's table and summary: ethogram learn --json)"
            )
    if path is not None:
        print(f"recording: {path}  (open it: ethogram view {path})")
    _serve_until_interrupted(rec)
    return EXIT_OK


def _listed_seats(seats: Sequence[Any]) -> list[tuple[Any, int]]:
    """The seats the learn command prints one by one, each with how many of its learner's
    seats are left out after it: a team of more than ``report.LISTED_AGENTS`` agents (a crowd)
    shows its first few, as a run's summary does."""
    from ethogram.report import listed_agents

    teams: dict[Any, list[Any]] = {}
    for seat in seats:
        teams.setdefault(getattr(seat, "learner", None), []).append(seat)
    out: list[tuple[Any, int]] = []
    for team in teams.values():
        shown = listed_agents(len(team))
        out += [(seat, 0) for seat in team[: shown - 1]]
        out.append((team[shown - 1], len(team) - shown))
    return out


def _tell_what_was_kept(session: Any, failure: str | None = None) -> None:
    """After an interruption or a ``failure``: say what the API kept of the session (a
    checkpoint) and how to go on, or why nothing could be kept."""
    from ethogram.api import keep_what_ran

    out, stopped = session.out, failure is not None
    if out is None:
        return
    unsaved = keep_what_ran(session)  # the API kept it already; this says if it could not
    if unsaved is not None and str(unsaved) != failure:
        print(f"ethogram learn: error: {unsaved}", file=sys.stderr)
    done = session.checkpointed
    if stopped and session.finished:
        print(f"ethogram learn: the session is complete; its results are in {out}", file=sys.stderr)
        return
    if not done:
        print(f"ethogram learn: nothing was saved in {out}", file=sys.stderr)
        return
    fix = "free some space or fix the folder, then " if stopped else ""
    print(
        f"ethogram learn: the checkpoint in {out} holds {done} scenarios; "
        f"{fix}continue with: ethogram learn --resume {out}",
        file=sys.stderr,
    )


class _ExperimentProgress:
    """Progress of an experiment on stderr: a bar on a terminal, else a line per session.
    :meth:`start` (the experiment, before its first session) sets it up."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.bar: Any = None
        self.experiment: Any = None

    def start(self, exp: Any) -> None:
        self.experiment = exp
        already = len(exp.load_rows())
        total = len(exp.cells) * exp.trials - already
        if already:
            print(f"resuming: {already} sessions already done, {total} to run", file=sys.stderr)
        if self.tty and total:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(
                TextColumn("sessions"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                TextColumn("left"),
                TimeRemainingColumn(),
                console=_stderr_console(),
                transient=True,
            )
            self.task = self.bar.add_task("exp", total=total, info="")
            self.bar.start()

    def __call__(self, p: Any) -> None:
        t = p.task
        cell = ", ".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in p.values.items())
        if p.error is not None:
            what = f"FAILED: {p.error}"
        else:
            conv = p.row.converged_at
            what = (
                f"converged at {conv}" if conv is not None else "not converged"
            ) + f", rewarded {p.row.rewarded}/{p.row.scenarios}"
        eta = f", about {p.eta:.0f} s left" if p.eta is not None and p.eta > 0 else ""
        line = (
            f"[{p.done + p.failed:>{len(str(p.total))}}/{p.total}] {cell} trial {t.trial}: "
            f"{what}  ({p.running} running, {p.elapsed:.0f} s{eta})"
        )
        if self.bar is not None:
            if p.error is not None:
                self.bar.console.print(line)
            self.bar.update(
                self.task,
                completed=p.done + p.failed,
                info=f"{p.running} running" + (f", {p.failed} failed" if p.failed else ""),
            )
        else:
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def cmd_experiment(args: argparse.Namespace) -> int:
    from ethogram import api
    from ethogram.experiments import PAPER
    from ethogram.learner.files import FileError
    from ethogram.report import experiment_table

    mission: Any = args.mission
    grid, trials, scenarios, ticks = list(args.grid), args.trials, args.scenarios, args.ticks
    if mission == "paper" and not Path("paper").is_file():
        if grid:
            raise UsageError("'paper' is the paper's study with its own grid; drop --grid")
        mission, grid = str(PAPER["mission"]), list(PAPER["grid"])
        trials = trials or int(PAPER["trials"])
        scenarios = scenarios or int(PAPER["scenarios"])
        ticks = ticks or int(PAPER["ticks"])
    out: Any = Path(args.out) if args.out is not None else None
    if args.resume:  # the API claims the folder, then resumes what it holds (or starts it)
        if out is None:
            raise UsageError("--resume continues the experiment in --out DIR; give --out")
    else:
        if mission is None:
            raise UsageError("give a mission (a file or a bundled name), or 'paper'")
        from ethogram.experiments import parse_grid

        if not parse_grid(grid):
            raise UsageError(
                "give at least one --grid KEY=V1,V2,... (or run 'ethogram experiment paper')"
            )
        name = Path(mission).stem
        mission = _load(mission, args.overrides, args.stubs)
        _print_warnings(mission)
        if out is None:

            def out(m: Any, seed: int) -> Path:
                import time

                stamp = time.strftime("%Y%m%d-%H%M%S")
                return _new_folder(Path("runs") / f"{name}-experiment-{stamp}")

    progress = _ExperimentProgress()

    def experiment() -> Any:
        return api.experiment(
            mission,
            grid,
            trials=trials,
            seed=args.seed,
            scenarios=scenarios,
            ticks=ticks,
            overrides=args.overrides if args.resume else (),
            stubs=args.stubs if args.resume else (),
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            out=out,
            resume=args.resume,
            progress=progress,
            started=_warning_first(progress.start) if args.resume else progress.start,
            outputs=True,
            record=args.record,
        )

    try:
        res = _as_flags(experiment)
    except KeyboardInterrupt:
        progress.close()
        if progress.experiment is None:
            raise
        folder = progress.experiment.out
        print(
            f"ethogram: interrupted; what finished is in {folder}/results.csv; continue with: "
            f"ethogram experiment --out {folder} --resume",
            file=sys.stderr,
        )
        return 130
    except FileError as e:
        progress.close()
        if progress.experiment is None:  # before the first session: nothing ran
            raise
        folder = progress.experiment.out
        print(f"ethogram experiment: error: {e}", file=sys.stderr)
        print(
            f"ethogram experiment: what finished is in {folder}/results.csv; free some space "
            f"or fix the folder, then continue with: ethogram experiment --out {folder} --resume",
            file=sys.stderr,
        )
        return EXIT_USAGE
    progress.close()
    exp = progress.experiment
    folder, recording = exp.out, res.recording
    if args.json:
        d = res.as_dict()
        d["figures"] = [str(f) for f in res.figures]
        d["recording"] = str(recording) if recording is not None else None
        print(json.dumps(d))
    else:
        from rich.console import Console

        Console(width=None if sys.stdout.isatty() else 120).print(experiment_table(res))
        print(
            f"{res.mission}: {len(res.rows)} sessions in {len(exp.cells)} cells, "
            f"{res.wall_time:.1f} s ({args.executor}"
            + (f", {args.workers} worker{'s' * (args.workers != 1)}" if args.workers else "")
            + ")"
        )
        print(f"outputs: {folder}/ (results.csv, summary.csv, sessions/, figures/)")
        if recording is not None:
            print(f"recording: {recording}  (open it: ethogram view {recording})")
    for f in res.failures:
        cell = ", ".join(f"{a.key}={f[a.key]}" for a in exp.axes)
        print(
            f"ethogram experiment: session failed: {cell} trial {f['trial']} (seed {f['seed']}): "
            f"{f['error']}",
            file=sys.stderr,
        )
    if res.failures:
        print(
            f"ethogram experiment: {len(res.failures)} session(s) failed (tracebacks in "
            f"{folder}/failures.json); --resume retries them",
            file=sys.stderr,
        )
        return EXIT_FAULT
    return EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    from ethogram.missions.model import json_schema

    text = json.dumps(json_schema(), indent=1) + "\n"
    if args.out is None:
        sys.stdout.write(text)
    else:
        from ethogram.learner.session import atomic_write

        atomic_write(Path(args.out), text)
        print(f"wrote {args.out}")
    return EXIT_OK


def cmd_reference(args: argparse.Namespace) -> int:
    from ethogram.reference import library_reference

    sys.stdout.write(library_reference())
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    from ethogram.figures import plot_folder

    folder = Path(args.folder)
    if not folder.is_dir():
        raise UsageError(f"{folder}: no such folder")
    for f in plot_folder(folder):
        print(f)
    return EXIT_OK


def cmd_view(args: argparse.Namespace) -> int:
    from ethogram.streams import screenshot, serve_file, view

    if args.screenshot is not None:
        png = screenshot(Path(args.recording), Path(args.screenshot), size=args.size)
        print(f"screenshot: {png}")
    elif args.serve:
        serve_file(Path(args.recording), bind=args.bind, port=args.port, announce=_announce)
    else:
        view(Path(args.recording))
    return EXIT_OK


def cmd_graph(args: argparse.Namespace) -> int:
    from ethogram.missions.graph import to_dot, to_mermaid
    from ethogram.sim.registry import did_you_mean

    m = _load(args.mission, args.overrides, args.stubs)
    if args.fsa is not None and args.fsa not in m.model.fsa:
        names = list(m.model.fsa)
        raise UsageError(
            f"--fsa: the mission has no FSA '{args.fsa}'{did_you_mean(args.fsa, names)}"
            f" (FSAs: {', '.join(names)})"
        )
    out = to_mermaid(m.model, args.fsa) if args.format == "mermaid" else to_dot(m.model, args.fsa)
    sys.stdout.write(out)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ethogram`` command; returns the exit code (in the command's own process, see
    :func:`_exit_now`, the process may end here with it)."""
    if argv is None:  # the command's own process (see _StartUp)
        _StartUp.pause()
    try:
        code = _main(argv)
    finally:
        _StartUp.over()
    if argv is None:
        _exit_now(code)
    return code


#: Modules whose presence means a process may still have work for the interpreter's exit:
#: child processes, a recording stream, a cluster connection.
_UNFINISHED = ("multiprocessing", "concurrent.futures", "subprocess", "ethogram.streams", "rerun")


def _exit_now(code: int) -> None:
    """End the command's own process with ``code`` once its work is done, without the
    interpreter's teardown: it frees every module and object one by one (8 ms of a run's CPU,
    13 ms of a learning session's; the system takes the memory back at once). The functions
    registered with :mod:`atexit` run first, as at any exit, and the standard streams are
    flushed. Only where the teardown has nothing else to finish: no thread but this one, no
    child process or recording stream (none of :data:`_UNFINISHED` imported), no profiler or
    tracer (a debugger, coverage, cProfile write their results after the program); anything
    else returns, and the interpreter exits as usual."""
    threading = sys.modules.get("threading")  # not imported: no thread was started with it
    if (
        sys.gettrace() is not None
        or sys.getprofile() is not None
        or any(m in sys.modules for m in _UNFINISHED)
        or (threading is not None and threading.active_count() > 1)
    ):
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except Exception:  # a closed pipe: the interpreter's exit says so, as it always did
        return
    import atexit

    atexit._run_exitfuncs()  # run once: they are not run again if the interpreter exits
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except Exception:
        return
    os._exit(code)


def _main(argv: Sequence[str] | None) -> int:
    parser = _parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    if args.command is None:  # a bare 'ethogram': the help, as a usage error
        parser.print_help()
        return EXIT_USAGE
    args.plugins = [*args.plugins, *getattr(args, "plugins_after", [])]
    if args.command in ("run", "learn"):
        _prestart_writer(args)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        from ethogram.plugins import load_plugins

        load_plugins(args.plugins)
        if not _loads_first(args):
            _StartUp.over()
        return func(args)
    except EthogramError as e:  # the tree: the input (exit 2), or a fault of ethogram's (1)
        if args.debug and e.exit_code == EXIT_FAULT:
            traceback.print_exc()
        for line in e.lines():
            print(line if e.located else f"ethogram {args.command}: error: {line}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("ethogram: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except OSError as e:
        if e.errno not in _WRITE_FAILURES:
            return _fault(args, e)
        # the machine, not ethogram: a full disk, a quota, a read-only file system
        where = f"{e.filename}: " if e.filename else ""
        print(f"ethogram {args.command}: error: {where}{e.strerror}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:  # an internal fault: one line, the traceback on request
        return _fault(args, e)


def _fault(args: argparse.Namespace, e: Exception) -> int:
    if args.debug:
        traceback.print_exc()
    else:
        msg = str(e).splitlines()[0] if str(e) else ""
        print(
            f"ethogram: internal error: {type(e).__name__}"
            f"{': ' + msg if msg else ''} (run again with --debug for the traceback)",
            file=sys.stderr,
        )
    return EXIT_FAULT


#: Errors of the machine a command writes on, not of ethogram (exit 2 with the path).
_WRITE_FAILURES = {
    getattr(errno, name)
    for name in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "EACCES", "EPERM")
    if hasattr(errno, name)
}


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
