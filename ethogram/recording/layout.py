"""The layout a recording opens with (its blueprint), built from a :class:`Plan`: plain
data, which :mod:`ethogram.streams` turns into rerun's blueprint where the stream lives."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ethogram.recording.behaviours import used_fsas, used_triggers
from ethogram.recording.graphs import fsa_layouts
from ethogram.recording.scene import legend_entries
from ethogram.recording.style import BACKGROUND, legend_rows, text_height
from ethogram.report import listed_agents

# rerun.blueprint's names, as plain data: only ethogram.streams imports rerun
from ethogram.streams import BLUEPRINT as rrb


@dataclass(frozen=True)
class Plan:
    """What a recording's blueprint lays out, as plain data (it is built where the stream lives):
    the world's size (m), the FSA graphs drawn, how many state and trigger lanes the timelines
    have and, for a learning session, its Q states, actions and length."""

    world_size: tuple[float, float]
    fsas: tuple[str, ...] = ()
    agents: int = 1
    triggers: int = 0
    learning: bool = False
    states: tuple[str, ...] = ()
    actions: tuple[str, ...] = ()
    scenarios: int = 0
    ticks: int = 0
    legend: int = 12
    #: per FSA drawn, its layout's width and height (points)
    graph_sizes: tuple[tuple[float, float], ...] = ()
    #: the learners' schedules by name (``Learned.schedules``: a Q-learner's alpha, epsilon)
    schedules: tuple[str, ...] = ("alpha", "epsilon")
    #: a crowd's agents whose lanes the timelines show (the first few; empty: every agent's)
    lanes: tuple[str, ...] = ()


def valued(seat: Any) -> bool:
    """Whether a seat's learner keeps a value per state and action (a Q-table)."""
    return seat.learner.learned(seat.agent).values is not None


def plan_for(runtime: Any, session: Any = None) -> Plan:
    """The :class:`Plan` of a run's recording (or, with ``session``, a learning session's)."""
    used = used_fsas(runtime)
    names = [a.name for a in runtime.world.agents]
    shown = listed_agents(len(names))
    lanes = tuple(names[:shown]) if shown < len(names) else ()
    triggers = sum(len(used_triggers(c)) for c in runtime.controllers[:shown])
    lays = fsa_layouts(runtime)
    sizes = tuple((lays[f].width, lays[f].height) for f in used)
    if session is None:
        ticks = int(runtime.mission.model.ticks)
        return Plan(
            tuple(runtime.spec.size),
            tuple(used),
            len(runtime.controllers),
            triggers,
            ticks=ticks,
            legend=len(legend_entries(runtime)),
            graph_sizes=sizes,
            lanes=lanes,
        )
    return Plan(
        tuple(runtime.spec.size),
        tuple(used),
        len(runtime.controllers),
        triggers,
        learning=True,
        states=tuple(
            (session.states if valued(session.seat) else [])
            if len(session.seats) == 1
            else [
                f"{st.learner.name}/{st.agent}/{x}"
                for st in session.seats
                if valued(st)
                for x in st.states
            ]
        ),
        schedules=tuple(
            dict.fromkeys(n for st in session.seats for n in st.learner.learned(st.agent).schedules)
        ),
        actions=tuple(session.seat.learner.actions),
        scenarios=int(session.scenarios),
        ticks=int(session.ticks),
        legend=len(legend_entries(runtime)),
        graph_sizes=sizes,
        lanes=lanes,
    )


#: Screen heights the viewer gives a state timeline: per lane, and its ruler and title.
_LANE_PX, _TIMELINE_PX = 40, 52


def blueprint(
    world_size: tuple[float, float] | Plan, fsas: Sequence[str] = (), *, learning: bool = False
) -> Any:
    """The layout a recording opens with (see :class:`Plan`; a world size and FSA names are a
    plan with nothing else known): for a run, the map beside the FSA state and trigger
    timelines, each FSA as a graph and the log; for a learning session two tabs, the learning
    curves and the replayed scenarios."""
    plan = (
        world_size
        if isinstance(world_size, Plan)
        else Plan(tuple(world_size), tuple(fsas), learning=learning)  # type: ignore[arg-type]
    )
    # a file opens at its end (the whole trail drawn); a served run follows the data in
    time = rrb.TimePanel(
        timeline="scenario" if plan.learning else "tick", play_state="following", state="collapsed"
    )
    if not plan.learning:
        return rrb.Blueprint(_run_views(plan), time, collapse_panels=True)
    tabs = rrb.Tabs(
        _curve_views(plan),
        _run_views(plan, name="replayed scenarios (tick timeline)"),
        name="learning session",
    )
    return rrb.Blueprint(tabs, time, collapse_panels=True)


