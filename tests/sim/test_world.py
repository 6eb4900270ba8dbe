"""ethogram.sim.world: determinism, reset, contacts, commands, effects, objects and sensors."""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import statistics
import struct
import subprocess
import sys

import pytest

from ethogram.sim import rng
from ethogram.sim.geometry import point_in_ring
from ethogram.sim.loop import run_ticks
from ethogram.sim.obstacles import Disc, Polygon, Segment
from ethogram.sim.sensing import SCAN_ALL
from ethogram.sim.world import AgentSpec, FieldSpec, ObjectSpec, SensorSpec, World, WorldSpec

# -- a busy scenario, self-contained so a subprocess can rebuild it -----------------------------


class _Goal:
    """Heads for a goal; the mine heads for where its sensor last saw the tank."""

    def __init__(self, goal, chase: str | None = None) -> None:
        self.goal = goal
        self.chase = chase
        self.finished = False

    def act(self, p):
        gx, gy = self.goal
        if self.chase is not None:
            s = p.sensed.get(self.chase)
            if s is not None:
                gx, gy = s.x, s.y
        dx, dy = gx - p.x, gy - p.y
        n = math.hypot(dx, dy)
        if n < 1e-9:
            return (0.0, 0.0)
        return (p.max_speed * dx / n, p.max_speed * dy / n)


def busy_spec(coverage: float = 0.2) -> WorldSpec:
    return WorldSpec(
        size=(40.0, 30.0),
        dt=0.1,
        obstacles=(
            Disc(20.0, 28.0, 1.5),
            Polygon(((5.0, 12.0), (8.0, 12.0), (8.0, 18.0), (5.0, 18.0))),
            Polygon(((30.0, 2.0), (33.0, 2.0), (33.0, 8.0), (31.0, 8.0), (31.0, 4.0), (30.0, 4.0))),
            Segment((34.0, 9.0), (34.0, 24.0), 0.2),
        ),
        fields=(FieldSpec("rocks", (11.0, 3.0, 29.0, 27.0), coverage, (0.5, 1.5), gap=0.4),),
        agents=(
            AgentSpec(
                "mine",
                "mine",
                0.3,
                2.0,
                (2.0, 15.0),
                sensor=SensorSpec(range=30.0, noise=0.2, dropout=0.1, ghost=0.05),
            ),
            AgentSpec("tank", "tank", 1.0, 1.0, (38.0, 15.0), sensor=SensorSpec(range=20.0)),
            AgentSpec("r1", "robot", 0.4, 1.5, (2.0, 4.0)),
            AgentSpec("r2", "robot", 0.4, 1.5, (2.0, 26.0)),
        ),
    )


def controllers_a():
    return [
        _Goal((38.0, 15.0), chase="tank"),
        _Goal((2.0, 15.0)),
        _Goal((38.0, 26.0)),
        _Goal((38.0, 4.0)),
    ]


def controllers_b():
    return [_Goal((20.0, 1.0)), _Goal((20.0, 29.0)), _Goal((15.0, 15.0)), _Goal((32.0, 5.0))]


class _Rec:
    def __init__(self) -> None:
        self.buf = bytearray()

    def on_tick(self, world) -> None:
        self.buf += struct.pack("<q", world.tick)
        for ag in world.agents:
            x, y = ag.position if ag.alive else (math.nan, math.nan)
            self.buf += struct.pack("<dd?", x, y, ag.alive)
        for name, s in world.agents[0].percept.sensed.items():
            vel = s.velocity or (math.nan, math.nan)
            self.buf += name.encode() + struct.pack("<dddd", s.x, s.y, *vel)


def run_busy(world: World, ctls, ticks: int) -> bytes:
    rec = _Rec()
    out = run_ticks(world, ctls, ticks, observer=rec)
    rec.buf += repr(out).encode()
    rec.buf += repr([ag.percept.odometer for ag in world.agents]).encode()
    return bytes(rec.buf)


def busy_digest(seed: int) -> str:
    return hashlib.sha256(run_busy(World(busy_spec(), seed), controllers_a(), 250)).hexdigest()


# -- determinism ------------------------------------------------------------------------------


def test_same_spec_and_seed_give_bit_identical_runs():
    a = run_busy(World(busy_spec(), 7), controllers_a(), 250)
    b = run_busy(World(busy_spec(), 7), controllers_a(), 250)
    assert a == b
    assert len(a) > 250 * 4 * 17


def test_chipmunk_step_called_straight_gives_pymunk_steps_run():
    # World._advance steps chipmunk itself when pymunk's Space.step has nothing pending
    a = World(busy_spec(), 7)
    assert a._cp_step is not None  # pymunk 7 keeps cpSpaceStep where the world looks
    b = World(busy_spec(), 7)
    b._cp_step = None  # every step through pymunk's Space.step
    assert run_busy(a, controllers_a(), 250) == run_busy(b, controllers_a(), 250)


def test_a_collision_handler_on_the_space_gets_pymunk_steps():
    # a handler's callbacks run inside the step: pymunk locks the space around it so that a
    # callback can remove a body, which chipmunk's step called straight would not
    w = World(busy_spec(), 7)
    removed = []

    def begin(arbiter, space, data):
        for shape in arbiter.shapes:
            body = shape.body
            if body.body_type == body.DYNAMIC and not removed:
                removed.append(body)
                space.remove(body, *body.shapes, *body.constraints)

    w.space.on_collision(begin=begin)
    ticks = 0
    while not removed and ticks < 250:
        w.begin_tick()
        for ag in w.agents:
            w.command(ag.index, *controllers_a()[ag.index].act(w.percept(ag.index)))
        w.step()
        ticks += 1
    assert removed, "no agent touched an obstacle"
    assert removed[0] not in w.space.bodies  # removed at the end of that step, as pymunk does


