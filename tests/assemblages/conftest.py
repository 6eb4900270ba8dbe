"""Percept factories for motor schema and assemblage tests.

A Percept is built directly (no world, no pymunk): an obstacle index over a fixed square, a road
``r`` along the x axis, a place ``home`` and optional sensed agents and objects.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from functools import partial
from typing import Any

import factories
import pytest
from factories import obj, sense

from ethogram.assemblages import SCHEMAS
from ethogram.sim.obstacles import Disc, Polygon, Segment
from ethogram.sim.params import BuildContext, Params
from ethogram.sim.percept import Percept
from ethogram.sim.roads import Road

ROAD = Road("r", ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), width=4.0)
ROADS = {"r": ROAD}

#: Values for required parameters, so any registered entry can be built with its defaults.
REQUIRED: dict[str, Any] = {
    "goal": [1.0, 2.0],
    "road": "r",
    "seconds": 1.0,
    "pickup": "can",
}

#: A Percept of agent ``me`` at ``(x, y)`` (see factories.make_percept), on this folder's road.
make_percept = partial(factories.make_percept, roads=ROADS, reach=12.0, noise_key=12345, stamp=0)
ctx = partial(factories.ctx, ROADS)


def move(p: Percept, x: float, y: float, *, ticks: int = 1) -> Percept:
    """Put the agent at ``(x, y)`` and advance the clock by ``ticks`` (fresh per-tick caches)."""
    return factories.advance(p, ticks, x=x, y=y)


def default_params(model: type[Params], **extra: Any) -> Params:
    """``model`` validated with its defaults, plus generic values for its required keys."""
    kw = factories.required_kw(model, REQUIRED)
    if "class" in extra:  # a class instead of a target
        kw.pop("target", None)
    kw.update(extra)
    return model.model_validate(kw)


def build_schema(name: str, *, salt: int = 0, **kw: Any) -> Callable[[Percept], tuple]:
    """Motor schema ``name`` built from ``kw`` (validated by its parameter model)."""
    entry = SCHEMAS.get(name)
    return entry.build(entry.params.model_validate(kw), ctx(salt))


# The helpers as fixtures (test modules cannot import this conftest under importlib mode).
@pytest.fixture(name="make_percept")
def _make_percept() -> Callable[..., Percept]:
    return make_percept


@pytest.fixture(name="move")
def _move() -> Callable[..., Percept]:
    return move


@pytest.fixture(name="default_params")
def _default_params() -> Callable[..., Params]:
    return default_params


@pytest.fixture(name="schema")
def _schema() -> Callable[..., Callable[[Percept], tuple]]:
    return build_schema


@pytest.fixture(name="ctx")
def _ctx() -> Callable[..., BuildContext]:
    return ctx


#: A fixed obstacle field for the random batches: discs, a wall and a polygon.
FIELD = (
    Disc(2.0, 2.0, 1.0),
    Disc(-3.0, 1.0, 0.5),
    Disc(0.0, -4.0, 1.5),
    Segment((-8.0, 6.0), (8.0, 6.0), 0.2),
    Polygon(((5.0, -5.0), (8.0, -5.0), (8.0, -2.0), (6.0, -1.0))),
)


def random_percepts(n: int = 40, seed: int = 7) -> list[Percept]:
    """``n`` random percepts in FIELD plus the coincident cases: on the goal [1, 2], on a disc's
    boundary, on the road's centreline and its end, exactly on the target ``t``."""
    rnd = random.Random(seed)
    out = []
    specials = [(1.0, 2.0), (1.0, 2.0), (5.0, 0.0), (10.0, 10.0), (-2.5, 1.0), (0.0, 0.0)]
    for i in range(n + len(specials)):
        if i < len(specials):
            x, y = specials[i]
        else:
            x, y = rnd.uniform(-10, 10), rnd.uniform(-10, 10)
        cans = {
            "c1": obj("c1", "can", rnd.uniform(-5, 5), rnd.uniform(-5, 5), x, y),
            "c2": obj("c2", "can", x, y, x, y),
        }
        p = make_percept(
            obstacles=FIELD,
            x=x,
            y=y,
            heading=rnd.uniform(-math.pi, math.pi),
            radius=rnd.choice([0.2, 0.5, 1.0]),
            tick=i,
            stamp=i,
            noise_key=rnd.getrandbits(64),
            objects=cans,
        )
        if i % 5 != 4:
            tx, ty = (x, y) if i < len(specials) else (rnd.uniform(-10, 10), rnd.uniform(-10, 10))
            vel = None if i % 7 == 3 else (rnd.uniform(-2, 2), rnd.uniform(-2, 2))
            if i % 11 == 0:
                vel = (0.0, 0.0)
            sense(p, "t", tx, ty, kind="tank", velocity=vel, detected=i % 9 != 8)
            sense(p, "u", x + 0.3, y, kind="robot", velocity=(0.5, 0.0))
        out.append(p)
    return out


@pytest.fixture(name="random_percepts")
def _random_percepts() -> Callable[..., list[Percept]]:
    return random_percepts
