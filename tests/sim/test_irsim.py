"""The IR-SIM world (world.backend: irsim): the same missions on a simulator we did not write.

Skipped where ir-sim is not installed (``pip install 'ethogram[irsim]'``)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

pytest.importorskip("irsim", reason="ir-sim is not installed: pip install 'ethogram[irsim]'")

import ethogram
from ethogram.missions.runtime import Runtime
from ethogram.sim.irsim import IrsimWorld
from ethogram.sim.world import World

IRSIM = ["world.backend=irsim"]


def test_intercept_runs_in_irsim_and_the_mine_destroys_the_tank() -> None:
    rt = Runtime(ethogram.load("intercept", IRSIM))
    assert isinstance(rt.world, IrsimWorld)
    r = rt.run()
    assert r.outcome == "ended"
    assert not r.agents["tank"].alive
    kinds = [e["kind"] for e in r.events]
    assert "detonate" in kinds and "destroyed" in kinds


@pytest.mark.slow
def test_an_irsim_run_is_deterministic_and_a_reset_replays_a_fresh_world() -> None:
    m = ethogram.load("intercept", [*IRSIM, "world.obstacles.field.coverage=0.2"])
    fresh = Runtime(m).run(episode=3).as_dict()
    rt = Runtime(m)
    rt.run(episode=0)
    assert rt.run(episode=3).as_dict() == fresh


def test_obstacles_near_agree_with_the_prior_map_to_irsim_polygon_accuracy() -> None:
    m = ethogram.load("intercept")
    ours = Runtime(m).world
    theirs = Runtime(ethogram.load("intercept", IRSIM)).world
    reach = ours.spec.obstacle_reach
    checked = 0
    for x in range(10, 91, 7):
        for y in range(36, 65, 3):
            a = sorted(d for _, _, d in ours.obstacles_near(x, y) if d <= reach - 0.1)
            b = sorted(d for _, _, d in theirs.obstacles_near(x, y))
            # a circle is a 64-gon in IR-SIM: it lies inside the disc, at most r(1 - cos(pi/64))
            # (under 2 mm for these radii) from the circle
            assert len(b) >= len(a)
            for d in a:
                assert any(0 <= e - d <= 0.01 for e in b), (x, y, d, b)
                checked += 1
    assert checked > 30


def test_nearest_points_lie_on_the_obstacles_and_zero_inside() -> None:
    w = Runtime(ethogram.load("intercept", IRSIM)).world
    disc = w.field_discs["field"][0]
    inside = w.obstacles_near(disc.x, disc.y)
    assert (disc.x, disc.y, 0.0) in inside
    for qx, qy, d in w.obstacles_near(disc.x + disc.r + 1.0, disc.y):
        assert d > 0
        assert math.isclose(math.hypot(qx - disc.x - disc.r - 1.0, qy - disc.y), d, rel_tol=1e-9)


MISSION = """\
mission: bump
ticks: 300
world:
  size: [30, 30]
  backend: irsim
  obstacles:
    discs: [{at: [15, 10], radius: 2}]
agents:
  rover:
    start: [5, 10]
    max_speed: 1.0
    drive: DRIVE
    fsa: go
triggers:
  THERE: {use: AtGoal, goal: [25, 10], tolerance: 0.5}
assemblages:
  GO: {use: GoTo, goal: [25, 10], avoid_obstacle_gain: 0.0}
fsa:
  go:
    start: GO
    states:
      GO: {run: GO, go: [{if: THERE, to: DONE}]}
      DONE: {run: null, final: true}
"""


@pytest.mark.parametrize("drive", ["holonomic", "differential"])
def test_a_body_stops_at_an_obstacle_as_in_pymunk_and_the_touch_is_an_event(
    tmp_path: Path, drive: str
) -> None:
    f = tmp_path / "bump.yaml"
    f.write_text(MISSION.replace("DRIVE", drive))
    r = Runtime(ethogram.load(f)).run()
    hits = [e for e in r.events if e["kind"] == "collision"]
    assert hits and hits[0]["with"] == ["obstacle"] and hits[0]["agent"] == "rover"
    # driven straight at the disc (centre 15, radius 2) with no avoidance, the rover (radius
    # 0.5) stops at its surface and never gets there, in IR-SIM as in pymunk
    ours = Runtime(ethogram.load(f, ["world.backend=pymunk"])).run()
    for res in (r, ours):
        assert res.outcome == "timeout" and res.agents["rover"].final_state == "GO"
        x, y = res.agents["rover"].position
        assert x == pytest.approx(12.5, abs=0.05) and y == pytest.approx(10.0, abs=0.05)


def test_a_body_slides_around_an_obstacle_it_meets_off_centre(tmp_path: Path) -> None:
    f = tmp_path / "bump.yaml"
    f.write_text(MISSION.replace("DRIVE", "holonomic").replace("[25, 10]", "[25, 11.5]"))
    r = Runtime(ethogram.load(f)).run()
    assert any(e["kind"] == "collision" for e in r.events)
    assert r.agents["rover"].final_state == "DONE"


def test_agents_push_each_other_instead_of_overlapping(tmp_path: Path) -> None:
    text = MISSION.replace("DRIVE", "holonomic").replace(
        "    fsa: go\n",
        "    fsa: go\n  other:\n    start: [25, 10]\n    mass: 1000\n    fsa: stay\n",
        1,
    )
    text += "  stay:\n    start: STAY\n    states:\n      STAY: {run: null, final: true}\n"
    text = text.replace("discs: [{at: [15, 10], radius: 2}]", "discs: []")
    f = tmp_path / "bump.yaml"
    f.write_text(text)
    rt = Runtime(ethogram.load(f))
    gaps: list[float] = []

    class Obs:
        def on_tick(self, world: World) -> None:
            (ax, ay), (bx, by) = (a.position for a in world.agents)
            gaps.append(math.hypot(ax - bx, ay - by))

    r = rt.run(observer=Obs())
    assert any(e["kind"] == "collision" and e["with"] == ["other"] for e in r.events)
    assert min(gaps) > 2 * 0.5 - 0.05  # the rover drives into the heavy one and stops there


def test_a_differential_agent_in_irsim_turns_within_its_turn_rate(tmp_path: Path) -> None:
    f = tmp_path / "bump.yaml"
    text = MISSION.replace("DRIVE", "differential\n    turn_rate: 30\n    heading: 90")
    f.write_text(text.replace("[{at: [15, 10], radius: 2}]", "[]"))  # nothing in its way
    rt = Runtime(ethogram.load(f))
    headings: list[float] = []

    class Obs:
        def on_tick(self, world: World) -> None:
            headings.append(world.agents[0].heading)

    rt.run(observer=Obs())
    turns = [abs(b - a) for a, b in itertools.pairwise(headings)]
    assert max(turns) <= math.radians(30) * 0.1 * 1.0011
    assert abs(headings[-1]) < 0.1  # it turned from 90 degrees to face the goal


@pytest.mark.slow
def test_a_policy_learned_in_pymunk_runs_in_irsim_unchanged(tmp_path: Path) -> None:
    out = tmp_path / "L"
    ethogram.learn("intercept", out=out)
    policy = out / "policy.yaml"
    results = [Runtime(ethogram.load(policy, IRSIM), seed=s).run() for s in range(1, 11)]
    hits = sum(not r.agents["tank"].alive for r in results)
    assert hits >= 7, [r.outcome for r in results]
