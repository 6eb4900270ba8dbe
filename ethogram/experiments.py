"""Experiments: a grid of mission parameters times trials of independent learning sessions.

An experiment takes a mission with a ``learn:`` block, one or more **axes** (a dotted key of the
mission and the values it takes: ``world.obstacles.field.coverage=0,0.05,0.10``) and a number
of **trials**. Every combination of axis values is a **cell**; every cell runs ``trials``
learning sessions. A session's seed is derived from the experiment's seed, the cell's values and
the trial number (:func:`trial_seed`), so a cell's result never depends on the executor, the
number of workers or the order in which sessions finish.

Sessions run on an executor (:mod:`ethogram.executors`: serial, a local process pool, Ray).
As each finishes, its row goes into ``results.csv`` in the output folder, rewritten atomically
and sorted by cell and trial, so an interruption (even SIGKILL) never corrupts it and the table
of a resumed experiment equals that of an uninterrupted one (but for the wall times). Each
session's per-scenario metrics go to ``sessions/``. ``--resume`` runs only what is missing; a
session that failed is reported with its cell and the error, the others still run, and a resume
retries it.

Files in the output folder: ``experiment.json`` (what was asked: mission text, overrides, axes,
trials, seed, scenarios, ticks), ``results.csv`` (one row per session), ``failures.json``
(sessions that raised), ``summary.csv`` (one row per cell) and ``figures/`` (see
:mod:`ethogram.figures`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import math
import statistics
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ethogram.errors import BadInput
from ethogram.learner.files import FileError, atomic_write, claimed, read_back
from ethogram.missions.errors import MissionError, format_path, one_line
from ethogram.missions.loader import Mission, load_source
from ethogram.missions.source import load_text
from ethogram.sim import rng

__all__ = [
    "PAPER",
    "Axis",
    "CellSummary",
    "Experiment",
    "ExperimentResult",
    "GridError",
    "SessionRow",
    "Task",
    "parse_grid",
    "run_task",
    "summary_rows",
    "trial_seed",
]

EXPERIMENT_VERSION = 1


class GridError(BadInput):
    """``--grid`` flags that do not fit the mission (exit code 2, before anything runs): one
    problem per line of the text, each a value's line breaks escaped."""

    def __init__(self, *problems: str) -> None:
        self.problems = [one_line(p) for p in dict.fromkeys(problems)]
        super().__init__("\n".join(self.problems))

    def lines(self) -> list[str]:
        return list(self.problems)


# -- the grid ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One ``--grid KEY=V1,V2,...`` flag: a dotted key of the mission and its values, as YAML
    texts (each is applied like ``--set KEY=V``)."""

    key: str
    values: tuple[str, ...]

    @property
    def flag(self) -> str:
        return f"{self.key}={','.join(self.values)}"


def _split_values(text: str) -> list[str]:
    """Split ``V1,V2,...`` at top-level commas (a value may be a YAML list: ``[1, 2],[3, 4]``)."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return out


def parse_grid(flags: Iterable[str]) -> list[Axis]:
    """Parse ``--grid`` flags; raises :class:`GridError` naming the flag and what is wrong."""
    axes: list[Axis] = []
    for text in flags:
        key, sep, rest = text.partition("=")
        key = key.strip()
        if not sep or not key:
            raise GridError(
                f"--grid {text}: expected KEY=V1,V2,..., e.g. "
                "world.obstacles.field.coverage=0,0.05,0.10"
            )
        values = _split_values(rest)
        if any(v == "" for v in values):
            raise GridError(f"--grid {text}: an empty value (two commas, or a comma at an end)")
        if any(a.key == key for a in axes):
            raise GridError(f"--grid {text}: '{key}' is already an axis; give its values once")
        seen: dict[str, str] = {}
        for v in values:
            c = _canonical(v)
            if c in seen:
                raise GridError(f"--grid {text}: '{seen[c]}' and '{v}' are the same value")
            seen[c] = v
        axes.append(Axis(key, tuple(values)))
    return axes


def _canonical(value: str) -> str:
    """A value's canonical text (``0.10`` and ``0.1`` alike), for seeds and duplicate checks."""
    try:
        parsed = load_text(value, "--grid").data
    except MissionError:
        return value
    return json.dumps(parsed, sort_keys=True)