def test_busy_scenario_really_pushes_into_obstacles():
    # Guard for the determinism tests: the scenario must have contacts to be a real check.
    w = World(busy_spec(), 7)
    assert len(w.field_discs["rocks"]) > 30
    run_ticks(w, controllers_a(), 250)
    stuck = [
        ag
        for ag in w.agents
        if ag.alive and ag.percept.odometer < 0.9 * 250 * w.dt * ag.spec.max_speed
    ]
    assert stuck, "no agent was slowed down by an obstacle"


def test_different_seed_gives_different_field_and_run():
    w7, w8 = World(busy_spec(), 7), World(busy_spec(), 8)
    assert w7.field_discs["rocks"] != w8.field_discs["rocks"]
    assert run_busy(w7, controllers_a(), 100) != run_busy(w8, controllers_a(), 100)


def test_field_seed_overrides_run_seed():
    spec = WorldSpec(
        size=(40.0, 30.0), fields=(FieldSpec("f", (5.0, 5.0, 35.0, 25.0), 0.1, seed=123),)
    )
    assert World(spec, 1).field_discs["f"] == World(spec, 2).field_discs["f"]
    spec2 = WorldSpec(size=(40.0, 30.0), fields=(FieldSpec("f", (5.0, 5.0, 35.0, 25.0), 0.1),))
    assert World(spec2, 1).field_discs["f"] != World(spec2, 2).field_discs["f"]


def test_field_keeps_agent_starts_clear():
    w = World(busy_spec(0.3), 3)
    for ag in w.spec.agents:
        for d in w.field_discs["rocks"]:
            assert math.hypot(d.x - ag.start[0], d.y - ag.start[1]) >= d.r + ag.radius + 0.5 - 1e-9


def test_same_run_in_another_process_with_other_hash_seed(tmp_path):
    here = busy_digest(7)
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('tw', {__file__!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(m.busy_digest(7))\n"
    )
    env = dict(os.environ, PYTHONHASHSEED="12345")
    # Run outside the repository: from its root, the source folder ethogram/ would shadow the
    # installed package (whose ethogram.sim comes from sim/).
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        cwd=tmp_path,
    )
    assert out.stdout.strip() == here


# -- reset ------------------------------------------------------------------------------------


def test_reset_replays_a_scenario_as_a_fresh_world():
    fresh = run_busy(World(busy_spec(), 7), controllers_a(), 200)
    w = World(busy_spec(), 7)
    first = run_busy(w, controllers_a(), 200)
    w.reset()
    other = run_busy(w, controllers_b(), 150)
    w.reset()
    again = run_busy(w, controllers_a(), 200)
    assert first == fresh
    assert other != fresh
    assert again == fresh


def test_reset_after_effects_replays_as_fresh_world():
    # Scenario B destroys agents and so removes bodies; A must still replay exactly.
    def boom(p):
        if p.tick == 30:
            p.request("detonate", radius=50.0)
        return (1.0, 0.0)

    class Boom:
        finished = False

        def act(self, p):
            return boom(p)

    fresh = run_busy(World(busy_spec(), 4), controllers_a(), 150)
    w = World(busy_spec(), 4)
    run_busy(w, [Boom(), *controllers_b()[1:]], 80)
    assert not any(ag.alive for ag in w.agents)
    w.reset()
    assert all(ag.alive and ag.active for ag in w.agents)
    assert w.tick == 0 and w.events == [] and w.ended is None
    assert run_busy(w, controllers_a(), 150) == fresh


def test_reset_restores_start_pose_and_clears_state():
    w = World(busy_spec(), 2)
    run_ticks(w, controllers_b(), 60)
    assert w.agents[1].percept.odometer > 1.0
    w.reset()
    for ag, spec in zip(w.agents, w.spec.agents, strict=True):
        assert ag.position == spec.start
        assert ag.heading == spec.heading
        assert ag.percept.odometer == 0.0
        assert ag.ctrl.velocity == (0.0, 0.0)
        assert ag.body.velocity == (0.0, 0.0)
    assert w.agents[0].percept.sensed == {}
    assert w.agents[0].sensor.records == {}
    # Old bodies are gone from the space: exactly one body, control body, shape and joint each.
    assert len(w.space.bodies) == 2 * len(w.agents)
    assert len(w.space.constraints) == len(w.agents)


def test_episode_changes_sensor_noise_and_replays_identically():
    w = World(busy_spec(), 7)
    w.reset(episode=0)
    e0 = run_busy(w, controllers_a(), 120)
    w.reset(episode=1)
    e1 = run_busy(w, controllers_a(), 120)
    w.reset(episode=0)
    e0_again = run_busy(w, controllers_a(), 120)
    w.reset(episode=1)
    e1_again = run_busy(w, controllers_a(), 120)
    assert e0 != e1
    assert e0 == e0_again
    assert e1 == e1_again
    fresh = World(busy_spec(), 7)
    fresh.reset(episode=1)
    assert run_busy(fresh, controllers_a(), 120) == e1


def test_reset_clears_stale_sensor_readings():
    # After reset every sensor must be as in a fresh world: a reading from the previous
    # scenario (say, where the tank was last seen, its track) must not leak into the next one.
    fresh = World(busy_spec(), 7)
    w = World(busy_spec(), 7)
    run_ticks(w, controllers_a(), 120)
    assert w.agents[0].sensor.records
    w.reset()
    assert w.agents[0].sensor.records == {} and w.agents[0].percept.sensed == {}

    class Readings:
        def __init__(self) -> None:
            self.rows: list = []

        def on_tick(self, world: World) -> None:
            self.rows += [
                (ag.name, n, s.x, s.y, s.distance, s.tick, list(s.track), s.velocity)
                for ag in world.agents
                for n, s in ag.percept.sensed.items()
            ]

    got, want = Readings(), Readings()
    run_ticks(w, controllers_a(), 120, observer=got)
    run_ticks(fresh, controllers_a(), 120, observer=want)
    assert len({row[:2] for row in want.rows}) >= 2  # the tank seen, ghosts...
    assert any(row[-1] is not None for row in want.rows)  # ...and its velocity estimated
    assert got.rows == want.rows


