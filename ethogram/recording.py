"""Recording runs and learning sessions to rerun: the only module that imports rerun.

A recording tells the whole story of a run and opens laid out (a default blueprint):

- ``/world/map``: the map, in world coordinates (y up: the entity flips rerun's y-down 2D
  view). Static: the world's bounds, walls, obstacles (discs, polygons), the obstacle field's
  box, roads, places. Per tick: each agent (``/world/map/agents/<name>``, moved by a transform)
  with its body labelled by its current state, its sensor range, its command vector and each
  motor schema's weighted vector of the running assemblage (drawn as the distance covered in
  ``ARROW_SECONDS`` = 3 s; an "infinite" repulsion at twice the top speed), the point its
  assemblage aims at (an intercept point, a goal);
  its trail (``/world/map/trails/<name>``: the path since the run began, a point every 5 ticks,
  redrawn every 25 ticks); objects.
- ``/fsa/<agent>``: the agent's state as a ``StateChange`` (a state timeline).
- ``/triggers/<agent>/<NAME>``: each trigger's value when it was evaluated (true/false; triggers
  of inactive states are not evaluated, MissionLab's demand-driven rule, and show no value).
- ``/graph/<fsa>``: each FSA as a graph (states, transitions).
- ``/log``: transitions, effects and, when learning, decisions as a text log.
- ``/learn/...`` (learning): per scenario reward (and its running mean), rewarded, ticks,
  policy changes, alpha, epsilon and every Q value, on the ``scenario`` timeline: the paper's
  Figs. 2 and 3.

Timelines: ``tick`` and ``sim_time``; ``scenario`` when learning. A learning recording replays
chosen scenarios in full (``first``, ``last``, ``every:N``, ``all``) on one continuous ``tick``
timeline, scenario after scenario.

Cost: per-tick data is buffered in plain lists and sent in columns (``send_columns``) every
``flush_every`` ticks and at the end; static geometry is logged once. With recording off no
recorder exists and the tick does no recording work. A run interrupted by Ctrl-C flushes what it
has, so the file stays readable.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ethogram.errors import BadInput
from ethogram.missions.fsa import FSA
from ethogram.sim.obstacles import Disc, Polygon, Segment

__all__ = [
    "LearningRecorder",
    "RecordingError",
    "RunRecorder",
    "ScenarioSelection",
    "blueprint",
    "display_available",
    "open_stream",
    "record_run",
    "record_session",
    "record_study",
    "screenshot",
    "view",
]

APP_ID = "ethogram"
#: Command and schema vectors (m/s) are drawn as the distance they cover in this many seconds.
ARROW_SECONDS = 3.0

# 0xRRGGBBAA colours
_PALETTE = [
    0x1F77B4FF,
    0xD62728FF,
    0x2CA02CFF,
    0xFF7F0EFF,
    0x9467BDFF,
    0x8C564BFF,
    0xE377C2FF,
    0x17BECFFF,
]
_OBSTACLE = 0x6E6E6EFF
_WALL = 0x404040FF
_ROAD = 0xC8B48CFF
_FIELD = 0xA0A0A080
_TRUE = 0x2CA02CFF
_FALSE = 0xB0B0B0FF


class RecordingError(BadInput):
    """A recording that cannot be made or shown (no display, no viewer binary, a bad path)."""


def _rr() -> Any:
    import rerun as rr

    return rr


# -- streams --------------------------------------------------------------------------------------
def display_available() -> bool:
    """Whether a native viewer window could open here (an X11 or Wayland display)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class Stream:
    """A recording stream and where it goes."""

    rec: Any
    path: Path | None
    url: str | None = None
    web_url: str | None = None

    def close(self) -> None:
        rec = self.rec
        rec.flush()
        if self.url is None:
            rec.disconnect()


def open_stream(
    recording_id: str,
    path: Path | None,
    *,
    blueprint_: Any = None,
    view: bool = False,
    serve: bool = False,
    name: str | None = None,
    grpc_port: int = 9876,
    web_port: int = 9090,
) -> Stream:
    """A ``RecordingStream`` with its own ``recording_id``, writing to ``path`` (if given), and
    streaming to a spawned native viewer (``view``) and/or serving the web viewer and a gRPC
    endpoint on localhost (``serve``)."""
    import urllib.parse

    rr = _rr()
    if view:
        if not display_available():
            raise RecordingError(
                "no display for a viewer window (DISPLAY and WAYLAND_DISPLAY are unset): use "
                "--serve for the web viewer, or open the recording later where there is a "
                "display with: ethogram view PATH"
            )
        _viewer()
    if path is None and not view and not serve:
        raise RecordingError("a recording needs a file, --view or --serve")
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)  # no wall-clock timeline: files do not depend on the machine
    sinks: list[Any] = []
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    url = web = None
    if serve:
        try:
            server = rr.GrpcServerSink("127.0.0.1", grpc_port)
        except Exception as e:  # the port is taken, most often
            raise RecordingError(f"cannot serve on port {grpc_port}: {e}") from None
        sinks.append(server)
        url = server.uri
    if view:
        rec.spawn(port=grpc_port + 1, connect=False)
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{grpc_port + 1}/proxy"))
    rec.set_sinks(*sinks, default_blueprint=blueprint_)
    if serve:
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=url)
        web = f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(str(url), safe='')}"
    if name:
        rec.send_recording_name(name)
    return Stream(rec, path, url, web)


