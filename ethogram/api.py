"""The public Python API: everything the command line does, as calls that return results.

The ``ethogram`` command calls these functions (its run, learn and experiment commands are
argument parsing and printing around them), so a call behaves as the command does: the same
checks, the same refusals with the same errors, the same files.

>>> import ethogram
>>> mission = ethogram.load("intercept", overrides=["world.obstacles.field.coverage=0"])
>>> result = ethogram.run(mission, seed=1)
>>> result.outcome, result.agents["tank"].alive
('ended', False)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ethogram.errors import BadInput
from ethogram.missions.loader import Mission
from ethogram.missions.loader import load as _load
from ethogram.missions.runtime import NeedsLearner, RunResult, Runtime

if TYPE_CHECKING:
    from ethogram.experiments import Experiment, ExperimentProgress, ExperimentResult
    from ethogram.learner.files import FileError
    from ethogram.learner.session import LearnResult, ScenarioRow, Session

__all__ = [
    "FolderTaken",
    "Recording",
    "ResumeConflict",
    "experiment",
    "keep_what_ran",
    "keywords",
    "learn",
    "load",
    "resume",
    "run",
]

Progress = Callable[["ScenarioRow", "Session"], None]
#: A folder given as a function of the loaded mission and the seed, called once the mission is
#: loaded and checked (so a mission that does not load leaves no folder behind).
FolderMaker = Callable[[Mission, int], str | Path]
Folder = str | Path | FolderMaker | None


#: How a message names a setting: ``spell(name, value)``, ``value`` ``None`` for the name alone.
#: The API writes keywords (``out=runs/x``, ``resume=True``); the command line its flags.
Spelling = Callable[[str, Any], str]


def keywords(name: str, value: Any = None) -> str:
    """A setting as a call spells it: ``seed``, ``out=runs/x``, ``resume=True``."""
    return name if value is None else f"{name}={value}"


class ResumeConflict(BadInput):
    """A resume given settings of its own: a session or an experiment continues with the
    settings it was started with, so settings given with ``resume`` (other than those that
    extend it) are refused, before anything runs (exit code 2). ``settings`` names them as
    the call spells them (``seed``, ``grid``): for a session every one given, for an
    experiment those that differ from the stored ones."""

    def __init__(self, kind: str, folder: Path, settings: Sequence[str]) -> None:
        self.kind = kind  # "session" or "experiment"
        self.folder = folder
        self.settings = list(settings)
        super().__init__(self.describe(keywords))

    def describe(self, spell: Spelling) -> str:
        """The message, each setting named by ``spell`` (the command line names its flags)."""
        names = ", ".join(spell(s, None) for s in self.settings)
        if self.kind == "session":
            return (
                f"{spell('resume', None)} takes the mission and its options from the "
                f"checkpoint; drop {names}"
            )
        return (
            f"{spell('resume', None)}: the experiment in {self.folder} was started with other "
            f"settings ({names}); give only {spell('out', self.folder)} "
            f"{spell('resume', True)} to continue it as it was"
        )


class FolderTaken(BadInput):
    """An output folder that already holds a session or an experiment, given to start a new
    one: resume it, or choose another folder (exit code 2; nothing in it is touched)."""

    def __init__(self, kind: str, folder: Path) -> None:
        self.kind = kind  # "session" or "experiment"
        self.folder = folder
        super().__init__(self.describe(keywords))

    def describe(self, spell: Spelling) -> str:
        """The message, ``out`` and ``resume`` named by ``spell``."""
        if self.kind == "session":
            return (
                f"{spell('out', self.folder)} already holds a session: resume it with "
                f"{spell('resume', self.folder)}, or choose another folder"
            )
        return (
            f"{spell('out', self.folder)} already holds an experiment: continue it with "
            f"{spell('resume', True)}, or choose another folder"
        )


@dataclass
class Recording:
    """How a run or a learning session is recorded for the rerun viewer (docs/viewing.md).

    ``path`` is the ``.rrd`` file (or a function of the mission and the seed that makes it);
    ``None`` means the default: no file for :func:`run`, ``OUT/learning.rrd`` for a learning
    session, and for a resumed one where it recorded before. ``file=False`` writes no file
    (``view`` or ``serve`` only). ``view`` streams to a viewer window, ``serve`` serves the web
    viewer and a gRPC endpoint on ``bind``:``port`` (the web viewer on ``port + 1``);
    ``on_ready(sink)`` is called once it is up. ``scenarios`` picks a session's replays
    (``first``, ``last``, ``every:N``, ``all``, ``none``, comma-separated; default
    ``first,last``, or the resumed session's).

    After the call, :attr:`written` is the file written (or ``None``) and, when serving,
    :attr:`stream` the sink still open: close it (``stream.close()``) to stop serving.
    """

    path: str | Path | FolderMaker | None = None
    file: bool = True
    view: bool = False
    serve: bool = False
    port: int = 9876
    bind: str = "127.0.0.1"
    scenarios: str | None = None
    on_ready: Callable[[Any], None] | None = None
    written: Path | None = field(default=None, init=False)
    stream: Any = field(default=None, init=False, repr=False)

    @property
    def live(self) -> bool:
        """Whether a viewer sees it as it goes (``view`` or ``serve``)."""
        return self.view or self.serve


def _recording(record: str | Path | Recording | bool | None) -> Recording | None:
    """``record`` as a :class:`Recording`: ``None`` or ``False`` none, ``True`` the defaults, a
    path that file."""
    if record is None or record is False:
        return None
    if record is True:
        return Recording()
    if isinstance(record, Recording):
        return record
    return Recording(path=Path(record))


def _folder(folder: Folder, mission: Mission, seed: int) -> Path | None:
    if folder is None:
        return None
    if callable(folder):
        return Path(folder(mission, seed))
    return Path(folder)


def _given(value: Any) -> bool:
    """Whether a setting was given (``0`` is a seed given; an empty list is nothing given)."""
    if value is None or value is False:
        return False
    if isinstance(value, (list, tuple, dict)):
        return bool(value)
    return True


def load(mission: str | Path, overrides: Iterable[str] = (), stubs: Iterable[str] = ()) -> Mission:
    """Load and validate a mission file, or a bundled mission by name (``"intercept"``).

    ``overrides`` are ``KEY=VALUE`` strings (``"world.dt=0.05"``), applied before validation;
    ``stubs`` replace triggers or assemblages by name (``"NEAR=true"``, ``"NEAR=0:false,50:true"``,
    ``"INTERCEPT=Stop"``; see :mod:`ethogram.missions.stubs`). Raises
    :class:`ethogram.missions.MissionError` listing every problem.
    """
    _plugins()
    return _load(mission, overrides, stubs)


def _plugins() -> None:
    """Load the installed plugins (once), so their entries are known to every mission."""
    from ethogram.plugins import load_plugins

    load_plugins()


def _mission(
    mission: Mission | str | Path, overrides: Iterable[str], stubs: Iterable[str] = ()
) -> Mission:
    overrides, stubs = tuple(overrides), tuple(stubs)
    _plugins()
    if isinstance(mission, Mission):
        return mission.replace(overrides, stubs) if overrides or stubs else mission
    return _load(mission, overrides, stubs)


def _prestart_writer() -> None:
    """A recording is coming: its writer process imports rerun while the mission loads."""
    from ethogram.streams import prestart

    prestart()


def run(
    mission: Mission | str | Path,
    *,
    seed: int | None = None,
    ticks: int | None = None,
    overrides: Iterable[str] = (),
    stubs: Iterable[str] = (),
    record: str | Path | Recording | None = None,
) -> RunResult:
    """Run every agent's FSA as drawn, once, and return the :class:`RunResult`.

    ``seed`` defaults to the mission's ``seed``; ``ticks`` to its ``ticks``. With ``record`` (a
    ``.rrd`` path, or a :class:`Recording`) the run is recorded (see :mod:`ethogram.recording`).
    A mission whose states hand their choice to a learner runs only in a learning session, or
    as its exported policy: a :class:`~ethogram.missions.MissionError` at the first such
    state's ``run`` key.
    """
    rec = _recording(record)
    if rec is not None:
        _prestart_writer()
    m = _mission(mission, overrides, stubs)
    try:
        rt = Runtime(m, seed)
    except NeedsLearner as e:  # at the first state that hands its choice to the learner
        from ethogram.missions.errors import Diagnostic, MissionError
        from ethogram.missions.learners import learned_states

        f, st = next(k for k, n in learned_states(m.model).items() if n == e.learner)
        at = ("fsa", f, "states", st, "run")
        raise MissionError([Diagnostic(m.source.origin(at), at, str(e), code="learn")]) from None
    path = _folder(rec.path, m, rt.seed) if rec is not None and rec.file else None
    if rec is None or (path is None and not rec.live):
        return rt.run(ticks=ticks)
    from ethogram.recording import record_run

    result, stream = record_run(
        rt,
        path,
        ticks=ticks,
        view=rec.view,
        serve=rec.serve,
        port=rec.port,
        bind=rec.bind,
        on_ready=rec.on_ready,
    )
    rec.written, rec.stream = path, stream if rec.serve else None
    return result


def learn(
    mission: Mission | str | Path | None = None,
    *,
    seed: int | None = None,
    scenarios: int | None = None,
    ticks: int | None = None,
    overrides: Iterable[str] = (),
    stubs: Iterable[str] = (),
    out: Folder = None,
    progress: Progress | None = None,
    record: str | Path | Recording | bool | None = None,
    record_scenarios: str | None = None,
    evaluate: int | None = None,
    learners: Sequence[str] | None = None,
    resume: str | Path | None = None,
    started: Callable[[Session], None] | None = None,
) -> LearnResult:
    """Learn the mission's learners (the agent named in its ``learn:`` block, or every entry of
    ``learn.learners``; ``learners`` names the only ones to learn). ``mission`` defaults to the
    bundled ``intercept``.

    ``seed`` defaults to the mission's, ``scenarios`` and ``ticks`` to the learn block's. With
    ``out`` (a folder, or a function of the mission and the seed that makes one) the session
    claims that folder before any work, checkpoints there and writes its outputs (see
    :mod:`ethogram.learner.session`); a folder that already holds a session is refused
    (:class:`FolderTaken`). ``progress(row, session)`` is called after every scenario,
    ``started(session)`` once before the first. With ``record`` (a ``.rrd`` path, ``True`` for
    ``OUT/learning.rrd``, or a :class:`Recording`) the session is recorded: its curves per
    scenario and full replays of the scenarios ``record_scenarios`` selects (``first``,
    ``last``, ``every:N``, ``all``, comma-separated; default ``first,last``).

    ``resume=OUT`` continues the session checkpointed in ``OUT`` instead (as :func:`resume`):
    its mission and options come from the checkpoint, so giving ``mission``, ``seed``,
    ``ticks``, ``overrides``, ``stubs``, ``out`` or ``learners`` with it is refused
    (:class:`ResumeConflict`); ``scenarios`` extends it, ``evaluate`` and ``record`` apply.

    After the session the greedy policy runs, with no exploration and no updates, on
    ``evaluate`` fresh scenarios (default the learn block's ``evaluate``, 20; 0: none): the
    result's ``evaluation`` says how often it was rewarded and its mean return, and its
    ``warnings`` name the options to change when the learner could not learn. Interrupted (a
    KeyboardInterrupt, a file or a recording that cannot be written), the session keeps a
    checkpoint of what ran in ``out`` and the exception goes on.
    """
    if resume is not None:
        fixed = (
            ("mission", mission),
            ("seed", seed),
            ("ticks", ticks),
            ("overrides", overrides),
            ("stubs", stubs),
            ("out", out),
            ("learners", learners),
        )
        clash = [name for name, value in fixed if _given(value)]
        if clash:
            raise ResumeConflict("session", Path(resume), clash)
        return _resume(resume, scenarios, progress, evaluate, record, record_scenarios, started)
    from ethogram.learner.files import claimed, command_line
    from ethogram.learner.session import Session

    rec = _recording(record)
    if rec is not None:
        _prestart_writer()
    from ethogram.plugins import loaded_modules

    m = _mission("intercept" if mission is None else mission, overrides, stubs)
    if m.model.learn is None:
        raise BadInput(
            f"mission '{m.name}' has no learn: block, so there is nothing to learn (see "
            "docs/learning.md)"
        )
    chosen_seed = int(m.model.seed if seed is None else seed)
    folder = _folder(out, m, chosen_seed)
    with claimed(folder, command_line()):  # before any work: writable, and ours
        if folder is not None and (folder / "session.json").exists():
            raise FolderTaken("session", folder)
        s = Session(
            m,
            chosen_seed,
            scenarios=scenarios,
            ticks=ticks,
            out=folder,
            plugins=loaded_modules(),
            evaluate=evaluate,
            learners=learners,
        )
        return _run_session(s, rec, record_scenarios, progress=progress, started=started)


def resume(
    out: str | Path,
    *,
    scenarios: int | None = None,
    progress: Progress | None = None,
    evaluate: int | None = None,
    record: str | Path | Recording | bool | None = None,
    record_scenarios: str | None = None,
    started: Callable[[Session], None] | None = None,
) -> LearnResult:
    """Continue the session checkpointed in ``out`` to its end (or to ``scenarios``); the result
    is exactly that of an uninterrupted session. ``evaluate`` defaults to the session's. It
    records as the session did (kept in its checkpoint) unless ``record`` says otherwise
    (``False``: not at all; see :func:`learn`). The folder is claimed (locked) from before the
    checkpoint is read to the end (see :func:`ethogram.learner.files.claim_folder`); a
    checkpoint that cannot be resumed is a :class:`ethogram.learner.session.CheckpointError`."""
    return _resume(out, scenarios, progress, evaluate, record, record_scenarios, started)


def _resume(
    out: str | Path,
    scenarios: int | None,
    progress: Progress | None,
    evaluate: int | None,
    record: str | Path | Recording | bool | None,
    record_scenarios: str | None,
    started: Callable[[Session], None] | None,
) -> LearnResult:
    from ethogram.learner.files import claimed, command_line
    from ethogram.learner.session import Session
    from ethogram.plugins import load_plugins

    folder = Path(out)
    rec = _recording(True if record is None else record)  # None: as the session did
    # claimed before the checkpoint is read: nobody else may write it meanwhile
    with claimed(folder if folder.is_dir() else None, command_line()):
        s = Session.resume(folder, scenarios, load_plugins=load_plugins, evaluate=evaluate)
        if rec is not None:
            _prestart_writer()
        return _run_session(s, rec, record_scenarios, progress=progress, started=started)


def _run_session(
    s: Session,
    rec: Recording | None,
    replays: str | None,
    *,
    progress: Progress | None,
    started: Callable[[Session], None] | None,
) -> LearnResult:
    """Run a session, recorded as ``rec`` says (its defaults: what the resumed session did),
    keeping the recording choice in its checkpoints and, when it stops early, a checkpoint of
    what ran (:func:`keep_what_ran`)."""
    kept = s.recording or {}
    path: Path | None = None
    stored = None
    if rec is None or not rec.file:
        pass
    elif rec.path is not None:
        path = _folder(rec.path, s.mission, s.seed)
        stored = str(Path(path).absolute())  # absolute, so a resume from elsewhere finds it
    elif kept.get("record", True):  # where the resumed session recorded, else OUT/learning.rrd
        stored = kept.get("path")
        if stored:
            path = Path(stored)
        elif s.out is not None:
            path = s.out / "learning.rrd"
        else:
            raise BadInput("a session's recording needs a path (record=PATH) or an output folder")
    which = (
        (rec.scenarios if rec is not None else None)
        or replays
        or kept.get("scenarios")
        or "first,last"
    )
    recorded = rec is not None and (path is not None or rec.live)
    if recorded:
        from ethogram.recording import ScenarioSelection

        try:
            selection = ScenarioSelection.parse(which)
        except ValueError as e:
            raise BadInput(f"record_scenarios: {e}") from None
    s.recording = {"record": path is not None, "path": stored, "scenarios": which}
    if started is not None:
        started(s)
    try:
        if rec is None or not recorded:
            return s.run(progress)
        from ethogram.recording import record_session

        res, stream = record_session(
            s,
            path,
            selection,
            progress=progress,
            view=rec.view,
            serve=rec.serve,
            port=rec.port,
            bind=rec.bind,
            on_ready=rec.on_ready,
        )
        rec.written, rec.stream = path, stream if rec.serve else None
        return res
    except BaseException:
        keep_what_ran(s)
        raise


def keep_what_ran(session: Session) -> FileError | None:
    """After ``session`` stopped early (an interruption, a failure elsewhere), checkpoint what
    ran when there is something new, and write the final outputs if every scenario ran. Returns
    the :class:`~ethogram.learner.files.FileError` when that cannot be written either (the
    last good checkpoint stays), else ``None``; once it succeeded, calling it again does
    nothing."""
    from ethogram.learner.files import FileError

    if session.out is None:
        return None
    if len(session.rows) > session.checkpointed or (session.done and not session.finished):
        try:
            session.save()
        except FileError as e:
            return e
    return None


def experiment(
    mission: Mission | str | Path | None = None,
    grid: Mapping[str, Sequence[Any]] | Iterable[str] = (),
    *,
    trials: int | None = None,
    seed: int | None = None,
    scenarios: int | None = None,
    ticks: int | None = None,
    overrides: Iterable[str] = (),
    stubs: Iterable[str] = (),
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    out: Folder = None,
    resume: bool = False,
    progress: Callable[[ExperimentProgress], None] | None = None,
    started: Callable[[Experiment], None] | None = None,
    outputs: bool = False,
    record: bool | None = None,
) -> ExperimentResult:
    """Run one learning session per grid cell and trial (see :mod:`ethogram.experiments`).

    ``grid`` maps dotted keys of the mission to the values they take
    (``{"world.obstacles.field.coverage": [0, 0.1, 0.2]}``), or is a list of ``"KEY=V1,V2"``
    strings as on the command line; the cells are every combination, ``trials`` sessions each
    (default 8). ``mission`` defaults to the bundled ``intercept``. ``executor`` is
    ``"serial"``, ``"process"`` (a local pool of ``workers``) or ``"ray"`` (``address``: a
    cluster to join). ``progress(p)`` is called after every session, ``started(experiment)``
    once before the first.

    With ``out`` (a folder, or a function of the mission and the seed that makes one) the
    results go to that folder as sessions finish; the folder is claimed before anything in it
    is read, and one that already holds an experiment is refused (:class:`FolderTaken`) unless
    ``resume=True``, which runs only the sessions its ``results.csv`` lacks (a folder holding no
    experiment yet starts one). A resumed experiment keeps the settings it was started with:
    settings given with ``resume`` that differ from those are refused (:class:`ResumeConflict`,
    naming them); those that agree are fine.

    ``outputs=True`` also writes what the command line writes once the sessions are done: the
    figures (``out/figures``) and the study's recording (``out/experiment.rrd``); ``record``
    says whether to record it (``None``: as the resumed experiment did, else as ``outputs``).
    The result's ``figures`` and ``recording`` name them.

    >>> import ethogram
    >>> res = ethogram.experiment(
    ...     "intercept", {"world.obstacles.field.coverage": [0, 0.3]}, trials=2, scenarios=20,
    ...     executor="serial")
    >>> [(c.values["world.obstacles.field.coverage"], c.sessions) for c in res.summary]
    [('0', 2), ('0.3', 2)]
    """
    from ethogram.experiments import Experiment, parse_grid
    from ethogram.learner.files import claimed, command_line

    if isinstance(grid, Mapping):
        flags = [f"{k}={','.join(_yaml_value(v) for v in vs)}" for k, vs in grid.items()]
    else:
        flags = list(grid)
    axes = parse_grid(flags)
    settings = {
        "mission": mission,
        "grid": axes,
        "overrides": tuple(overrides),
        "stubs": tuple(stubs),
        "trials": trials,
        "seed": seed,
        "scenarios": scenarios,
        "ticks": ticks,
    }
    running = (executor, workers, address, progress, started)
    if not resume:
        exp = _new_experiment(settings)
        folder = _folder(out, exp.mission, exp.seed)
        with claimed(folder, command_line()):  # before experiment.json is looked for
            if folder is not None and (folder / "experiment.json").exists():
                raise FolderTaken("experiment", folder)
            exp.out = folder
            return _run_experiment(exp, outputs, record, *running)
    if out is None or callable(out):
        raise BadInput("resume=True continues the experiment in out: give out, a folder")
    folder = Path(out)
    with claimed(folder if folder.exists() else None, command_line()):  # before it is read
        if not (folder / "experiment.json").exists():  # nothing to resume yet: start it here
            if mission is None:
                raise BadInput(
                    f"{folder} holds no experiment to resume (no experiment.json); give a "
                    "mission and a grid to start one there"
                )
            exp = _new_experiment(settings)
            exp.out = folder
            return _run_experiment(exp, outputs, record, *running)
        exp = Experiment.resume(folder)
        differ = _differences(exp, {k: v for k, v in settings.items() if _given(v)})
        if differ:
            raise ResumeConflict("experiment", folder, differ)
        if record is None and exp.record is None:  # an experiment that did not say: recorded
            record = True
        return _run_experiment(exp, outputs, record, *running)


def _new_experiment(settings: dict[str, Any]) -> Experiment:
    """The experiment ``settings`` describe (every value checked against the mission)."""
    from ethogram.experiments import Experiment

    if not settings["grid"]:
        raise BadInput("give at least one grid axis (KEY=V1,V2,...)")
    mission = settings["mission"]
    m = _mission(
        "intercept" if mission is None else mission, settings["overrides"], settings["stubs"]
    )
    trials = settings["trials"]
    return Experiment(
        m,
        settings["grid"],
        trials=8 if trials is None else trials,
        seed=settings["seed"],
        scenarios=settings["scenarios"],
        ticks=settings["ticks"],
    )


def _differences(exp: Experiment, given: dict[str, Any]) -> list[str]:
    """The settings in ``given`` that differ from those ``exp`` was started with, by name."""
    differ = []
    if {"mission", "overrides", "stubs"} & given.keys():
        from ethogram.missions.loader import loads

        stored = exp.mission
        base = given.get("mission") or loads(stored.source.text, stored.path)
        asked = _mission(base, given.get("overrides", ()), given.get("stubs", ()))
        if asked.source.text != stored.source.text:
            differ.append("mission")
        if asked.overrides != stored.overrides:
            differ += [k for k in ("overrides", "stubs") if k in given] or ["overrides"]
    if "grid" in given and given["grid"] != exp.axes:
        differ.append("grid")
    spec = exp.spec()
    differ += [
        k for k in ("trials", "seed", "scenarios", "ticks") if k in given and given[k] != spec[k]
    ]
    return differ


def _run_experiment(
    exp: Experiment,
    outputs: bool,
    record: bool | None,
    executor: str,
    workers: int | None,
    address: str | None,
    progress: Callable[[ExperimentProgress], None] | None,
    started: Callable[[Experiment], None] | None,
) -> ExperimentResult:
    """Run ``exp``'s missing sessions, then write the outputs asked for."""
    if record is not None:
        exp.record = record
    elif exp.record is None:
        exp.record = outputs
    exp.record = exp.record and exp.out is not None  # kept in experiment.json
    if started is not None:
        started(exp)
    res = exp.run(executor, workers=workers, address=address, progress=progress)
    if exp.out is not None and outputs:
        from ethogram.figures import experiment_figures

        res.figures = experiment_figures(exp, res, exp.out)
    if exp.out is not None and exp.record:
        from ethogram.recording import record_study

        res.recording = record_study(res, exp.out / "experiment.rrd")
    return res


def _yaml_value(v: Any) -> str:
    """A grid value as the YAML text an override takes (numbers, booleans, lists, strings)."""
    import json

    return v if isinstance(v, str) else json.dumps(v)
