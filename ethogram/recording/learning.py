"""Recording a learning session: a row per scenario (the curves, every Q value, the Q-table)
and the replays of chosen scenarios."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ethogram.recording.capture import RunRecorder
from ethogram.recording.layout import valued
from ethogram.recording.style import PALETTE, u32
from ethogram.streams import Index, Sink


@dataclass(frozen=True)
class ScenarioSelection:
    """Which scenarios of a session to replay in full: ``first``, ``last``, ``every:N``,
    ``all``, comma-separated (``first,last`` by default)."""

    first: bool = True
    last: bool = True
    every: int = 0
    all: bool = False

    @classmethod
    def parse(cls, text: str) -> ScenarioSelection:
        first = last = every_all = False
        every = 0
        for part in (p.strip() for p in text.split(",") if p.strip()):
            if part == "first":
                first = True
            elif part == "last":
                last = True
            elif part == "all":
                every_all = True
            elif part.startswith("every:") and part[6:].isdigit() and int(part[6:]) > 0:
                every = int(part[6:])
            elif part == "none":
                pass
            else:
                raise ValueError(f"expected first, last, every:N, all or none, found '{part}'")
        return cls(first, last, every, every_all)

    def wants(self, scenario: int, total: int) -> bool:
        """Whether scenario number ``scenario`` (1-based) of ``total`` is replayed."""
        return (
            self.all
            or (self.first and scenario == 1)
            or (self.last and scenario == total)
            or (self.every > 0 and scenario % self.every == 0)
        )


#: The colours of a Q-learner's schedules in the learning curves.
_SCHEDULE_COLOURS = {"alpha": 0x2CA02CFF, "epsilon": 0x9467BDFF}


class LearningRecorder:
    """Records a learning session: per-scenario curves, replays of chosen scenarios.

    A session of one learner with one agent writes ``learn/reward``, ``learn/q/STATE/ACTION``
    and so on; with several (learner, agent) seats each seat's series go one level down,
    named by it (``learn/reward/LEARNER/AGENT/...``, ``learn/q/LEARNER/AGENT/STATE/ACTION``),
    so each plot shows every seat, the Q-table document holds a table per seat and a replay's
    log names the seat of each decision."""

    def __init__(
        self, sink: Sink, session: Any, selection: ScenarioSelection, window: int = 10
    ) -> None:
        self.sink = sink
        self.session = session
        self.selection = selection
        self.window = window
        self.world = RunRecorder(sink, session.runtime)
        self.offset = 0
        #: Per scenario, every seat's row (in seat order).
        self._rows: list[list[Any]] = []
        self._rewards: list[list[float]] = [[] for _ in session.seats]

    def _names(self) -> list[str]:
        """Each seat's name in the entity paths: "" for a session of one seat."""
        seats = self.session.seats
        return [""] if len(seats) == 1 else [f"{st.learner.name}/{st.agent}/" for st in seats]

    def static(self) -> None:
        """The map and the FSAs (a run's), the curves' styles: each scenario's reward as a dot
        and its running mean as a line, one colour per action for the Q values."""
        log = self.sink.log
        self.world.static()
        for i, (pre, seat) in enumerate(zip(self._names(), self.session.seats, strict=True)):
            who = f"{pre[:-1]}: " if pre else ""
            line = PALETTE[i % len(PALETTE)] if pre else 0x1F77B4FF
            log(
                f"learn/reward/{pre}reward",
                "SeriesPoints",
                names=[f"{who}each scenario"],
                colors=u32(0x9DB9D9B0 if not pre else (line & 0xFFFFFF00) | 0x70),
                markers=["circle"],
                marker_sizes=[1.5],
                static=True,
            )
            log(
                f"learn/reward/{pre}smoothed",
                "SeriesLines",
                names=[f"{who}running mean of {self.window}"],
                colors=u32(line),
                widths=[2.5],
                static=True,
            )
            log(
                f"learn/policy_changes/{pre}changes" if pre else "learn/policy_changes",
                "SeriesLines",
                names=[f"{who}policy changes"],
                colors=u32(line if pre else 0xD62728FF),
                static=True,
            )
            for j, name in enumerate(seat.learner.learned(seat.agent).schedules):
                log(
                    f"learn/schedule/{pre}{name}",
                    "SeriesLines",
                    names=[f"{who}{name}"],
                    colors=u32(_SCHEDULE_COLOURS.get(name, PALETTE[(j + 3) % len(PALETTE)])),
                    static=True,
                )
            for st in seat.states if valued(seat) else ():
                for j, a in enumerate(seat.learner.actions):
                    log(
                        f"learn/q/{pre}{st}/{a}",
                        "SeriesLines",
                        names=[a],
                        colors=u32(PALETTE[j % len(PALETTE)]),
                        static=True,
                    )
        log("learn/q_table", "TextDocument.from_fields", media_type="text/markdown", static=True)

    def observer(self, k: int) -> RunRecorder | None:
        """The tick observer for scenario ``k`` (0-based) if it is replayed, else None."""
        if not self.selection.wants(k + 1, self.session.scenarios):
            return None
        self.world.begin(self.offset, k + 1)
        return self.world

    def after(self, k: int, row: Any, result: Any, replayed: bool) -> None:
        """Scenario ``k`` is done: its metrics rows (``row`` is the first seat's; every
        seat's is read from the session) and the replay's end."""
        seats = self.session.seats
        if replayed:
            decisions = []
            for pre, seat in zip(self._names(), seats, strict=True):
                who = f"{pre[:-1]} " if pre else ""
                states, actions = seat.states, seat.learner.actions
                for d in seat.learner.coordinators[seat.agent].stats.log:
                    decisions.append(
                        (
                            d.tick,
                            f"{who}decision: state {states[d.state]} -> {actions[d.action]}"
                            f"{' (explored)' if d.explored else ''}",
                        )
                    )
            for tick, text in sorted(decisions, key=lambda x: x[0]):
                self.world.decision(tick, text)
            self.world.end(result)
            self.offset += result.ticks + 1
        self._rows.append([row] if len(seats) == 1 else [seat.rows[-1] for seat in seats])
        if len(self._rows) >= 200:
            self.flush()

    def flush(self) -> None:
        per_scenario = self._rows
        if not per_scenario:
            return
        idx = [
            (
                "scenario",
                "sequence",
                np.asarray([rs[0].scenario for rs in per_scenario], dtype=np.int64),
            )
        ]

        def col(path: str, values: Iterable[float]) -> None:
            scalars = np.asarray(list(values), dtype=np.float64)
            self.sink.send_columns(path, idx, "Scalars", scalars=scalars)

        tables = []
        for i, (pre, seat) in enumerate(zip(self._names(), self.session.seats, strict=True)):
            rows = [rs[i] for rs in per_scenario]
            col(f"learn/reward/{pre}reward", (r.reward for r in rows))
            smooth = []
            for r in rows:
                self._rewards[i].append(r.reward)
                tail = self._rewards[i][-self.window :]
                smooth.append(sum(tail) / len(tail))
            col(f"learn/reward/{pre}smoothed", smooth)
            col(
                f"learn/rewarded/{pre}rewarded" if pre else "learn/rewarded",
                (float(r.rewarded) for r in rows),
            )
            col(f"learn/ticks/{pre}ticks" if pre else "learn/ticks", (r.ticks for r in rows))
            col(
                f"learn/policy_changes/{pre}changes" if pre else "learn/policy_changes",
                (r.policy_changes for r in rows),
            )
            for name in rows[0].schedules:
                col(f"learn/schedule/{pre}{name}", (r.schedules[name] for r in rows))
            if not rows[0].q:  # a learner without values: no Q plots, no Q-table
                continue
            actions = list(seat.learner.actions)
            n_a = len(actions)
            for si, st in enumerate(seat.states):
                for j, a in enumerate(actions):
                    col(f"learn/q/{pre}{st}/{a}", (r.q[si * n_a + j] for r in rows))
            tables.append(
                _QTables(
                    scenarios=[r.scenario for r in rows],
                    q=[list(r.q) for r in rows],
                    states=list(seat.states),
                    actions=actions,
                    triggers=list(seat.learner.triggers),
                    seat=pre[:-1],
                )
            )
        if tables:
            self.sink.derive(_q_table_columns, tables)
        self._rows = []
        self.sink.flush()

    def close(self) -> None:
        self.flush()
        self.world.flush()