def trial_seed(seed: int, cell: Sequence[tuple[str, str]], trial: int) -> int:
    """The seed of trial ``trial`` (1-based) of the cell with ``(key, value)`` pairs ``cell``:
    a stable hash of the experiment seed, the cell's canonical values and the trial, below 2**31
    (it never depends on the order of the axes, the executor or the platform)."""
    parts = sorted(f"{k}={_canonical(v)}" for k, v in cell)
    return rng.key(seed, "experiment", *parts, trial) % (1 << 31)


# -- tasks and rows ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Task:
    """One learning session to run: everything a worker needs, plain data (picklable)."""

    cell: int  # index of the cell, in grid order
    values: tuple[str, ...]  # one per axis
    trial: int  # 1-based
    seed: int
    mission_text: str
    mission_path: str
    overrides: tuple[str, ...]  # the mission's own, then the cell's
    scenarios: int | None
    ticks: int | None
    plugins: tuple[str, ...] = ()  # --plugin modules the mission needs (installed ones load)

    @property
    def key(self) -> tuple[int, int]:
        return (self.cell, self.trial)


@dataclass
class SessionRow:
    """One session's result (a row of ``results.csv``)."""

    cell: int
    trial: int
    seed: int
    values: dict[str, str]
    scenarios: int
    converged_at: int | None
    rewarded: int
    ticks: int
    policy: dict[str, str]
    matches: list[str]
    q: dict[str, float]  # "state,action" -> value
    wall_s: float

    @property
    def success(self) -> float:
        """The share of scenarios rewarded (the paper's successful intercepts)."""
        return self.rewarded / self.scenarios if self.scenarios else 0.0


def run_task(task: Task) -> dict[str, Any]:
    """Run one session (in a worker): ``{"row": ..., "metrics": ...}`` or ``{"error": ...}``.

    Errors are returned, not raised, so every executor reports a failed session the same way.
    """
    t0 = time.perf_counter()
    try:
        from ethogram.learner.session import Session
        from ethogram.plugins import load_plugins

        load_plugins(task.plugins)
        m = load_source(
            load_text(task.mission_text, task.mission_path), task.mission_path, task.overrides
        )
        # The study compares learning itself (the paper's Figs. 5 and 6): no evaluation runs.
        s = Session(m, task.seed, scenarios=task.scenarios, ticks=task.ticks, evaluate=0)
        res = s.run()
        row = {
            "cell": task.cell,
            "trial": task.trial,
            "seed": task.seed,
            "scenarios": res.scenarios,
            "ticks": sum(r.ticks for r in res.rows),
            **_outcome(res),
            "wall_s": time.perf_counter() - t0,
        }
        return {"row": row, "metrics": s.metrics_csv()}
    except Exception as e:  # reported with the cell; the other sessions go on
        return {
            "error": f"{type(e).__name__}: {e}".strip(),
            "traceback": traceback.format_exc(),
        }


def _outcome(res: Any) -> dict[str, Any]:
    """A session's convergence, rewards, policy, reference policies and Q values, for its row.

    With one learner of one agent, as the learner has them. With several (learner, agent)
    seats, the session's: it converged when every seat had (the last of them), a scenario
    counts as rewarded when any seat was, a reference policy is matched when every seat
    matches it, and the policy and Q values of each seat are keyed ``LEARNER/AGENT:STATE``."""
    seats = res.seats or [res]
    if len(seats) == 1:
        return {
            "converged_at": res.converged_at,
            "rewarded": res.rewarded,
            "policy": res.policy_map(),
            "matches": res.matches,
            "q": {f"{st},{a}": v for st, qs in res.q_map().items() for a, v in qs.items()},
        }
    conv = [r.converged_at for r in seats]
    return {
        "converged_at": None if any(c is None for c in conv) else max(conv),
        "rewarded": sum(
            any(row.rewarded for row in rows) for rows in zip(*(r.rows for r in seats), strict=True)
        ),
        "policy": {
            f"{r.learner}/{r.agent}:{st}": a for r in seats for st, a in r.policy_map().items()
        },
        "matches": [m for m in seats[0].matches if all(m in r.matches for r in seats)],
        "q": {
            f"{r.learner}/{r.agent}:{st},{a}": v
            for r in seats
            for st, qs in r.q_map().items()
            for a, v in qs.items()
        },
    }


