"""A learning session: scenarios of a mission in which its learners learn, all at once.

A mission's learners (:mod:`ethogram.missions.learners`) each drive some agents whole or choose
inside some of their FSA states; a session builds one runtime in which every learner's agents
run its coordinators (:mod:`ethogram.learner.learners`), and learns them together (or, with
``learners=[NAME]``, only those named: the others choose greedily by their initial tables and
never update). Each (learner, agent) pair is a *seat*, with its own metrics rows.

A session is a pure function of the mission, its overrides and the seed: the Q-tables start from
``stream(seed, "q-init", ...)``, scenario ``k`` explores with ``stream(seed, "explore", k,
...)`` and its world runs as episode ``k``. So a session checkpointed after any scenario and
resumed gives exactly the result of an uninterrupted one, in any process.

Outputs (``out`` folder), each written atomically (a temporary file, then a rename):

- ``session.json``: the checkpoint (mission text and overrides, seed, learner state, metrics).
- ``metrics.csv``: one row per scenario: reward, rewarded, ticks, decisions, policy changes,
  alpha, epsilon, outcome and every Q value (with several seats, a row per scenario and seat,
  ``learner`` and ``agent`` after ``scenario``).
- ``q.json``: the final Q-table and policy, by state label and action name (with several
  seats, under ``learners``).
- ``policy.yaml``: the learned policy as a plain FSA mission (see :mod:`ethogram.learner.export`).

After its scenarios a session evaluates its greedy policy on ``evaluate`` fresh scenarios (see
:mod:`ethogram.learner.evaluation`) and checks itself for signs that nothing was learned (see
:mod:`ethogram.learner.diagnostics`).
"""

from __future__ import annotations

import csv
import errno
import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ethogram.learner.build import learner_for, term_decides
from ethogram.learner.coordinator import QCoordinator
from ethogram.learner.diagnostics import LearnWarning, task_warnings
from ethogram.learner.evaluation import Evaluation, evaluate_learners, evaluation_seeds
from ethogram.learner.export import (
    LearnedExport,
    end_guards,
    policy_fsa,
    policy_mission,
    policy_yaml,
)
from ethogram.learner.files import FileError, atomic_write, claimed, read_back
from ethogram.learner.qlearning import QLearner
from ethogram.missions.coordinators import COORDINATORS
from ethogram.missions.errors import Diagnostic, MissionError, Origin
from ethogram.missions.guards import names as guard_names
from ethogram.missions.guards import parse_guard, render
from ethogram.missions.learners import learner_specs
from ethogram.missions.loader import Mission, loads
from ethogram.missions.runtime import Runtime
from ethogram.sim.errors import EthogramError
from ethogram.sim.registry import did_you_mean

__all__ = [
    "CheckpointError",
    "LearnResult",
    "ScenarioRow",
    "Session",
    "atomic_write",
    "learner_for",
]

CHECKPOINT_VERSION = 1


class CheckpointError(MissionError):
    """A session that cannot be resumed from its folder: no ``session.json``, one that cannot be
    read or is not ethogram's, another checkpoint version, or ``scenarios`` fewer than it has
    run. The user's input, reported like a mission's problems (``PATH: error: message``, exit
    code 2); a :class:`MissionError`, as it always was."""

    def __init__(self, where: str | Path, message: str) -> None:
        super().__init__([Diagnostic(Origin(str(where), 0, 0), (), message, code="resume")])


@dataclass
class ScenarioRow:
    """The metrics of one scenario (a row of metrics.csv): what the coordinator's ``stats``
    say, and what its learner's :class:`~ethogram.missions.coordinators.Learned` holds after
    it (its ``schedules`` by name, its values flattened state by state, empty without)."""

    scenario: int
    reward: float
    rewarded: bool
    ticks: int
    decisions: int
    policy_changes: int
    schedules: dict[str, float]
    outcome: str
    q: list[float]

    @property
    def alpha(self) -> float:
        """The Q-learner's learning rate after the scenario (NaN for a kind without one)."""
        return self.schedules.get("alpha", math.nan)

    @property
    def epsilon(self) -> float:
        """The Q-learner's exploration rate after the scenario (NaN for a kind without one)."""
        return self.schedules.get("epsilon", math.nan)

    def as_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "reward": self.reward,
            "rewarded": self.rewarded,
            "ticks": self.ticks,
            "decisions": self.decisions,
            "policy_changes": self.policy_changes,
            "schedules": self.schedules,
            "outcome": self.outcome,
            "q": self.q,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ScenarioRow:
        d = dict(d)
        if "schedules" not in d:  # a checkpoint written before schedules had names
            d["schedules"] = {"alpha": d.pop("alpha"), "epsilon": d.pop("epsilon")}
        return cls(**d)


