"""The graph checks: each FSA of a mission is a sound automaton.

Per FSA: its start state exists; each state runs a known assemblage or FSA (not a name that is
both), a state that hands its choice to a learner has a way out, a final state has no
transitions, every other state has a way out (``go`` or ``end``), every transition's target
exists and its guard checks (:func:`~ethogram.missions.check.guards.check_guard`), and every
state is reachable from the start. Across FSAs: none runs itself, directly or through others.

A state or a ``go`` of the wrong type hides its edges; the type error is reported and the
reachability and way-out checks of that FSA, whose findings would only echo it, are skipped.
"""

from __future__ import annotations

from ethogram.missions.check.guards import check_guard
from ethogram.missions.check.names import Names, Used, library_hint
from ethogram.missions.check.report import Report

__all__ = ["check_fsas"]


def check_fsas(report: Report, nm: Names, used: Used) -> None:
    """Check every FSA of the mission (see the module's docstring); record in ``used`` the
    assemblages, FSAs and triggers they use."""
    fsas = report.src.data.get("fsa")
    if not isinstance(fsas, dict):
        return
    runs_fsa: dict[str, set[str]] = {}
    for fname, fsa in fsas.items():
        base = ("fsa", fname)
        if not isinstance(fsa, dict):
            continue
        states = fsa.get("states") if isinstance(fsa.get("states"), dict) else {}
        state_names = list(states)
        start = fsa.get("start")
        if isinstance(start, str) and states and start not in states:
            report.unknown((*base, "start"), "start state", start, state_names, code="graph")
        edges: dict[str, list[str]] = {s: [] for s in state_names}
        # A state or a 'go' of the wrong type hides its edges: the type error is reported, and
        # "unreachable" or "no way out" would only be its echoes.
        graph_known = True
        runs_fsa[fname] = set()
        for sname, st in states.items():
            sp = (*base, "states", sname)
            if not isinstance(st, dict):
                graph_known = False
                continue
            run = st.get("run")
            sub_fsa = False
            if isinstance(run, dict) and isinstance(run.get("learn"), str) and "go" not in st:
                report.at_key(
                    sp,
                    "a state that hands its choice to a learner needs a way out (go): the "
                    "learner chooses what runs, the state's transitions leave it",
                    code="graph",
                )
            if isinstance(run, str) and not {"assemblage", "fsa"} & nm.bad:
                in_a, in_f = run in nm.assemblages, run in nm.fsas
                if in_a and in_f:
                    report.at(
                        (*sp, "run"),
                        f"'{run}' is both an assemblage and an FSA; rename one",
                        code="ambiguous",
                    )
                elif in_f:
                    sub_fsa = True
                    runs_fsa[fname].add(run)
                elif in_a:
                    used.assemblages.add(run)
                else:
                    options = nm.assemblages + nm.fsas
                    report.unknown(
                        (*sp, "run"),
                        "assemblage or FSA",
                        run,
                        options,
                        otherwise=library_hint("assemblages", run),
                    )
            go = st.get("go") if isinstance(st.get("go"), list) else []
            go_known = "go" not in st or isinstance(st["go"], list)
            graph_known = graph_known and go_known
            final = st.get("final") is True
            if final and go:
                report.at(
                    (*sp, "go"),
                    "a final state has no transitions; remove 'go' or 'final'",
                    code="graph",
                )
            if "end" in st:
                check_guard(report, st["end"], (*sp, "end"), nm, used, done_ok=sub_fsa)
            ends = "end" in st
            if (
                not final
                and not go
                and not ends
                and go_known
                and isinstance(st.get("final", False), bool)
            ):
                src = report.src
                report.at(
                    sp,
                    "the state has no way out: give it transitions ('go') or mark it 'final: true'",
                    code="graph",
                    origin=src.origin((*sp, "go")) if "go" in st else src.key_origin(sp),
                )
            for i, tr in enumerate(go):
                tp = (*sp, "go", i)
                if not isinstance(tr, dict):
                    continue
                to = tr.get("to")
                if isinstance(to, str):
                    if to in states:
                        edges[sname].append(to)
                    else:
                        report.unknown((*tp, "to"), "target state", to, state_names, code="graph")
                if "if" not in tr:
                    continue
                check_guard(
                    report, tr["if"], (*tp, "if"), nm, used, done_ok=sub_fsa, transition=True
                )
        if isinstance(start, str) and start in states and graph_known:
            seen = {start}
            todo = [start]
            while todo:
                for nxt in edges[todo.pop()]:
                    if nxt not in seen:
                        seen.add(nxt)
                        todo.append(nxt)
            for sname in state_names:
                if sname not in seen:
                    report.at_key(
                        (*base, "states", sname),
                        f"the state is unreachable from the start state '{start}'",
                        code="graph",
                    )
    # An FSA may not run itself, directly or through others.
    for fname in runs_fsa:
        cycle = _find_cycle(fname, runs_fsa)
        if cycle:
            report.at_key(
                ("fsa", fname), "the FSA runs itself: " + " -> ".join(cycle), code="graph"
            )
    for deps in runs_fsa.values():
        used.fsas |= deps


def _find_cycle(start: str, graph: dict[str, set[str]]) -> list[str] | None:
    """A path from ``start`` back to itself in ``graph`` (which FSA runs which), if any."""
    stack = [(start, [start])]
    while stack:
        node, path = stack.pop()
        for nxt in sorted(graph.get(node, ())):
            if nxt == start:
                return [*path, nxt]
            if nxt not in path:
                stack.append((nxt, [*path, nxt]))
    return None