def _run_views(plan: Plan, name: str | None = None) -> Any:
    """The map beside the timelines, the FSA graphs and the log."""
    whole = rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seq=0), end=rrb.TimeRangeBoundary.infinite()
        )
    )
    # a crowd's timelines show its first agents' lanes (the others' are recorded: add them in
    # the viewer)
    some = f" of the first {len(plan.lanes)} of {plan.agents} agents" if plan.lanes else ""
    states = rrb.StateTimelineView(
        origin="/",
        contents=[*([f"/fsa/{a}" for a in plan.lanes] or ["/fsa/**"]), "/replay"],
        name="FSA state" + some + (" (and the replayed scenario)" if plan.learning else ""),
        time_view=whole,
    )
    triggers = rrb.StateTimelineView(
        origin="/triggers",
        contents=[f"/triggers/{a}/**" for a in plan.lanes] or None,
        name="triggers" + some + " (green: true)",
        time_view=whole,
    )
    # each timeline as tall as its lanes need; the graphs and the log get the rest (at least a
    # third of a 900-point-high window)
    lanes = (len(plan.lanes) or plan.agents) + (1 if plan.learning else 0)
    # (the triggers' no taller than eight lanes or the states' timeline: more scroll)
    states_px = lanes * _LANE_PX + _TIMELINE_PX
    triggers_px = min(plan.triggers, max(lanes, 8)) * _LANE_PX + _TIMELINE_PX
    heights = [states_px, max(triggers_px, _LANE_PX + _TIMELINE_PX)]
    rest = max(280, 800 - sum(heights))
    # the graph panel's shape on a 1600 x 900 window: about 850 points wide, the rest high
    aspect = 850.0 / max(150.0, 800.0 * rest / (sum(heights) + rest) - 30.0)
    # the view's origin is /graph: /graph/<fsa>'s own transform (its y flip) applies under it
    sizes = plan.graph_sizes or tuple((0.0, 0.0) for _ in plan.fsas)
    graphs = [
        rrb.Spatial2DView(
            origin="/graph",
            contents=f"/graph/{f}/**",
            name=f"FSA {f}",
            background=BACKGROUND,
            visual_bounds=_graph_bounds(*size, aspect) if size[0] else None,
        )
        for f, size in zip(plan.fsas, sizes, strict=True)
    ]
    side = rrb.Vertical(
        states,
        triggers,
        rrb.Tabs(*graphs, rrb.TextLogView(origin="/log", name="log")),
        row_shares=[*heights, rest],
    )
    x0, x1, y0, y1 = _map_bounds(plan.world_size, plan.legend)
    world = rrb.Spatial2DView(
        origin="/world",
        name="map (m)",
        visual_bounds=rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1]),
        background=BACKGROUND,
    )
    return rrb.Horizontal(world, side, column_shares=[1, 1.15], name=name)


def _graph_bounds(w: float, h: float, aspect: float) -> Any:
    """What an FSA graph's view shows: the layout with a margin, in the panel's shape
    (``aspect``: width over height), and at least about as many points as the panel has pixels,
    so that a small FSA is not blown up around its labels (which keep their size)."""
    pad = 24.0
    width = max(w + 2 * pad, 560.0, (h + 2 * pad) * aspect)
    height = width / aspect
    x0, y0 = (w - width) / 2, (h - height) / 2
    return rrb.VisualBounds2D(x_range=[x0, x0 + width], y_range=[y0, y0 + height])


def _map_bounds(size: tuple[float, float], legend: int) -> tuple[float, float, float, float]:
    """What the map view shows (x from, to, y from, to, in the view's y-down frame): the world,
    its grid's numbers and the legend of ``legend`` entries below it."""
    w, h = size
    u = text_height(w, h)
    below = 2.0 * u + 1.45 * u * legend_rows(legend) + u
    return -2.6 * u, max(w, 1.05 * w), -0.5 * u, h + below


def _curve_views(plan: Plan) -> Any:
    """The learning curves on the ``scenario`` timeline: reward (each scenario's and the running
    mean), policy changes, alpha and epsilon; the Q values of each state; the Q-table at the
    scenario under the cursor. Every plot's x range runs half as far again past the last
    scenario (the narrow Q plots' nine tenths): its legend sits there, clear of the curves."""
    n = max(plan.scenarios, 1)

    def margin(room: float) -> Any:
        return rrb.TimeAxis(
            view_range=rrb.TimeRange(
                start=rrb.TimeRangeBoundary.absolute(seq=0),
                end=rrb.TimeRangeBoundary.absolute(seq=int(n * room) + 1),
            )
        )

    def plot(origin: str, name: str, legend: bool = True, room: float = 1.5) -> Any:
        return rrb.TimeSeriesView(
            origin=origin,
            name=name,
            axis_x=margin(room),
            plot_legend=rrb.PlotLegend("RightTop", visible=legend),
        )

    top = rrb.Horizontal(
        plot("/learn/reward", "reward per scenario"),
        plot("/learn/policy_changes", "policy changes per scenario", legend=False),
        plot("/learn/schedule", f"{' and '.join(plan.schedules) or 'schedules'} per scenario"),
    )
    # the Q plots are narrow: their legends need more room
    q = [plot(f"/learn/q/{st}", f"Q({st}, action) per scenario", room=1.9) for st in plan.states]
    table = rrb.TextDocumentView(origin="/learn/q_table", name="Q-table at the scenario")
    grid = rrb.Grid(*q, grid_columns=min(4, max(1, len(q))))
    bottom = rrb.Horizontal(grid, table, column_shares=[3, 1.4])
    return rrb.Vertical(top, bottom, row_shares=[2, 3], name="learning curves (scenario timeline)")