def test_episode_changes_noise_keys():
    w = World(busy_spec(), 7)
    k0 = w.agents[0].percept.noise_key
    w.reset(episode=3)
    k3 = w.agents[0].percept.noise_key
    w.reset(episode=3)
    assert w.agents[0].percept.noise_key == k3
    assert k0 != k3
    assert w.episode == 3


def test_episode_does_not_change_the_field():
    w = World(busy_spec(), 7)
    discs = list(w.field_discs["rocks"])
    w.reset(episode=5)
    assert w.field_discs["rocks"] == discs


# -- contacts: no tunnelling ------------------------------------------------------------------

R = 0.3


def _signed_distance(ob, x, y) -> float:
    """Centre-to-surface distance, negative inside the obstacle."""
    if isinstance(ob, Disc):
        return math.hypot(x - ob.x, y - ob.y) - ob.r
    d = ob.nearest(x, y)[2]
    if isinstance(ob, Polygon):
        return -d if point_in_ring(x, y, ob.ring) else d
    from ethogram.sim.geometry import nearest_on_segment

    qx, qy, _ = nearest_on_segment(x, y, ob.a[0], ob.a[1], ob.b[0], ob.b[1])
    return math.hypot(x - qx, y - qy) - ob.radius


ELL = Polygon(((10.0, 2.0), (14.0, 2.0), (14.0, 8.0), (12.0, 8.0), (12.0, 4.0), (10.0, 4.0)))
CASES = {
    # name: (obstacle or None for the world's walls, start, goal behind or inside the obstacle)
    "wall-head-on": (None, (5.0, 5.0), (-5.0, 5.0)),
    "wall-oblique": (None, (15.0, 5.0), (25.0, 12.0)),
    "wall-corner": (None, (15.0, 5.0), (30.0, 20.0)),
    "disc-head-on": (Disc(12.0, 5.0, 1.5), (5.0, 5.0), (12.0, 5.0)),
    "disc-glancing": (Disc(12.0, 5.0, 1.5), (5.0, 5.6), (13.0, 6.0)),
    "square": (Polygon(((11.0, 3.0), (13.0, 3.0), (13.0, 7.0), (11.0, 7.0))), (5.0, 9.0), (13, 6)),
    "concave-notch": (ELL, (17.0, 9.0), (11.0, 5.0)),
    "concave-outside": (ELL, (5.0, 3.0), (13.0, 3.0)),
    "thin-segment": (Segment((12.0, 1.0), (12.0, 9.0), 0.05), (5.0, 5.3), (13.0, 6.0)),
}


def _push(case: str, speed: float, dt: float, substeps: int, ticks: int):
    ob, start, goal = CASES[case]
    obstacles = () if ob is None else (ob,)
    spec = WorldSpec(
        size=(20.0, 10.0),
        dt=dt,
        substeps=substeps,
        obstacles=obstacles,
        agents=(AgentSpec("a", "robot", R, speed, start),),
    )
    w = World(spec, 0)
    surfaces = list(w.statics)  # the walls and the obstacle
    dists: list[float] = []

    class Obs:
        def on_tick(self, world):
            x, y = world.agents[0].position
            dists.append(min(_signed_distance(s, x, y) for s in surfaces))

    class Go:
        finished = False

        def act(self, p):
            dx, dy = goal[0] - p.x, goal[1] - p.y
            n = math.hypot(dx, dy) or 1.0
            return (speed * dx / n, speed * dy / n)

    run_ticks(w, [Go()], ticks, observer=Obs())
    w.settle()
    x, y = w.agents[0].position
    dists.append(min(_signed_distance(s, x, y) for s in surfaces))
    return dists


@pytest.mark.parametrize("case", sorted(CASES))
def test_pushing_into_obstacles_never_sinks_in(case):
    # 1 m/s with 4 substeps of 25 ms: at most 2.5 cm of motion per physics step.
    dists = _push(case, speed=1.0, dt=0.1, substeps=4, ticks=200)
    assert min(dists) >= R - 0.05, f"centre {min(dists):.3f} m from the surface"
    # It really pressed against something (so the check above is not vacuous).
    assert dists[-1] <= R + 0.05
    assert min(dists[-50:]) >= R - 0.02  # steady contact: only the collision slop


@pytest.mark.parametrize("case", sorted(CASES))
def test_default_step_contact_depth_is_bounded_by_one_tick_of_motion(case):
    # With one physics step per tick Chipmunk finds a contact only after the overlap happened,
    # so an approach sinks in by up to one tick of motion before it is pushed out again.
    speed, dt = 2.0, 0.1
    dists = _push(case, speed=speed, dt=dt, substeps=1, ticks=200)
    assert min(dists) >= R - speed * dt - 0.02
    assert min(dists[-50:]) >= R - 0.02


@pytest.mark.parametrize("case", ["thin-segment", "disc-head-on", "wall-head-on"])
def test_fast_agent_with_substeps_does_not_pass_through(case):
    # 8 m/s is 0.8 m per tick, more than the agent's diameter plus a thin wall: substeps keep
    # it on the right side.
    dists = _push(case, speed=8.0, dt=0.1, substeps=8, ticks=100)
    assert min(dists) >= R - 0.1
    assert dists[-1] <= R + 0.05


def test_agent_slides_along_a_wall_without_friction():
    # Pushed at 45 degrees into the bottom wall, the agent keeps the tangential part of its
    # command: 1 m/s * cos 45 along the wall (friction would slow it).
    spec = WorldSpec(size=(40.0, 10.0), agents=(AgentSpec("a", "robot", R, 1.0, (5.0, 1.0)),))
    w = World(spec, 0)
    xs = []

    class Obs:
        def on_tick(self, world):
            xs.append(world.agents[0].position)

    s = math.sqrt(0.5)
    run_ticks(w, [_Const45(s)], 150, observer=Obs())
    (x0, y0), (x1, y1) = xs[50], xs[150 - 1]
    assert y0 == pytest.approx(R, abs=0.02) and y1 == pytest.approx(R, abs=0.02)
    assert (x1 - x0) / (99 * w.dt) == pytest.approx(s, rel=0.02)


