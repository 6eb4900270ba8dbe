"""The per-tick capture of a run (:class:`RunRecorder`, a tick observer): on the tick path,
as little as it can be; the columns are built where the stream lives (:mod:`.columns`)."""

from __future__ import annotations

from itertools import chain
from typing import Any

from ethogram.recording.behaviours import (
    active_trigger_ids,
    assemblages_under,
    fsas_under,
    state_names,
    sub_fsas,
    used_triggers,
)
from ethogram.recording.columns import run_columns
from ethogram.recording.graphs import fsa_layouts, graph_drawing
from ethogram.recording.rows import (
    ONLY_COMMAND,
    ONLY_POSITION,
    ROW,
    AgentBuffer,
    RunBatch,
    Styles,
)
from ethogram.recording.scene import (
    legend_entries,
    log_geometry,
    log_grid,
    log_legend,
    schema_palette,
)
from ethogram.recording.style import (
    AIM,
    BIG_SENSOR,
    FALSE,
    TRUE,
    circle_points,
    label_offset,
    palette_colors,
    text_height,
    u32,
)
from ethogram.report import listed_agents
from ethogram.streams import Sink

#: The heading mark's draw order: over the body's disc (rerun draws 2D points at 30, over
#: line strips at 20), so the mark shows across the disc, not only its tip past the edge.
_OVER_POINTS = 35.0


class _Trigger:
    """A named trigger an agent's behaviour can evaluate, with its rows so far: its value when
    it changes, and ``None`` (no value) once the agent is in states that do not use it."""

    __slots__ = ("active", "key", "last", "ticks", "trigger", "values")

    def __init__(self, key: str, trigger: Any) -> None:
        self.key = key
        self.trigger = trigger
        self.active = True  # the agent's active states use it
        self.last: bool | None = None  # the last value recorded in this run (None: no value)
        self.ticks: list[int] = []  # rows: when the value changed, and to what
        self.values: list[bool | None] = []


class _Track:
    """What :meth:`RunRecorder.on_tick` follows of one agent during a run, bound once."""

    __slots__ = ("agent", "aims", "buf", "controller", "index", "leaf", "log_seen", "state")

    def __init__(self, index: int, agent: Any, controller: Any, buf: AgentBuffer) -> None:
        self.index = index
        self.agent = agent
        self.controller = controller
        self.buf = buf
        self.state: str | None = None
        self.leaf: Any = None  # the running assemblage
        self.aims: tuple = ()  # its members that can say where they aim
        self.log_seen = 0  # transitions of the controller's log already recorded