# -- summaries ----------------------------------------------------------------------------------
@dataclass
class CellSummary:
    """One cell over its trials: convergence, successful intercepts, policies reached."""

    cell: int
    values: dict[str, str]
    sessions: int
    failed: int
    converged: int
    #: over the sessions that converged
    converged_mean: float | None
    converged_std: float | None
    converged_median: float | None
    #: over every session, one that never converged counted at its length (a lower bound)
    censored_mean: float | None
    censored_std: float | None
    success_mean: float
    success_std: float
    rewarded_sessions: int  # sessions rewarded at least once
    policies: dict[str, float]  # reference policy -> share of sessions that reached it


def _mean_std(xs: Sequence[float]) -> tuple[float | None, float | None]:
    if not xs:
        return None, None
    return statistics.fmean(xs), (statistics.stdev(xs) if len(xs) > 1 else 0.0)


def summarise(
    cells: Sequence[tuple[int, dict[str, str]]],
    rows: Sequence[SessionRow],
    failed: dict[int, int],
    policy_names: Sequence[str],
) -> list[CellSummary]:
    """One :class:`CellSummary` per cell. A session that never converged (its policy changed in
    its last scenario) is left out of ``converged_*`` and counted at its length in
    ``censored_*``."""
    out = []
    for cell, values in cells:
        rs = [r for r in rows if r.cell == cell]
        conv = [float(r.converged_at) for r in rs if r.converged_at is not None]
        cm, cs = _mean_std(conv)
        cens_m, cens_s = _mean_std(
            [float(r.scenarios if r.converged_at is None else r.converged_at) for r in rs]
        )
        sm, ss = _mean_std([r.success for r in rs])
        out.append(
            CellSummary(
                cell=cell,
                values=values,
                sessions=len(rs),
                failed=failed.get(cell, 0),
                converged=len(conv),
                converged_mean=cm,
                converged_std=cs,
                converged_median=statistics.median(conv) if conv else None,
                censored_mean=cens_m,
                censored_std=cens_s,
                success_mean=sm if sm is not None else 0.0,
                success_std=ss if ss is not None else 0.0,
                rewarded_sessions=sum(1 for r in rs if r.rewarded),
                policies={
                    p: (sum(1 for r in rs if p in r.matches) / len(rs) if rs else 0.0)
                    for p in policy_names
                },
            )
        )
    return out


@dataclass
class ExperimentResult:
    """What an experiment produced: a row per session, a summary per cell, the failures."""

    mission: str
    axes: list[Axis]
    trials: int
    seed: int
    rows: list[SessionRow]
    summary: list[CellSummary]
    failures: list[dict[str, Any]]
    out: Path | None
    wall_time: float = 0.0
    policy_names: list[str] = field(default_factory=list)
    #: The figures drawn and the study's recording (see :func:`ethogram.api.experiment`).
    figures: list[Path] = field(default_factory=list)
    recording: Path | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "mission": self.mission,
            "axes": {a.key: list(a.values) for a in self.axes},
            "trials": self.trials,
            "seed": self.seed,
            "sessions": len(self.rows),
            "failures": self.failures,
            "summary": [_summary_dict(c) for c in self.summary],
            "out": str(self.out) if self.out is not None else None,
            "wall_time": round(self.wall_time, 3),
        }


def _summary_dict(c: CellSummary) -> dict[str, Any]:
    return {
        "cell": c.cell,
        **c.values,
        "sessions": c.sessions,
        "failed": c.failed,
        "converged": c.converged,
        "converged_mean": c.converged_mean,
        "converged_std": c.converged_std,
        "converged_median": c.converged_median,
        "censored_mean": c.censored_mean,
        "censored_std": c.censored_std,
        "success_mean": c.success_mean,
        "success_std": c.success_std,
        "rewarded_sessions": c.rewarded_sessions,
        **{f"policy:{p}": share for p, share in c.policies.items()},
    }


