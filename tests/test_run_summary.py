"""The run's summary for the terminal: each agent in full for a few, a tally for a crowd."""

from __future__ import annotations

import re

from ethogram.missions.runtime import AgentResult, RunResult
from ethogram.report import LISTED_AGENTS, LISTED_EVENTS, run_summary


def _result(agents: int, events: int) -> RunResult:
    crowd = {}
    for i in range(agents):
        moved = i % 3 != 0
        crowd[f"r{i}"] = AgentResult(
            f"r{i}",
            "HOME" if moved else "SEARCH",
            alive=i != 1,
            active=i != 2,
            transitions=[{"tick": i, "from": "SEARCH", "to": "HOME", "trigger": "FOUND"}] * moved,
            distance=float(i),
            position=(float(i), 0.0),
        )
    happened = [
        {"tick": t, "agent": f"r{t % agents}", "kind": "pickup", "object": f"can.{t}"}
        for t in range(events)
    ]
    return RunResult("swarm", 1, 0, 100, "timeout", "tick limit 100 reached", crowd, happened)


def test_a_few_agents_are_listed_in_full() -> None:
    text = run_summary(_result(LISTED_AGENTS, LISTED_EVENTS), 0.1)
    assert "final states" not in text and "more agent" not in text and "more event" not in text
    assert len(re.findall(r"^r\d+ +final state", text, re.M)) == LISTED_AGENTS
    assert text.count("picks up") == LISTED_EVENTS


def test_a_crowd_gets_a_tally_and_its_first_agents() -> None:
    text = run_summary(_result(40, 100), 0.1)
    assert "40 agents: 38 active, 1 stopped, 1 destroyed; travelled 0.0 to 39.0 m" in text
    states = text.split("final states\n", 1)[1].split("transitions", 1)[0].split()
    assert states == ["HOME", "26", "SEARCH", "14"]
    assert "transitions (26 in all)\n    SEARCH -> HOME  [FOUND]  26" in text
    assert len(re.findall(r"^r\d+ +final state", text, re.M)) == LISTED_AGENTS // 2
    assert f"... and {40 - LISTED_AGENTS // 2} more agents (every agent: ethogram run --json)" in (
        text
    )
    assert f"events (100: pickup 100; the first {LISTED_EVENTS // 2})" in text
    assert text.count("picks up") == LISTED_EVENTS // 2
    assert f"... and {100 - LISTED_EVENTS // 2} more events" in text
