"""Differential drive: a base that must turn to move follows the same assemblage vectors."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

import ethogram
from ethogram.missions.errors import MissionError
from ethogram.missions.runtime import Runtime
from ethogram.sim.drive import DifferentialDrive, wrap_angle

DT = 0.1


def test_wrap_angle_lands_in_minus_pi_to_pi() -> None:
    for a in (-10.0, -math.pi, -1.0, 0.0, 1.0, math.pi, 3 * math.pi, 10.0):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
        assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-12)


def test_an_aligned_command_speeds_up_at_the_acceleration_to_the_top_speed() -> None:
    d = DifferentialDrive(top_speed=1.0, turn_rate=math.pi / 2, acceleration=2.0)
    speeds = [d.control(5.0, 0.0, 0.0, DT) for _ in range(8)]
    assert [round(v, 9) for v, _ in speeds] == [0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0, 1.0]
    assert all(w == 0.0 for _, w in speeds)


def test_a_command_behind_turns_on_the_spot_at_the_turn_rate() -> None:
    d = DifferentialDrive(top_speed=1.0, turn_rate=1.0, acceleration=2.0)
    v, w = d.control(-1.0, 0.01, 0.0, DT)  # almost straight behind, a little to the left
    assert (v, w) == (0.0, 1.0)
    v, w = d.control(-1.0, -0.01, 0.0, DT)  # a little to the right: turns the other way
    assert (v, w) == (0.0, -1.0)


def test_a_small_error_is_turned_away_within_the_tick_without_overshoot() -> None:
    d = DifferentialDrive(top_speed=1.0, turn_rate=10.0, acceleration=100.0)
    v, w = d.control(math.cos(0.3), math.sin(0.3), 0.0, DT)
    assert math.isclose(w, 3.0)  # 0.3 rad in 0.1 s
    assert math.isclose(v, 1.0)  # no error left after the turn: full speed


def test_speed_is_scaled_by_the_cosine_of_the_error_left() -> None:
    d = DifferentialDrive(top_speed=2.0, turn_rate=1.0, acceleration=100.0)
    err = 1.0  # 1 rad off, 0.1 rad turned this tick: 0.9 left
    v, w = d.control(math.cos(err), math.sin(err), 0.0, DT)
    assert w == 1.0
    assert math.isclose(v, math.cos(0.9))


def test_a_zero_command_brakes_at_the_acceleration_and_does_not_turn() -> None:
    d = DifferentialDrive(top_speed=1.0, turn_rate=1.0, acceleration=2.0)
    d.v = 1.0
    out = [d.control(0.0, 0.0, 0.5, DT) for _ in range(6)]
    assert [round(v, 9) for v, _ in out] == [0.8, 0.6, 0.4, 0.2, 0.0, 0.0]
    assert all(w == 0.0 for _, w in out)


def test_steer_keeps_the_heading_and_drives_along_it() -> None:
    d = DifferentialDrive(top_speed=1.0, turn_rate=math.pi, acceleration=100.0, heading=0.0)
    vx, vy = d.steer(0.0, 1.0, DT)  # straight up: turns pi/10, drives along the new heading
    assert math.isclose(d.heading, math.pi / 10)
    assert math.isclose(math.atan2(vy, vx), d.heading)
    assert math.isclose(math.hypot(vx, vy), math.cos(math.pi / 2 - math.pi / 10))


MISSION = """\
mission: drive
ticks: 400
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


class Trace:
    """A tick observer: each tick's heading and command."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float]] = []

    def on_tick(self, world: object) -> None:
        ag = world.agents[0]  # type: ignore[attr-defined]
        self.rows.append((ag.heading, ag.cmd_x, ag.cmd_y))


def _mission(tmp_path: Path, text: str = MISSION, overrides: tuple[str, ...] = ()) -> object:
    f = tmp_path / "drive.yaml"
    f.write_text(text)
    return ethogram.load(f, overrides)


def test_a_differential_agent_turns_within_its_limits_and_reaches_the_goal(tmp_path: Path) -> None:
    rt = Runtime(_mission(tmp_path))  # type: ignore[arg-type]
    trace = Trace()
    result = rt.run(observer=trace)
    assert result.agents["rover"].final_state == "DONE"
    rows = trace.rows
    limit = math.radians(45) * 0.1 + 1e-9
    turns = [abs(wrap_angle(b[0] - a[0])) for a, b in itertools.pairwise(rows)]
    assert max(turns) <= limit
    assert max(turns) > limit * 0.99  # it starts facing away: it turns at its limit first
    speeds = [math.hypot(vx, vy) for _, vx, vy in rows]
    assert max(speeds) <= 1.5 + 1e-9
    steps = [abs(b - a) for a, b in itertools.pairwise(speeds)]
    assert max(steps) <= 0.5 * 0.1 + 1e-9
    for h, vx, vy in rows:  # it only ever drives along its heading (never sideways)
        if math.hypot(vx, vy) > 1e-9:
            assert abs(wrap_angle(math.atan2(vy, vx) - h)) < 1e-9
    # the same mission holonomic goes straight there, sooner
    holo = Runtime(
        _mission(
            tmp_path,
            MISSION.replace("    turn_rate: 45\n    acceleration: 0.5\n", ""),
            ("agents.rover.drive=holonomic",),
        )  # type: ignore[arg-type]
    ).run()
    assert holo.agents["rover"].final_state == "DONE"
    assert holo.ticks < result.ticks


def test_a_differential_run_is_deterministic(tmp_path: Path) -> None:
    m = _mission(tmp_path)
    a = Runtime(m).run()  # type: ignore[arg-type]
    rt = Runtime(m)  # type: ignore[arg-type]
    rt.run()
    assert rt.run().as_dict() == a.as_dict()  # a reset world replays the fresh one


def test_limits_without_a_differential_drive_are_an_error_at_each_key(tmp_path: Path) -> None:
    text = MISSION.replace("    drive: differential\n", "")
    with pytest.raises(MissionError) as e:
        _mission(tmp_path, text)
    lines = str(e.value).splitlines()
    for where, key, value in (("11:16", "turn_rate", 45), ("12:19", "acceleration", 0.5)):
        assert any(
            line.endswith(
                f"drive.yaml:{where}: error: agents.rover.{key}: {key} limits a differential base: "
                "add 'drive: differential', or remove it (a holonomic base moves along any command "
                f"at once), found {value}"
            )
            for line in lines
        ), lines
    assert not any("error: agents.rover:" in line for line in lines), lines


def test_an_unknown_drive_is_an_error_with_the_choices(tmp_path: Path) -> None:
    with pytest.raises(MissionError) as e:
        _mission(tmp_path, overrides=("agents.rover.drive=diferential",))
    text = str(e.value)
    assert "agents.rover.drive: expected one of 'holonomic' or 'differential', found " in text
    assert "did you mean 'differential'?" in text


def test_turn_rate_and_acceleration_are_bounded(tmp_path: Path) -> None:
    for o, bound in (
        ("agents.rover.turn_rate=0", "> 0"),
        ("agents.rover.turn_rate=4000", "<= 3600"),
        ("agents.rover.acceleration=1e9", "<= 1000"),
    ):
        with pytest.raises(MissionError) as e:
            _mission(tmp_path, overrides=(o,))
        assert f"expected a number {bound}" in str(e.value), str(e.value)