def _viewer() -> str:
    """The rerun viewer executable: next to this Python (a virtual environment), or on PATH."""
    import sys

    local = Path(sys.executable).with_name("rerun")
    if local.is_file():
        return str(local)
    exe = shutil.which("rerun")
    if exe is None:
        raise RecordingError("the rerun viewer is not installed (it comes with rerun-sdk)")
    return exe


def view(path: Path, *, serve: bool = False) -> None:
    """Open a recording in the rerun viewer (a window), or serve it to a browser."""
    import subprocess

    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    exe = _viewer()
    if serve:
        subprocess.run([exe, "--serve-web", str(path)], check=False)
        return
    if not display_available():
        raise RecordingError(
            f"no display for a viewer window (DISPLAY and WAYLAND_DISPLAY are unset): serve it "
            f"to a browser with: ethogram view {path} --serve"
        )
    subprocess.Popen([exe, str(path)], start_new_session=True)


def screenshot(
    path: Path, png: Path, *, size: tuple[int, int] = (1600, 900), timeout: float = 120.0
) -> Path:
    """Open a recording in the real viewer and save a screenshot of it (then quit).

    Without a display it runs the viewer under ``xvfb-run`` (Debian packages xvfb, xauth and
    Mesa's drivers); the mouse is moved to a corner first (with ``xdotool`` if present) so no
    hover tooltip lands in the picture.
    """
    import shlex
    import subprocess

    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    exe = _viewer()
    w, h = size
    png.parent.mkdir(parents=True, exist_ok=True)
    cmd = [exe, str(path), "--window-size", f"{w}x{h}", "--screenshot-to", str(png)]
    if display_available():
        argv = cmd
    else:
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            raise RecordingError(
                "no display, and xvfb-run is not installed (Debian: apt-get "
                "install xvfb xauth mesa-vulkan-drivers libgl1-mesa-dri)"
            )
        move = f"xdotool mousemove {w * 2} {h * 2} 2>/dev/null; " if shutil.which("xdotool") else ""
        inner = move + " ".join(shlex.quote(c) for c in cmd)
        argv = [xvfb, "-a", "-s", f"-screen 0 {w * 2}x{h * 2}x24", "sh", "-c", inner]
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise RecordingError(
            f"the viewer did not take the screenshot within {timeout:.0f} s"
        ) from None
    if done.returncode != 0 or not png.is_file():
        tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
        raise RecordingError("the viewer failed to take the screenshot: " + " | ".join(tail))
    return png