class _Const45:
    finished = False

    def __init__(self, s: float) -> None:
        self.s = s

    def act(self, p):
        return (self.s, -self.s)


def test_agents_push_each_other_without_overlapping_much():
    spec = WorldSpec(
        size=(30.0, 10.0),
        agents=(
            AgentSpec("a", "robot", 0.5, 1.0, (5.0, 5.0)),
            AgentSpec("b", "robot", 0.5, 1.0, (25.0, 5.0)),
        ),
    )
    w = World(spec, 0)
    gaps: list[float] = []

    class Obs:
        def on_tick(self, world):
            (ax, ay), (bx, by) = world.agents[0].position, world.agents[1].position
            gaps.append(math.hypot(ax - bx, ay - by))

    class Go:
        finished = False

        def __init__(self, vx):
            self.vx = vx

        def act(self, p):
            return (self.vx, 0.0)

    run_ticks(w, [Go(1.0), Go(-1.0)], 250, observer=Obs())
    assert min(gaps) >= 1.0 - 0.25  # transient overlap at most ~one tick of closing motion
    assert gaps[-1] == pytest.approx(1.0, abs=0.05)


# -- command ----------------------------------------------------------------------------------


def _one_agent_world(**kw) -> World:
    agent = AgentSpec("a", "robot", 0.3, 1.5, (10.0, 10.0), heading=0.25, **kw)
    return World(WorldSpec(size=(20.0, 20.0), agents=(agent,)), 0)


@pytest.mark.parametrize(
    ("v", "expected"),
    [
        ((10.0, 0.0), (1.5, 0.0)),
        ((0.0, -3.0), (0.0, -1.5)),
        ((3.0, 4.0), (0.9, 1.2)),
        ((0.3, 0.4), (0.3, 0.4)),
        ((math.inf, 0.0), (1.5, 0.0)),
    ],
)
def test_command_clips_to_max_speed(v, expected):
    w = _one_agent_world()
    w.begin_tick()
    w.command(0, *v)
    c = w.agents[0].ctrl.velocity
    assert (c.x, c.y) == pytest.approx(expected)


@pytest.mark.parametrize("v", [(math.nan, 0.0), (0.0, math.nan), (math.nan, math.nan)])
def test_command_nan_stops_and_keeps_heading(v):
    w = _one_agent_world()
    w.begin_tick()
    w.command(0, 1.0, 0.0)
    w.step()
    w.begin_tick()
    w.command(0, *v)
    c = w.agents[0].ctrl.velocity
    assert (c.x, c.y) == (0.0, 0.0)
    assert w.agents[0].heading == 0.0  # from the earlier, valid command


def test_heading_follows_command_and_holds_when_stopped():
    w = _one_agent_world()
    assert w.percept(0).heading == 0.25  # the spec's heading before any command
    seen = []
    cmds = [(0.0, 1.0), (-1.0, 0.0), (0.0, 0.0), (1.0, -1.0), (1e-9, 0.0)]
    for vx, vy in cmds:
        w.begin_tick()
        w.command(0, vx, vy)
        w.step()
        w.begin_tick()
        seen.append(w.percept(0).heading)
    expected = [math.pi / 2, math.pi, math.pi, -math.pi / 4, -math.pi / 4]
    assert seen == pytest.approx(expected)


def test_body_speed_never_exceeds_max_speed():
    w = _one_agent_world()
    speeds = []
    for _ in range(40):
        w.begin_tick()
        w.command(0, 100.0, 100.0)
        w.step()
        v = w.agents[0].body.velocity
        speeds.append(math.hypot(v.x, v.y))
    assert max(speeds) <= 1.5 + 1e-9
    assert speeds[-1] == pytest.approx(1.5)
    p = w.percept(0)
    assert math.hypot(*p.velocity) == pytest.approx(1.5)


# -- effects: detonate, end_agent, end_scenario -------------------------------------------------


class _Still:
    finished = False

    def __init__(self) -> None:
        self.calls = 0

    def act(self, p):
        self.calls += 1
        return (0.0, 0.0)


class _Detonator(_Still):
    def __init__(self, tick: int, radius: float) -> None:
        super().__init__()
        self.tick = tick
        self.radius = radius

    def act(self, p):
        self.calls += 1
        if p.tick == self.tick:
            p.request("detonate", radius=self.radius)
        return (0.0, 0.0)


def _blast_world() -> World:
    # Mine at (10, 10). Surfaces from the mine's centre: t1 1.5 m, t3 1.95 m (within 2), t2
    # 2.6 m, t4 2.05 m (beyond 2).
    return World(
        WorldSpec(
            size=(20.0, 20.0),
            agents=(
                AgentSpec("mine", "mine", 0.3, 1.0, (10.0, 10.0)),
                AgentSpec("t1", "tank", 1.0, 1.0, (12.5, 10.0)),
                AgentSpec("t2", "tank", 1.0, 1.0, (10.0, 13.6)),
                AgentSpec("t3", "tank", 1.0, 1.0, (7.05, 10.0)),
                AgentSpec("t4", "tank", 1.0, 1.0, (10.0, 6.95), sensor=SensorSpec(range=15.0)),
            ),
        ),
        0,
    )


