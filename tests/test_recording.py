"""Recordings: what a run and a learning session write to rerun, read back with RrdReader; the
CLI's recording flags; a Ctrl-C mid-run; the real viewer under Xvfb."""

from __future__ import annotations

import bisect
import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from limits import HANG_S, free_port

import ethogram
from ethogram.recording import ScenarioSelection
from ethogram.sim.drive import wrap_angle

rerun_chunk = pytest.importorskip("rerun.chunk")


def chunks(path: Path) -> list:
    store = rerun_chunk.RrdReader(str(path)).stream().collect()
    return list(store.stream())


def column(path: Path, entity: str, component: str, index: str = "tick") -> tuple[list, list]:
    """``(times, values)`` of a temporal component on timeline ``index``, in time order."""
    ticks, values = [], []
    for ch in chunks(path):
        if ch.entity_path == entity and not ch.is_static:
            rb = ch.to_record_batch()
            if component in rb.schema.names:
                ticks += rb.column(index).to_pylist()
                values += rb.column(component).to_pylist()
    order = sorted(range(len(ticks)), key=ticks.__getitem__)
    return [ticks[i] for i in order], [values[i] for i in order]


@pytest.fixture(scope="module")
def run_rrd(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    result = ethogram.run("intercept", seed=1, record=path)
    return path, result.as_dict()


def test_a_run_recording_has_the_map_the_timelines_and_the_fsa(run_rrd) -> None:
    path, _ = run_rrd
    entities = {c.entity_path for c in chunks(path)}
    for e in [
        "/world/map/bounds",
        "/world/map/obstacles/discs",
        "/world/map/fields/field",
        "/world/map/roads/main",
        "/world/map/agents/mine",
        "/world/map/agents/mine/body",
        "/world/map/agents/mine/sensor",
        "/world/map/agents/mine/command",
        "/world/map/agents/mine/schemas",
        "/world/map/agents/mine/aim",
        "/world/map/trails/mine",
        "/fsa/mine",
        "/fsa/tank",
        "/triggers/mine/NEAR",
        "/triggers/mine/CAN_INTERCEPT",
        "/graph/hunt",
        "/graph/drive",
        "/log",
    ]:
        assert e in entities, e
    timelines = set()
    for c in chunks(path):
        if c.entity_path == "/world/map/agents/mine" and not c.is_static:
            timelines |= set(c.to_record_batch().schema.names)
    assert {"tick", "sim_time"} <= timelines
    assert "log_time" not in timelines  # files do not depend on the wall clock


def test_recorded_positions_equal_the_runs_positions(run_rrd) -> None:
    path, result = run_rrd
    for name in ("mine", "tank"):
        ticks, tr = column(path, f"/world/map/agents/{name}", "Transform3D:translation")
        assert ticks[0] == 0
        # a destroyed agent's last frame is the tick it was destroyed in
        destroyed = [
            e["tick"]
            for e in result["events"]
            if e["kind"] in ("destroyed", "detonate") and e["agent"] == name
        ]
        assert ticks[-1] == (destroyed[0] if destroyed else result["ticks"])
        x, y, _ = tr[-1][0]
        # the final position after the last step, stored as float32
        assert (x, y) == pytest.approx(tuple(result["agents"][name]["position"]), abs=1e-4)
    # the mine's start
    ticks, tr = column(path, "/world/map/agents/mine", "Transform3D:translation")
    assert tr[0][0][:2] == pytest.approx([50.0, 30.0])


def joined(pieces: list) -> list:
    """A trail row's pieces (each starts where the one before ends) as one path."""
    return [*pieces[0], *(p for piece in pieces[1:] for p in piece[1:])] if pieces else []


def test_the_trail_is_the_path_so_far(run_rrd) -> None:
    path, _ = run_rrd
    pos_ticks, tr = column(path, "/world/map/agents/tank", "Transform3D:translation")
    at = {t: v[0][:2] for t, v in zip(pos_ticks, tr, strict=True)}
    ticks, strips = column(path, "/world/map/trails/tank", "LineStrips2D:strips")
    assert ticks[0] == 0 and strips[0] == []  # a run starts with no trail
    assert ticks[-1] == pos_ticks[-1]  # and ends with the whole path, to the final position
    last = joined(strips[-1])
    assert last[-1] == pytest.approx(at[ticks[-1]], abs=1e-4)
    # a point every 5 ticks: where the agent was at those ticks
    for k, xy in enumerate(last[:-1]):
        assert xy == pytest.approx(at[5 * k], abs=1e-4)
    # each row extends the previous one
    rows = [joined(s) for s in strips if s]
    assert all(b[: len(a)] == a for a, b in itertools.pairwise(rows))
    # drawn in pieces that fade in: the oldest faintest, the newest in the agent's colour
    _, colors = column(path, "/world/map/trails/tank", "LineStrips2D:colors")
    alpha = [c & 0xFF for c in colors[-1]]
    assert len(alpha) == len(strips[-1]) > 1
    assert alpha == sorted(alpha) and alpha[0] < 0x40 and alpha[-1] == 0xFF


def test_the_state_timeline_matches_the_transitions(run_rrd) -> None:
    path, result = run_rrd
    for name in ("mine", "tank"):
        ticks, states = column(path, f"/fsa/{name}", "StateChange:state")
        transitions = result["agents"][name]["transitions"]
        start = states[0][0]
        assert ticks[0] == 0
        assert list(zip(ticks[1:], [s[0] for s in states[1:]], strict=True)) == [
            (t["tick"], t["to"]) for t in transitions
        ]
        assert start in ("WAIT", "DRIVE")


def test_trigger_values_are_recorded_when_they_change(run_rrd) -> None:
    path, _ = run_rrd
    ticks, values = column(path, "/triggers/mine/NEAR", "StateChange:state")
    assert values[0] == ["false"] and values[-1] == ["true"]
    near_tick = ticks[-1]
    ticks, states = column(path, "/fsa/mine", "StateChange:state")
    assert states[-1] == ["TERMINATE"] and ticks[-1] == near_tick


def state_at(ticks: list, states: list, tick: int) -> str:
    """The state of a ``StateChange`` column at ``tick``."""
    return [s[0] for t, s in zip(ticks, states, strict=True) if t <= tick][-1]


def test_a_trigger_has_no_value_while_no_active_state_uses_it(tmp_path: Path) -> None:
    # patrol: each AT_X is a guard of one state only; its lane ends once that state is left
    path = tmp_path / "patrol.rrd"
    ethogram.run("patrol", ticks=700, record=path)
    fsa_ticks, states = column(path, "/fsa/alpha", "StateChange:state")
    for point, state in [("B", "GO_B"), ("C", "GO_C")]:
        ticks, values = column(path, f"/triggers/alpha/AT_{point}", "StateChange:state")
        values = [v[0] for v in values]
        assert values[:3] == ["false", "true", ""], point  # evaluated in its state, then none
        assert ticks[1] + 1 == ticks[2]
        assert state_at(fsa_ticks, states, ticks[0]) == state
        assert state_at(fsa_ticks, states, ticks[2]) != state
    # intercept: the tank's AT_END is not evaluated once it stopped
    path = tmp_path / "intercept.rrd"
    ethogram.run("intercept", seed=1, record=path)
    ticks, values = column(path, "/triggers/tank/AT_END", "StateChange:state")
    fsa_ticks, states = column(path, "/fsa/tank", "StateChange:state")
    assert [v[0] for v in values] == ["false", ""]
    assert state_at(fsa_ticks, states, ticks[1]) == "STOPPED"


def test_each_replay_starts_its_trigger_lanes_afresh(tmp_path: Path) -> None:
    path = tmp_path / "learn.rrd"
    ethogram.learn("intercept", seed=2, scenarios=3, record=path, record_scenarios="all")
    starts, _ = column(path, "/replay", "StateChange:state")
    assert len(starts) == 3
    for trigger in ("AT_END", "CAUGHT"):  # the tank drives on at each start
        ticks, values = column(path, f"/triggers/tank/{trigger}", "StateChange:state")
        assert len(set(ticks)) == len(ticks)  # one row a tick
        rows = dict(zip(ticks, (v[0] for v in values), strict=True))
        assert all(rows.get(start) == "false" for start in starts)


def test_the_text_log_tells_the_transitions_and_the_detonation(run_rrd) -> None:
    path, _ = run_rrd
    _, texts = column(path, "/log", "TextLog:text")
    flat = [t[0] for t in texts]
    assert any("mine: WAIT -> INTERCEPT [CAN_INTERCEPT]" in t for t in flat)
    assert any("detonates" in t and "tank" in t for t in flat)
    assert flat[-1].startswith("ended:")


def test_schema_vectors_and_the_intercept_point_are_recorded(run_rrd) -> None:
    path, _ = run_rrd
    ticks, vectors = column(path, "/world/map/agents/mine/schemas", "Arrows2D:vectors")
    # While intercepting, the Intercept assemblage's members are drawn (m/s).
    busy = [v for t, v in zip(ticks, vectors, strict=True) if 10 < t < 200]
    assert busy and all(len(v) >= 1 for v in busy)
    # drawn as 3 s of travel, a repulsion inside its margin (1e9) clipped to twice top speed
    assert max(np.hypot(*np.asarray(v).T).max() for v in busy) <= 12.0 + 1e-3
    ticks, marks = column(path, "/world/map/agents/mine/aim", "Points2D:positions")
    assert any(len(m) == 1 for t, m in zip(ticks, marks, strict=True) if t > 10)


def record_runs(path: Path, flush_every: int, runs: int = 6) -> None:
    """Intercept scenarios back to back in one recording, in this process, flushed every
    ``flush_every`` ticks."""
    from ethogram.missions.runtime import Runtime
    from ethogram.recording import RunRecorder, open_stream

    rt = Runtime(ethogram.load("intercept", ["world.obstacles.field.coverage=0.1"]), 3)
    sink = open_stream("batches", path, process=False)
    rec = RunRecorder(sink, rt, flush_every=flush_every)
    rec.static()
    offset = 0
    for k in range(runs):
        rec.begin(offset)
        result = rt.run(episode=k, observer=rec)
        rec.end(result)
        offset += result.ticks + 1
    rec.flush()
    sink.close()


def test_batches_do_not_change_what_a_recording_holds(tmp_path: Path) -> None:
    # Batches that cut runs anywhere (aiming, trails, the ticks of the rows carry over from one
    # batch to the next) hold what one batch at the end holds.
    from recordings import content

    record_runs(tmp_path / "one.rrd", flush_every=10**9)
    ticks, aims = column(tmp_path / "one.rrd", "/world/map/agents/mine/aim", "Points2D:positions")
    # the first tick the mine stops aiming: a batch that starts there must clear the point
    stop = next(
        t for t, a, before in zip(ticks[1:], aims[1:], aims, strict=False) if before and not a
    )
    one = content(tmp_path / "one.rrd")
    for every in (97, stop):
        record_runs(tmp_path / f"{every}.rrd", flush_every=every)
        many = content(tmp_path / f"{every}.rrd")
        assert one.keys() == many.keys()
        for key in one:
            assert one[key] == many[key], (every, key)


def test_a_tick_cut_short_leaves_a_recording_of_the_ticks_before(tmp_path: Path) -> None:
    # Ctrl-C between an agent's acting and the recorder's row, or between two appends of one
    # sparse row: vectors, an aim point and half rows are left out, and the rest is written.
    from recordings import content

    from ethogram.missions.runtime import Runtime
    from ethogram.recording import RunRecorder, open_stream
    from ethogram.recording.rows import ROW

    m = ethogram.load("intercept")
    for name, cut in (("whole", False), ("cut", True)):
        rt = Runtime(m, 1)
        sink = open_stream(name, tmp_path / f"{name}.rrd", process=False)
        rec = RunRecorder(sink, rt)
        rec.static()
        rec.begin()
        result = rt.run(ticks=120, observer=rec)
        if cut:  # what an assemblage and an aim had appended when the interrupt came
            for b in rec.buffers:
                b.comp += (0.5, 0.5, 1.0, 0.0)
                b.mark += (10.0, 20.0)
                # a new stretch's first tick, interrupted before its row (a replay's start)
                b.stretches += (result.ticks + 5, len(b.rows) // ROW)
                b.label_ticks.append(result.ticks)  # a label's tick, not its text
                b.names_ticks.append(result.ticks)
            rec._triggers[0][0].ticks.append(result.ticks)
            rec._log_rows[0].append(result.ticks)
        rec.end(result)
        rec.flush()
        sink.close()
    assert content(tmp_path / "whole.rrd") == content(tmp_path / "cut.rrd")


def test_assemblages_record_only_during_a_recorded_run() -> None:
    from ethogram.missions.runtime import Runtime
    from ethogram.recording import RunRecorder
    from ethogram.recording.behaviours import assemblages_under
    from ethogram.streams import Sink, Target

    rt = Runtime(ethogram.load("intercept"), 1)
    rec = RunRecorder(Sink(Target("unused")), rt)
    parts = [a for c in rt.controllers for a in assemblages_under(c.behaviour)]
    rec.begin()
    assert all(a.record is not None for a in parts)
    rec.end(rt.run(observer=rec))
    assert all(a.record is None for a in parts)  # an unrecorded scenario pays nothing
    kept = [len(b.comp) for b in rec.buffers]
    rt.run(episode=1)
    assert [len(b.comp) for b in rec.buffers] == kept


class _Hooked:
    """A coordinator known to the recorder only by its hooks (a plugin's, say): it runs an FSA
    but is not one."""

    def __init__(self, inner) -> None:
        self.inner, self.name = inner, "hooked"

    def enter(self, p):
        self.inner.enter(p)

    def act(self, p):
        return self.inner.act(p)

    def leaf(self):
        return self.inner.leaf()

    @property
    def finished(self) -> bool:
        return self.inner.finished

    @property
    def state_path(self) -> str:
        return self.inner.state_path

    @property
    def state_names(self) -> list[str]:
        return ["hooked", *self.inner.state_names]

    def behaviours(self):
        return self.inner.behaviours()

    def triggers(self):
        return self.inner.triggers()

    def active_triggers(self):
        return self.inner.active_triggers()


def test_a_coordinator_is_recorded_through_its_hooks() -> None:
    """The recorder reads a coordinator's states, assemblages and triggers through its public
    hooks (state_names, behaviours(), triggers(), active_triggers()) and each trigger's value
    through value_at: one that is no FSA gets the same lanes and rows as the FSA it runs."""
    from ethogram.missions.runtime import Runtime
    from ethogram.recording import RunRecorder
    from ethogram.streams import Sink, Target

    def recorded(hooked: bool):
        rt = Runtime(ethogram.load("intercept"), 1)
        mine = rt.controller("mine")
        if hooked:
            mine.behaviour = _Hooked(mine.behaviour)
        sink = Sink(Target("unused"))
        rec = RunRecorder(sink, rt)
        rec.static()
        rec.begin()
        rec.end(rt.run(observer=rec))
        i = rt.world.agent("mine").index
        lanes = {t.key: (t.ticks, t.values) for t in rec._triggers[i]}
        configs = [c for c in sink._pending if c[1] == "fsa/mine"]
        return lanes, len(rec._assemblages[i]), len(rec.buffers[i].comp), configs

    lanes, parts, vectors, _ = recorded(False)
    lanes_h, parts_h, vectors_h, configs_h = recorded(True)
    assert lanes and any(v for _, v in lanes.values())
    assert lanes_h == lanes
    assert (parts_h, vectors_h) == (parts, vectors)
    assert "hooked" in str(configs_h)


def test_a_trigger_reports_its_value_only_on_the_ticks_it_was_evaluated() -> None:
    from ethogram.sim.percept import Percept
    from ethogram.triggers import Constant, Trigger

    class Odd(Trigger):
        def evaluate(self, p: Percept) -> bool:
            return p.stamp % 2 == 1

    p = Percept.__new__(Percept)
    t = Odd()
    assert t.value_at(3) is None
    p.stamp = 3
    assert t(p) is True
    assert t.value_at(3) is True and t.value_at(4) is None
    assert Constant(True).value_at(3) is None  # uncached: it cannot say


def test_a_learning_recording_has_one_row_per_scenario_and_the_replays(tmp_path: Path) -> None:
    path = tmp_path / "learn.rrd"
    res = ethogram.learn(
        "intercept", seed=2, scenarios=30, record=path, record_scenarios="first,last"
    )
    rows: dict[str, int] = {}
    for c in chunks(path):
        if c.entity_path.startswith("/learn/") and not c.is_static:
            rb = c.to_record_batch()
            assert "scenario" in rb.schema.names
            rows[c.entity_path] = rows.get(c.entity_path, 0) + rb.num_rows
    for e in [
        "/learn/reward/reward",
        "/learn/reward/smoothed",
        "/learn/rewarded",
        "/learn/ticks",
        "/learn/policy_changes",
        "/learn/schedule/alpha",
        "/learn/schedule/epsilon",
    ]:
        assert rows.get(e) == 30, e
    q_series = [e for e in rows if e.startswith("/learn/q/")]
    assert len(q_series) == 4 * 3 and all(rows[e] == 30 for e in q_series)
    scenarios, rewards = column(path, "/learn/reward/reward", "Scalars:scalars", "scenario")
    assert scenarios == list(range(1, 31))
    assert [v[0] for v in rewards] == [r.reward for r in res.rows]
    # the replays: the first and the last scenario, one after the other on the tick timeline
    scen = set()
    for c in chunks(path):
        if c.entity_path == "/world/map/agents/mine" and not c.is_static:
            scen |= set(c.to_record_batch().column("scenario").to_pylist())
    assert scen == {1, 30}
    assert len(res.rows) == 30


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("first,last", {1, 10}),
        ("every:4", {4, 8}),
        ("all", set(range(1, 11))),
        ("none", set()),
        ("first,every:5", {1, 5, 10}),
    ],
)
def test_scenario_selection(text: str, want: set[int]) -> None:
    sel = ScenarioSelection.parse(text)
    assert {k for k in range(1, 11) if sel.wants(k, 10)} == want