# -- geometry helpers -----------------------------------------------------------------------------
def _circle(r: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.c_[r * np.cos(a), r * np.sin(a)]


def _u32(*colors: int) -> np.ndarray:
    """Colours as 0xRRGGBBAA in a uint32 array (a plain list of ints is ambiguous to rerun)."""
    return np.array(colors, dtype=np.uint32)


def _colors(n: int) -> np.ndarray:
    return np.array([_PALETTE[i % len(_PALETTE)] for i in range(n)], dtype=np.uint32)


# -- the blueprint --------------------------------------------------------------------------------
def blueprint(
    world_size: tuple[float, float], fsas: Sequence[str] = (), *, learning: bool = False
) -> Any:
    """The layout a recording opens with: the map beside the FSA state and trigger timelines,
    each FSA as a graph and the log; the learning curves above them when learning."""
    import rerun.blueprint as rrb

    w, h = world_size
    pad = 0.03 * max(w, h)
    graphs = [rrb.GraphView(origin=f"/graph/{f}", name=f"FSA {f}") for f in fsas]
    side = rrb.Vertical(
        rrb.StateTimelineView(origin="/fsa", name="FSA state"),
        rrb.StateTimelineView(origin="/triggers", name="triggers"),
        rrb.Tabs(*graphs, rrb.TextLogView(origin="/log", name="log")),
        row_shares=[1, 2, 2],
    )
    world = rrb.Spatial2DView(
        origin="/world",
        name="map",
        visual_bounds=rrb.VisualBounds2D(x_range=[-pad, w + pad], y_range=[-pad, h + pad]),
    )
    main = rrb.Horizontal(world, side, column_shares=[3, 2])
    # A learning recording opens on the scenario timeline, where its curves live; its replays
    # play on the tick timeline.
    timeline = "scenario" if learning else "tick"
    time = rrb.TimePanel(timeline=timeline, play_state="following", state="collapsed")
    if not learning:
        return rrb.Blueprint(main, time, collapse_panels=True)
    curves = rrb.Horizontal(
        rrb.TimeSeriesView(origin="/learn/reward", name="reward per scenario"),
        rrb.TimeSeriesView(origin="/learn/policy_changes", name="policy changes"),
        rrb.TimeSeriesView(origin="/learn/q", name="Q values"),
        rrb.TimeSeriesView(origin="/learn/schedule", name="alpha, epsilon"),
    )
    return rrb.Blueprint(rrb.Vertical(curves, main, row_shares=[2, 3]), time, collapse_panels=True)


# -- runs -----------------------------------------------------------------------------------------
@dataclass
class _AgentBuffer:
    """One agent's buffered columns: dense per tick, or sparse (on change) where noted."""

    # Dense rows are flat lists of numbers: no object per row for the garbage collector to scan.
    pos: list[float] = field(default_factory=list)  # tick, x, y
    #: tick, command x, y, how many schema vectors
    act: list[float] = field(default_factory=list)
    comp: list[float] = field(default_factory=list)  # x, y of each schema vector
    #: sparse (while aiming, and once when it stops): tick, how many aim points
    aim: list[int] = field(default_factory=list)
    mark: list[float] = field(default_factory=list)  # x, y of each aim point, from the agent
    label_ticks: list[int] = field(default_factory=list)  # sparse: on a state change
    labels: list[str] = field(default_factory=list)
    names_ticks: list[int] = field(default_factory=list)  # sparse: on an assemblage change
    names: list[tuple[str, ...]] = field(default_factory=list)
    #: the path of each run in the buffer (x, y every trail_every ticks); the last is growing
    paths: list[list[float]] = field(default_factory=lambda: [[]])
    #: trail rows (every trail_rows ticks): tick, which path, how many of its points
    trail: list[int] = field(default_factory=list)

    def trail_row(self, tick: int) -> None:
        self.trail += (tick, len(self.paths) - 1, len(self.paths[-1]) >> 1)

    def clear(self) -> None:
        """Forget what was sent; the path under way stays (its run goes on)."""
        for k, v in self.__dict__.items():
            if k != "paths":
                v.clear()
        del self.paths[:-1]


class RunRecorder:
    """Records one :class:`~ethogram.missions.runtime.Runtime`'s runs (a tick observer).

    ``static()`` logs what does not change; each run must be framed by :meth:`begin` and
    :meth:`end`.
    ``tick_offset`` places a run on a continuous tick timeline (a learning session's replays).

    Per tick it only appends floats to lists; what changes rarely (state labels, the running
    assemblage's member names, trigger values, the trail) is kept only when it changes, and
    everything goes out in columns at :meth:`flush`: every ``flush_every`` ticks, and when the
    owner of the recorder says so (at the end of a recorded run or session, or on Ctrl-C).

    A trail is one entity per agent whose rows are the path so far (a point every
    ``trail_every`` ticks, a row every ``trail_rows`` ticks and at the end of the run): the
    viewer shows the latest row, so a replay's trail starts afresh.
    """

    def __init__(
        self,
        rec: Any,
        runtime: Any,
        *,
        flush_every: int = 2000,
        trail_every: int = 5,
        trail_rows: int = 25,
    ) -> None:
        self.rr = _rr()
        self.rec = rec
        self.rt = runtime
        self.world = runtime.world
        self.flush_every = flush_every
        self.trail_every = trail_every
        self.trail_rows = trail_rows
        self.names = [a.name for a in self.world.agents]
        self.speeds = [a.spec.max_speed for a in self.world.agents]
        self.buffers = [_AgentBuffer() for _ in self.names]
        self.tick_offset = 0
        self.scenario: int | None = None
        #: The runs the buffers hold: (first tick, tick offset, scenario), in tick order.
        self._spans: list[tuple[int, int, int | None]] = []
        self._last_tick = -1
        self._pending = 0
        #: Time columns built during a flush, by their ticks (agents share theirs).
        self._indexes: dict[bytes, list[Any]] = {}
        for c in runtime.controllers:
            _keep(c.behaviour)
        #: Per agent, the named triggers its behaviour can evaluate (the others never change).
        self._used = [_used_triggers(c) for c in runtime.controllers]
        self._triggers = [list(used.values()) for used in self._used]
        self._trigger_keys = [
            [f"{name}/{tname}" for tname in used]
            for name, used in zip(self.names, self._used, strict=True)
        ]
        self._state_rows: dict[str, tuple[list[int], list[str]]] = {}
        self._trig_rows: dict[str, tuple[list[int], list[str]]] = {}
        self._log_rows: tuple[list[int], list[str], list[str]] = ([], [], [])
        self._obj_ticks: list[int] = []
        self._obj_n: list[int] = []
        self._obj_xy: list[float] = []  # x, y of each free object, flat

    # -- static -----------------------------------------------------------------------------
    def static(self) -> None:
        """Log what never changes: the map's geometry, styles, state sets, the FSA graphs."""
        rr, rec, world = self.rr, self.rec, self.world
        w, h = world.spec.size
        # Rerun's 2D views point y down (image coordinates); the world's y points up.
        rec.log("world/map", rr.Transform3D(translation=[0, h, 0], scale=[1, -1, 1]), static=True)
        rec.log(
            "world/map/bounds",
            rr.LineStrips2D(
                [[[0, 0], [w, 0], [w, h], [0, h], [0, 0]]], colors=_u32(0x00000040), radii=[0.05]
            ),
            static=True,
        )
        discs = [o for o in world.statics if isinstance(o, Disc)]
        if discs:
            rec.log(
                "world/map/obstacles/discs",
                rr.Points2D(
                    [[d.x, d.y] for d in discs],
                    radii=[d.r for d in discs],
                    colors=_u32(*[_OBSTACLE] * len(discs)),
                ),
                static=True,
            )
        polys = [o for o in world.statics if isinstance(o, Polygon)]
        if polys:
            rec.log(
                "world/map/obstacles/polygons",
                rr.LineStrips2D(
                    [[*p.ring, p.ring[0]] for p in polys],
                    colors=_u32(*[_OBSTACLE] * len(polys)),
                    radii=[0.15],
                ),
                static=True,
            )
        walls = [o for o in world.statics if isinstance(o, Segment)]
        if walls:
            rec.log(
                "world/map/walls",
                rr.LineStrips2D(
                    [[s.a, s.b] for s in walls],
                    radii=[s.radius for s in walls],
                    colors=_u32(*[_WALL] * len(walls)),
                ),
                static=True,
            )
        for f in world.spec.fields:
            x0, y0, x1, y1 = f.region
            rec.log(
                f"world/map/fields/{f.name}",
                rr.Boxes2D(
                    mins=[[x0, y0]],
                    sizes=[[x1 - x0, y1 - y0]],
                    colors=_u32(_FIELD),
                    labels=[f"{f.name}: {f.coverage:.0%} coverage"],
                ),
                static=True,
            )
        for r in world.spec.roads:
            rec.log(
                f"world/map/roads/{r.name}",
                rr.LineStrips2D(
                    [list(r.points)], radii=[r.width / 2], colors=_u32(_ROAD), labels=[r.name]
                ),
                static=True,
            )
        if world.spec.places:
            rec.log(
                "world/map/places",
                rr.Points2D(
                    [p for _, p in world.spec.places],
                    labels=[n for n, _ in world.spec.places],
                    radii=[0.3],
                    colors=_u32(0x000000A0),
                ),
                static=True,
            )
        if world.objects:
            rec.log(
                "world/map/objects",
                rr.Points2D.from_fields(radii=[0.3], colors=_u32(0xE8A317FF)),
                static=True,
            )
        cols = _colors(len(self.names))
        for i, ag in enumerate(world.agents):
            base = f"world/map/agents/{ag.name}"
            c = int(cols[i])
            # Static: only what never changes. A component logged static shadows its values on
            # the timelines, so the changing ones (vectors, positions, labels) are never static.
            rec.log(
                f"{base}/body",
                rr.Points2D([[0, 0]], radii=[ag.spec.radius], colors=_u32(c), show_labels=True),
                static=True,
            )
            if ag.spec.sensor is not None:
                rec.log(
                    f"{base}/sensor",
                    rr.LineStrips2D(
                        [_circle(ag.spec.sensor.range)],
                        colors=_u32(c & 0xFFFFFF00 | 0x30),
                        radii=[0.05],
                    ),
                    static=True,
                )
            rec.log(
                f"{base}/command",
                rr.Arrows2D.from_fields(colors=_u32(c), radii=[0.08]),
                static=True,
            )
            rec.log(
                f"{base}/schemas",
                rr.Arrows2D.from_fields(radii=[0.05], show_labels=False),
                static=True,
            )
            rec.log(
                f"{base}/aim",
                rr.Points2D.from_fields(radii=[0.35], colors=_u32(0xFF00FFFF)),
                static=True,
            )
            rec.log(
                f"world/map/trails/{ag.name}",
                rr.LineStrips2D.from_fields(colors=_u32(c & 0xFFFFFF00 | 0x90), radii=[0.08]),
                static=True,
            )
        for ag, c in zip(world.agents, self.rt.controllers, strict=True):
            b = c.behaviour
            if isinstance(b, FSA):
                states = list(self.rt.mission.model.fsa[b.name].states)
            else:  # a Q coordinator: its actions are its states
                states = list(getattr(b, "action_names", [b.name]))
            rec.log(
                f"fsa/{ag.name}", rr.StateConfiguration(values=states, labels=states), static=True
            )
            for tname in self._used[ag.index]:
                rec.log(
                    f"triggers/{ag.name}/{tname}",
                    rr.StateConfiguration(values=["true", "false"], colors=_u32(_TRUE, _FALSE)),
                    static=True,
                )
        self._log_graphs()

    def _log_graphs(self) -> None:
        rr, model = self.rr, self.rt.mission.model
        for fname, spec in model.fsa.items():
            ids = list(spec.states)
            labels = []
            for s, st in spec.states.items():
                run = st.run or "Stop"
                mark = " (final)" if st.final else (" (start)" if s == spec.start else "")
                labels.append(f"{s}{mark}" if run == s else f"{s}: {run}{mark}")
            edges = [(s, tr.to) for s, st in spec.states.items() for tr in st.go]
            self.rec.log(
                f"graph/{fname}", rr.GraphNodes(ids, labels=labels, show_labels=True), static=True
            )
            if edges:
                self.rec.log(
                    f"graph/{fname}", rr.GraphEdges(edges, graph_type="directed"), static=True
                )

    # -- a run ------------------------------------------------------------------------------
    def begin(self, tick_offset: int = 0, scenario: int | None = None) -> None:
        """Frame a run: its ticks start at ``tick_offset`` on the ``tick`` timeline (after the
        previous run's, or the buffers are flushed first)."""
        if tick_offset <= self._last_tick:  # the tick timeline goes back: a new batch
            self.flush()
            self._spans = []
        self.tick_offset = tick_offset
        self.scenario = scenario
        self._spans.append((tick_offset, tick_offset, scenario))
        n = len(self.names)
        self._last_state: list[str | None] = [None] * n
        self._leaf: list[Any] = [None] * n
        #: per agent: each trigger's last known value; the last tick's values (None: not evaluated)
        self._trig_last: list[list[bool | None]] = [[None] * len(t) for t in self._triggers]
        self._trig_raw: list[list[bool | None]] = [[None] * len(t) for t in self._triggers]
        self._log_seen = [0] * n
        self._events_seen = 0
        self._aiming = [False] * n
        for b in self.buffers:  # no trail, no aim: a replay does not show the previous one's
            b.paths.append([])
            b.trail_row(tick_offset)
            b.aim += (tick_offset, 0)
        self._gone: set[int] = set()
        if scenario is not None:
            self._text(tick_offset, f"scenario {scenario}: replay starts", "INFO")

    def on_tick(self, world: Any) -> None:
        t = world.tick
        tick = t + self.tick_offset
        self._last_tick = tick
        trail = t % self.trail_every == 0
        controllers = self.rt.controllers
        gone = self._gone
        for i, ag in enumerate(world.agents):
            if i in gone:
                continue
            c = controllers[i]
            b = self.buffers[i]
            x, y = ag.x, ag.y
            b.pos += (tick, x, y)
            if c.started:
                # The state, hence the running assemblage, changes only with a logged transition.
                if self._log_seen[i] != len(c.log) or self._leaf[i] is None:
                    self._state_changed(i, ag, c, tick)
                leaf = self._leaf[i]
                last = leaf.last
                b.comp += last
                b.act += (tick, ag.cmd_x, ag.cmd_y, len(last) >> 1)
                marks = leaf.markers(ag.percept) if leaf.aims and ag.active else ()
                if marks:
                    for _, mx, my in marks:
                        b.mark += (mx - x, my - y)
                    b.aim += (tick, len(marks))
                    self._aiming[i] = True
                elif self._aiming[i]:  # it stopped aiming: clear the point
                    b.aim += (tick, 0)
                    self._aiming[i] = False
            else:
                b.act += (tick, ag.cmd_x, ag.cmd_y, 0)
            if trail:
                b.paths[-1] += (x, y)
                if t % self.trail_rows == 0:
                    b.trail_row(tick)
            # each trigger's value if evaluated this tick (None if not), kept when it changes
            stamp = ag.percept.stamp
            values = [tg._value if tg._tick == stamp else None for tg in self._triggers[i]]
            if values != self._trig_raw[i]:
                self._trig_raw[i] = values
                self._triggers_changed(i, tick, values)
            if not ag.alive:  # its trail ends here
                gone.add(i)
                if not trail:
                    b.paths[-1] += (x, y)
                b.trail_row(tick)
        ev = world.events
        while self._events_seen < len(ev):
            e = ev[self._events_seen]
            self._events_seen += 1
            self._text(e.tick + self.tick_offset, _event_text(e), "WARN")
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

    def _triggers_changed(self, i: int, tick: int, values: list[bool | None]) -> None:
        seen = self._trig_last[i]
        for key, v, old in zip(self._trigger_keys[i], values, seen, strict=True):
            if v is not None and v is not old:
                rows = self._trig_rows.setdefault(key, ([], []))
                rows[0].append(tick)
                rows[1].append("true" if v else "false")
        # a trigger not evaluated this tick keeps its last value
        self._trig_last[i] = [old if v is None else v for v, old in zip(values, seen, strict=True)]

    def _state_changed(self, i: int, ag: Any, c: Any, tick: int) -> None:
        """Agent ``i`` made transitions (or started): log them, its new state and assemblage."""
        log = c.log
        while self._log_seen[i] < len(log):
            tk, a, bb, g = log[self._log_seen[i]]
            self._log_seen[i] += 1
            self._text(tk + self.tick_offset, f"{ag.name}: {a} -> {bb} [{g}]", "INFO")
        b = self.buffers[i]
        state = c.state
        if self._last_state[i] != state:
            self._last_state[i] = state
            b.label_ticks.append(tick)
            b.labels.append(f"{ag.name}: {state}")
            rows = self._state_rows.setdefault(ag.name, ([], []))
            rows[0].append(tick)
            rows[1].append(state.split("/")[0] if isinstance(c.behaviour, FSA) else state)
        leaf = c.behaviour.leaf()
        if leaf is not self._leaf[i]:
            self._leaf[i] = leaf
            b.names_ticks.append(tick)
            b.names.append(leaf.labels)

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
        for i, ag in enumerate(self.world.agents):
            if i in self._gone:
                continue
            b = self.buffers[i]
            b.pos += (tick, ag.x, ag.y)  # where the last step left it; its command stays
            b.paths[-1] += (ag.x, ag.y)
            b.trail_row(tick)
        for i, ag in enumerate(self.world.agents):
            if not ag.alive:
                b = self.buffers[i]
                b.label_ticks.append(tick)
                b.labels.append(f"{ag.name}: destroyed")
                b.act += (tick, 0.0, 0.0, 0)  # nothing to command any more
                b.aim += (tick, 0)
        if result is not None:
            self._text(tick, f"{result.outcome}: {result.reason}", "INFO")

    # -- flushing ---------------------------------------------------------------------------
    def _index(self, ticks: Sequence[int]) -> list[Any]:
        """The time columns of buffered rows: ``tick``; ``sim_time`` and ``scenario`` from the
        run each tick belongs to."""
        rr = self.rr
        t = np.asarray(ticks, dtype=np.int64)
        key = t.tobytes()  # agents alive together share their dense rows' ticks
        if key in self._indexes:
            return self._indexes[key]
        starts = np.asarray([s[0] for s in self._spans], dtype=np.int64)
        run = np.searchsorted(starts, t, side="right") - 1
        offsets = np.asarray([s[1] for s in self._spans], dtype=np.int64)[run]
        idx = [
            rr.TimeColumn("tick", sequence=t),
            rr.TimeColumn("sim_time", duration=(t - offsets) * self.world.dt),
        ]
        scenarios = [s[2] for s in self._spans]
        if all(s is not None for s in scenarios):
            idx.append(rr.TimeColumn("scenario", sequence=np.asarray(scenarios)[run]))
        self._indexes[key] = idx
        return idx

    def flush(self) -> None:
        """Send everything buffered, in columns."""
        rr, rec = self.rr, self.rec
        self._indexes = {}
        for name, ms, b in zip(self.names, self.speeds, self.buffers, strict=True):
            base = f"world/map/agents/{name}"
            if b.pos:
                pos = np.array(b.pos, dtype=np.float64).reshape(-1, 3)
                xyz = np.zeros((len(pos), 3), dtype=np.float32)  # rerun's own precision
                xyz[:, :2] = pos[:, 1:]
                rec.send_columns(
                    base,
                    indexes=self._index(pos[:, 0].astype(np.int64)),
                    columns=rr.Transform3D.columns(translation=xyz),
                )
            if b.act:
                act = np.array(b.act, dtype=np.float64).reshape(-1, 4)
                idx = self._index(act[:, 0].astype(np.int64))
                comp_n = act[:, 3].astype(np.int64)
                # Vectors are drawn as the distance they would cover in ARROW_SECONDS.
                cmd = (act[:, 1:3] * ARROW_SECONDS).astype(np.float32)
                rec.send_columns(
                    f"{base}/command", indexes=idx, columns=rr.Arrows2D.columns(vectors=cmd)
                )
                comp = np.asarray(b.comp, dtype=np.float64).reshape(-1, 2) * (ms * ARROW_SECONDS)
                # a repulsion inside a safety margin is "infinite" (1e9): draw it at twice the
                # top speed, so one arrow does not swallow the map
                norm = np.hypot(comp[:, 0], comp[:, 1])
                cap = 2 * ms * ARROW_SECONDS
                big = norm > cap
                comp[big] *= (cap / norm[big])[:, None]
                rec.send_columns(
                    f"{base}/schemas",
                    indexes=idx,
                    columns=rr.Arrows2D.columns(vectors=comp.astype(np.float32)).partition(comp_n),
                )
            if b.aim:
                aim = np.array(b.aim, dtype=np.int64).reshape(-1, 2)
                mark = np.asarray(b.mark, dtype=np.float32).reshape(-1, 2)
                rec.send_columns(
                    f"{base}/aim",
                    indexes=self._index(aim[:, 0]),
                    columns=rr.Points2D.columns(positions=mark).partition(aim[:, 1]),
                )
            if b.label_ticks:
                rec.send_columns(
                    f"{base}/body",
                    indexes=self._index(b.label_ticks),
                    columns=rr.Points2D.columns(labels=b.labels),
                )
            if b.names_ticks:
                flat = [n for names in b.names for n in names]
                rec.send_columns(
                    f"{base}/schemas",
                    indexes=self._index(b.names_ticks),
                    columns=rr.Arrows2D.columns(labels=flat).partition([len(n) for n in b.names]),
                )
            if b.trail:
                rows = np.array(b.trail, dtype=np.int64).reshape(-1, 3)
                strips, one = _prefix_strips(b.paths, rows[:, 1], rows[:, 2])
                rec.send_columns(
                    f"world/map/trails/{name}",
                    indexes=self._index(rows[:, 0]),
                    columns=rr.LineStrips2D.columns(strips=strips).partition(one),
                )
            b.clear()
        for name, (ticks, states) in self._state_rows.items():
            rec.send_columns(
                f"fsa/{name}",
                indexes=self._index(ticks),
                columns=rr.StateChange.columns(state=states),
            )
        self._state_rows = {}
        for key, (ticks, values) in self._trig_rows.items():
            rec.send_columns(
                f"triggers/{key}",
                indexes=self._index(ticks),
                columns=rr.StateChange.columns(state=values),
            )
        self._trig_rows = {}
        ticks, texts, levels = self._log_rows
        if ticks:
            rec.send_columns(
                "log",
                indexes=self._index(ticks),
                columns=rr.TextLog.columns(text=texts, level=levels),
            )
        self._log_rows = ([], [], [])
        if self._obj_ticks:
            xy = np.asarray(self._obj_xy, dtype=np.float64).reshape(-1, 2)
            rec.send_columns(
                "world/map/objects",
                indexes=self._index(self._obj_ticks),
                columns=rr.Points2D.columns(positions=xy).partition(self._obj_n),
            )
            self._obj_ticks, self._obj_n, self._obj_xy = [], [], []
        self._pending = 0
        self._spans = self._spans[-1:]  # the run under way, if any


def _prefix_strips(
    paths: Sequence[list[float]], which: np.ndarray, count: np.ndarray
) -> tuple[Any, np.ndarray]:
    """Line strips, one per row ``k``: the first ``count[k]`` points of ``paths[which[k]]`` (rows
    with fewer than 2 points have none), as one Arrow array (rerun converts a list of strips one
    by one, in Python), and each row's number of strips (0 or 1)."""
    import pyarrow as pa

    arrays = [np.asarray(p, dtype=np.float32).reshape(-1, 2) for p in paths]
    one = (count >= 2).astype(np.int64)
    kept = [arrays[w][:c] for w, c in zip(which, count, strict=True) if c >= 2]
    points = np.concatenate(kept) if kept else np.zeros((0, 2), np.float32)
    offsets = np.zeros(len(kept) + 1, dtype=np.int32)
    np.cumsum([len(s) for s in kept], out=offsets[1:])
    dtype = _rr().components.LineStrip2DBatch._ARROW_DATATYPE
    inner = pa.FixedSizeListArray.from_arrays(pa.array(points.ravel()), type=dtype.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets), inner, type=dtype), one