def test_detonate_destroys_agents_within_radius_and_itself():
    w = _blast_world()
    ctls = [_Detonator(3, 2.0), _Still(), _Still(), _Still(), _Still()]
    log = []

    class Watch:
        finished = False

        def act(self, p):
            log.append((p.tick, "mine" in p.sensed, "t1" in p.sensed))
            return ctls[4].act(p)

    out = run_ticks(w, [*ctls[:4], Watch()], 8)
    alive = {ag.name: ag.alive for ag in w.agents}
    assert alive == {"mine": False, "t1": False, "t2": True, "t3": False, "t4": True}
    assert [e.as_dict() for e in w.events] == [
        {"tick": 3, "agent": "mine", "kind": "detonate", "radius": 2.0, "destroyed": ["t1", "t3"]},
        {"tick": 3, "agent": "t1", "kind": "destroyed", "by": "mine"},
        {"tick": 3, "agent": "t3", "kind": "destroyed", "by": "mine"},
    ]
    # Destroyed agents acted up to and including the tick of the blast, never after.
    assert [c.calls for c in ctls[:4]] == [4, 4, 8, 4]
    assert out.outcome == "timeout"
    # Their bodies left the space; a survivor's sensor stops seeing them.
    assert len(w.space.bodies) == 2 * 2
    assert all(ag.body is None for ag in w.agents if not ag.alive)
    assert log[3] == (3, True, True)
    assert log[4] == (4, False, False)
    # Destroyed agents stay where they were.
    assert w.agent("t1").position == (12.5, 10.0)


def test_detonate_radius_zero_hits_only_touching_agents():
    w = World(
        WorldSpec(
            size=(20.0, 20.0),
            agents=(
                AgentSpec("mine", "mine", 0.3, 1.0, (10.0, 10.0)),
                AgentSpec("far", "tank", 1.0, 1.0, (11.5, 10.0)),
            ),
        ),
        0,
    )
    run_ticks(w, [_Detonator(0, 0.4), _Still()], 3)
    assert not w.agent("mine").alive
    assert w.agent("far").alive  # surface 0.5 m away


def test_effects_of_an_agent_destroyed_earlier_in_the_tick_are_dropped():
    w = _blast_world()
    ctls = [_Detonator(2, 2.0), _Detonator(2, 30.0), _Still(), _Still(), _Still()]
    run_ticks(w, ctls, 5)
    kinds = [(e.agent, e.kind) for e in w.events]
    assert kinds == [("mine", "detonate"), ("t1", "destroyed"), ("t3", "destroyed")]
    assert w.agent("t2").alive and w.agent("t4").alive


def test_end_scenario_ends_the_run():
    class Ender(_Still):
        def act(self, p):
            self.calls += 1
            if p.tick == 5:
                p.request("end_scenario", reason="boom")
            return (1.0, 0.0)

    w = _one_agent_world()
    out = run_ticks(w, [Ender()], 100)
    assert out.outcome == "ended"
    assert out.ticks == 6
    assert out.reason == "a: boom"
    assert w.ended is not None and w.ended.kind == "end_scenario"
    assert [e.as_dict() for e in w.events] == [
        {"tick": 5, "agent": "a", "kind": "end_scenario", "reason": "boom"}
    ]


def test_end_scenario_without_reason():
    class Ender(_Still):
        def act(self, p):
            p.request("end_scenario")
            return (0.0, 0.0)

    out = run_ticks(_one_agent_world(), [Ender()], 100)
    assert (out.outcome, out.ticks) == ("ended", 1)
    assert "a:" in out.reason and "ended the scenario" in out.reason


def test_end_agent_stops_the_agent():
    class Quitter(_Still):
        def act(self, p):
            self.calls += 1
            if p.tick == 10:
                p.request("end_agent")
            return (1.0, 0.0)

    spec = WorldSpec(
        size=(30.0, 10.0),
        agents=(
            AgentSpec("q", "robot", 0.3, 1.0, (5.0, 5.0)),
            AgentSpec("other", "robot", 0.3, 1.0, (5.0, 8.0)),
        ),
    )
    w = World(spec, 0)
    q = Quitter()
    positions = []

    class Obs:
        def on_tick(self, world):
            positions.append(world.agent("q").position)

    out = run_ticks(w, [q, _Still()], 40, observer=Obs())
    assert q.calls == 11
    assert out.outcome == "timeout"
    assert not w.agent("q").active and w.agent("q").alive
    assert [(e.tick, e.agent, e.kind) for e in w.events] == [(10, "q", "end_agent")]
    # It stops within a tick or two and then stays put.
    assert len(set(positions[13:])) == 1
    assert positions[-1][0] < 5.0 + 1.3


def test_last_active_agent_ending_completes_the_run():
    class Quitter(_Still):
        def act(self, p):
            if p.tick == 4:
                p.request("end_agent")
            return (0.0, 0.0)

    out = run_ticks(_one_agent_world(), [Quitter()], 100)
    assert (out.outcome, out.ticks) == ("completed", 5)


# -- objects: pickup, drop, delivery ---------------------------------------------------------


def _forage_world() -> World:
    return World(
        WorldSpec(
            size=(30.0, 20.0),
            objects=(
                ObjectSpec("can1", "can", (5.5, 5.0), deliver_to=(15.0, 5.0), deliver_radius=1.0),
                ObjectSpec("can2", "can", (8.0, 8.0)),
                ObjectSpec("rock", "rock", (5.2, 5.3)),
            ),
            agents=(AgentSpec("ant", "forager", 0.3, 1.0, (5.0, 5.0), sensor=SensorSpec(10.0)),),
        ),
        0,
    )


class _Courier:
    """Picks up the nearest can at tick 0, drives +x, drops it once past ``drop_x``."""

    def __init__(self, drop_x: float) -> None:
        self.drop_x = drop_x
        self.finished = False
        self.seen: list[tuple[int, tuple | None, set[str]]] = []

    def act(self, p):
        self.seen.append((p.tick, p.carrying, set(p.objects())))
        if p.tick == 0:
            p.request("pickup", kind="can", reach=1.0)
            p.request("pickup", kind="can", reach=10.0)  # already carrying: ignored
        if p.carrying is not None and p.x >= self.drop_x:
            p.request("drop")
            self.finished = True
        return (1.0, 0.0)