@dataclass(frozen=True)
class _QTables:
    """The Q-table after each of some scenarios, as a learning recorder captured it."""

    scenarios: list[int]
    q: list[list[float]]  # per scenario, Q(state, action) state by state
    states: list[str]
    actions: list[str]
    triggers: list[str]
    #: The seat it is of (``LEARNER/AGENT``; "" for a session of one seat).
    seat: str = ""


def _q_table_columns(
    tables: _QTables | list[_QTables],
) -> list[tuple[str, Index, str, dict[str, Any], Any]]:
    """The Q-table at each scenario as a Markdown table (the paper's Table 1): a row per state,
    a column per action, the greedy action's value in bold and starred; one table per seat,
    one after the other."""
    many = tables if isinstance(tables, list) else [tables]
    per_seat = []
    for t in many:
        head = f"| state ({', '.join(t.triggers)}) | " + " | ".join(t.actions) + " |"
        rule = "|---|" + "---:|" * len(t.actions)
        n = len(t.actions)
        texts = []
        of = f" of {t.seat}" if t.seat else ""
        for k, q in zip(t.scenarios, t.q, strict=True):
            lines = [f"**Q-table{of} after scenario {k}** (★ the greedy action)", "", head, rule]
            for i, st in enumerate(t.states):
                row = q[i * n : (i + 1) * n]
                best = max(range(n), key=row.__getitem__)
                cells = [f"**{v:.3g} ★**" if j == best else f"{v:.3g}" for j, v in enumerate(row)]
                lines.append(f"| {st} | " + " | ".join(cells) + " |")
            texts.append("\n".join(lines))
        per_seat.append(texts)
    texts = ["\n\n".join(parts) for parts in zip(*per_seat, strict=True)]
    idx = [("scenario", "sequence", np.asarray(many[0].scenarios, dtype=np.int64))]
    return [("learn/q_table", idx, "TextDocument", {"text": texts}, None)]
