"""What a recording opens with and what each view holds: the blueprint read back (which views,
over which entities, which time range, named how), and the drawing in them (the FSA graphs and
the active state, the map's grid, legend, labels, sensors, headings, schema colours; a learning
session's curves, Q-table and replays)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

import ethogram

pytest.importorskip("rerun.chunk")
from recordings import containers, static, temporal, views

SCENARIOS = 30


@pytest.fixture(scope="module")
def run_rrd(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    result = ethogram.run("intercept", seed=1, record=path)
    return path, result.as_dict()


@pytest.fixture(scope="module")
def learn_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("learn") / "learning.rrd"
    ethogram.learn("intercept", seed=2, scenarios=SCENARIOS, record=path)
    return path


def overlap(a: tuple, b: tuple) -> bool:
    """Whether two boxes (centre x, y, half width, half height) overlap."""
    return abs(a[0] - b[0]) < a[2] + b[2] and abs(a[1] - b[1]) < a[3] + b[3]


# -- a run ------------------------------------------------------------------------------------
def test_a_run_opens_on_the_map_the_whole_timelines_and_each_fsa(run_rrd) -> None:
    path, _ = run_rrd
    v = views(path)
    world = v["map (m)"]
    assert world["class_identifier"] == ["2D"] and world["space_origin"] == ["/world"]
    (bounds,) = world["range"]
    assert bounds["x_range"][0] < 0 and bounds["x_range"][1] >= 100  # the map and its numbers
    assert bounds["y_range"][1] > 100  # and the legend below it
    states, triggers = v["FSA state"], v["triggers (green: true)"]
    for timeline in (states, triggers):
        assert timeline["class_identifier"] == ["StateTimeline"]
        # the whole run from tick 0, not a window about the cursor
        assert timeline["view_range"] == [{"start": 0, "end": None}]
    assert states["query"] == ["/fsa/**", "/replay"]
    assert triggers["space_origin"] == ["/triggers"]
    for fsa in ("hunt", "drive"):
        g = v[f"FSA {fsa}"]
        assert g["class_identifier"] == ["2D"] and g["query"] == [f"/graph/{fsa}/**"]
    # every trigger lane fits: the triggers' share of the side column is 40 points a lane
    side = next(c for c in containers(path).values() if "row_shares" in c)
    ids = side["contents"]
    assert ids[:2] == [states["id"], triggers["id"]]
    assert side["row_shares"][1] >= 4 * 40 and side["row_shares"][0] >= 2 * 40
    assert side["row_shares"][2] >= 280  # the graphs and the log


def test_each_fsa_is_drawn_with_its_states_guards_and_arrows(run_rrd) -> None:
    path, _ = run_rrd
    names = static(path, "/graph/hunt/names", "Points2D:labels")
    assert sorted(names) == ["INTERCEPT", "TERMINATE", "WAIT"]
    guards = static(path, "/graph/hunt/guards", "Points2D:labels")
    assert sorted(guards) == ["1. NEAR", "2. not CAN_INTERCEPT", "CAN_INTERCEPT"]
    centers = static(path, "/graph/hunt/states", "Boxes2D:centers")
    halves = static(path, "/graph/hunt/states", "Boxes2D:half_sizes")
    boxes = [(*c, *h) for c, h in zip(centers, halves, strict=True)]
    assert not any(overlap(a, b) for a, b in itertools.combinations(boxes, 2))
    # a final state is drawn doubled; each transition and the start has an arrowhead
    assert len(static(path, "/graph/hunt/finals", "Boxes2D:centers")) == 1
    assert len(static(path, "/graph/hunt/arrowheads", "Arrows2D:vectors")) == 3 + 1
    assert len(static(path, "/graph/hunt/transitions", "LineStrips2D:strips")) == 3 + 1


def test_the_graph_follows_the_active_state(run_rrd) -> None:
    path, _ = run_rrd
    names = static(path, "/graph/hunt/names", "Points2D:labels")
    centers = static(path, "/graph/hunt/states", "Boxes2D:centers")
    where = dict(zip(names, (tuple(c) for c in centers), strict=True))
    ticks, states = temporal(path, "/fsa/mine", "StateChange:state")
    at_ticks, boxes = temporal(path, "/graph/hunt/at/mine", "Boxes2D:centers")
    assert at_ticks == ticks  # a row where the state changes
    for (state,), (box,) in zip(states, boxes, strict=True):
        assert tuple(box) == pytest.approx(where[state])
    # drawn in the agent's colour, as on the map
    assert static(path, "/graph/hunt/at/mine", "Boxes2D:colors") == static(
        path, "/world/map/agents/mine/body", "Points2D:colors"
    )


def test_trigger_lanes_name_their_trigger(run_rrd) -> None:
    path, _ = run_rrd
    labels = static(path, "/triggers/mine/NEAR", "StateConfiguration:labels")
    assert labels == ["NEAR", "not NEAR"]


def test_the_map_has_a_metre_grid_and_a_legend(run_rrd) -> None:
    path, _ = run_rrd
    numbers = static(path, "/world/map/grid/numbers", "Points2D:labels")
    assert "0" in numbers and "100 m" in numbers and "50" in numbers
    legend = static(path, "/world/map/legend/texts", "Points2D:labels")
    for entry in (
        "tank (FSA drive)",
        "mine (FSA hunt)",
        "command (3 s of travel)",
        "aim point",
        "move_to_intercept",
        "avoid_obstacles",
        "sensor range",
        "heading",
    ):
        assert entry in legend
    # below the map, clear of it (y up: below 0)
    assert all(y < 0 for _, y in static(path, "/world/map/legend/texts", "Points2D:positions"))


def test_labels_stand_apart_from_each_other_and_the_agents(run_rrd) -> None:
    path, _ = run_rrd
    (tank,) = static(path, "/world/map/agents/tank/label", "Points2D:positions")
    (mine,) = static(path, "/world/map/agents/mine/label", "Points2D:positions")
    assert tank[1] > 1.0 and mine[1] < -0.5  # one above its agent, the other below
    _, labels = temporal(path, "/world/map/agents/mine/label", "Points2D:labels")
    assert labels[0] == ["mine: WAIT"] and labels[-1] == ["mine: destroyed"]


def test_a_sensor_larger_than_the_map_can_show_is_cut_to_it(run_rrd) -> None:
    path, _ = run_rrd
    pos_ticks, pos = temporal(path, "/world/map/agents/mine", "Transform3D:translation")
    at = dict(zip(pos_ticks, (p[0][:2] for p in pos), strict=True))
    ticks, strips = temporal(path, "/world/map/agents/mine/sensor", "LineStrips2D:strips")
    assert ticks[0] == 0 and len(ticks) > 5
    for t, arcs in zip(ticks, strips, strict=True):
        x0, y0 = at[t]
        for arc in arcs:
            for x, y in arc:
                assert -1e-3 <= x + x0 <= 100 + 1e-3 and -1e-3 <= y + y0 <= 100 + 1e-3
                assert math.hypot(x, y) == pytest.approx(80.0, abs=1.0)  # on the range
    # the tank's 5 m sensor fits the map: drawn whole, once
    assert static(path, "/world/map/agents/tank/sensor", "LineStrips2D:strips") is not None


def test_the_body_turns_with_the_heading(run_rrd) -> None:
    path, _ = run_rrd
    ticks, quats = temporal(path, "/world/map/agents/tank/body", "Transform3D:quaternion")
    assert ticks[0] == 0
    *_, z, w = quats[0][0]
    assert 2 * math.atan2(z, w) == pytest.approx(0.0, abs=0.06)  # the tank faces east
    ticks, quats = temporal(path, "/world/map/agents/mine/body", "Transform3D:quaternion")
    headings = [2 * math.atan2(q[0][2], q[0][3]) for q in quats]
    assert headings[0] == pytest.approx(math.pi / 2, abs=0.06)  # the mine faces north first
    assert len(set(round(h, 3) for h in headings)) > 2  # and turns as it intercepts


def test_schema_arrows_are_coloured_apart_from_the_command(run_rrd) -> None:
    path, _ = run_rrd
    _, colors = temporal(path, "/world/map/agents/mine/schemas", "Arrows2D:colors")
    _, labels = temporal(path, "/world/map/agents/mine/schemas", "Arrows2D:labels")
    command = static(path, "/world/map/agents/mine/command", "Arrows2D:colors")
    by_name = {}
    for names, cols in zip(labels, colors, strict=True):
        by_name.update(zip(names, cols, strict=True))
    assert {"move_to_intercept", "avoid_obstacles"} <= set(by_name)
    assert len(set(by_name.values())) == len(by_name)  # one colour per schema
    assert not set(by_name.values()) & set(command)


# -- a learning session -----------------------------------------------------------------------
def test_a_learning_session_opens_on_its_curves_beside_its_replays(learn_rrd) -> None:
    v = views(learn_rrd)
    tabs = [c.get("display_name", [None])[0] for c in containers(learn_rrd).values()]
    assert "learning curves (scenario timeline)" in tabs
    assert "replayed scenarios (tick timeline)" in tabs
    curves = [
        "reward per scenario",
        "policy changes per scenario",
        "alpha and epsilon per scenario",
    ]
    curves += [f"Q({s}, action) per scenario" for s in ("00", "01", "10", "11")]
    for name in curves:
        plot = v[name]
        assert plot["class_identifier"] == ["TimeSeries"]
        # the x axis runs past the last scenario: the legend sits there, off the curves
        (rng,) = plot["view_range"]
        assert rng["start"] == 0 and rng["end"] >= 1.4 * SCENARIOS
    assert v["Q(01, action) per scenario"]["space_origin"] == ["/learn/q/01"]
    assert v["Q-table at the scenario"]["class_identifier"] == ["TextDocument"]
    assert v["FSA state (and the replayed scenario)"]["query"] == ["/fsa/**", "/replay"]
    # the mine is learning: only the tank's FSA is drawn
    assert "FSA drive" in v and "FSA hunt" not in v


def test_reward_dots_and_the_running_mean_look_apart(learn_rrd) -> None:
    assert static(learn_rrd, "/learn/reward/reward", "SeriesPoints:names") == ["each scenario"]
    assert static(learn_rrd, "/learn/reward/smoothed", "SeriesLines:names") == [
        "running mean of 10"
    ]


def test_the_q_table_is_shown_per_scenario_with_the_greedy_action_marked(learn_rrd) -> None:
    scenarios, docs = temporal(learn_rrd, "/learn/q_table", "TextDocument:text", "scenario")
    assert scenarios == list(range(1, SCENARIOS + 1))
    last = docs[-1][0]
    assert f"Q-table after scenario {SCENARIOS}" in last
    rows = [line for line in last.splitlines() if line.startswith("| 0") or line.startswith("| 1")]
    assert len(rows) == 4 and all(row.count("★") == 1 for row in rows)


def test_each_replay_is_marked_where_it_starts(learn_rrd) -> None:
    ticks, marks = temporal(learn_rrd, "/replay", "StateChange:state")
    assert [m[0] for m in marks] == ["scenario 1", f"scenario {SCENARIOS}"]
    assert ticks[0] == 0 and ticks[1] > 0
    pos_ticks, _ = temporal(learn_rrd, "/world/map/agents/mine", "Transform3D:translation")
    assert ticks[1] in pos_ticks  # the second replay's first tick


def test_a_folder_names_its_recording(tmp_path: Path) -> None:
    from ethogram.streams import RecordingError, find_recording

    for name in ("run.rrd", "learning.rrd", "experiment.rrd"):
        folder = tmp_path / name.split(".")[0]
        folder.mkdir()
        (folder / name).write_bytes(b"")
        (folder / "other.rrd").write_bytes(b"")
        assert find_recording(folder) == folder / name  # ethogram's own name first
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "x.rrd").write_bytes(b"")
    assert find_recording(tmp_path / "mine") == tmp_path / "mine" / "x.rrd"
    (tmp_path / "mine" / "y.rrd").write_bytes(b"")
    with pytest.raises(RecordingError, match="several recordings in this folder"):
        find_recording(tmp_path / "mine")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingError, match="no recording in this folder"):
        find_recording(tmp_path / "empty")
    with pytest.raises(RecordingError, match="no such recording"):
        find_recording(tmp_path / "missing")


# -- a crowd ----------------------------------------------------------------------------------
def _crowd(n: int) -> str:
    """A mission of ``n`` wanderers in a row, each a robot with a sensor."""
    agents = "\n".join(
        f"  a{i}: {{class: robot, start: [{2 + 2 * i}, 10], sensor: {{range: 4}}, fsa: roam}}"
        for i in range(n)
    )
    return f"""\