def test_pickup_carry_and_deliver():
    w = _forage_world()
    follow = []

    class Obs:
        def on_tick(self, world):
            o = world.objects[0]
            follow.append((world.tick, o.status, (o.x, o.y), world.agents[0].position))

    ctl = _Courier(14.5)
    out = run_ticks(w, [ctl], 200, observer=Obs())
    assert out.outcome == "completed"
    evs = [(e.kind, e.details.get("object")) for e in w.events]
    assert evs == [("pickup", "can1"), ("delivered", "can1")]
    assert w.delivered == 1
    assert w.objects[0].status == "delivered"
    assert w.objects[1].status == "free" and w.objects[2].status == "free"
    # Before the pickup the sensor saw everything in range; while carried, can1 is not sensed.
    assert ctl.seen[0] == (0, None, {"can1", "can2", "rock"})
    assert ctl.seen[1][1] == ("can1", "can")
    assert "can1" not in ctl.seen[1][2]
    # The carried can follows the carrier from the first step after the pickup until the tick
    # it is dropped (observers run after that tick's effects).
    assert follow[-1][1] == "delivered"
    assert len(follow) > 80
    for tick, status, opos, apos in follow[1:-1]:
        assert status == "carried", tick
        assert opos == apos
    assert w.agents[0].percept.carrying is None


def test_drop_outside_delivery_radius_leaves_it_free_where_dropped():
    w = _forage_world()
    ctl = _Courier(10.0)
    run_ticks(w, [ctl], 200)
    assert [e.kind for e in w.events] == ["pickup", "drop"]
    o = w.objects[0]
    assert o.status == "free"
    assert w.delivered == 0
    ax, ay = w.agents[0].position
    assert o.x == pytest.approx(ax, abs=0.15)  # dropped at the carrier's position that tick
    assert o.y == pytest.approx(ay)
    # Sensed again, at its new place.
    w.begin_tick()
    p = w.percept(0)
    s = p.objects()["can1"]
    assert (s.x, s.y) == (o.x, o.y)
    assert s.velocity == (0.0, 0.0)
    assert p.closest("can").name == "can1"


def test_pickup_with_nothing_in_reach():
    class Grab(_Still):
        def act(self, p):
            if p.tick == 0:
                p.request("pickup", kind="rock", reach=0.1)
                p.request("pickup", kind="tree", reach=100.0)
            return (0.0, 0.0)

    w = _forage_world()
    run_ticks(w, [Grab()], 2)
    assert [e.as_dict() for e in w.events] == [
        {"tick": 0, "agent": "ant", "kind": "pickup", "object": None},
        {"tick": 0, "agent": "ant", "kind": "pickup", "object": None},
    ]
    assert w.agents[0].percept.carrying is None


def test_reset_puts_objects_back():
    w = _forage_world()
    run_ticks(w, [_Courier(14.5)], 200)
    assert w.delivered == 1
    w.reset()
    assert w.delivered == 0
    assert [(o.status, (o.x, o.y)) for o in w.objects] == [
        ("free", (5.5, 5.0)),
        ("free", (8.0, 8.0)),
        ("free", (5.2, 5.3)),
    ]
    assert w.agents[0].percept.carrying is None


def test_destroyed_carrier_drops_its_load():
    class CarryAndBlow(_Still):
        def act(self, p):
            if p.tick == 0:
                p.request("pickup", kind="can", reach=1.0)
            if p.tick == 20:
                p.request("detonate", radius=0.5)
            return (1.0, 0.0)

    w = _forage_world()
    run_ticks(w, [CarryAndBlow()], 25)
    o = w.objects[0]
    assert o.status == "free" and o.carrier is None
    assert (o.x, o.y) == w.agents[0].position


def test_objects_out_of_range_are_not_sensed():
    w = World(
        WorldSpec(
            size=(40.0, 20.0),
            objects=(ObjectSpec("near", "can", (14.0, 5.0)), ObjectSpec("far", "can", (15.5, 5.0))),
            agents=(AgentSpec("ant", "forager", 0.3, 1.0, (5.0, 5.0), sensor=SensorSpec(10.0)),),
        ),
        0,
    )
    w.begin_tick()
    p = w.percept(0)
    assert set(p.objects()) == {"near"}
    assert p.lookup("near").distance == pytest.approx(9.0)
    assert p.lookup("far") is None


# -- sensors ----------------------------------------------------------------------------------


def _sensor_world(sensor: SensorSpec, targets, seed: int = 0) -> World:
    agents = [AgentSpec("obs", "robot", 0.3, 1.0, (20.0, 20.0), sensor=sensor)]
    agents += [AgentSpec(n, "tank", 0.5, 2.0, pos) for n, pos in targets]
    return World(WorldSpec(size=(100.0, 40.0), agents=tuple(agents)), seed)


def _log_sensing(world: World, target: str, ctls, ticks: int, sim_helpers):
    logger = sim_helpers.SensorLog(sim_helpers.Const(0.0, 0.0), target)
    trace = sim_helpers.Trace()
    ctls = list(ctls)
    ctls += [sim_helpers.Const(0.0, 0.0) for _ in range(len(world.agents) - 1 - len(ctls))]
    run_ticks(world, [logger, *ctls], ticks, observer=trace)
    return logger, trace


def test_sensor_range_limit(sim_helpers):
    w = _sensor_world(SensorSpec(range=10.0), [("in", (29.9, 20.0)), ("out", (30.2, 20.0))])
    w.begin_tick()
    p = w.percept(0)
    assert p.sensed["in"].detected
    assert p.sensed["in"].distance == pytest.approx(9.9)
    assert "out" not in p.sensed
    assert p.lookup("out") is None
    assert [s.name for s in p.agents()] == ["in"]
    assert p.closest("tank").name == "in"


