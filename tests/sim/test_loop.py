"""ethogram.sim.loop: run_ticks outcomes, tick order, observers and odometers."""

from __future__ import annotations

import math

import pytest

from ethogram.sim.loop import Outcome, run_ticks
from ethogram.sim.world import AgentSpec, SensorSpec, World, WorldSpec


def _world(n: int = 1, dt: float = 0.1, **kw) -> World:
    agents = tuple(
        AgentSpec(f"a{i}", "robot", 0.3, 1.0, (5.0, 5.0 + 3.0 * i), **kw) for i in range(n)
    )
    return World(WorldSpec(size=(60.0, 20.0), dt=dt, agents=agents), 0)


def test_timeout_at_tick_limit(sim_helpers):
    w = _world()
    c = sim_helpers.Const(0.5, 0.0)
    out = run_ticks(w, [c], 37)
    assert out == Outcome("timeout", 37, "tick limit 37 reached")
    assert w.tick == 37
    assert c.calls == 37
    assert w.t == pytest.approx(3.7)


def test_zero_ticks_runs_nothing(sim_helpers):
    w = _world()
    c = sim_helpers.Const(1.0, 0.0)
    out = run_ticks(w, [c], 0)
    assert (out.outcome, out.ticks, c.calls) == ("timeout", 0, 0)


def test_completed_when_every_controller_is_finished(sim_helpers):
    w = _world(3)
    ctls = [sim_helpers.Const(1.0, 0.0, finish_after=k) for k in (3, 9, 5)]
    out = run_ticks(w, ctls, 100)
    assert out == Outcome("completed", 9, "every agent finished")
    # A finished controller still drives its agent until the run ends.
    assert [c.calls for c in ctls] == [9, 9, 9]


def test_one_unfinished_controller_keeps_the_run_going(sim_helpers):
    w = _world(2)
    out = run_ticks(w, [sim_helpers.Const(0.0, 0.0, 1), sim_helpers.Const(0.0, 0.0)], 20)
    assert out.outcome == "timeout"


def test_end_when_callback(sim_helpers):
    w = _world()
    seen = []

    def far(world):
        seen.append(world.tick)
        x, _ = world.agents[0].position
        return "far enough" if x >= 7.0 else None

    out = run_ticks(w, [sim_helpers.Const(1.0, 0.0)], 500, end_when=far)
    assert out.outcome == "completed"
    assert out.reason == "far enough"
    assert w.agents[0].position[0] >= 7.0
    # Checked after every tick's physics step, so it stopped at the first tick that got there.
    assert seen == list(range(1, out.ticks + 1))
    assert 20 <= out.ticks <= 22


def test_end_when_returning_empty_string_does_not_end(sim_helpers):
    out = run_ticks(_world(), [sim_helpers.Const(0.0, 0.0)], 10, end_when=lambda w: "")
    assert out.outcome == "timeout"


def test_ended_beats_end_when_and_completed(sim_helpers):
    def fn(p):
        if p.tick == 2:
            p.request("end_scenario", reason="stop")
        return (0.0, 0.0)

    ctl = sim_helpers.Script(fn)
    ctl.finished = True
    out = run_ticks(_world(), [ctl], 10, end_when=lambda w: "cb" if w.tick >= 3 else None)
    # Finished from the start: completed after the first tick, before the request.
    assert out == Outcome("completed", 1, "every agent finished")
    ctl2 = sim_helpers.Script(fn)
    out = run_ticks(_world(), [ctl2], 10, end_when=lambda w: "cb" if w.tick >= 3 else None)
    assert out == Outcome("ended", 3, "a0: stop")


def test_controller_count_must_match_agents(sim_helpers):
    with pytest.raises(ValueError):
        run_ticks(_world(2), [sim_helpers.Const(0.0, 0.0)], 5)


def test_observer_sees_each_tick_before_physics(sim_helpers):
    w = _world()
    rows = []

    class Obs:
        def on_tick(self, world):
            c = world.agents[0].ctrl.velocity
            rows.append((world.tick, world.agents[0].position, (c.x, c.y)))

    def fn(p):
        return (1.0, 0.0) if p.tick % 2 == 0 else (0.0, 1.0)

    run_ticks(w, [sim_helpers.Script(fn)], 6, observer=Obs())
    assert [r[0] for r in rows] == list(range(6))
    assert rows[0][1] == (5.0, 5.0)  # the start, before any step
    # The command just given is visible to the observer.
    assert [r[2] for r in rows] == [(1.0, 0.0), (0.0, 1.0)] * 3


