"""Percept factories for trigger tests (the Percept is built directly: no world, no pymunk).

Triggers cache their value per ``percept.stamp``: :func:`tick` advances the clock and the stamp.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from typing import Any

import pytest

from ethogram.sim.obstacles import Disc, ObstacleIndex
from ethogram.sim.params import BuildContext, Targeted
from ethogram.sim.percept import Percept, Sensed
from ethogram.sim.roads import Road
from ethogram.triggers import TRIGGERS, Trigger

BOUNDS = (-50.0, -50.0, 50.0, 50.0)
ROADS = {"r": Road("r", ((0.0, 0.0), (10.0, 0.0)))}
PLACES = {"home": (3.0, 4.0)}
REQUIRED: dict[str, Any] = {
    "goal": [1.0, 2.0],
    "seconds": 1.0,
    "road": "r",
    "at": [[0, False], [10, True]],
}


def make_percept(
    *,
    x: float = 0.0,
    y: float = 0.0,
    heading: float = 0.0,
    radius: float = 0.5,
    max_speed: float = 1.0,
    dt: float = 0.1,
    tick: int = 0,
    stamp: int | None = None,
    objects: Mapping[str, Sensed] | None = None,
    obstacles=(),
) -> Percept:
    objs = dict(objects or {})
    p = Percept(
        agent="me",
        index=0,
        kind="robot",
        radius=radius,
        max_speed=max_speed,
        dt=dt,
        noise_key=7,
        sensor_range=50.0,
        obstacle_index=ObstacleIndex.build(list(obstacles), BOUNDS, 5.0),
        roads=dict(ROADS),
        places=dict(PLACES),
        sense_objects=(lambda _p: objs) if objs else None,
    )
    p.x, p.y, p.heading = x, y, heading
    p.tick = tick
    p.stamp = tick if stamp is None else stamp
    p.t = tick * dt
    return p


def tick(p: Percept, n: int = 1, **attrs: Any) -> Percept:
    """Advance ``n`` ticks (tick, stamp and sim time) and set attributes such as ``x``."""
    p.tick += n
    p.stamp += n
    p.t = p.tick * p.dt
    p._sensed_objects = None
    for k, v in attrs.items():
        setattr(p, k, v)
    return p


def sense(
    p: Percept,
    name: str,
    x: float,
    y: float,
    *,
    kind: str = "tank",
    radius: float = 0.5,
    velocity: tuple[float, float] | None = None,
    detected: bool = True,
) -> Sensed:
    """Report agent ``name`` at ``(x, y)``; with ``velocity``, a full track (six samples, one
    second apart) at that constant velocity gives it."""
    s = Sensed(name, kind, radius, True, 5)
    s.x, s.y = x, y
    s.distance = math.hypot(x - p.x, y - p.y)
    s.detected = detected
    s.tick = p.tick
    if velocity is not None:
        for k in range(5, 0, -1):
            s.track.append((p.t - k, x - k * velocity[0], y - k * velocity[1]))
    s.track.append((p.t, x, y))
    p.sensed[name] = s
    return s


def obj(name: str, kind: str, x: float, y: float, p_x: float = 0.0, p_y: float = 0.0) -> Sensed:
    s = Sensed(name, kind, 0.2, False, 1)
    s.x, s.y = x, y
    s.distance = math.hypot(x - p_x, y - p_y)
    s.detected = True
    return s


def ctx(salt: int = 0) -> BuildContext:
    return BuildContext("me", PLACES, ROADS, salt)


def make_trigger(name: str, **kw: Any) -> Trigger:
    """Trigger ``name`` made from ``kw`` (validated by its model, ``debounce`` included)."""
    kind = TRIGGERS.get(name)
    return kind.make(kind.params.model_validate(kw), ctx())


def default_kw(name: str) -> dict[str, Any]:
    """Generic values for the required keys of trigger ``name``."""
    model = TRIGGERS.get(name).params
    kw = {
        k: v
        for k, v in REQUIRED.items()
        if k in model.model_fields and model.model_fields[k].is_required()
    }
    if issubclass(model, Targeted):
        kw["target"] = "t"
    return kw


def random_percepts(n: int = 30, seed: int = 3) -> list[Percept]:
    rnd = random.Random(seed)
    out = []
    for i in range(n):
        x, y = rnd.uniform(-5, 5), rnd.uniform(-5, 5)
        if i == 0:
            x, y = 1.0, 2.0  # on the goal
        cans = {"c": obj("c", "can", rnd.uniform(-5, 5), rnd.uniform(-5, 5), x, y)}
        p = make_percept(
            x=x, y=y, tick=i, objects=cans if i % 2 else None, obstacles=[Disc(0, 0, 1)]
        )
        p.odometer = rnd.uniform(0, 10)
        p.carrying = ("c0", "can") if i % 3 == 0 else None
        if i % 4:
            vel = None if i % 5 == 0 else (rnd.uniform(-2, 2), rnd.uniform(-2, 2))
            tx, ty = (x, y) if i == 1 else (rnd.uniform(-5, 5), rnd.uniform(-5, 5))
            sense(p, "t", tx, ty, velocity=vel, detected=i % 7 != 6)
        out.append(p)
    return out


@pytest.fixture(name="make_percept")
def _make_percept() -> Callable[..., Percept]:
    return make_percept


@pytest.fixture(name="tick")
def _tick() -> Callable[..., Percept]:
    return tick


@pytest.fixture(name="sense")
def _sense() -> Callable[..., Sensed]:
    return sense


@pytest.fixture(name="obj")
def _obj() -> Callable[..., Sensed]:
    return obj


@pytest.fixture(name="make_trigger")
def _make_trigger() -> Callable[..., Trigger]:
    return make_trigger


@pytest.fixture(name="default_kw")
def _default_kw() -> Callable[..., dict[str, Any]]:
    return default_kw


@pytest.fixture(name="random_percepts")
def _random_percepts() -> Callable[..., list[Percept]]:
    return random_percepts


@pytest.fixture(name="ctx")
def _ctx() -> Callable[..., BuildContext]:
    return ctx