def test_sensor_detects_exactly_while_in_range(sim_helpers):
    # A target drives away through the edge of the range and comes back.
    class OutAndBack:
        finished = False

        def act(self, p):
            return (1.0, 0.0) if p.tick < 60 else (-1.0, 0.0)

    w = _sensor_world(SensorSpec(range=10.0), [("t", (26.0, 20.0))])
    log, trace = _log_sensing(w, "t", [OutAndBack()], 120, sim_helpers)
    flips = 0
    for (tick, det, *_), (_, pos) in zip(log.rows, trace.rows, strict=True):
        true_d = math.hypot(pos[1][0] - 20.0, pos[1][1] - 20.0)
        if abs(true_d - 10.0) > 1e-9:
            assert det == (true_d <= 10.0), tick
    for a, b in zip(log.rows, log.rows[1:], strict=False):
        flips += a[1] != b[1]
    assert flips == 2


def test_sensor_noise_is_gaussian_and_deterministic(sim_helpers):
    sensor = SensorSpec(range=30.0, noise=0.3)
    log, _ = _log_sensing(_sensor_world(sensor, [("t", (25.0, 22.0))]), "t", [], 1500, sim_helpers)
    ex = [r[2] - 25.0 for r in log.rows]
    ey = [r[3] - 22.0 for r in log.rows]
    assert all(r[1] for r in log.rows)
    assert abs(statistics.fmean(ex)) < 0.03 and abs(statistics.fmean(ey)) < 0.03
    assert statistics.pstdev(ex) == pytest.approx(0.3, rel=0.1)
    assert statistics.pstdev(ey) == pytest.approx(0.3, rel=0.1)
    assert abs(statistics.correlation(ex, ey)) < 0.1
    again, _ = _log_sensing(
        _sensor_world(sensor, [("t", (25.0, 22.0))]), "t", [], 1500, sim_helpers
    )
    assert again.as_bytes() == log.as_bytes()
    other, _ = _log_sensing(
        _sensor_world(sensor, [("t", (25.0, 22.0))], seed=1), "t", [], 1500, sim_helpers
    )
    assert other.as_bytes() != log.as_bytes()


def test_sensor_without_noise_is_exact(sim_helpers):
    log, _ = _log_sensing(
        _sensor_world(SensorSpec(range=30.0), [("t", (25.0, 22.0))]), "t", [], 5, sim_helpers
    )
    assert all((r[2], r[3]) == (25.0, 22.0) for r in log.rows)


def test_sensor_noise_differs_per_target(sim_helpers):
    sensor = SensorSpec(range=30.0, noise=0.3)
    w = _sensor_world(sensor, [("t1", (25.0, 22.0)), ("t2", (25.0, 22.0))])
    w.begin_tick()
    p = w.percept(0)
    assert (p.sensed["t1"].x, p.sensed["t1"].y) != (p.sensed["t2"].x, p.sensed["t2"].y)


def test_sensor_dropout_flickers_at_the_configured_rate(sim_helpers):
    sensor = SensorSpec(range=30.0, dropout=0.3)
    w = _sensor_world(sensor, [("t", (25.0, 22.0)), ("u", (15.0, 22.0))])
    log, _ = _log_sensing(w, "t", [], 2000, sim_helpers)
    det = [r[1] for r in log.rows]
    rate = sum(det) / len(det)
    assert rate == pytest.approx(0.7, abs=0.04)
    losses = sum(1 for a, b in itertools.pairwise(det) if a and not b)
    # Independent per tick: about 0.7 * 0.3 * 2000 = 420 losses, not a few long gaps.
    assert 300 < losses < 540
    # The other target's pattern is not the same.
    w.reset()
    log_u, _ = _log_sensing(w, "u", [], 2000, sim_helpers)
    assert [r[1] for r in log_u.rows] != det


def test_sensor_ghosts_appear_within_range(sim_helpers):
    sensor = SensorSpec(range=10.0, ghost=0.2)
    w = _sensor_world(sensor, [("t", (60.0, 20.0))])  # 40 m away: never truly seen
    log, _ = _log_sensing(w, "t", [], 2000, sim_helpers)
    ghosts = log.detected_rows()
    assert len(ghosts) / 2000 == pytest.approx(0.2, abs=0.03)
    dists = [math.hypot(x - 20.0, y - 20.0) for _, _, x, y, _ in ghosts]
    assert max(dists) <= 10.0 + 1e-9
    # Spread over the disc of the range (area-uniform: median radius about 7 m).
    assert statistics.median(dists) == pytest.approx(10.0 / math.sqrt(2.0), abs=0.7)
    assert len({(x, y) for _, _, x, y, _ in ghosts}) == len(ghosts)


def test_no_ghosts_by_default(sim_helpers):
    w = _sensor_world(SensorSpec(range=10.0), [("t", (60.0, 20.0))])
    log, _ = _log_sensing(w, "t", [], 500, sim_helpers)
    assert log.detected_rows() == []


def test_sensed_velocity_from_track(sim_helpers):
    w = _sensor_world(SensorSpec(range=60.0, track=5), [("t", (25.0, 10.0))])
    log, _ = _log_sensing(w, "t", [sim_helpers.Const(1.0, 0.5)], 60, sim_helpers)
    # The estimate needs a full track: track + 1 = 6 detections.
    assert all(r[4] is None for r in log.rows[:5])
    assert log.rows[5][4] is not None
    for tick, _, _, _, vel in log.rows[8:]:
        assert vel == pytest.approx((1.0, 0.5), abs=1e-6), tick


def test_sensed_velocity_none_until_the_track_is_full(sim_helpers):
    # The target starts out of range and drives in: velocity stays None until it has been seen
    # track + 1 = 6 times (a short baseline would amplify sensor noise).
    w = _sensor_world(SensorSpec(range=10.0), [("t", (32.0, 20.0))])
    log, _ = _log_sensing(w, "t", [sim_helpers.Const(-1.0, 0.0)], 60, sim_helpers)
    first = next(i for i, r in enumerate(log.rows) if r[1])
    assert first > 5
    assert all(r[4] is None for r in log.rows[: first + 5])
    assert log.rows[first + 5][4] == pytest.approx((-1.0, 0.0))