# -- the experiment -----------------------------------------------------------------------------
#: The paper's obstacle-density study (Section 5.4, Figs. 5 and 6).
PAPER = {
    "mission": "intercept",
    "grid": ["world.obstacles.field.coverage=0,0.05,0.10,0.15,0.20,0.25,0.30,0.35"],
    "trials": 8,
    "scenarios": 200,
    "ticks": 300,
}

Progress = Callable[["ExperimentProgress"], None]


@dataclass
class ExperimentProgress:
    """What the progress callback sees after each finished (or failed) session."""

    done: int
    failed: int
    total: int
    running: int
    elapsed: float
    task: Task
    values: dict[str, str]  # the task's cell
    row: SessionRow | None
    error: str | None

    @property
    def eta(self) -> float | None:
        """Seconds left, from the mean time per finished session so far."""
        finished = self.done + self.failed
        if not finished:
            return None
        return self.elapsed / finished * (self.total - finished)


#: Most sessions (cells x trials) of one experiment: the grid is expanded before it runs.
MAX_SESSIONS = 1_000_000


class Experiment:
    """A grid of learning sessions over ``mission`` (see the module docstring)."""

    def __init__(
        self,
        mission: Mission,
        axes: Sequence[Axis],
        *,
        trials: int = 8,
        seed: int | None = None,
        scenarios: int | None = None,
        ticks: int | None = None,
        out: Path | None = None,
    ) -> None:
        if mission.model.learn is None:
            raise BadInput(
                f"mission '{mission.name}' has no learn: block, so there is nothing to "
                "learn in an experiment (see docs/learning.md)"
            )
        if trials < 1:
            raise BadInput(f"--trials must be at least 1, found {trials}")
        self.mission = mission
        self.axes = list(axes)
        self.trials = trials
        self.seed = int(mission.model.seed if seed is None else seed)
        self.scenarios = scenarios
        self.ticks = ticks
        self.out = out
        #: Whether the front end records the study (experiment.rrd), kept in experiment.json so
        #: that a resume does as the experiment it resumes did; ``None`` when nobody said.
        self.record: bool | None = None
        from ethogram.plugins import loaded_modules

        #: the --plugin modules loaded here, for the workers (and a resume) to load too
        self.plugins = loaded_modules()
        sessions = math.prod(len(a.values) for a in self.axes) * trials
        if sessions > MAX_SESSIONS:
            raise BadInput(
                f"the grid and --trials make {sessions:,} sessions, more than the "
                f"{MAX_SESSIONS:,} an experiment may hold: use fewer values or trials"
            )
        self.cells = [tuple(combo) for combo in itertools.product(*(a.values for a in self.axes))]
        self._check_cells()

    # -- checks -----------------------------------------------------------------------------
    def _check_cells(self) -> None:
        """Every axis value must fit the mission (validated like --set), before anything runs."""
        problems: list[str] = []
        for a in self.axes:
            for v in a.values:
                try:
                    self.mission.replace([f"{a.key}={v}"])
                except MissionError as e:
                    for d in e.errors:
                        if d.origin.override is not None:  # the value itself
                            where = f"{format_path(d.path)}: " if d.path else ""
                            problems.append(f"--grid {a.flag}: {v}: {where}{d.message}")
                        else:  # what the value does to the mission (file:line:col)
                            problems.append(f"--grid {a.flag}: {v}: {d}")
        if problems:
            raise GridError(*problems)

    # -- tasks ------------------------------------------------------------------------------
    def cell_values(self, cell: int) -> dict[str, str]:
        return {a.key: v for a, v in zip(self.axes, self.cells[cell], strict=True)}

    def tasks(self) -> list[Task]:
        text, path = self.mission.source.text, self.mission.path
        out = []
        for c, values in enumerate(self.cells):
            pairs = [(a.key, v) for a, v in zip(self.axes, values, strict=True)]
            cell_over = tuple(f"{k}={v}" for k, v in pairs)
            for t in range(1, self.trials + 1):
                out.append(
                    Task(
                        cell=c,
                        values=values,
                        trial=t,
                        seed=trial_seed(self.seed, pairs, t),
                        mission_text=text,
                        mission_path=path,
                        overrides=(*self.mission.overrides, *cell_over),
                        scenarios=self.scenarios,
                        ticks=self.ticks,
                        plugins=self.plugins,
                    )
                )
        return out

    @property
    def policy_names(self) -> list[str]:
        learn = self.mission.model.learn
        return list(learn.policies) if learn is not None else []

    # -- files ------------------------------------------------------------------------------
    def spec(self) -> dict[str, Any]:
        return {
            "version": EXPERIMENT_VERSION,
            "mission": {
                "name": self.mission.name,
                "path": self.mission.path,
                "text": self.mission.source.text,
                "overrides": list(self.mission.overrides),
            },
            "axes": [{"key": a.key, "values": list(a.values)} for a in self.axes],
            "trials": self.trials,
            "seed": self.seed,
            "scenarios": self.scenarios,
            "ticks": self.ticks,
            "plugins": list(self.plugins),
        }

    @classmethod
    def from_spec(cls, spec: dict[str, Any], out: Path | None = None) -> Experiment:
        from ethogram.plugins import load_plugins

        load_plugins(spec.get("plugins", ()))
        m = spec["mission"]
        mission = load_source(load_text(m["text"], m["path"]), m["path"], m["overrides"])
        exp = cls(
            mission,
            [Axis(a["key"], tuple(a["values"])) for a in spec["axes"]],
            trials=int(spec["trials"]),
            seed=int(spec["seed"]),
            scenarios=spec["scenarios"],
            ticks=spec["ticks"],
            out=out,
        )
        record = spec.get("record")
        exp.record = record if isinstance(record, bool) else None
        return exp

    @classmethod
    def resume(cls, out: Path) -> Experiment:
        """The experiment whose ``experiment.json`` is in ``out``."""
        path = out / "experiment.json"
        if not path.exists():
            raise BadInput(f"--resume {out}: no experiment.json here, so nothing to resume")
        try:
            spec = json.loads(read_back(path, "experiment file"))
        except FileError as e:
            raise BadInput(f"--resume {out}: {e}") from None
        except ValueError as e:
            raise BadInput(f"--resume {out}: cannot read experiment.json ({e})") from None
        if not isinstance(spec, dict):
            raise BadInput(f"--resume {out}: experiment.json is not a JSON object")
        if spec.get("version") != EXPERIMENT_VERSION:
            raise BadInput(
                f"--resume {out}: experiment.json has version {spec.get('version')}, "
                f"not {EXPERIMENT_VERSION}"
            )
        try:
            return cls.from_spec(spec, out)
        except (KeyError, TypeError, AttributeError) as e:
            what = f"no {e}" if isinstance(e, KeyError) else str(e)
            raise BadInput(f"--resume {out}: experiment.json is damaged ({what})") from None

    def load_rows(self) -> list[SessionRow]:
        """The rows already in ``results.csv`` (none without an output folder)."""
        if self.out is None or not (self.out / "results.csv").exists():
            return []
        return read_results(self.out / "results.csv", self)

    # -- running ----------------------------------------------------------------------------
    def run(
        self,
        executor: str = "process",
        *,
        workers: int | None = None,
        address: str | None = None,
        progress: Progress | None = None,
    ) -> ExperimentResult:
        """Run every session not in ``results.csv`` yet; returns the whole experiment's result.

        ``executor`` is ``serial``, ``process`` (a local process pool of ``workers``, default
        the CPU count) or ``ray`` (``address``: a cluster to join; none starts a local Ray).
        The output folder is claimed first (:func:`ethogram.learner.files.claim_folder`): one
        that cannot be written, or that another process is writing, fails before anything runs.
        """
        with claimed(self.out, "an experiment"):
            return self._run(executor, workers, address, progress)

    def _run(
        self, executor: str, workers: int | None, address: str | None, progress: Progress | None
    ) -> ExperimentResult:
        from ethogram.executors import make_executor

        t0 = time.perf_counter()
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            kept = {"record": self.record} if self.record is not None else {}
            atomic_write(
                self.out / "experiment.json", json.dumps({**self.spec(), **kept}, indent=1)
            )
        rows = {(r.cell, r.trial): r for r in self.load_rows()}
        todo = [t for t in self.tasks() if t.key not in rows]
        failures: dict[tuple[int, int], dict[str, Any]] = {}
        ex = make_executor(executor, workers=workers, address=address)
        done = failed = 0
        try:
            for task, out, running in ex.map(run_task, todo):
                err = out.get("error")
                row = None
                if err is None:
                    row = _row_from(out["row"], self.cell_values(task.cell))
                    rows[task.key] = row
                    done += 1
                    self._save_session(task, out["metrics"])
                    self._save_results(rows)
                else:
                    failed += 1
                    failures[task.key] = {
                        "cell": task.cell,
                        **self.cell_values(task.cell),
                        "trial": task.trial,
                        "seed": task.seed,
                        "error": err,
                        "traceback": out.get("traceback", ""),
                    }
                    self._save_failures(failures)
                if progress is not None:
                    progress(
                        ExperimentProgress(
                            done,
                            failed,
                            len(todo),
                            running,
                            time.perf_counter() - t0,
                            task,
                            self.cell_values(task.cell),
                            row,
                            err,
                        )
                    )
        finally:
            ex.close()
        if not failures and self.out is not None:
            with contextlib.suppress(FileNotFoundError):
                (self.out / "failures.json").unlink()
        return self.result(list(rows.values()), list(failures.values()), time.perf_counter() - t0)

    def result(
        self, rows: list[SessionRow], failures: list[dict[str, Any]], wall: float = 0.0
    ) -> ExperimentResult:
        rows = sorted(rows, key=lambda r: (r.cell, r.trial))
        failed: dict[int, int] = {}
        for f in failures:
            failed[f["cell"]] = failed.get(f["cell"], 0) + 1
        cells = [(c, self.cell_values(c)) for c in range(len(self.cells))]
        summary = summarise(cells, rows, failed, self.policy_names)
        res = ExperimentResult(
            mission=self.mission.name,
            axes=self.axes,
            trials=self.trials,
            seed=self.seed,
            rows=rows,
            summary=summary,
            failures=sorted(failures, key=lambda f: (f["cell"], f["trial"])),
            out=self.out,
            wall_time=wall,
            policy_names=self.policy_names,
        )
        if self.out is not None:
            atomic_write(self.out / "summary.csv", summary_csv(res))
        return res

    def _save_results(self, rows: dict[tuple[int, int], SessionRow]) -> None:
        if self.out is not None:
            ordered = [rows[k] for k in sorted(rows)]
            atomic_write(self.out / "results.csv", results_csv(ordered, self))

    def _save_session(self, task: Task, metrics: str) -> None:
        if self.out is not None:
            d = self.out / "sessions"
            d.mkdir(exist_ok=True)
            atomic_write(d / f"cell{task.cell:03d}-trial{task.trial:02d}.csv", metrics)

    def _save_failures(self, failures: dict[tuple[int, int], dict[str, Any]]) -> None:
        if self.out is not None:
            ordered = [failures[k] for k in sorted(failures)]
            atomic_write(self.out / "failures.json", json.dumps(ordered, indent=1))

    # -- columns ----------------------------------------------------------------------------
    def seat_columns(self) -> tuple[list[str], list[str]]:
        """The keys of a session row's policy and its Q values: ``STATE`` and ``STATE,ACTION``
        for a mission of one learner with one agent; with several (learner, agent) seats,
        ``LEARNER/AGENT:STATE`` and ``LEARNER/AGENT:STATE,ACTION`` for each."""
        from ethogram.missions.coordinators import COORDINATORS
        from ethogram.missions.learners import learner_specs

        specs = learner_specs(self.mission.model)
        seats = [(name, agent, spec) for name, spec in specs.items() for agent in spec.agents]
        policy: list[str] = []
        q: list[str] = []
        learners = {name: COORDINATORS.get(s.kind).load()(s, 0) for name, s in specs.items()}
        for name, agent, spec in seats:
            pre = "" if len(seats) == 1 else f"{name}/{agent}:"
            got = learners[name].learned(agent)  # its state labels; values or none
            policy += [pre + st for st in got.states]
            if got.values is not None:
                q += [f"{pre}{st},{a}" for st in got.states for a in spec.block.actions]
        return policy, q


