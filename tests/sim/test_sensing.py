"""Sensing other agents through the grid: exactly what looking at every pair would report."""

from __future__ import annotations

import math
import random

import pytest

from ethogram.sim import rng
from ethogram.sim.sensing import SCAN_ALL, AgentGrid
from ethogram.sim.world import AgentSpec, ObjectSpec, SensorSpec, World, WorldSpec


def _swarm(n: int, seed: int, *, walls: bool = True, size: float = 60.0) -> WorldSpec:
    r = random.Random(seed)
    sensors = [
        None,
        SensorSpec(range=3.0),
        SensorSpec(range=5.0, noise=0.1),
        SensorSpec(range=5.0, dropout=0.2),
        SensorSpec(range=12.0, noise=0.05, dropout=0.1, track=3),
        SensorSpec(range=70.0),
    ]
    agents = tuple(
        AgentSpec(
            f"a{i}",
            r.choice(["robot", "tank"]),
            0.3,
            1.5,
            (r.uniform(2, size - 2), r.uniform(2, size - 2)),
            sensor=r.choice(sensors),
        )
        for i in range(n)
    )
    return WorldSpec(size=(size, size), walls=walls, agents=agents)


def _expected(w: World, obs: int) -> list[tuple[str, float, float]]:
    """What the observer's sensor reports this tick, worked out pair by pair."""
    o = w.agents[obs]
    sensor = o.spec.sensor
    assert sensor is not None and sensor.ghost == 0.0
    out = []
    for t in w.agents:
        if t is o or not t.alive:
            continue
        if math.hypot(t.x - o.x, t.y - o.y) > sensor.range:
            continue
        k = rng.key(w.seed, w.episode, "sensor", o.name, t.name)
        if sensor.dropout > 0.0 and rng.uniform(k, w.tick, 0) < sensor.dropout:
            continue
        x, y = t.x, t.y
        if sensor.noise > 0.0:
            x += sensor.noise * rng.gauss(k, w.tick, 1)
            y += sensor.noise * rng.gauss(k, w.tick, 2)
        out.append((t.name, x, y))
    return out


def _drive(w: World, ticks: int, seed: int, check) -> int:
    r = random.Random(seed)
    heading = [r.uniform(0, 2 * math.pi) for _ in w.agents]
    checked = 0
    for tick in range(ticks):
        w.begin_tick()
        for i, ag in enumerate(w.agents):
            if ag.sensor is not None and ag.active:
                checked += check(w, i)
        if tick == ticks // 2:  # some agents blow up (radius 0: only themselves)
            for ag in w.agents[::7]:
                ag.percept.request("detonate", radius=0.0)
            w.apply_effects()
        for i, ag in enumerate(w.agents):
            if ag.active:
                heading[i] += r.uniform(-0.3, 0.3)
                w.command(i, 1.5 * math.cos(heading[i]), 1.5 * math.sin(heading[i]))
        w.step()
    return checked


def _same_as_every_pair(w: World, i: int) -> int:
    got = [(n, s.x, s.y) for n, s in w.agents[i].percept.sensed.items()]
    assert got == _expected(w, i), (w.tick, w.agents[i].name)
    assert all(s.detected and s.tick == w.tick for s in w.agents[i].percept.sensed.values())
    return len(got)


@pytest.mark.parametrize("n", [3, SCAN_ALL + 1, 90])
def test_grid_reports_exactly_what_every_pair_would(n: int) -> None:
    w = World(_swarm(n, n), seed=3)
    reported = _drive(w, 60, n, _same_as_every_pair)
    assert reported > n  # the check saw detections, not only empty reports


def _expected_objects(w: World, obs: int) -> list[tuple[str, float, float]]:
    """What the observer's sensor reports of the objects this tick, object by object."""
    o = w.agents[obs]
    sensor = o.spec.sensor
    assert sensor is not None
    out = []
    for ob in w.objects:
        if ob.status != "free" or math.hypot(ob.x - o.x, ob.y - o.y) > sensor.range:
            continue
        k = rng.key(w.seed, w.episode, "sensor", o.name, ob.spec.name)
        if sensor.dropout > 0.0 and rng.uniform(k, w.tick, 0) < sensor.dropout:
            continue
        x, y = ob.x, ob.y
        if sensor.noise > 0.0:
            x += sensor.noise * rng.gauss(k, w.tick, 1)
            y += sensor.noise * rng.gauss(k, w.tick, 2)
        out.append((ob.spec.name, x, y))
    return out