def test_sensed_velocity_with_noise_is_right_on_average(sim_helpers):
    sensor = SensorSpec(range=90.0, noise=0.05, track=5)
    w = _sensor_world(sensor, [("t", (25.0, 10.0))])
    log, _ = _log_sensing(w, "t", [sim_helpers.Const(1.0, 0.5)], 300, sim_helpers)
    vs = [r[4] for r in log.rows[10:]]
    assert statistics.fmean(v[0] for v in vs) == pytest.approx(1.0, abs=0.05)
    assert statistics.fmean(v[1] for v in vs) == pytest.approx(0.5, abs=0.05)
    # Noise reaches the estimate (it comes from the track, not the ground truth), smoothed by the
    # track: the end points are 5 ticks (0.5 s) apart, so the error's std is about
    # 0.05 * sqrt(2) / 0.5 = 0.14 m/s per axis (0.7 m/s from two neighbouring ticks).
    sd = statistics.pstdev(v[0] for v in vs)
    assert 0.1 < sd < 0.2
    s = w.agents[0].percept.sensed["t"]
    assert len(s.track) == 6


def test_sensor_is_off_without_a_spec():
    spec = WorldSpec(
        size=(20.0, 20.0),
        agents=(
            AgentSpec("blind", "robot", 0.3, 1.0, (5.0, 5.0)),
            AgentSpec("t", "tank", 0.5, 1.0, (6.0, 5.0)),
        ),
    )
    w = World(spec, 0)
    w.begin_tick()
    p = w.percept(0)
    assert p.sensed == {}
    assert p.lookup("t") is None
    assert p.sensor_range == 0.0


# -- percept obstacles ------------------------------------------------------------------------


def test_percept_obstacles_include_everything_within_reach():
    w = World(busy_spec(0.3), 11)
    reach = w.spec.obstacle_reach
    p = w.agents[0].percept
    r = rng.stream(0, "points")
    checked = 0
    for k in range(300):
        p.x, p.y = r.uniform(0.0, 40.0), r.uniform(0.0, 30.0)
        p.stamp = -10 - k  # a new tick: drop the per-tick cache
        got = sorted(round(d, 9) for _, _, d in p.obstacles())
        for ob in w.statics:
            d = ob.nearest(p.x, p.y)[2]
            if d <= reach:
                checked += 1
                assert round(d, 9) in got
    assert checked > 1000


def test_percept_obstacle_distances_are_surface_distances():
    spec = WorldSpec(
        size=(20.0, 20.0),
        obstacles=(Disc(10.0, 10.0, 2.0),),
        agents=(AgentSpec("a", "robot", 0.3, 1.0, (13.0, 14.0)),),
    )
    w = World(spec, 0)
    w.begin_tick()
    obs = w.percept(0).obstacles()
    near = [o for o in obs if o[2] <= 5.0]
    assert len(near) == 1
    assert near[0] == pytest.approx((11.2, 11.6, 3.0))


def test_many_agents_are_driven_as_one_agent_alone_is():
    """With more than SCAN_ALL agents the commands reach the control bodies in one batch write
    at the step: each agent, far from the others, moves exactly as it would alone, also after
    another one is stopped for good or destroyed."""
    n = SCAN_ALL + 8
    specs = tuple(
        AgentSpec(f"a{i}", "robot", 0.3, 1.5, (5.0 + 10.0 * (i % 5), 5.0 + 10.0 * (i // 5)))
        for i in range(n)
    )
    size = (50.0, 10.0 * (n // 5 + 1))

    def command(i: int, tick: int) -> tuple[float, float]:
        a = 0.7 * i + 0.3 * tick
        return ((0.5 + 0.2 * i) * math.cos(a), (0.5 + 0.2 * i) * math.sin(a))  # some clip

    crowd = World(WorldSpec(size=size, agents=specs), 0)
    alone = [World(WorldSpec(size=size, agents=(s,)), 0) for s in specs]
    for tick in range(30):
        if tick == 10:
            crowd.agents[3].percept.request("end_agent")
            crowd.apply_effects()
            alone[3].agents[0].percept.request("end_agent")
            alone[3].apply_effects()
        crowd.begin_tick()
        for i, w in enumerate(alone):
            w.begin_tick()
            if crowd.agents[i].active:
                crowd.command(i, *command(i, tick))
                w.command(0, *command(i, tick))
            w.step()
        if tick == 20:  # between the commands and the step, as effects come in a tick
            crowd.agents[7].percept.request("detonate", radius=0.1)
            crowd.apply_effects()
        crowd.step()
    crowd.settle()
    for i, w in enumerate(alone):
        w.settle()
        if i == 7:
            assert not crowd.agents[i].alive
            continue
        assert crowd.agents[i].position == w.agents[0].position
        assert crowd.agents[i].ctrl.velocity == w.agents[0].ctrl.velocity


@pytest.mark.parametrize("n", [2, SCAN_ALL + 2])
def test_sensors_see_the_positions_a_world_of_another_body_reads(n):
    """A world of another body fills only each agent's ``x, y`` in ``_read_poses`` (as
    docs/robots.md says): the sensors report those positions, with and without the grid."""

    class Teleport(World):
        def _read_poses(self) -> None:
            for k, ag in enumerate(self.agents):
                ag.x, ag.y = 10.0 + k, 10.0

    specs = tuple(
        AgentSpec(f"a{k}", "robot", 0.3, 1.0, (45.0, 5.0 + 3.0 * k), sensor=SensorSpec(range=2.5))
        for k in range(n)
    )
    w = Teleport(WorldSpec(size=(50.0, 50.0), agents=specs), 0)
    w.begin_tick()
    s = w.agents[0].percept.sensed
    assert list(s) == [f"a{k}" for k in (1, 2) if k < n]  # a3 is 3 m off, out of range
    assert (s["a1"].x, s["a1"].y) == (11.0, 10.0)