def _row_from(d: dict[str, Any], values: dict[str, str]) -> SessionRow:
    return SessionRow(
        cell=int(d["cell"]),
        trial=int(d["trial"]),
        seed=int(d["seed"]),
        values=values,
        scenarios=int(d["scenarios"]),
        converged_at=d["converged_at"],
        rewarded=int(d["rewarded"]),
        ticks=int(d["ticks"]),
        policy=dict(d["policy"]),
        matches=list(d["matches"]),
        q={k: float(v) for k, v in d["q"].items()},
        wall_s=float(d["wall_s"]),
    )


# -- tables -------------------------------------------------------------------------------------
def _columns(exp: Experiment) -> tuple[list[str], list[str], list[str]]:
    pkeys, qkeys = exp.seat_columns()
    keys = [a.key for a in exp.axes]
    return keys, [f"policy[{k}]" for k in pkeys], [f"Q[{k}]" for k in qkeys]


def results_csv(rows: Sequence[SessionRow], exp: Experiment) -> str:
    """``results.csv``: a row per session (cell values, trial, seed, outcome, policy, Q)."""
    keys, pcols, qcols = _columns(exp)
    pkeys, qkeys = exp.seat_columns()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "cell",
            *keys,
            "trial",
            "seed",
            "scenarios",
            "converged_at",
            "rewarded",
            "success",
            "ticks",
            *pcols,
            "matches",
            *qcols,
            "wall_s",
        ]
    )
    for r in rows:
        w.writerow(
            [
                r.cell,
                *(r.values[k] for k in keys),
                r.trial,
                r.seed,
                r.scenarios,
                "" if r.converged_at is None else r.converged_at,
                r.rewarded,
                repr(r.success),
                r.ticks,
                *(r.policy.get(k, "") for k in pkeys),  # blank: a learner that exports none
                ";".join(r.matches),
                *(repr(r.q[k]) for k in qkeys),
                f"{r.wall_s:.3f}",
            ]
        )
    return buf.getvalue()