def test_percept_reports_tick_time_and_own_position(sim_helpers):
    w = _world(dt=0.25)
    seen = []

    def fn(p):
        seen.append((p.tick, p.t, p.x, p.y, p.agent, p.dt, p.max_speed, p.radius))
        return (1.0, 0.0)

    run_ticks(w, [sim_helpers.Script(fn)], 5)
    assert [s[0] for s in seen] == [0, 1, 2, 3, 4]
    assert [s[1] for s in seen] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert seen[0][2:4] == (5.0, 5.0)
    assert all(s[4:] == ("a0", 0.25, 1.0, 0.3) for s in seen)
    # Positions grow along +x once the agent moves.
    xs = [s[2] for s in seen]
    assert xs == sorted(xs) and xs[-1] > xs[0]


def test_odometer_equals_path_length_of_a_straight_drive(sim_helpers):
    w = _world()
    out = run_ticks(w, [sim_helpers.Const(1.0, 0.0)], 50)
    assert out.outcome == "timeout"
    ag = w.agents[0]
    x, y = ag.position
    path = math.hypot(x - 5.0, y - 5.0)
    assert ag.percept.odometer == pytest.approx(path, abs=1e-9)
    # 50 ticks at 1 m/s and 0.1 s: 5 m, less at most the first tick's start-up.
    assert 4.9 - 1e-9 <= path <= 5.0 + 1e-9
    assert y == pytest.approx(5.0)


def test_odometer_sums_a_bent_path(sim_helpers):
    w = _world()

    def fn(p):
        return (1.0, 0.0) if p.tick < 30 else (0.0, 1.0)

    run_ticks(w, [sim_helpers.Script(fn)], 60)
    ag = w.agents[0]
    x, y = ag.position
    legs = abs(x - 5.0) + abs(y - 5.0)
    assert ag.percept.odometer == pytest.approx(legs, abs=0.05)
    assert ag.percept.odometer > math.hypot(x - 5.0, y - 5.0) + 1.0


def test_odometer_counts_no_motion_against_a_wall(sim_helpers):
    w = _world()
    run_ticks(w, [sim_helpers.Const(-1.0, 0.0)], 200)
    ag = w.agents[0]
    # From x = 5 to the wall at x = 0 (centre at about the radius): about 4.7 m, not 20 m.
    # The contact is found one step late, so the agent sinks in by up to one tick of motion and
    # is pushed back out: that in-and-out is real motion and counts (at most 2 v dt).
    travelled = 5.0 - ag.position[0]
    assert travelled == pytest.approx(4.7, abs=0.02)
    assert travelled - 1e-9 <= ag.percept.odometer <= travelled + 2 * 1.0 * w.dt


def test_run_continues_from_the_current_tick(sim_helpers):
    w = _world()
    run_ticks(w, [sim_helpers.Const(1.0, 0.0)], 10)
    out = run_ticks(w, [sim_helpers.Const(1.0, 0.0)], 25)
    assert (out.outcome, out.ticks) == ("timeout", 25)
    w.reset()
    assert w.tick == 0


def test_inactive_agents_are_not_asked(sim_helpers):
    def quit_at_3(p):
        if p.tick == 3:
            p.request("end_agent")
        return (1.0, 0.0)

    q = sim_helpers.Script(quit_at_3)
    other = sim_helpers.Const(0.0, 0.0)
    run_ticks(_world(2), [q, other], 20)
    assert q.calls == 4
    assert other.calls == 20


def test_sensing_agents_in_the_loop(sim_helpers):
    w = _world(2, sensor=SensorSpec(range=5.0))
    seen = []

    def fn(p):
        s = p.lookup("a1")
        seen.append(None if s is None else round(s.distance, 9))
        return (0.0, 0.0)

    run_ticks(w, [sim_helpers.Script(fn), sim_helpers.Const(0.0, 0.0)], 3)
    assert seen == [3.0, 3.0, 3.0]