@dataclass
class LearnResult:
    """The outcome of a session (``ethogram learn --json`` prints :meth:`as_dict`)."""

    mission: str
    seed: int
    scenarios: int
    states: list[str]
    actions: list[str]
    triggers: list[str]
    q: list[list[float]]
    policy: list[int]
    converged_at: int | None
    rewarded: int
    rows: list[ScenarioRow]
    out: Path | None
    matches: list[str] = field(default_factory=list)
    visits: list[int] = field(default_factory=list)
    wall_time: float = 0.0
    #: CPU seconds of this process over the same stretch as ``wall_time`` (the scenarios and the
    #: evaluation of this run of the session: ``time.process_time``).
    cpu_time: float = 0.0
    #: The greedy policy on fresh scenarios (None: not evaluated).
    evaluation: Evaluation | None = None
    warnings: list[LearnWarning] = field(default_factory=list)
    #: Table updates over the session.
    updates: int = 0
    #: The seat this result is of: its learner and agent.
    learner: str = ""
    agent: str = ""
    #: Every seat's result (this one first); set on a session's result.
    seats: list[LearnResult] = field(default_factory=list)
    #: Per learner learned, whether its agents share one table.
    shared: dict[str, bool] = field(default_factory=dict)
    #: What else the learner has learned, JSON-ready (its ``Learned.data``; empty for a
    #: Q-learner, whose table is ``q``).
    learned: dict[str, Any] = field(default_factory=dict)
    #: Whether every learned choice can be written back as transitions (``policy.yaml``).
    exportable: bool = True

    @property
    def unvisited(self) -> list[str]:
        """States in which the table was never queried: their rows keep their initial values."""
        return [s for s, n in zip(self.states, self.visits, strict=True) if n == 0]

    def rewarded_in(self, first: int, last: int) -> int:
        """Rewarded scenarios among scenarios ``first`` to ``last`` (1-based, inclusive)."""
        return sum(r.rewarded for r in self.rows if first <= r.scenario <= last)

    def policy_map(self) -> dict[str, str]:
        """The greedy choice by state (empty for a learner that exports none)."""
        if not self.policy:
            return {}
        return {s: self.actions[a] for s, a in zip(self.states, self.policy, strict=True)}

    def q_map(self) -> dict[str, dict[str, float]]:
        """The value of each action by state (empty for a learner without values)."""
        if not self.q:
            return {}
        return {
            s: dict(zip(self.actions, row, strict=True))
            for s, row in zip(self.states, self.q, strict=True)
        }

    def seat_dict(self) -> dict[str, Any]:
        """This seat's result, as ``ethogram learn --json`` prints a session of one learner."""
        return {
            "mission": self.mission,
            "seed": self.seed,
            "scenarios": self.scenarios,
            "triggers": self.triggers,
            "actions": self.actions,
            "policy": self.policy_map() if self.policy else None,
            "q": self.q_map() if self.q else None,
            "learned": self.learned,
            "converged_at": self.converged_at,
            "rewarded": self.rewarded,
            "matches": self.matches,
            "visits": dict(zip(self.states, self.visits, strict=True)),
            "unvisited": self.unvisited,
            "updates": self.updates,
            "evaluation": self.evaluation.as_dict() if self.evaluation is not None else None,
            "warnings": [str(w) for w in self.warnings],
            "out": str(self.out) if self.out is not None else None,
            "wall_time": round(self.wall_time, 3),
            "cpu_time": round(self.cpu_time, 3),
        }

    def by_learner(self) -> dict[str, list[LearnResult]]:
        """Every seat's result, grouped by learner, in session order."""
        out: dict[str, list[LearnResult]] = {}
        for r in self.seats or [self]:
            out.setdefault(r.learner, []).append(r)
        return out

    def learner_dict(self, name: str) -> dict[str, Any]:
        """One learner's result: what a session of one learner holds (for a team, over its
        agents: rewarded in a scenario if any agent was, the evaluation per scenario likewise,
        its mean return per agent; the table's policy, values and visits when there is one
        table, else null), and ``agents``, each agent's own result."""
        seats = self.by_learner()[name]
        first = seats[0]
        one_table = len(seats) == 1 or self.shared.get(name, False)
        n = max(len(r.rows) for r in seats)
        rewarded = sum(any(r.rows[i].rewarded for r in seats) for i in range(n))
        changes = [
            ScenarioRow(
                scenario=i + 1,
                reward=0.0,
                rewarded=False,
                ticks=0,
                decisions=0,
                policy_changes=sum(r.rows[i].policy_changes for r in seats),
                schedules={},
                outcome="",
                q=[],
            )
            for i in range(n)
        ]
        d = first.seat_dict()
        for k in ("mission", "seed", "out", "wall_time", "cpu_time"):
            d.pop(k)
        d["converged_at"] = convergence(changes)
        d["rewarded"] = rewarded
        d["warnings"] = list(
            dict.fromkeys(
                f"{r.agent}: {w}" if len(seats) > 1 else str(w) for r in seats for w in r.warnings
            )
        )
        d["evaluation"] = team_evaluation([r.evaluation for r in seats])
        if one_table:
            visits = [sum(v) for v in zip(*(r.visits for r in seats), strict=True)]
            d["visits"] = dict(zip(first.states, visits, strict=True))
            d["unvisited"] = [s for s, v in zip(first.states, visits, strict=True) if v == 0]
        else:
            for k in ("policy", "q", "learned", "visits", "unvisited", "matches", "updates"):
                d[k] = None
        d["shared"] = bool(self.shared.get(name, False))
        d["agents"] = []
        for r in seats:
            a = r.seat_dict()
            for k in (
                "mission",
                "seed",
                "out",
                "wall_time",
                "cpu_time",
                "scenarios",
                "triggers",
                "actions",
            ):
                a.pop(k)
            d["agents"].append({"agent": r.agent, **a})
        return d

    def as_dict(self) -> dict[str, Any]:
        """``ethogram learn --json``: with one seat (today's files) its result at the top level;
        always ``learners``, each learner's (:meth:`learner_dict`)."""
        groups = self.by_learner()
        learners = {name: self.learner_dict(name) for name in groups}
        if len(self.seats) <= 1:
            return {**self.seat_dict(), "learners": learners}
        return {
            "mission": self.mission,
            "seed": self.seed,
            "scenarios": self.scenarios,
            "learners": learners,
            "warnings": [f"{n}: {w}" for n, d in learners.items() for w in d["warnings"]],
            "out": str(self.out) if self.out is not None else None,
            "wall_time": round(self.wall_time, 3),
            "cpu_time": round(self.cpu_time, 3),
        }