def test_a_bad_scenario_selection_is_rejected() -> None:
    with pytest.raises(ValueError, match="every:N"):
        ScenarioSelection.parse("every:x")


# -- the command line ---------------------------------------------------------------------------
def ethogram_cli(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ethogram", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )


@pytest.mark.slow
def test_run_records_by_default_and_says_how_to_open_it(tmp_path: Path) -> None:
    r = ethogram_cli("run", "intercept", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = list(tmp_path.glob("runs/*/run.rrd"))
    assert len(files) == 1
    assert "recording: runs/" in r.stdout and "ethogram view runs/" in r.stdout
    r = ethogram_cli("run", "intercept", "--json", "--record", "x/y.rrd", cwd=tmp_path)
    assert json.loads(r.stdout)["recording"] == "x/y.rrd" and (tmp_path / "x/y.rrd").is_file()


def test_no_record_writes_nothing(tmp_path: Path) -> None:
    r = ethogram_cli("run", "intercept", "--no-record", "--json", cwd=tmp_path)
    assert r.returncode == 0 and json.loads(r.stdout)["recording"] is None
    assert not list(tmp_path.rglob("*.rrd"))


def test_learn_records_into_its_output_folder(tmp_path: Path) -> None:
    r = ethogram_cli(
        "learn", "--scenarios", "20", "--out", "o", "--record-scenarios", "last", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o" / "learning.rrd").is_file()
    assert "recording: o/learning.rrd" in r.stdout


@pytest.mark.slow
def test_view_without_a_display_says_what_to_do(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = ethogram_cli("run", "intercept", "--view", cwd=tmp_path, env=env)  # never a hang
    assert r.returncode == 2 and "no display" in r.stderr and "--serve" in r.stderr
    f = tmp_path / "f.rrd"
    ethogram.run("intercept", record=f)
    r = ethogram_cli("view", str(f), cwd=tmp_path, env=env)
    assert r.returncode == 2 and "no display" in r.stderr
    r = ethogram_cli("view", "missing.rrd", cwd=tmp_path, env=env)
    assert r.returncode == 2 and "no such recording" in r.stderr


def refused(host: str, port: int) -> bool:
    import socket

    with socket.socket() as s:
        s.settimeout(5)
        return s.connect_ex((host, port)) != 0


def test_serve_prints_the_url_as_it_starts_on_localhost_and_stops_on_ctrl_c(
    tmp_path: Path,
) -> None:
    port = free_port(2)  # gRPC on PORT, the web viewer on PORT+1
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ethogram",
            "run",
            "forage",
            "--serve",
            "--no-record",
            "--port",
            str(port),
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lines: list[str] = []
        deadline = time.monotonic() + HANG_S
        while not any("the run is over" in x for x in lines) and time.monotonic() < deadline:
            lines.append(p.stderr.readline())
        # the URL as soon as serving starts: before the run ends
        first = next(i for i, x in enumerate(lines) if "serving the web viewer at" in x)
        over = next(i for i, x in enumerate(lines) if "the run is over" in x)
        assert first < over and f"http://127.0.0.1:{port + 1}/" in lines[first]
        with urllib.request.urlopen(f"http://127.0.0.1:{port + 1}/", timeout=HANG_S) as resp:
            assert resp.status == 200
        # like the gRPC endpoint, on localhost only: another loopback address is refused
        assert refused("127.0.0.2", port + 1) and refused("127.0.0.2", port)
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=HANG_S)
    assert p.returncode == 0, err
    assert "delivers" in out


@pytest.mark.slow
def test_ctrl_c_leaves_a_readable_recording(tmp_path: Path) -> None:
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ethogram",
            "learn",
            "intercept",
            "--scenarios",
            "3000",
            "--out",
            "o",
            "--record-scenarios",
            "every:1",
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    # Interrupt once the first checkpoint (25 scenarios, each one recorded) is on disk, however
    # long a loaded machine took to get there.
    checkpoint = tmp_path / "o" / "session.json"
    deadline = time.monotonic() + HANG_S
    while not checkpoint.is_file():
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < deadline, f"no checkpoint in {HANG_S:.0f} s"
        time.sleep(0.05)
    # as a terminal does: to the whole process group, the recording's writer process too
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=HANG_S)
    assert p.returncode == 130, err
    path = tmp_path / "o" / "learning.rrd"
    rows = sum(
        c.to_record_batch().num_rows
        for c in chunks(path)
        if c.entity_path == "/learn/reward/reward" and not c.is_static
    )
    assert rows > 0
    ticks, _ = column(path, "/world/map/agents/mine", "Transform3D:translation")
    assert len(ticks) > 100


def test_tests_keep_reruns_files_out_of_the_home_folder() -> None:
    home = Path.home()
    for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME"):
        assert not Path(os.environ[var]).is_relative_to(home / ".config")
    assert not str(os.environ["XDG_CONFIG_HOME"]).startswith(str(home / ".config"))


# -- the real viewer ----------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian: xvfb)")
def test_the_real_viewer_shows_a_recording(tmp_path: Path, run_rrd) -> None:
    path, _ = run_rrd
    png = tmp_path / "shot.png"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    # the run's folder names its recording; the viewer starts on a free port of its own
    r = ethogram_cli("view", str(path.parent), "--screenshot", str(png), cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    from PIL import Image  # matplotlib's dependency

    img = np.asarray(Image.open(png).convert("RGB"), dtype=np.float32)
    assert img.shape[0] >= 900 and img.shape[1] >= 1600
    # not blank: the map, the road and the panels make a varied picture
    assert img.std() > 10
    assert len(np.unique(img.reshape(-1, 3)[::97], axis=0)) > 50


ROVER = """\
mission: rover
ticks: 120
world:
  size: [40, 40]
  walls: false
agents:
  rover:
    start: [5, 5]
    heading: 180
    max_speed: 1.5
    drive: differential
    turn_rate: 45
    acceleration: 0.5
    fsa: go
triggers:
  THERE: {use: AtGoal, goal: [30, 20], tolerance: 0.5}
assemblages:
  GO: {use: GoTo, goal: [30, 20]}
fsa:
  go:
    start: GO
    states:
      GO: {run: GO, go: [{if: THERE, to: DONE}]}
      DONE: {run: null, final: true}
"""


def test_a_differential_base_is_drawn_turned_by_its_heading_and_commanded_where_it_is_asked(
    tmp_path: Path,
) -> None:
    """A differential base facing away from its goal turns before it drives: its body is drawn
    turned by the heading the world keeps (to within the 3-degree rows), not by its velocity,
    which is nil while it turns; its command arrow points where its assemblage asks."""
    from recordings import temporal

    from ethogram.missions.runtime import Runtime
    from ethogram.recording import record_run

    f = tmp_path / "rover.yaml"
    f.write_text(ROVER)
    mission = ethogram.load(f)

    class Headings:
        def __init__(self) -> None:
            self.rows: list[tuple[float, float]] = []

        def on_tick(self, world) -> None:
            ag = world.agents[0]
            self.rows.append((ag.heading, math.hypot(ag.cmd_x, ag.cmd_y)))

    trace = Headings()
    Runtime(mission).run(observer=trace)
    record_run(Runtime(mission), tmp_path / "rover.rrd")
    ticks, quats = temporal(
        tmp_path / "rover.rrd", "/world/map/agents/rover/body", "Transform3D:quaternion"
    )
    drawn = {t: 2 * math.atan2(q[0][2], q[0][3]) for t, q in zip(ticks, quats, strict=True)}
    # it turns on the spot first (its speed stays 0 while the goal is more than 90 degrees off)
    turning = [t for t, (_, v) in enumerate(trace.rows) if v < 1e-9 and t < 10]
    assert len(turning) >= 3
    assert len([t for t in drawn if t <= turning[-1]]) >= 3  # drawn turning, not standing
    at = sorted(drawn)
    for t, (heading, _) in enumerate(trace.rows):
        shown = drawn[at[bisect.bisect_right(at, t) - 1]]
        assert abs(wrap_angle(shown - heading)) <= math.radians(1.5) + 1e-6
    ticks, vectors = temporal(
        tmp_path / "rover.rrd", "/world/map/agents/rover/command", "Arrows2D:vectors"
    )
    vx, vy = vectors[0][0]
    assert ticks[0] == 0
    assert math.isclose(math.atan2(vy, vx), math.atan2(15, 25), abs_tol=1e-3)
    assert math.isclose(math.hypot(vx, vy), 1.5 * 3.0, rel_tol=1e-3)  # 3 s at top speed