mission: crowd
ticks: 20
world: {{size: [{4 + 2 * n}, 20]}}
agents:
{agents}
triggers:
  CROWDED: {{use: Near, class: robot, distance: 1.5}}
  LATE: {{use: Timeout, seconds: 1.0}}
assemblages:
  WANDER: {{use: Wander}}
  AVOID: {{use: MoveAway, class: robot}}
fsa:
  roam:
    start: WANDER
    states:
      WANDER: {{run: WANDER, go: [{{if: CROWDED or LATE, to: AVOID}}]}}
      AVOID: {{run: AVOID, go: [{{if: not CROWDED, to: WANDER}}]}}
"""


def test_a_crowd_opens_on_its_first_agents_and_a_legend_by_fsa(tmp_path: Path) -> None:
    """Past 12 agents the map labels, and the timelines show, only the first 6 (every agent's
    rows are still recorded), and the legend names the agents by what runs them."""
    (tmp_path / "crowd.yaml").write_text(_crowd(20))
    path = tmp_path / "crowd.rrd"
    ethogram.run(ethogram.load(tmp_path / "crowd.yaml"), record=path)
    v = views(path)
    states = v["FSA state of the first 6 of 20 agents"]
    triggers = v["triggers of the first 6 of 20 agents (green: true)"]
    assert states["query"] == [*(f"/fsa/a{i}" for i in range(6)), "/replay"]
    assert triggers["query"] == [f"/triggers/a{i}/**" for i in range(6)]
    legend = static(path, "/world/map/legend/texts", "Points2D:labels")
    assert "a0 ... a19: 20 agents (FSA roam, a colour each)" in legend
    assert not any(t.startswith("a1 (") for t in legend)
    assert static(path, "/world/map/agents/a5/label", "Points2D:positions") is not None
    assert static(path, "/world/map/agents/a6/label", "Points2D:positions") is None
    ticks, _ = temporal(path, "/fsa/a19", "StateChange:state")
    assert ticks  # the unlisted agents' rows are recorded all the same