class RunRecorder:
    """Records one :class:`~ethogram.missions.runtime.Runtime`'s runs (a tick observer) to a
    :class:`~ethogram.streams.Sink`.

    ``static()`` logs what does not change; each run must be framed by :meth:`begin` and
    :meth:`end`.
    ``tick_offset`` places a run on a continuous tick timeline (a learning session's replays).

    Per tick it only appends floats to lists (and, between :meth:`begin` and :meth:`end`, the
    agents' assemblages append their members' vectors); what changes rarely (state labels, the
    running assemblage's member names, trigger values) is kept only when it changes. At
    :meth:`flush` (every ``flush_every`` ticks, and when the owner of the recorder says so: at
    the end of a recorded run or session, or on Ctrl-C) the buffers go to the sink as captured,
    and :func:`run_columns` builds the columns where the stream lives.

    A trail is one entity per agent whose rows are the path so far (a point every
    ``trail_every`` ticks, a row every ``trail_rows`` ticks and at the end of the run): the
    viewer shows the latest row, so a replay's trail starts afresh.
    """

    def __init__(
        self,
        sink: Sink,
        runtime: Any,
        *,
        flush_every: int = 2000,
        trail_every: int = 5,
        trail_rows: int = 25,
    ) -> None:
        self.sink = sink
        self.rt = runtime
        self.world = runtime.world
        self.flush_every = flush_every
        self.trail_every = trail_every
        self.trail_rows = trail_rows
        self.names = [a.name for a in self.world.agents]
        self.speeds = [a.spec.max_speed for a in self.world.agents]
        self.buffers = [AgentBuffer() for _ in self.names]
        #: Per agent, whether the map labels it with its state (a crowd's first few only).
        self.labelled = [i < listed_agents(len(self.names)) for i in range(len(self.names))]
        self.tick_offset = 0
        #: The runs the buffers hold: (first tick, scenario), in tick order.
        self._spans: list[tuple[int, int | None]] = []
        self._last_tick = -1
        self._next_tick = -1  # the tick that continues the stretch under way
        self._pending = 0
        from ethogram.missions.fsa import FSA

        #: Per agent, its assemblages: during a run they append their vectors to its buffer.
        self._assemblages = [assemblages_under(c.behaviour) for c in runtime.controllers]
        #: Per agent, whether an FSA runs it (its state timeline shows the top-level state).
        self._is_fsa = [isinstance(c.behaviour, FSA) for c in runtime.controllers]
        #: Per agent, the named triggers its behaviour can evaluate (the others never change).
        self._used = [used_triggers(c) for c in runtime.controllers]
        self._triggers = [
            [_Trigger(f"{name}/{tname}", t) for tname, t in used.items()]
            for name, used in zip(self.names, self._used, strict=True)
        ]
        self._state_rows: dict[str, tuple[list[int], list[str]]] = {}
        self._log_rows: tuple[list[int], list[str], list[str]] = ([], [], [])
        self._obj_ticks: list[int] = []
        self._obj_n: list[int] = []
        self._obj_xy: list[float] = []  # x, y of each free object, flat
        #: The agents of the run under way, and of those the ones still in it (see begin()).
        self._tracks: list[_Track] = []
        self._live: list[tuple[_Track, Any, Any, AgentBuffer, tuple]] = []
        #: The replays begun since the last flush: (first tick, scenario).
        self._replays: list[tuple[int, int]] = []
        # What the columns are built with, fixed for the recording (see Styles)
        w, h = self.world.spec.size
        self.colors = palette_colors(len(self.names))
        self.big_sensor = [
            ag.spec.sensor is not None and ag.spec.sensor.range >= BIG_SENSOR * min(w, h)
            for ag in self.world.agents
        ]
        self.schema_colors = schema_palette(runtime)
        self.layouts = fsa_layouts(runtime)
        self.styles = Styles(
            world_size=(float(w), float(h)),
            colors=[int(c) for c in self.colors],
            sensors=[
                ag.spec.sensor.range if big else 0.0
                for ag, big in zip(self.world.agents, self.big_sensor, strict=True)
            ],
            headings=[float(ag.spec.heading) for ag in self.world.agents],
            schema_colors=self.schema_colors,
            roots=[
                getattr(c.behaviour, "name", None) if fsa else None
                for c, fsa in zip(runtime.controllers, self._is_fsa, strict=True)
            ],
            subs=sub_fsas(runtime.mission.model),
            boxes={
                f: {n: (b.x, b.y, b.w, b.h) for n, b in lay.boxes.items()}
                for f, lay in self.layouts.items()
            },
            trail_every=trail_every,
        )
        #: Each agent's heading and state when the last batch was taken (the next batch's rows
        #: start from them).
        self._headings_before = list(self.styles.headings)
        self._states_before: list[str | None] = [None] * len(self.names)

    # -- static -----------------------------------------------------------------------------
    def static(self) -> None:
        """Log what never changes (the map's geometry, its grid and legend, styles, state sets,
        the FSA graphs) and hand it over at once, so the writer turns it into rerun's data while
        the run goes on."""
        log, world = self.sink.log, self.world
        w, h = world.spec.size
        # Rerun's 2D views point y down (image coordinates); the world's y points up.
        log("world/map", "Transform3D", translation=[0, h, 0], scale=[1, -1, 1], static=True)
        log_grid(log, w, h)
        log_geometry(log, world)
        self._log_agents()
        self._log_timelines()
        self._log_graphs()
        log_legend(log, legend_entries(self.rt), w, h)
        self.sink.flush()

    def _log_agents(self) -> None:
        """Each agent's body (a disc and a heading mark, turned by the rows), its label's place
        (apart from the others' labels, so two agents side by side stay readable), its sensor
        range, and the styles of its vectors, aim point and trail."""
        log, world = self.sink.log, self.world
        w, h = world.spec.size
        u = text_height(w, h)
        for i, ag in enumerate(world.agents):
            base = f"world/map/agents/{ag.name}"
            c = int(self.colors[i])
            r = ag.spec.radius
            # Static: only what never changes. A component logged static shadows its values on
            # the timelines, so the changing ones (vectors, positions, labels) are never static.
            log(
                f"{base}/body",
                "Points2D",
                positions=[[0, 0]],
                radii=[r],
                colors=u32(c),
                static=True,
            )
            log(
                f"{base}/body/heading",
                "LineStrips2D",
                strips=[[[0.15 * r, 0], [r, 0]]],
                radii=[max(0.12 * r, 0.0012 * max(w, h))],
                colors=u32(0xFFFFFFD0),
                draw_order=_OVER_POINTS,  # on the disc (points are drawn over lines)
                static=True,
            )
            if self.labelled[i]:
                log(
                    f"{base}/label",
                    "Points2D",
                    positions=[[0, label_offset(i, r, u)]],
                    radii=[0.001],
                    colors=u32(c | 0xFF),
                    show_labels=True,
                    static=True,
                )
            if ag.spec.sensor is not None:
                rng = ag.spec.sensor.range
                ring = u32(c & 0xFFFFFF00 | 0x50)
                if self.big_sensor[i]:  # drawn cut to the map by the rows
                    log(f"{base}/sensor", "LineStrips2D.from_fields", colors=ring, static=True)
                    log(f"{base}/sensor", "LineStrips2D.from_fields", radii=[0.05], static=True)
                else:
                    log(
                        f"{base}/sensor",
                        "LineStrips2D",
                        strips=[circle_points(rng)],
                        colors=ring,
                        radii=[0.05],
                        static=True,
                    )
            e = max(w, h)
            log(
                f"{base}/command",
                "Arrows2D.from_fields",
                colors=u32(c),
                radii=[0.003 * e],
                static=True,
            )
            log(
                f"{base}/schemas",
                "Arrows2D.from_fields",
                radii=[0.0018 * e],
                show_labels=False,
                static=True,
            )
            log(
                f"{base}/aim",
                "Points2D.from_fields",
                radii=[max(0.35, 0.006 * e)],
                colors=u32(AIM),
                static=True,
            )
            log(
                f"world/map/trails/{ag.name}",
                "LineStrips2D.from_fields",
                radii=[0.0012 * e],
                static=True,
            )

    def _log_timelines(self) -> None:
        """The state sets: each agent's states (an FSA's top-level states, a Q coordinator's
        actions) and each trigger's two values, named by the trigger (``NEAR``, ``not NEAR``)."""
        log = self.sink.log
        for ag, c in zip(self.world.agents, self.rt.controllers, strict=True):
            states = state_names(c.behaviour)  # an FSA's states, a learner's actions
            log(
                f"fsa/{ag.name}",
                "StateConfiguration",
                values=[*states, "destroyed"],
                labels=[*states, "destroyed"],
                static=True,
            )
            for tname in self._used[ag.index]:
                log(
                    f"triggers/{ag.name}/{tname}",
                    "StateConfiguration",
                    values=["true", "false"],
                    labels=[tname, f"not {tname}"],
                    colors=u32(TRUE, FALSE),
                    static=True,
                )
        if self._replays:
            log("replay", "StateConfiguration", values=[], static=True)

    def _log_graphs(self) -> None:
        """Each FSA an agent runs, drawn as its layout places it (graphviz's, when installed):
        states as boxes (final ones doubled), the start marked, transitions as arrows labelled
        with their guards. Where each agent is goes on at ``graph/<fsa>/at/<agent>``, in the
        agent's colour, from the state rows."""
        for fsa, lay in self.layouts.items():
            for path, archetype, fields in graph_drawing(lay):
                self.sink.log(f"graph/{fsa}{path}", archetype, static=True, **fields)
        subs = self.styles.subs
        for i, (name, c) in enumerate(zip(self.names, self.rt.controllers, strict=True)):
            root = self.styles.roots[i]
            tops = (
                [root] if root is not None else [a for a in state_names(c.behaviour) if a in subs]
            )
            for fsa in fsas_under(subs, tops):
                if fsa in self.layouts:
                    self.sink.log(
                        f"graph/{fsa}/at/{name}",
                        "Boxes2D.from_fields",
                        colors=u32(int(self.colors[i])),
                        radii=[2.2],
                        static=True,
                    )

    # -- a run ------------------------------------------------------------------------------
    def begin(self, tick_offset: int = 0, scenario: int | None = None) -> None:
        """Frame a run: its ticks start at ``tick_offset`` on the ``tick`` timeline (after the
        previous run's, or the buffers are flushed first)."""
        for b in self.buffers:  # rows of a run that was not ended
            self._sample(b)
        if tick_offset <= self._last_tick:  # the tick timeline goes back: a new batch
            self.flush()
            self._spans = []
        self.tick_offset = tick_offset
        self._next_tick = -1
        self._spans.append((tick_offset, scenario))
        self._tracks = [
            _Track(i, ag, c, b)
            for i, (ag, c, b) in enumerate(
                zip(self.world.agents, self.rt.controllers, self.buffers, strict=True)
            )
        ]
        # what on_tick reads of each agent still in the run, unpacked in one step (a
        # differential base's drive: its command is what the behaviour asked it, not the
        # velocity along its heading)
        self._live = [
            (
                tr,
                tr.agent,
                tr.controller,
                tr.buf,
                tuple((t.trigger, t) for t in triggers),
                getattr(tr.agent, "drive", None),
            )
            for tr, triggers in zip(self._tracks, self._triggers, strict=True)
        ]
        for triggers in self._triggers:
            for trig in triggers:
                if trig.last is not None and tick_offset > self._last_tick:
                    trig.ticks.append(tick_offset)  # the previous run's value ends with it
                    trig.values.append(None)
                trig.last = None
                trig.active = True
        self._events_seen = 0
        for b, assemblages in zip(self.buffers, self._assemblages, strict=True):
            for a in assemblages:
                a.record = b.comp
            # no trail, no aim: a replay does not show the previous one's
            b.paths.append([])
            b.trail_row(tick_offset)
            b.clears.append(tick_offset)
        if scenario is not None:
            self._text(tick_offset, f"scenario {scenario}: replay starts", "INFO")
            self._replays.append((tick_offset, scenario))

    def on_tick(self, world: Any) -> None:
        t = world.tick
        tick = t + self.tick_offset
        self._last_tick = tick
        if tick != self._next_tick:  # a new stretch of consecutive ticks: rows carry no tick
            for live in self._live:
                b = live[3]
                b.stretches += (tick, len(b.rows) // ROW)
        self._next_tick = tick + 1
        gone = False
        for tr, ag, c, b, triggers, drive in self._live:
            # The state, hence the running assemblage, changes only with a logged transition.
            if tr.log_seen != len(c.log) or tr.leaf is None:
                self._state_changed(tr, tick)
            if tr.aims and ag.active:
                p = ag.percept
                for mark in tr.aims:
                    pt = mark(p)
                    if pt is not None:
                        b.mark += pt
            # the position, the command, the heading; the schema vectors went to b.comp as the
            # agent acted
            if drive is None:
                b.rows += (ag.x, ag.y, ag.cmd_x, ag.cmd_y, ag.heading, len(b.comp), len(b.mark))
            else:
                b.rows += (
                    ag.x,
                    ag.y,
                    drive.ask_x,
                    drive.ask_y,
                    ag.heading,
                    len(b.comp),
                    len(b.mark),
                )
            if triggers:  # each trigger's value when evaluated this tick, kept when it changes
                stamp = ag.percept.stamp
                for tg, trig in triggers:
                    v = tg.value_at(stamp)
                    if v is not None:
                        if v is not trig.last:
                            trig.last = v
                            if trig.ticks and trig.ticks[-1] == tick:  # a replay's first tick
                                trig.values[-1] = v
                            else:
                                trig.ticks.append(tick)
                                trig.values.append(v)
                    elif trig.last is not None and not trig.active:  # its states were left
                        trig.last = None
                        trig.ticks.append(tick)
                        trig.values.append(None)
            if not ag.alive:  # its trail ends here
                gone = True
                self._sample(b)
                if t % self.trail_every:
                    b.paths[-1] += (ag.x, ag.y)
                b.trail_row(tick)
        if gone:
            self._live = [live for live in self._live if live[1].alive]
        if self._events_seen != len(world.events):
            ev = world.events
            for e in ev[self._events_seen :]:
                self._text(e.tick + self.tick_offset, _event_text(e), "WARN")
            self._events_seen = len(ev)
        if world.objects:
            xy, n = self._obj_xy, 0
            for o in world.objects:
                if o.status != "delivered":
                    xy += (o.x, o.y)
                    n += 1
            self._obj_ticks.append(tick)
            self._obj_n.append(n)
        self._pending += 1
        if self._pending >= self.flush_every:
            self.flush()

    def _state_changed(self, tr: _Track, tick: int) -> None:
        """An agent made transitions (or started): log them, its new state and assemblage."""
        ag, c, b = tr.agent, tr.controller, tr.buf
        if not c.started:  # it has not acted yet: no state, no assemblage
            return
        log = c.log
        while tr.log_seen < len(log):
            tk, a, bb, g = log[tr.log_seen]
            tr.log_seen += 1
            self._text(tk + self.tick_offset, f"{ag.name}: {a} -> {bb} [{g}]", "INFO")
        state = c.state
        if tr.state != state:
            tr.state = state
            triggers = self._triggers[tr.index]
            if triggers:
                used = active_trigger_ids(c)
                for trig in triggers:
                    trig.active = id(trig.trigger) in used
            if self.labelled[tr.index]:
                b.label_ticks.append(tick)
                b.labels.append(f"{ag.name}: {state}")
            rows = self._state_rows.setdefault(ag.name, ([], []))
            rows[0].append(tick)
            rows[1].append(state)
        leaf = c.behaviour.leaf()
        if leaf is not tr.leaf:
            tr.leaf = leaf
            tr.aims = tuple(mark for _, mark in leaf.aims)
            b.names_ticks.append(tick)
            b.names.append(leaf.labels)
            b.gains.append(leaf.gains)

    def _sample(self, b: AgentBuffer) -> None:
        """Put the rows not sampled yet into the trail of the run under way: their position
        every ``trail_every`` ticks of the run, a trail row every ``trail_rows`` ticks. (Done
        when rows leave the buffer, and before a run's last point; not every tick.)"""
        rows, every = b.rows, self.trail_every
        n = len(rows) // ROW
        st = b.stretches
        for k in range(0, len(st), 2):  # each stretch of consecutive ticks
            t0, r0 = st[k], st[k + 1]
            r1 = st[k + 3] if k + 3 < len(st) else n
            i = max(r0, b.sampled)
            if i >= r1:
                continue
            run_tick = t0 + (i - r0) - self.tick_offset  # of row i, in the run
            first = i + (-run_tick) % every
            xs = rows[first * ROW : r1 * ROW : every * ROW]
            ys = rows[first * ROW + 1 : r1 * ROW : every * ROW]
            path = b.paths[-1]
            done = len(path) >> 1
            path += chain.from_iterable(zip(xs, ys, strict=True))
            run_tick += first - i
            for j in range(len(xs)):
                if (run_tick + j * every) % self.trail_rows == 0:
                    b.trail += (
                        run_tick + j * every + self.tick_offset,
                        len(b.paths) - 1,
                        done + j + 1,
                    )
        b.sampled = n

    def _text(self, tick: int, text: str, level: str) -> None:
        self._log_rows[0].append(tick)
        self._log_rows[1].append(text)
        self._log_rows[2].append(level)

    def decision(self, tick: int, text: str) -> None:
        """A learner's decision, for the text log."""
        self._text(tick + self.tick_offset, text, "DEBUG")

    def end(self, result: Any = None) -> None:
        """Close the run: the final positions after the last step, the whole trails, the
        outcome. The data goes out at the next :meth:`flush`."""
        tick = (result.ticks if result is not None else self.world.tick) + self.tick_offset
        self._last_tick = tick
        for _, ag, _, b, _, _ in self._live:
            b.finals += (tick, ONLY_POSITION, ag.x, ag.y)  # its command stays
            self._sample(b)
            b.paths[-1] += (ag.x, ag.y)
            b.trail_row(tick)
        for tr in self._tracks:
            if not tr.agent.alive:
                b = tr.buf
                if self.labelled[tr.index]:
                    b.label_ticks.append(tick)
                    b.labels.append(f"{tr.agent.name}: destroyed")
                b.finals += (tick, ONLY_COMMAND, 0.0, 0.0)  # nothing to command
                b.clears.append(tick)
        self._live = []
        for assemblages in self._assemblages:  # runs not recorded record nothing
            for a in assemblages:
                a.record = None
        if result is not None:
            self._text(tick, f"{result.outcome}: {result.reason}", "INFO")

    # -- flushing ---------------------------------------------------------------------------
    def flush(self) -> None:
        """Hand everything buffered to the sink as it was captured; :func:`run_columns` builds
        the columns where the stream lives (in the writer process, by default: off the
        simulation's core)."""
        for b in self.buffers:
            self._sample(b)
        batch = RunBatch(
            dt=self.world.dt,
            spans=self._spans,
            agents=[
                (name, ms, b.take())
                for name, ms, b in zip(self.names, self.speeds, self.buffers, strict=True)
            ],
            states=self._state_rows,
            triggers=[(t.key, t.ticks, t.values) for ts in self._triggers for t in ts if t.ticks],
            log=self._log_rows,
            objects=(self._obj_ticks, self._obj_n, self._obj_xy),
            styles=self.styles,
            headings=self._headings_before,
            states_before=self._states_before,
            replays=self._replays,
        )
        self._headings_before = [ag.heading for ag in self.world.agents]
        self._states_before = [tr.state for tr in self._tracks] or self._states_before
        self._replays = []
        for triggers in self._triggers:
            for trig in triggers:
                trig.ticks, trig.values = [], []
        self._state_rows = {}
        self._log_rows = ([], [], [])
        self._obj_ticks, self._obj_n, self._obj_xy = [], [], []
        self.sink.derive(run_columns, batch)
        self._pending = 0
        self._next_tick = -1  # the rows start afresh
        self._spans = self._spans[-1:]  # the run under way, if any
        self.sink.flush()


def _event_text(e: Any) -> str:
    d = e.details
    if e.kind == "detonate":
        hit = ", ".join(d.get("destroyed") or []) or "nothing"
        return f"{e.agent} detonates (radius {d.get('radius')} m): destroyed {hit}"
    if e.kind == "destroyed":
        return f"{e.agent} is destroyed by {d.get('by')}"
    if e.kind in ("pickup", "drop", "delivered"):
        return f"{e.agent} {e.kind} {d.get('object')}"
    return f"{e.agent}: {e.kind} {d.get('reason', '')}".rstrip()