def _used_triggers(controller: Any) -> dict[str, Any]:
    """The controller's named triggers that its behaviour (FSA, sub-FSAs, Q coordinator) uses."""
    seen: set[int] = set()

    def triggers_of(t: Any) -> None:
        if id(t) in seen:
            return
        seen.add(id(t))
        for ch in t.children():
            triggers_of(ch)

    def walk(b: Any) -> None:
        if isinstance(b, FSA):
            for st in b.states.values():
                for guard, _, _ in st.transitions:
                    triggers_of(guard)
                walk(st.behaviour)
        elif hasattr(b, "vector"):  # a Q coordinator
            for t in b.vector.triggers:
                triggers_of(t)
            for term in b.reward.terms:
                if term.guard is not None:
                    triggers_of(term.guard)
            for a in b.actions:
                walk(a)

    walk(controller.behaviour)
    return {n: t for n, t in controller.triggers.items() if id(t) in seen}


def _keep(behaviour: Any) -> None:
    """Ask every assemblage under a behaviour to keep its members' vectors."""
    from ethogram.assemblages import Assemblage

    if isinstance(behaviour, Assemblage):
        behaviour.keep = True
    elif isinstance(behaviour, FSA):
        for st in behaviour.states.values():
            _keep(st.behaviour)
    else:
        for a in getattr(behaviour, "actions", ()):
            _keep(a)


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