def _copied(data: Any) -> Any:
    """A deep copy of JSON-ready data (dicts, lists and tuples, scalars), tuples as lists as a
    JSON round trip gives them back: the learners' state before a scenario, to go back to if
    the scenario is interrupted (the round trip took ten times as long, every scenario)."""
    if isinstance(data, dict):
        return {k: _copied(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_copied(v) for v in data]
    return data


def _cell(schedules: dict[str, float], name: str) -> str:
    """A schedule's metrics.csv cell (blank for a seat whose learner has no such number)."""
    v = schedules.get(name)
    return "" if v is None else repr(v)


def team_evaluation(evals: Sequence[Evaluation | None]) -> dict[str, Any] | None:
    """A team's evaluation from its agents' (the same scenarios): a scenario is rewarded if
    any agent was; the mean return is per agent."""
    evs = [e for e in evals if e is not None]
    if not evs:
        return None
    if len(evs) == 1:
        return evs[0].as_dict()
    first = evs[0]
    flags = [any(e.rewarded_flags[i] for e in evs) for i in range(first.scenarios)]
    returns = [sum(e.returns[i] for e in evs) / len(evs) for i in range(first.scenarios)]
    return {
        "scenarios": first.scenarios,
        "rewarded": sum(flags),
        "mean_return": sum(returns) / len(returns) if returns else 0.0,
        "seeds": first.seeds,
        "outcomes": first.outcomes,
        "returns": returns,
        "rewarded_each": flags,
        "ticks": first.ticks,
    }


def convergence(rows: list[ScenarioRow], total: int | None = None) -> int | None:
    """The scenario after which the policy never changed again (0 if it never changed), or
    ``None`` when it still changed in the last scenario run (``total`` is not needed: the rows
    say how far the session got)."""
    last = 0
    for r in rows:
        if r.policy_changes:
            last = r.scenario
    if rows and last == rows[-1].scenario:
        return None
    return last


class Seat:
    """One agent of one learner in a session: its coordinator's records over the scenarios."""

    def __init__(self, learner: Any, agent: str) -> None:
        self.learner = learner
        self.agent = agent
        #: The labels of the states its decisions are made in (``Learned.states``).
        self.states = list(learner.learned(agent).states)
        n = len(self.states)
        self.rows: list[ScenarioRow] = []
        #: Decisions made in each state over the session.
        self.visits = [0] * n
        #: Decisions per state and chosen action (None: unknown, from an older checkpoint).
        self.tries: list[list[int]] | None = [[0] * len(learner.actions) for _ in range(n)]
        self.evaluation: Evaluation | None = None

    @property
    def key(self) -> str:
        return f"{self.learner.name}/{self.agent}"

    @property
    def table(self) -> QLearner:
        """A Q-learner's table of this agent (the environments and today's files use it)."""
        return self.learner.tables_of(self.agent)  # type: ignore[no-any-return]

    def record(self, k: int, result: Any) -> ScenarioRow:
        """Scenario ``k`` (0-based) is over: its row, and the decisions it made."""
        st = self.learner.coordinators[self.agent].stats
        for d in st.log:
            self.visits[d.state] += 1
            if self.tries is not None:
                self.tries[d.state][d.action] += 1
        got = self.learner.learned(self.agent)
        row = ScenarioRow(
            scenario=k + 1,
            reward=st.reward,
            rewarded=st.rewarded,
            ticks=result.ticks,
            decisions=st.decisions,
            policy_changes=st.policy_changes,
            schedules=dict(got.schedules),
            outcome=result.outcome,
            q=[v for r in got.values for v in r] if got.values is not None else [],
        )
        self.rows.append(row)
        return row

    def warnings(self) -> list[LearnWarning]:
        """Its learner's warnings for it (see :mod:`ethogram.learner.learners`), or the ones
        every kind gets."""
        own = getattr(self.learner, "warnings", None)
        if own is not None:
            return list(own(self.agent, self))
        return task_warnings(self.rows, self.evaluation)


def _csv_line(values: Sequence[Any]) -> str:
    """One line of metrics.csv, as a ``csv.writer`` writes it."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


def _with_last(d: dict[str, Any], key: str, value_json: str) -> str:
    """``json.dumps(d | {key: value})`` where the value is given as its JSON text and ``key`` is
    not in ``d``: the same text, the value not encoded again."""
    head = json.dumps(d)
    return (
        f"{head[:-1]}, {json.dumps(key)}: {value_json}}}"
        if d
        else f"{{{json.dumps(key)}: {value_json}}}"
    )


class _RowTexts:
    """The text of each item of a growing table (a scenario's row in session.json, its line
    in metrics.csv), each made once: rows are records, appended as scenarios end and never
    changed, so a checkpoint makes only the texts of the rows since the one before.

    :meth:`lines` gives the texts of items ``0..n-1``: those made before are kept while the
    rows they were made of are still the same objects (a session resumed from its checkpoint
    has new ones) and ``key`` (what else the texts depend on: a CSV's columns) is the same."""

    def __init__(self) -> None:
        self.key: Any = None
        self.made: list[tuple[tuple[Any, ...], str]] = []

    def lines(
        self,
        n: int,
        rows: Callable[[int], tuple[Any, ...]],
        text: Callable[[int], str],
        key: Any = None,
    ) -> list[str]:
        made = self.made
        k = len(made)
        if (
            key != self.key
            or k > n
            or (k and not (_same(made[0][0], rows(0)) and _same(made[-1][0], rows(k - 1))))
        ):
            self.key = key
            made.clear()
        made += [(rows(i), text(i)) for i in range(len(made), n)]
        return [t for _, t in made]


def _same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return len(a) == len(b) and all(x is y for x, y in zip(a, b, strict=True))


class Session:
    """A learning session over ``mission``'s learners (see the module docstring)."""

    def __init__(
        self,
        mission: Mission,
        seed: int | None = None,
        *,
        scenarios: int | None = None,
        ticks: int | None = None,
        out: Path | None = None,
        checkpoint_every: int = 25,
        plugins: Sequence[str] = (),
        evaluate: int | None = None,
        learners: Sequence[str] | None = None,
    ) -> None:
        learn = mission.model.learn
        specs = learner_specs(mission.model)
        if learn is None or not specs:
            raise MissionError(
                [
                    Diagnostic(
                        Origin(mission.path, 0, 0),
                        (),
                        f"mission '{mission.name}' has no 'learn' block: nothing to learn",
                        code="learn",
                    )
                ]
            )
        unknown = [n for n in learners or () if n not in specs]
        if unknown:
            raise MissionError(
                [
                    Diagnostic(
                        Origin(mission.path, 0, 0),
                        (),
                        f"--learner {n}: mission '{mission.name}' has no learner '{n}' (its "
                        f"learners: {', '.join(specs)}){did_you_mean(n, specs)}",
                        code="unknown-name",
                    )
                    for n in unknown
                ]
            )
        self.mission = mission
        self.learn = learn
        self.seed = int(mission.model.seed if seed is None else seed)
        self.scenarios = int(learn.scenarios if scenarios is None else scenarios)
        self.ticks = int(learn.ticks if ticks is None else ticks)
        self.out = Path(out) if out is not None else None
        self.checkpoint_every = max(1, checkpoint_every)
        #: Plugin modules the mission needs (``--plugin``), kept in the checkpoint so a resume
        #: can load them before it reads the mission again.
        self.plugins = tuple(plugins)
        #: Evaluation scenarios after the session (the learn block's ``evaluate`` by default).
        self.evaluate_scenarios = int(learn.evaluate if evaluate is None else evaluate)
        #: How the front end records this session (what it needs to do it again, e.g.
        #: ``{"path": None}`` for no recording), kept in the checkpoint so that a resume records
        #: as the session it resumes did; ``None`` when nobody said. Opaque to the session.
        self.recording: dict[str, Any] | None = None
        #: Scenarios in the last checkpoint written (0: none yet), and in the final outputs.
        self.checkpointed = self.written = 0
        #: Every learner of the mission, by name, and those this session learns.
        self.learners: dict[str, Any] = {
            name: COORDINATORS.get(spec.kind).load()(spec, self.seed)
            for name, spec in specs.items()
        }
        self.learning = [n for n in specs if learners is None or n in learners]
        self.runtime = Runtime(mission, self.seed, choose=self._choose)
        self.seats = [
            Seat(L, a)
            for name, L in self.learners.items()
            if name in self.learning
            for a in L.agents
        ]
        #: Scenarios run so far.
        self.ran = 0
        #: The rows' texts in the checkpoint files, made once each (see checkpoint()).
        self._texts: dict[tuple[str, ...], _RowTexts] = {}

    @property
    def legacy(self) -> bool:
        """A session of today's files: one learner, the learn block's own, with one agent."""
        return len(self.learners) == 1 and len(self.seats) == 1 and self.seat.learner.spec.single

    def _choose(self, builder: Any, name: str) -> Any:
        return self.learners[name].coordinator(builder)

    # -- the one seat of a session of one learner and one agent (today's files) -------------
    @property
    def seat(self) -> Seat:
        return self.seats[0]

    @property
    def coordinator(self) -> QCoordinator:
        """The first seat's coordinator (the only one, for today's files)."""
        s = self.seat
        return s.learner.coordinators[s.agent]  # type: ignore[no-any-return]

    @property
    def learner(self) -> QLearner:
        return self.seat.table

    @property
    def states(self) -> list[str]:
        return self.seat.states

    @property
    def rows(self) -> list[ScenarioRow]:
        return self.seat.rows

    @property
    def visits(self) -> list[int]:
        return self.seat.visits

    @property
    def tries(self) -> list[list[int]] | None:
        return self.seat.tries

    @property
    def evaluation(self) -> Evaluation | None:
        return self.seat.evaluation

    # -- running ----------------------------------------------------------------------------
    def run_scenario(
        self, k: int, *, learning: bool = True, explore: bool = True, observer: Any = None
    ) -> Any:
        """Scenario ``k`` (0-based): returns the run's :class:`RunResult`. ``observer`` sees
        every tick (a recording's replay)."""
        self.begin_scenario(k, learning=learning, explore=explore)
        result = self.runtime.run(episode=k, ticks=self.ticks, observer=observer)
        self.finish_scenario(result.outcome)
        return result

    def begin_scenario(self, k: int, *, learning: bool = True, explore: bool = True) -> None:
        """Every learner begins scenario ``k`` (0-based): the learners this session learns
        explore with their streams of ``k`` (``explore``) and update their tables
        (``learning``); the others choose greedily and learn nothing. (What
        :meth:`run_scenario` does before the run; an environment that runs the world itself,
        :mod:`ethogram.external`, calls it, then :meth:`finish_scenario`.)"""
        for name, L in self.learners.items():
            mine = name in self.learning
            L.begin(k if explore and mine else None, learning and mine)

    def terminal(self, outcome: str, agent: str) -> bool:
        """Whether a scenario that ended with ``outcome`` (a :class:`RunResult`'s) ended the task
        for ``agent``: an effect ended the scenario, the mission's end condition held, the agent
        is gone or stopped; not when the tick limit cut it short (a truncation)."""
        return outcome != "timeout" or not self.runtime.world.agent(agent).active

    def finish_scenario(self, outcome: str) -> None:
        """The scenario ended with ``outcome``: every learner settles its agents' last
        decisions, each terminal or truncated as :meth:`terminal` says."""
        for L in self.learners.values():
            L.finish({a: self.terminal(outcome, a) for a in L.agents})

    def _state(self) -> dict[str, Any]:
        return {name: self.learners[name].state() for name in self.learning}

    def _restore(self, state: dict[str, Any]) -> None:
        for name, st in state.items():
            self.learners[name].restore(st)

    def run(
        self, progress: Callable[[ScenarioRow, Session], None] | None = None, recorder: Any = None
    ) -> LearnResult:
        """Run the remaining scenarios, checkpointing; returns the session's result.

        ``progress(row, session)`` is called after every scenario (with the first seat's row;
        ``session.seats`` holds every seat's). ``recorder`` (see
        :class:`ethogram.recording.LearningRecorder`) gives a tick observer for the scenarios it
        replays (``observer(k)``) and receives every scenario's row (``after(k, row, result,
        replayed)``). Interrupted inside a scenario (a KeyboardInterrupt, a recording that
        fails), the learners go back to their state before that scenario, so a checkpoint taken
        then resumes to the uninterrupted result.

        With an output folder, the folder is claimed first (see
        :func:`ethogram.learner.files.claim_folder`): a folder that cannot be written, or that
        another process is writing, fails here, before any scenario runs.
        """
        with claimed(self.out, "a learning session"):
            return self._run(progress, recorder)

    def _run(self, progress: Any, recorder: Any) -> LearnResult:
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(self.ran, self.scenarios):
            before = _copied(self._state())
            obs = recorder.observer(k) if recorder is not None else None
            try:
                result = self.run_scenario(k, observer=obs)
            except BaseException:
                self._restore(before)
                raise
            rows = [seat.record(k, result) for seat in self.seats]
            self.ran = k + 1
            if recorder is not None:
                recorder.after(k, rows[0], result, obs is not None)
            if progress is not None:
                progress(rows[0], self)
            if self.out is not None and (k + 1) % self.checkpoint_every == 0:
                self.checkpoint()
        if self.evaluate_scenarios:
            self.evaluate(self.evaluate_scenarios)
        res = self.result(time.perf_counter() - t0, time.process_time() - c0)
        self.save(res)
        return res

    def evaluate(self, scenarios: int) -> Evaluation:
        """The greedy policies of the current tables on ``scenarios`` fresh scenarios (see
        :mod:`ethogram.learner.evaluation`), one evaluation per seat (the first returned); the
        tables and the schedules are left as they are."""
        evals = evaluate_learners(
            self.mission, self.learners, evaluation_seeds(self.seed, scenarios), self.ticks
        )
        for seat in self.seats:
            seat.evaluation = evals[seat.learner.name][seat.agent]
        return self.seats[0].evaluation  # type: ignore[return-value]

    def seat_result(self, seat: Seat, wall: float = 0.0, cpu: float = 0.0) -> LearnResult:
        """One seat's result: what a session of today's files returns (read from its
        learner's ``learned`` and ``policy``, whatever its kind)."""
        learner = seat.learner
        block = learner.block
        got = learner.learned(seat.agent)
        states = list(got.states)
        actions = list(block.actions)
        pol = learner.policy(seat.agent)
        policy = list(pol.table) if pol is not None else []
        pol_map = dict(zip(states, (actions[a] for a in policy), strict=False))
        visited = {s for s, n in zip(states, seat.visits, strict=True) if n}
        # A reference policy matches on the states the agent met: a row never queried keeps its
        # random initial values and says nothing about what was learned.
        # With bits_and_action, a reference policy (keyed by bits) matches when every visited
        # (bits, running action) state picks the reference's action for those bits.
        matches = [
            name
            for name, ref in (getattr(block, "policies", None) or {}).items()
            if pol_map
            and any(s.split("/")[0] in ref for s in visited)
            and all(pol_map[s] == ref[s.split("/")[0]] for s in visited if s.split("/")[0] in ref)
        ]
        return LearnResult(
            mission=self.mission.name,
            seed=self.seed,
            scenarios=len(seat.rows),
            states=states,
            actions=actions,
            triggers=list(block.triggers),
            q=[list(r) for r in got.values] if got.values is not None else [],
            policy=policy,
            converged_at=convergence(seat.rows, self.scenarios),
            rewarded=sum(r.rewarded for r in seat.rows),
            rows=list(seat.rows),
            out=self.out,
            matches=matches,
            visits=list(seat.visits),
            wall_time=wall,
            cpu_time=cpu,
            evaluation=seat.evaluation,
            warnings=seat.warnings(),
            updates=got.updates,
            learner=learner.name,
            agent=seat.agent,
            learned=dict(got.data),
            exportable=pol is not None,
        )

    def result(self, wall: float = 0.0, cpu: float = 0.0) -> LearnResult:
        """The session's result: the first seat's (the only one for today's files), with every
        seat's in ``seats`` and the learners' summaries in ``learners``."""
        seats = [self.seat_result(seat, wall, cpu) for seat in self.seats]
        res = seats[0]
        res.seats = seats
        # policy.yaml holds every learned choice, or is not written
        res.exportable = all(
            L.policy(a) is not None for n, L in self.learners.items() for a in L.agents
        )
        res.shared = {n: bool(getattr(self.learners[n], "shared", False)) for n in self.learning}
        return res

    # -- files ------------------------------------------------------------------------------
    def save(self, res: LearnResult | None = None) -> None:
        """Checkpoint (with an output folder), and once the session is done (every scenario
        run, the evaluation made) write the final outputs too: ``res`` at the end of a run;
        without it, after a run stopped by a failure elsewhere (a recording), only what is not
        written yet."""
        if self.out is None:
            return
        if res is not None or len(self.rows) > self.checkpointed:
            self.checkpoint()
        if self.done and (res is not None or self.written < len(self.rows)):
            self.write_outputs(res if res is not None else self.result())

    @property
    def done(self) -> bool:
        """Whether every scenario has run and the evaluation (if any) was made."""
        evaluated = not self.evaluate_scenarios or self.evaluation is not None
        return len(self.rows) >= self.scenarios and evaluated

    @property
    def finished(self) -> bool:
        """Whether the session is done and its final outputs are written."""
        return self.done and self.written == len(self.rows) == self.checkpointed

    def checkpoint(self) -> None:
        """Write session.json and metrics.csv (atomically).

        Both hold every row so far; a row's text (its JSON, its CSV line) is made once, when
        the first checkpoint after its scenario writes it (see :class:`_RowTexts`), so a
        session's checkpoints cost what its new rows do. The files are byte for byte what
        ``json.dumps`` of the whole checkpoint and a ``csv.writer`` over every row write."""
        assert self.out is not None
        state = {
            "version": CHECKPOINT_VERSION,
            "mission": {
                "name": self.mission.name,
                "path": self.mission.path,
                "text": self.mission.source.text,
                "overrides": list(self.mission.overrides),
            },
            "plugins": list(self.plugins),
            "recording": self.recording,
            "seed": self.seed,
            "scenarios": self.scenarios,
            "ticks": self.ticks,
            "done": self.ran,
            "evaluate": self.evaluate_scenarios,
        }
        if self.legacy:  # today's files: today's checkpoint
            state.update(
                {
                    "learner": self.learner.state(),
                    "visits": self.visits,
                    "tries": self.tries,
                    "evaluation": self.evaluation.as_dict() if self.evaluation else None,
                }
            )
            text = _with_last(state, "rows", self._row_json(self.seat))
        else:
            state["learning"] = list(self.learning)
            state["learners"] = self._state()
            seats = [
                _with_last(
                    {
                        "learner": seat.learner.name,
                        "agent": seat.agent,
                        "visits": seat.visits,
                        "tries": seat.tries,
                        "evaluation": seat.evaluation.as_dict() if seat.evaluation else None,
                    },
                    "rows",
                    self._row_json(seat),
                )
                for seat in self.seats
            ]
            text = _with_last(state, "seats", f"[{', '.join(seats)}]")
        atomic_write(self.out / "session.json", text)
        self.checkpointed = len(self.rows)
        atomic_write(self.out / "metrics.csv", self.metrics_csv())

    def _row_json(self, seat: Seat) -> str:
        """The JSON of ``seat``'s rows, a list (each row's text made once)."""
        texts = self._texts.setdefault(("json", seat.key), _RowTexts())
        rows = seat.rows
        lines = texts.lines(
            len(rows), lambda i: (rows[i],), lambda i: json.dumps(rows[i].as_dict())
        )
        return f"[{', '.join(lines)}]"

    def metrics_csv(self) -> str:
        if not self.legacy:
            return self._seats_csv()
        qcols = [f"Q[{s},{a}]" for s in self.states for a in self.seat.learner.actions]
        names = self._schedule_names()
        head = _csv_line(
            [
                "scenario",
                "reward",
                "rewarded",
                "ticks",
                "decisions",
                "policy_changes",
                *names,
                "outcome",
                *qcols,
            ]
        )
        rows = self.rows

        def line(i: int) -> str:
            r = rows[i]
            return _csv_line(
                [
                    r.scenario,
                    repr(r.reward),
                    int(r.rewarded),
                    r.ticks,
                    r.decisions,
                    r.policy_changes,
                    *(_cell(r.schedules, n) for n in names),
                    r.outcome,
                    *map(repr, r.q),
                ]
            )

        texts = self._texts.setdefault(("csv",), _RowTexts())
        return head + "".join(texts.lines(len(rows), lambda i: (rows[i],), line, key=head))

    def _schedule_names(self) -> list[str]:
        """The schedules' names over every seat, in the order they first appear."""
        names: dict[str, None] = {}
        for seat in self.seats:
            names.update(dict.fromkeys(seat.learner.learned(seat.agent).schedules))
        return list(names)

    def _seats_csv(self) -> str:
        """metrics.csv of several seats: a row per scenario and seat, ``learner`` and ``agent``
        after ``scenario``, then the Q values of every learner's states (blank in the rows of
        the others): ``Q[LEARNER:STATE,ACTION]``."""
        cols: dict[str, list[str]] = {}
        for seat in self.seats:
            name = seat.learner.name
            has_values = seat.learner.learned(seat.agent).values is not None
            cols.setdefault(
                name,
                [f"Q[{name}:{s},{a}]" for s in seat.states for a in seat.learner.actions]
                if has_values
                else [],
            )
        names = self._schedule_names()
        head = [
            "scenario",
            "learner",
            "agent",
            "reward",
            "rewarded",
            "ticks",
            "decisions",
            "policy_changes",
            *names,
            "outcome",
        ]
        header = _csv_line([*head, *(c for cs in cols.values() for c in cs)])
        seats = self.seats

        def line(i: int) -> str:  # scenario i's rows, a line per seat
            out = []
            for seat in seats:
                r = seat.rows[i]
                q = []
                for name, cs in cols.items():
                    q += list(map(repr, r.q)) if name == seat.learner.name else [""] * len(cs)
                out.append(
                    _csv_line(
                        [
                            r.scenario,
                            seat.learner.name,
                            seat.agent,
                            repr(r.reward),
                            int(r.rewarded),
                            r.ticks,
                            r.decisions,
                            r.policy_changes,
                            *(_cell(r.schedules, n) for n in names),
                            r.outcome,
                            *q,
                        ]
                    )
                )
            return "".join(out)

        def rows(i: int) -> tuple[ScenarioRow, ...]:
            return tuple(seat.rows[i] for seat in seats)

        texts = self._texts.setdefault(("csv",), _RowTexts())
        return header + "".join(texts.lines(self.ran, rows, line, key=header))

    def write_outputs(self, res: LearnResult) -> None:
        assert self.out is not None
        if not self.legacy:
            seats = {}
            for r in res.seats:
                seats.setdefault(r.learner, {})[r.agent] = {
                    "q": r.q_map() if r.q else None,
                    "policy": r.policy_map() if r.policy else None,
                    "learned": r.learned,
                    "converged_at": r.converged_at,
                }
            learners = {
                name: {
                    "triggers": d["triggers"],
                    "actions": d["actions"],
                    "shared": d["shared"],
                    "q": d["q"],
                    "policy": d["policy"],
                    "learned": d["learned"],
                    "converged_at": d["converged_at"],
                    "evaluation": d["evaluation"],
                    "warnings": d["warnings"],
                    "agents": seats[name],
                }
                for name, d in res.as_dict()["learners"].items()
            }
            atomic_write(self.out / "q.json", json.dumps({"learners": learners}, indent=1))
            if res.exportable:
                atomic_write(self.out / "policy.yaml", self.policy_yaml(res))
            self.written = len(self.rows)
            return
        q = {
            "triggers": res.triggers,
            "actions": res.actions,
            "states": res.states,
            "q": res.q_map(),
            "policy": res.policy_map(),
            "converged_at": res.converged_at,
            "evaluation": res.evaluation.as_dict() if res.evaluation is not None else None,
            "warnings": [str(w) for w in res.warnings],
        }
        atomic_write(self.out / "q.json", json.dumps(q, indent=1))
        if res.exportable:
            atomic_write(self.out / "policy.yaml", self.policy_yaml(res))
        self.written = len(self.rows)

    def _ends(self, block: Any, actions: Sequence[str], always: str) -> dict[int, str]:
        enders = [
            (
                actions.index(t.action) if t.action is not None else None,
                render(parse_guard(t.if_)) if t.if_ is not None else None,
            )
            for t in block.reward
            if t.end
        ]
        return end_guards(enders, len(actions), always)

    def _guard_names(self) -> tuple[str, str]:
        names = set(self.mission.source.data.get("triggers", {}))
        always, never = "ALWAYS", "NEVER"
        while always in names:
            always += "_"
        while never in names:
            never += "_"
        return always, never

    def learned_yaml(self, res: LearnResult) -> str:
        """Every learned choice written back into the drawn mission (see
        :class:`ethogram.learner.export.LearnedExport`)."""
        data = self.mission.source.data
        always, never = self._guard_names()
        specs = {name: L.spec for name, L in self.learners.items()}

        def policy(name: str, agent: str) -> Any:
            return self.learners[name].policy(agent)

        def ends(name: str) -> dict[int, str]:
            L = self.learners[name]
            return self._ends(L.block, L.actions, always)

        ex = LearnedExport(data, specs, policy, ends, always, never)
        doc = ex.mission()
        doc["ticks"] = self.ticks
        in_guards = {
            n.name
            for f in doc.get("fsa", {}).values()
            for st in f["states"].values()
            for g in [*(t["if"] for t in st.get("go", [])), *([st["end"]] if "end" in st else [])]
            for n in guard_names(parse_guard(g))
        }
        for name, use in ((always, "Immediate"), (never, "Never")):
            if name in in_guards:
                doc.setdefault("triggers", {})[name] = {"use": use}
        lines = [
            f"{res.mission}: every learned choice ({res.scenarios} scenarios, seed {res.seed}) "
            "written back into the drawn FSAs.",
            "Run it without the learners: ethogram run policy.yaml",
            "",
        ]
        for r in res.seats:
            ev = r.evaluation
            evaluated = (
                f"; evaluation rewarded in {ev.rewarded} of {ev.scenarios}"
                if ev is not None and ev.scenarios
                else ""
            )
            pol = ", ".join(f"{s} {a}" for s, a in r.policy_map().items())
            conv = (
                "not converged"
                if r.converged_at is None
                else f"converged at scenario {r.converged_at}"
            )
            lines.append(f"{r.learner}/{r.agent}: {pol} ({conv}{evaluated})")
        ev = res.evaluation
        if ev is not None and ev.scenarios:
            lines.append(
                f"replay an evaluation scenario: ethogram run policy.yaml --seed {ev.seeds[0]} "
                f"({ev.outcomes[0]} after {ev.ticks[0]} ticks)"
            )
        lines += [f"{n}" for n in ex.notes]
        return policy_yaml(doc, "\n".join(lines))

    def policy_yaml(self, res: LearnResult) -> str:
        """The learned policy as a mission file (see :mod:`ethogram.learner.export`)."""
        if not self.legacy or not self.seat.learner.spec.whole:
            return self.learned_yaml(res)
        data = self.mission.source.data
        always, never = self._guard_names()
        with_action = self.learn.state == "bits_and_action"
        enders = [
            (
                res.actions.index(t.action) if t.action is not None else None,
                render(parse_guard(t.if_)) if t.if_ is not None else None,
            )
            for t in self.learn.reward
            if t.end
        ]
        ends = end_guards(enders, len(res.actions), always)
        fsa = policy_fsa(res.policy, res.actions, res.triggers, with_action, always, never, ends)
        doc = policy_mission(data, self.learn.agent, fsa, f"learned_{self.learn.agent}")
        doc["ticks"] = self.ticks  # the scenario length it was learned for
        in_guards = {
            n.name
            for st in fsa["states"].values()
            for g in [*(t["if"] for t in st.get("go", [])), *([st["end"]] if "end" in st else [])]
            for n in guard_names(parse_guard(g))
        }
        for name, use in ((always, "Immediate"), (never, "Never")):
            if name in in_guards:
                doc.setdefault("triggers", {})[name] = {"use": use}
        notes = []
        if with_action and (
            self.learn.decide != "on_change" or any(term_decides(t) for t in self.learn.reward)
        ):
            notes.append(
                "Inexact: with state bits_and_action the learner also re-decides (on a reward, "
                "a timeout or every tick) with unchanged bits, which this FSA cannot express."
            )
        if with_action and any(a in data.get("fsa", {}) for a in res.actions):
            notes.append(
                "Inexact: a sub-FSA action restarts when the bits change here; the "
                "learner keeps it running."
            )
        ev = res.evaluation
        evaluated = ""
        if ev is not None and ev.scenarios:
            evaluated = (
                f"Evaluated on {ev.scenarios} fresh scenarios: rewarded in {ev.rewarded}, mean "
                f"return {ev.mean_return:.4g}; replay one: ethogram run policy.yaml --seed "
                f"{ev.seeds[0]} ({ev.outcomes[0]} after {ev.ticks[0]} ticks).\n"
            )
        header = (
            f"{res.mission}: the policy '{self.learn.agent}' learned ({res.scenarios} scenarios, "
            f"seed {res.seed}), as a plain FSA.\n"
            f"Converged at scenario {res.converged_at}; rewarded in {res.rewarded} scenarios.\n"
            + evaluated
            + "Run it without the learner: ethogram run policy.yaml\n\n"
            + "\n".join(f"{s}: {a}" for s, a in res.policy_map().items())
            + ("\n\n" + "\n".join(notes) if notes else "")
        )
        return policy_yaml(doc, header)

    @classmethod
    def resume(
        cls,
        out: Path,
        scenarios: int | None = None,
        checkpoint_every: int = 25,
        load_plugins: Callable[[Sequence[str]], object] | None = None,
        evaluate: int | None = None,
    ) -> Session:
        """The session checkpointed in ``out``, ready to run its remaining scenarios.
        ``load_plugins`` loads the plugin modules the checkpoint names before its mission is
        read again (the front end passes :func:`ethogram.plugins.load_plugins`)."""
        path = Path(out) / "session.json"
        try:
            state = json.loads(read_back(path, "checkpoint"))
        except FileError as e:
            if e.errno == errno.ENOENT:
                raise CheckpointError(out, "no session.json here: nothing to resume") from None
            raise CheckpointError(path, e.reason) from None
        except ValueError as e:
            raise CheckpointError(path, f"cannot read the checkpoint: {e}") from None
        if not isinstance(state, dict):
            raise CheckpointError(path, "cannot read the checkpoint: not a JSON object")
        if state.get("version") != CHECKPOINT_VERSION:
            raise CheckpointError(
                path, f"checkpoint version {state.get('version')} is not {CHECKPOINT_VERSION}"
            )
        try:
            return cls._from_checkpoint(
                state, Path(out), path, scenarios, checkpoint_every, load_plugins, evaluate
            )
        except EthogramError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
            what = f"no {e}" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
            raise CheckpointError(path, f"the checkpoint is damaged ({what})") from None

    @classmethod
    def _from_checkpoint(
        cls,
        state: dict[str, Any],
        out: Path,
        path: Path,
        scenarios: int | None,
        checkpoint_every: int,
        load_plugins: Callable[[Sequence[str]], object] | None,
        evaluate: int | None,
    ) -> Session:
        done = int(state["done"])
        if scenarios is not None and scenarios < done:
            raise CheckpointError(
                path,
                f"--scenarios {scenarios} is fewer than the {done} scenarios this session has "
                "already run; a session can be extended, not shortened",
            )
        plugins = state.get("plugins", [])
        if plugins and load_plugins is not None:
            load_plugins(plugins)
        m = state["mission"]
        mission = loads(m["text"], m["path"], m["overrides"])
        s = cls(
            mission,
            state["seed"],
            scenarios=scenarios or state["scenarios"],
            ticks=state["ticks"],
            out=out,
            checkpoint_every=checkpoint_every,
            plugins=plugins,
            evaluate=state.get("evaluate") if evaluate is None else evaluate,
            learners=state.get("learning"),
        )
        s.recording = state.get("recording")
        s.ran = done
        if "seats" not in state:  # a session of today's files
            s.learner.restore(state["learner"])
            seats = [{**state, "learner": s.seat.learner.name, "agent": s.seat.agent}]
        else:
            s._restore(state["learners"])
            seats = state["seats"]
        for seat, st in zip(s.seats, seats, strict=True):
            seat.rows = [ScenarioRow.from_dict(r) for r in st["rows"]]
            seat.visits = list(st["visits"])
            tries = st.get("tries")
            seat.tries = [list(r) for r in tries] if tries is not None else None
        s.checkpointed = done
        return s
