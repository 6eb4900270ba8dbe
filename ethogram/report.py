"""Human-readable summaries for the terminal (the CLI prints these; the API returns objects)."""

from __future__ import annotations

from collections import Counter
from typing import Any

from ethogram.missions.loader import Mission
from ethogram.missions.runtime import RunResult

__all__ = ["experiment_table", "listed_agents", "mission_summary", "run_summary"]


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


#: Up to this many agents a run's summary lists each agent's transitions and a recording
#: labels and lanes each; past it (a crowd), a tally first and only the first
#: ``LISTED_AGENTS // 2`` one by one (``--json`` and the recording's rows have every agent).
LISTED_AGENTS = 12
#: Up to this many events the summary lists each; past it, a tally by kind, then the first.
LISTED_EVENTS = 30


def listed_agents(n: int) -> int:
    """How many of ``n`` agents are shown one by one (the first, in file order): all up to
    :data:`LISTED_AGENTS`, else half that many."""
    return n if n <= LISTED_AGENTS else LISTED_AGENTS // 2


def _status(a: Any) -> str:
    """How an agent ended: ``active``, ``stopped`` or ``destroyed``."""
    return "destroyed" if not a.alive else ("stopped" if not a.active else "active")


def run_summary(r: RunResult, dt: float) -> str:
    """The run in a few lines: outcome, then each agent's transitions, then the events. A run
    of more than :data:`LISTED_AGENTS` agents (or :data:`LISTED_EVENTS` events) gets a tally
    first and only the first agents (events) in full."""
    lines = [
        f"{r.mission} (seed {r.seed}): {r.outcome} after {r.ticks} ticks "
        f"({r.ticks * dt:.1f} s sim time): {r.reason}",
        "",
    ]
    agents = list(r.agents.items())
    if listed_agents(len(agents)) < len(agents):
        lines += _crowd(agents)
        agents = agents[: listed_agents(len(agents))]
    width = max((len(n) for n, _ in agents), default=0)
    for name, a in agents:
        x, y = a.position
        lines.append(
            f"{name:<{width}}  final state {a.final_state}  ({_status(a)}; travelled "
            f"{a.distance:.1f} m; at {x:.1f}, {y:.1f})"
        )
        for t in a.transitions:
            lines.append(
                f"{'':<{width}}    tick {t['tick']:>5}  {t['from']} -> {t['to']}  [{t['trigger']}]"
            )
        if not a.transitions:
            lines.append(f"{'':<{width}}    no transitions")
    if len(agents) < len(r.agents):
        more = len(r.agents) - len(agents)
        lines.append(f"... and {_plural(more, 'more agent')} (every agent: ethogram run --json)")
    detonated = any(e["kind"] == "detonate" for e in r.events)  # it says who ended the run
    events = [e for e in r.events if not (detonated and e["kind"] == "end_scenario")]
    if events:
        listed = events if len(events) <= LISTED_EVENTS else events[: LISTED_EVENTS // 2]
        if len(listed) < len(events):
            tally = Counter(e["kind"] for e in events)
            kinds = ", ".join(f"{k} {n}" for k, n in tally.most_common())
            lines += ["", f"events ({len(events)}: {kinds}; the first {len(listed)})"]
        else:
            lines += ["", "events"]
        lines += [f"    tick {e['tick']:>5}  {_event(e)}" for e in listed]
        if len(listed) < len(events):
            more = len(events) - len(listed)
            lines.append(
                f"... and {_plural(more, 'more event')} (every event: ethogram run --json)"
            )
    return "\n".join(lines)


def _crowd(agents: list[tuple[str, Any]]) -> list[str]:
    """A tally of many agents: how many ended how, in which final state, how far they went,
    and which transitions they took how often."""
    status = Counter(_status(a) for _, a in agents)
    dist = sorted(a.distance for _, a in agents)
    lines = [
        f"{_plural(len(agents), 'agent')}: "
        + ", ".join(f"{status[k]} {k}" for k in ("active", "stopped", "destroyed") if status[k])
        + f"; travelled {dist[0]:.1f} to {dist[-1]:.1f} m (median {dist[len(dist) // 2]:.1f})",
        "final states",
    ]
    finals = Counter(a.final_state for _, a in agents)
    w = max(len(s) for s in finals)
    lines += [f"    {s:<{w}}  {n}" for s, n in finals.most_common()]
    taken = Counter(
        f"{t['from']} -> {t['to']}  [{t['trigger']}]" for _, a in agents for t in a.transitions
    )
    lines.append(f"transitions ({sum(taken.values())} in all)")
    w = max((len(k) for k in taken), default=0)
    lines += [f"    {k:<{w}}  {n}" for k, n in taken.most_common(10)]
    if len(taken) > 10:
        lines.append(f"    ... and {_plural(len(taken) - 10, 'other transition')}")
    lines += ["", f"the first {listed_agents(len(agents))} agents"]
    return lines


def policy_table(res: Any) -> Any:
    """The Q-table in the layout of the paper's Table 1: per state the trigger values, each
    action's Q value (three decimals, so the column lines up), the best action starred (a rich
    Table)."""
    from rich import box
    from rich.table import Table

    if not res.q:  # a learner without a value per state and action: what it says it learned
        t = Table(
            box=box.SIMPLE_HEAD,
            title=f"learned after {res.scenarios} scenarios",
            title_justify="left",
            show_edge=False,
            show_header=False,
        )
        t.add_column("")
        t.add_column("")
        for k, v in res.learned.items():
            t.add_row(k, _compact(v))
        return t
    t = Table(
        box=box.SIMPLE_HEAD,
        title=f"Q-table after {res.scenarios} scenarios",
        title_justify="left",
        show_edge=False,
    )
    heads, justify, rows = _policy_rows(res)
    for c, (name, j) in enumerate(zip(heads, justify, strict=True)):
        t.add_column(name, justify=j, style="dim" if c == len(heads) - 1 else None)  # type: ignore[arg-type]
    for cells, best, end in rows:
        t.add_row(*cells, style="bold" if best else None, end_section=end)
    return t


def _policy_rows(res: Any) -> tuple[list[str], list[str], list[tuple[list[str], bool, bool]]]:
    """The Q-table's columns (their headers, and "left" or "right"), and its rows: the cells,
    whether the row is the state's best action, whether it ends the state's section."""
    heads = [*res.triggers]
    with_action = any("/" in s for s in res.states)
    if with_action:
        heads.append("running")
    heads += ["action", "Q value", "visits"]
    justify = ["left"] * (len(heads) - 2) + ["right", "right"]
    k = len(res.triggers)
    rows = []
    for i, (state, row) in enumerate(zip(res.states, res.q, strict=True)):
        bits, _, running = state.partition("/")
        best = res.policy[i]
        for a, (name, v) in enumerate(zip(res.actions, row, strict=True)):
            cells = [("True" if b == "1" else "False") if a == 0 else "" for b in bits[:k]]
            if with_action:
                cells.append(running if a == 0 else "")
            star = " *" if a == best else ""
            cells += [name + star, f"{v:.3f}", str(res.visits[i]) if a == 0 else ""]
            rows.append((cells, a == best, a == len(res.actions) - 1))
    return heads, justify, rows


def _plain(text: str) -> bool:
    """Whether rich prints ``text`` as it is: printable ASCII, no markup (``[``), no emoji code
    (``:name:``)."""
    return text.isascii() and text.isprintable() and "[" not in text and ":" not in text


def policy_text(res: Any, width: int) -> str | None:
    """:func:`policy_table` as rich prints it to a console of ``width`` columns that is not a
    terminal (no styles), character for character, without importing rich (a tenth of the
    learn command's start-up); ``None`` where only rich can say: a learner without Q values, a
    name rich would read as markup or measure otherwise than by its length, a table wider than
    the console (rich would wrap it)."""
    if not res.q:
        return None
    heads, justify, rows = _policy_rows(res)
    title = f"Q-table after {res.scenarios} scenarios"
    texts = [title, *heads, *(c for cells, _, _ in rows for c in cells)]
    if not all(_plain(t) for t in texts):
        return None
    widths = [len(h) for h in heads]
    for cells, _, _ in rows:
        widths = [max(w, len(c)) for w, c in zip(widths, cells, strict=True)]
    total = sum(widths) + 3 * len(widths) - 1  # a space of padding each side, one between
    if total > width or len(title) > total:
        return None

    def line(cells: list[str]) -> str:
        return " ".join(
            f" {c.rjust(w) if j == 'right' else c.ljust(w)} "
            for c, w, j in zip(cells, widths, justify, strict=True)
        )

    lines = [title.ljust(total), line(heads), "─" * total]
    for n, (cells, _, end) in enumerate(rows):
        lines.append(line(cells))
        if end and n < len(rows) - 1:
            lines.append(" " * total)
    return "\n".join(lines)


def learn_summary(res: Any) -> str:
    """The lines under the table: rewards, convergence, the policy and what it matches."""
    n = res.scenarios
    half = min(50, n // 2) if n >= 2 else n
    lines = [
        f"{res.mission}: {n} scenarios, seed {res.seed}, {res.wall_time:.2f} s",
        f"rewarded in {res.rewarded} of {n} scenarios (first {half}: "
        f"{res.rewarded_in(1, half)}, last {half}: {res.rewarded_in(n - half + 1, n)})",
    ]
    if res.converged_at is None:
        conv = "not converged: the policy still changed in the last scenario"
    elif res.converged_at == 0:
        conv = "converged at once: the initial policy never changed"
    else:
        conv = f"converged at scenario {res.converged_at} (the policy never changed after)"
    lines.append(conv + "; " + evaluation_line(res.evaluation))
    if res.policy:
        pol = ", ".join(f"{s} {a}" for s, a in res.policy_map().items())
        match = f" = {', '.join(res.matches)}" if res.matches else ""
        lines.append(f"policy: {pol}{match}")
    else:
        lines.append("policy: none as transitions (this kind of learner does not export one)")
    if res.unvisited and res.q:
        lines.append(
            f"never visited: {', '.join(res.unvisited)} (rows keep their initial "
            "random values; reference policies are matched on visited states)"
        )
    for w in res.warnings:
        lines.append(f"warning: {w}")
    if res.out is not None:
        files = "q.json, metrics.csv, " + ("policy.yaml, " if res.exportable else "")
        lines.append(f"outputs: {res.out}/ ({files}session.json)")
    return "\n".join(lines)


def _compact(v: Any) -> str:
    """A learned value in one line: numbers to 4 significant digits, mappings as k=v."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={_compact(x)}" for k, x in v.items())
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_compact(x) for x in v) + "]"
    return str(v)


def evaluation_line(ev: Any) -> str:
    """What the greedy policy did on the evaluation scenarios, in words."""
    if ev is None or not ev.scenarios:
        return "not evaluated (--evaluate 0)"
    n = ev.scenarios
    outcomes = ", ".join(
        f"{c} {o}" for o, c in sorted(Counter(ev.outcomes).items(), key=lambda x: -x[1])
    )
    if not ev.rewarded:
        return (
            f"but the greedy policy was rewarded in none of {n} fresh scenarios "
            f"(mean return {ev.mean_return:.4g}; {outcomes}): it has not learned the task"
        )
    return (
        f"the greedy policy was rewarded in {ev.rewarded} of {n} fresh scenarios "
        f"(mean return {ev.mean_return:.4g}; {outcomes})"
    )


def experiment_table(res: Any) -> Any:
    """The per-cell summary of an experiment as a rich table."""
    from rich.table import Table

    from ethogram.experiments import fmt_stat

    t = Table(
        title=f"{res.mission}: {res.trials} trials per cell. Mean ± s.d. of the scenarios to "
        "convergence (a session that never converged counts at its length; then over the "
        "converged ones only) and of the successful intercepts (% of scenarios rewarded); "
        "sessions rewarded at least once; sessions ending with each reference policy",
        title_justify="left",
    )
    for a in res.axes:
        t.add_column(a.key.rsplit(".", 1)[-1], justify="right")
    t.add_column("sessions", justify="right")
    t.add_column("converged", justify="right")
    t.add_column("to convergence", justify="right")
    t.add_column("if converged", justify="right")
    t.add_column("intercepts", justify="right")
    t.add_column("rewarded", justify="right")
    for p in res.policy_names:
        t.add_column(p, justify="right")
    for c in res.summary:
        failed = f" ({c.failed} failed)" if c.failed else ""
        t.add_row(
            *c.values.values(),
            f"{c.sessions}{failed}",
            f"{c.converged}/{c.sessions}",
            fmt_stat(c.censored_mean, c.censored_std),
            fmt_stat(c.converged_mean, c.converged_std),
            fmt_stat(100 * c.success_mean, 100 * c.success_std) + " %",
            f"{c.rewarded_sessions}/{c.sessions}",
            *(f"{100 * c.policies[p]:.0f} %" for p in res.policy_names),
        )
    return t