# -- learning -------------------------------------------------------------------------------------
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


class LearningRecorder:
    """Records a learning session: per-scenario curves, replays of chosen scenarios."""

    def __init__(
        self, rec: Any, session: Any, selection: ScenarioSelection, window: int = 10
    ) -> None:
        self.rr = _rr()
        self.rec = rec
        self.session = session
        self.selection = selection
        self.window = window
        self.world = RunRecorder(rec, session.runtime)
        self.offset = 0
        self._rows: list[Any] = []
        self._rewards: list[float] = []

    def static(self) -> None:
        rr, rec, s = self.rr, self.rec, self.session
        self.world.static()
        rec.log(
            "learn/reward/reward",
            rr.SeriesLines(names=["reward"], colors=_u32(0x1F77B480)),
            static=True,
        )
        rec.log(
            "learn/reward/smoothed",
            rr.SeriesLines(
                names=[f"running mean ({self.window})"], colors=_u32(0x1F77B4FF), widths=[2.5]
            ),
            static=True,
        )
        rec.log("learn/policy_changes", rr.SeriesLines(names=["policy changes"]), static=True)
        rec.log("learn/schedule/alpha", rr.SeriesLines(names=["alpha"]), static=True)
        rec.log("learn/schedule/epsilon", rr.SeriesLines(names=["epsilon"]), static=True)
        for st in s.states:
            for a in s.learn.actions:
                rec.log(f"learn/q/{st}/{a}", rr.SeriesLines(names=[f"Q({st}, {a})"]), static=True)

    def observer(self, k: int) -> RunRecorder | None:
        """The tick observer for scenario ``k`` (0-based) if it is replayed, else None."""
        if not self.selection.wants(k + 1, self.session.scenarios):
            return None
        self.world.begin(self.offset, k + 1)
        return self.world

    def after(self, k: int, row: Any, result: Any, replayed: bool) -> None:
        """Scenario ``k`` is done: its metrics row (and the replay's end)."""
        if replayed:
            for d in self.session.coordinator.stats.log:
                self.world.decision(
                    d.tick,
                    f"decision: state {self.session.states[d.state]} "
                    f"-> {self.session.learn.actions[d.action]}"
                    f"{' (explored)' if d.explored else ''}",
                )
            self.world.end(result)
            self.offset += result.ticks + 1
        self._rows.append(row)
        if len(self._rows) >= 200:
            self.flush()

    def flush(self) -> None:
        rr, rec = self.rr, self.rec
        rows = self._rows
        if not rows:
            return
        sc = np.asarray([r.scenario for r in rows], dtype=np.int64)
        idx = [rr.TimeColumn("scenario", sequence=sc)]

        def col(path: str, values: Iterable[float]) -> None:
            rec.send_columns(
                path,
                indexes=idx,
                columns=rr.Scalars.columns(scalars=np.asarray(list(values), dtype=np.float64)),
            )

        col("learn/reward/reward", (r.reward for r in rows))
        smooth = []
        for r in rows:
            self._rewards.append(r.reward)
            tail = self._rewards[-self.window :]
            smooth.append(sum(tail) / len(tail))
        col("learn/reward/smoothed", smooth)
        col("learn/rewarded", (float(r.rewarded) for r in rows))
        col("learn/ticks", (r.ticks for r in rows))
        col("learn/policy_changes", (r.policy_changes for r in rows))
        col("learn/schedule/alpha", (r.alpha for r in rows))
        col("learn/schedule/epsilon", (r.epsilon for r in rows))
        s = self.session
        n_a = len(s.learn.actions)
        for i, st in enumerate(s.states):
            for j, a in enumerate(s.learn.actions):
                col(f"learn/q/{st}/{a}", (r.q[i * n_a + j] for r in rows))
        self._rows = []

    def close(self) -> None:
        self.flush()
        self.world.flush()