def read_results(path: Path, exp: Experiment) -> list[SessionRow]:
    """Read ``results.csv`` back (for --resume and ``ethogram plot``)."""
    keys, _, _ = _columns(exp)
    pkeys, qkeys = exp.seat_columns()
    rows = []
    text = read_back(path, "results table")
    try:
        for d in csv.DictReader(io.StringIO(text, newline="")):
            rows.append(
                SessionRow(
                    cell=int(d["cell"]),
                    trial=int(d["trial"]),
                    seed=int(d["seed"]),
                    values={k: d[k] for k in keys},
                    scenarios=int(d["scenarios"]),
                    converged_at=int(d["converged_at"]) if d["converged_at"] else None,
                    rewarded=int(d["rewarded"]),
                    ticks=int(d["ticks"]),
                    policy={k: d[f"policy[{k}]"] for k in pkeys},
                    matches=[m for m in d["matches"].split(";") if m],
                    q={k: float(d[f"Q[{k}]"]) for k in qkeys},
                    wall_s=float(d["wall_s"]),
                )
            )
    except (KeyError, ValueError, TypeError, AttributeError, csv.Error) as e:
        what = f"no column {e}" if isinstance(e, KeyError) else str(e)
        raise BadInput(
            f"{path}: line {len(rows) + 2}: not a results table of this experiment ({what})"
        ) from None
    return rows


def summary_rows(res: ExperimentResult) -> list[dict[str, Any]]:
    """The summary as dicts: the cell's values, then its statistics (``summary.csv``'s rows)."""
    return [_summary_dict(c) for c in res.summary]


def summary_csv(res: ExperimentResult) -> str:
    """``summary.csv``: a row per cell."""
    rows = summary_rows(res)
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


def fmt_stat(mean: float | None, std: float | None, digits: int = 1) -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    return f"{mean:.{digits}f} ± {std or 0.0:.{digits}f}"