@pytest.mark.parametrize("count", [5, SCAN_ALL + 1, 300])
def test_object_grid_reports_exactly_what_every_object_would(count: int) -> None:
    """Objects picked up, carried and dropped elsewhere leave and re-enter the object grid;
    every sensor still reports what looking at each object would, in file order."""
    r = random.Random(count)
    spec = _swarm(40, 7)
    objects = tuple(
        ObjectSpec(f"o{i}", r.choice(["can", "rock"]), (r.uniform(-5, 65), r.uniform(-5, 65)))
        for i in range(count)
    )
    w = World(WorldSpec(size=spec.size, agents=spec.agents, objects=objects), seed=5)
    heading = [r.uniform(0, 2 * math.pi) for _ in w.agents]
    reported, happened = 0, set()
    for episode in range(2):
        w.reset(episode)
        for tick in range(40):
            w.begin_tick()
            for i, ag in enumerate(w.agents):
                if ag.sensor is None:
                    continue
                got = [(n, s.x, s.y) for n, s in w.percept(i).objects().items()]
                assert got == _expected_objects(w, i), (episode, tick, ag.name)
                reported += len(got)
                # pick-ups on even ticks, drops on odd ones: each must update the grid
                if r.random() < 0.3 and tick % 2 == 0:
                    ag.percept.request("pickup", kind="can", reach=6.0)
                elif r.random() < 0.3 and tick % 2 == 1:
                    ag.percept.request("drop")
            w.apply_effects()
            for i in range(len(w.agents)):
                heading[i] += r.uniform(-0.3, 0.3)
                w.command(i, 1.5 * math.cos(heading[i]), 1.5 * math.sin(heading[i]))
            w.step()
        happened |= {(e.kind, e.details.get("object") is not None) for e in w.events}
    assert reported > count  # the check saw detections, not only empty reports
    assert {("pickup", True), ("drop", True)} <= happened  # and objects leaving and returning


def test_agents_outside_the_world_are_sensed_too() -> None:
    # No walls: agents drift out of [0, size] to negative coordinates.
    w = World(_swarm(60, 5, walls=False, size=12.0), seed=1)
    _drive(w, 120, 5, _same_as_every_pair)
    assert min(min(ag.x, ag.y) for ag in w.agents) < -5.0


def test_episodes_change_the_noise_and_replay() -> None:
    def readings(w: World) -> list:
        rows: list = []

        def log(w: World, i: int) -> int:
            rows.extend((i, n, s.x, s.y) for n, s in w.agents[i].percept.sensed.items())
            return 0

        _drive(w, 40, 2, log)
        return rows

    w = World(_swarm(40, 2), seed=9)
    w.reset(episode=4)
    first = readings(w)
    w.reset(episode=5)
    other = readings(w)
    w.reset(episode=4)
    assert readings(w) == first != other


def test_records_and_keys_only_for_pairs_that_met() -> None:
    # Two clusters far apart: no sensor ever holds a record (or a noise key) of the other
    # cluster's agents.
    agents = [
        AgentSpec(f"a{i}", "robot", 0.3, 1.0, (5.0 + i, 5.0), sensor=SensorSpec(5.0, noise=0.1))
        for i in range(20)
    ]
    agents += [
        AgentSpec(f"b{i}", "robot", 0.3, 1.0, (5.0 + i, 90.0), sensor=SensorSpec(5.0))
        for i in range(20)
    ]
    w = World(WorldSpec(size=(100.0, 100.0), agents=tuple(agents)), 0)
    for _ in range(5):
        w.begin_tick()
        w.step()
    for ag in w.agents:
        assert ag.sensor is not None
        same = {i for i in range(40) if (i < 20) == (ag.index < 20) and abs(i - ag.index) <= 5}
        assert set(ag.sensor.records) == same - {ag.index}
        assert set(ag.sensor.keys) <= same
        if ag.index >= 20:  # a noiseless sensor without dropouts never needs a key
            assert ag.sensor.keys == {}


def test_grid_near_holds_every_agent_in_range() -> None:
    r = random.Random(0)
    xs = [r.uniform(-30, 30) for _ in range(400)]
    ys = [r.uniform(-30, 30) for _ in range(400)]
    for i in range(0, 400, 9):  # some dead
        xs[i] = ys[i] = math.nan
    grid = AgentGrid(4.0, len(xs))
    grid.update(xs, ys)
    for _ in range(3):  # everyone moves (some across cells), some die
        _check_near(grid, xs, ys, r)
        for i in range(400):
            xs[i] += r.uniform(-3, 3)
            ys[i] += r.uniform(-3, 3)
            if r.random() < 0.05:
                xs[i] = ys[i] = math.nan
        grid.update(xs, ys)
    _check_near(grid, xs, ys, r)
    assert grid.live == sum(x == x for x in xs)
    assert sorted(i for cell in grid.cells.values() for i in cell) == [
        i for i in range(400) if xs[i] == xs[i]
    ]


def _check_near(grid: AgentGrid, xs: list[float], ys: list[float], r: random.Random) -> None:
    for i in range(1, 400, 2):
        if xs[i] != xs[i]:  # the dead sense nothing
            continue
        rad = r.choice([0.5, 4.0, 9.0, 80.0])
        near = grid.near(i, xs[i], ys[i], rad)
        inside = {k for k in range(400) if math.hypot(xs[k] - xs[i], ys[k] - ys[i]) <= rad}
        assert inside <= set(near)
        assert len(near) == len(set(near))
        # from any point (the object grid's question): the same, and in file order
        px, py = xs[i] + r.uniform(-2, 2), ys[i] + r.uniform(-2, 2)
        around = grid.around(px, py, rad)
        assert {k for k in range(400) if math.hypot(xs[k] - px, ys[k] - py) <= rad} <= set(around)
        assert around == sorted(set(around))
        if rad <= grid.cell:  # the 3 x 3 block around its cell, kept from earlier ticks
            c = grid.cell
            ci, cj = int(xs[i] // c), int(ys[i] // c)
            block = {
                k
                for k in range(400)
                if xs[k] == xs[k]
                and abs(int(xs[k] // c) - ci) <= 1
                and abs(int(ys[k] // c) - cj) <= 1
            }
            assert set(near) == block