# -- recorded runs and sessions --------------------------------------------------------------------
def _recording_id(kind: str, name: str, seed: int) -> str:
    import uuid

    return f"{kind}-{name}-seed{seed}-{uuid.uuid4().hex[:8]}"


def record_run(
    runtime: Any,
    path: Path | None,
    *,
    ticks: int | None = None,
    episode: int = 0,
    view: bool = False,
    serve: bool = False,
    port: int = 9876,
) -> tuple[Any, Stream]:
    """Run ``runtime`` once, recorded. The stream stays open when serving (close it)."""
    stream = open_stream(
        _recording_id("run", runtime.mission.name, runtime.seed),
        path,
        blueprint_=blueprint(runtime.spec.size, list(runtime.mission.model.fsa)),
        view=view,
        serve=serve,
        grpc_port=port,
        web_port=port + 1,
        name=f"{runtime.mission.name} (seed {runtime.seed})",
    )
    rec = RunRecorder(stream.rec, runtime)
    rec.static()
    rec.begin()
    result = None
    try:
        result = runtime.run(episode=episode, ticks=ticks, observer=rec)
    finally:  # a Ctrl-C still leaves a readable recording of what happened
        rec.end(result)
        rec.flush()
        stream.rec.flush()
        if not serve:
            stream.close()
    return result, stream


