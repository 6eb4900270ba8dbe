"""Human-readable summaries for the terminal (the CLI prints these; the API returns objects)."""

from __future__ import annotations

from typing import Any

from ethogram.missions.loader import Mission
from ethogram.missions.runtime import RunResult

__all__ = ["mission_summary", "run_summary"]


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def mission_summary(m: Mission) -> str:
    """One line: what the mission holds."""
    md = m.model
    parts = [
        _plural(len(md.agents), "agent"),
        _plural(len(md.triggers), "trigger"),
        _plural(len(md.assemblages), "assemblage"),
        _plural(len(md.fsa), "FSA"),
    ]
    return f"mission '{md.mission}': " + ", ".join(parts)


def _event(e: dict[str, Any]) -> str:
    kind, who = e["kind"], e["agent"]
    if kind == "detonate":
        hit = ", ".join(e.get("destroyed") or []) or "nothing"
        return f"{who} detonates (radius {e['radius']:g} m): destroyed {hit}"
    if kind == "destroyed":
        return f"{who} is destroyed by {e.get('by')}"
    if kind == "end_scenario":
        return f"{who} ends the scenario"
    if kind == "end_agent":
        return f"{who} stops for good"
    if kind in ("pickup", "drop", "delivered"):
        obj = e.get("object") or "nothing"
        verb = {"pickup": "picks up", "drop": "drops", "delivered": "delivers"}[kind]
        return f"{who} {verb} {obj}"
    return f"{who}: {kind}"


def run_summary(r: RunResult, dt: float) -> str:
    """The run in a few lines: outcome, then each agent's transitions, then the events."""
    lines = [
        f"{r.mission} (seed {r.seed}): {r.outcome} after {r.ticks} ticks "
        f"({r.ticks * dt:.1f} s sim time): {r.reason}",
        "",
    ]
    width = max((len(n) for n in r.agents), default=0)
    for name, a in r.agents.items():
        status = "destroyed" if not a.alive else ("stopped" if not a.active else "active")
        x, y = a.position
        lines.append(
            f"{name:<{width}}  final state {a.final_state}  ({status}; travelled "
            f"{a.distance:.1f} m; at {x:.1f}, {y:.1f})"
        )
        for t in a.transitions:
            lines.append(
                f"{'':<{width}}    tick {t['tick']:>5}  {t['from']} -> {t['to']}  [{t['trigger']}]"
            )
        if not a.transitions:
            lines.append(f"{'':<{width}}    no transitions")
    if r.events:
        lines += ["", "events"]
        for e in r.events:
            if e["kind"] == "end_scenario" and any(x["kind"] == "detonate" for x in r.events):
                continue
            lines.append(f"    tick {e['tick']:>5}  {_event(e)}")
    return "\n".join(lines)
