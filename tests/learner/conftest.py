"""Helpers for the learner tests: a one-robot mission whose trigger bits change at known ticks,
recorders that see what the Q coordinator does each tick, and the ``ethogram`` command.

The mission ``mini``: one robot, two clock triggers (sim time, so stateless and exact),
``LATE`` (true from tick 10) and ``LATER`` (true from tick 20), written ``LATE,LATER``: the bits
are ``00`` for ticks 0-9, ``10`` for ticks 10-19 and ``11`` from tick 20 (``01`` never occurs).
Actions ``GO`` (drive east) and ``STAY``.

Tests reach the helpers through the ``kit`` fixture (``kit.mini(...)``, ``kit.record(s)``...).
"""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from limits import HANG_S

from ethogram.learner import Session
from ethogram.learner.qtable import QTable
from ethogram.missions.loader import Mission, loads

MINI = """\
mission: mini
ticks: 40
world: {size: [100, 100]}
agents:
  bot: {start: [5, 50], fsa: idle}
triggers:
  LATE: {use: Timeout, seconds: 1.0}
  LATER: {use: Timeout, seconds: 2.0}
assemblages:
  GO: {use: GoTo, goal: [95, 50]}
  STAY: {use: Stop}
fsa:
  idle: {start: S, states: {S: {run: STAY, final: true}}}
learn:
  agent: bot
  triggers: [LATE, LATER]
  actions: [GO, STAY]
"""
#: ``mini``'s world with a sub-FSA action: ``dash`` runs GO for 0.5 s (a Wait), then rests.
SUB = """\
mission: sub
ticks: 40
world: {size: [100, 100]}
agents:
  bot: {start: [5, 50], fsa: idle}
triggers:
  LATE: {use: Timeout, seconds: 1.0}
  LATER: {use: Timeout, seconds: 2.0}
  SOON: {use: Wait, seconds: 0.5}
assemblages:
  GO: {use: GoTo, goal: [95, 50]}
  STAY: {use: Stop}
fsa:
  idle: {start: S, states: {S: {run: STAY, final: true}}}
  dash:
    start: RUN
    states:
      RUN: {run: GO, go: [{if: SOON, to: REST}]}
      REST: {run: STAY, final: true}
learn:
  agent: bot
  triggers: [LATE, LATER]
  actions: [STAY, dash]
  reward:
    - {action: dash, if: LATER, value: 1}
"""
#: The bits of ``mini`` as state indices.
B00, B10, B11 = 0, 2, 3
GO, STAY = 0, 1


def mini_text(*learn: str, reward: tuple[str, ...] = ("{action: GO, if: LATER, value: 5}",)) -> str:
    """``mini`` with extra ``learn:`` lines (``"decide: every_tick"``) and the reward terms."""
    lines = [f"  {line}\n" for line in learn]
    terms = "".join(f"    - {t}\n" for t in reward)
    return MINI + "".join(lines) + "  reward:\n" + terms


def mini(*learn: str, **kw: Any) -> Mission:
    return loads(mini_text(*learn, **kw))


def session(mission: Mission, seed: int = 1, scenarios: int = 30, ticks: int = 40) -> Session:
    return Session(mission, seed, scenarios=scenarios, ticks=ticks)


def force(s: Session, rows: list[list[float]]) -> None:
    """Give the session's learner a hand-made Q-table (so the greedy policy is known)."""
    s.learner.q = QTable(rows)


@dataclass
class Recorder:
    """What the coordinator saw and did: per tick the bits and the reward; every update call.
    (The coordinator asks for the reward only on the ticks of an action some term pays for: a
    tick it did not ask reads 0.0, what the reward spec answers then.)"""

    bits: dict[int, int] = field(default_factory=dict)
    rewards: defaultdict[int, float] = field(default_factory=lambda: defaultdict(float))
    updates: list[tuple[int, int, float, int, int | None]] = field(default_factory=list)

    def clear(self) -> None:
        self.bits.clear()
        self.rewards.clear()
        self.updates.clear()


class _Vector:
    def __init__(self, inner: Any, rec: Recorder) -> None:
        self.inner = inner
        self.rec = rec

    def bits(self, p: Any) -> int:
        b = self.inner.bits(p)
        self.rec.bits[p.tick] = b
        return b

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def record(s: Session) -> Recorder:
    """Wrap the session's coordinator so each tick's bits and reward and each update are kept."""
    rec = Recorder()
    c = s.coordinator
    c.vector = _Vector(c.vector, rec)
    reward = c.reward

    def rewarded(p: Any, action: int) -> Any:
        out = reward(p, action)
        rec.rewards[p.tick] = out[0]
        return out

    c.reward = rewarded
    learner = s.learner
    update = learner.update

    def updated(st: int, a: int, r: float, ticks: int, s_next: int | None) -> bool:
        rec.updates.append((st, a, r, ticks, s_next))
        return update(st, a, r, ticks, s_next)

    learner.update = updated  # type: ignore[method-assign]
    return rec


def decision_ticks(s: Session) -> list[int]:
    return [d.tick for d in s.coordinator.stats.log]


def ethogram(*args: str, cwd: Path, timeout: float = HANG_S) -> subprocess.CompletedProcess[str]:
    """The ``ethogram`` command as a user runs it: a subprocess, from ``cwd``."""
    return subprocess.run(
        [sys.executable, "-m", "ethogram", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@pytest.fixture(name="kit", scope="session")
def _kit() -> SimpleNamespace:
    return SimpleNamespace(
        MINI=MINI,
        SUB=SUB,
        B00=B00,
        B10=B10,
        B11=B11,
        GO=GO,
        STAY=STAY,
        mini_text=mini_text,
        mini=mini,
        session=session,
        force=force,
        record=record,
        decision_ticks=decision_ticks,
        ethogram=ethogram,
    )