def record_session(
    session: Any,
    path: Path | None,
    selection: ScenarioSelection,
    *,
    progress: Any = None,
    view: bool = False,
    serve: bool = False,
    port: int = 9876,
) -> tuple[Any, Stream]:
    """Run a learning session, recorded (curves per scenario, chosen replays)."""
    stream = open_stream(
        _recording_id("learn", session.mission.name, session.seed),
        path,
        blueprint_=blueprint(
            session.runtime.spec.size, list(session.mission.model.fsa), learning=True
        ),
        view=view,
        serve=serve,
        grpc_port=port,
        web_port=port + 1,
        name=f"learning {session.mission.name} (seed {session.seed})",
    )
    rec = LearningRecorder(stream.rec, session, selection)
    rec.static()
    try:
        result = session.run(progress, recorder=rec)
    finally:
        rec.close()
        stream.rec.flush()
        if not serve:
            stream.close()
    return result, stream


def record_study(res: Any, path: Path) -> Path:
    """An experiment's study (Figs. 5 and 6) as a recording: per cell, on the ``cell``
    timeline, the scenarios to convergence (all sessions, a session that never converged at its
    length; and the converged ones only) and the successful intercepts (% of scenarios rewarded),
    each with its mean and mean ± one standard deviation; the cells' values in the text log."""
    import rerun.blueprint as rrb

    rr = _rr()
    series = rrb.Horizontal(
        rrb.TimeSeriesView(origin="/study/convergence", name="scenarios to convergence"),
        rrb.TimeSeriesView(origin="/study/intercepts", name="successful intercepts (%)"),
    )
    bp = rrb.Blueprint(
        rrb.Vertical(series, rrb.TextLogView(origin="/log", name="cells"), row_shares=[3, 1]),
        collapse_panels=True,
    )
    stream = open_stream(
        _recording_id("experiment", res.mission, res.seed),
        path,
        blueprint_=bp,
        name=f"experiment {res.mission} (seed {res.seed})",
    )
    rec = stream.rec
    for group, label, color in (
        ("convergence/all", "all sessions", 0x1F77B4),
        ("convergence/converged", "converged sessions only", 0x9467BD),
        ("intercepts", "successful intercepts", 0xFF7F0E),
    ):
        rec.log(
            f"study/{group}/mean",
            rr.SeriesLines(names=[label], widths=[2.5], colors=_u32(color << 8 | 0xFF)),
            static=True,
        )
        for side in ("low", "high"):
            rec.log(
                f"study/{group}/{side}",
                rr.SeriesLines(
                    names=[f"{label} {'-' if side == 'low' else '+'} s.d."],
                    colors=_u32(color << 8 | 0x70),
                ),
                static=True,
            )
    for c in res.summary:
        rec.set_time("cell", sequence=c.cell)
        values = ", ".join(f"{k}={v}" for k, v in c.values.items())
        rec.log(
            "log",
            rr.TextLog(
                f"cell {c.cell}: {values}: {c.converged}/{c.sessions} converged, "
                f"{100 * c.success_mean:.1f} % intercepts"
            ),
        )
        for group, mean, std, scale in (
            ("convergence/all", c.censored_mean, c.censored_std, 1.0),
            ("convergence/converged", c.converged_mean, c.converged_std, 1.0),
            ("intercepts", c.success_mean, c.success_std, 100.0),
        ):
            if mean is None:
                continue
            m, s = scale * mean, scale * (std or 0.0)
            rec.log(f"study/{group}/mean", rr.Scalars(m))
            rec.log(f"study/{group}/low", rr.Scalars(m - s))
            rec.log(f"study/{group}/high", rr.Scalars(m + s))
    stream.close()
    return path
