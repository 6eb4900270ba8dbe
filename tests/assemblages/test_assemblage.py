"""Assemblage: the gain-weighted sum of its members, dropped zero gains, effects on entry."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from ethogram.assemblages import Assemblage, Effects, effect_requests
from ethogram.assemblages.library import build_custom
from ethogram.sim.obstacles import Disc

approx = pytest.approx


def const(v):
    return lambda p: v


def boom(p):
    raise AssertionError("a member with gain 0 was evaluated")


def test_act_is_the_gain_weighted_sum(make_percept):
    a = Assemblage("a", [("f", const((1.0, 2.0)), 2.0), ("g", const((4.0, -2.0)), -0.5)])
    p = make_percept()
    assert a.act(p) == approx((0.0, 5.0))
    assert a(p) == a.act(p)


def test_act_does_not_normalise(make_percept):
    a = Assemblage("a", [("f", const((3.0, 0.0)), 1.0), ("g", const((0.0, 4.0)), 1.0)])
    assert a.act(make_percept()) == approx((3.0, 4.0))


def test_act_matches_components(make_percept, sense, schema):
    p = make_percept(obstacles=[Disc(2.0, 0.0, 0.5)], x=0.0, y=0.3, heading=0.4)
    sense(p, "t", 5.0, 5.0, velocity=(0.0, -1.0))
    members = [
        ("move_to_goal", schema("move_to_goal", goal=[10.0, 3.0]), 1.0),
        ("avoid_obstacles", schema("avoid_obstacles", sphere=1.2, safety_margin=0.3), 0.7),
        ("move_to_intercept", schema("move_to_intercept", target="t"), 0.25),
        ("noise", schema("noise"), 0.3),
    ]
    a = Assemblage("mix", members)
    comps = a.components(p)
    assert [c[0] for c in comps] == [m[0] for m in members]
    for (label, cx, cy), (_, fn, g) in zip(comps, members, strict=True):
        x, y = fn(p)
        assert (cx, cy) == approx((g * x, g * y)), label
    total = a.act(p)
    assert total == approx((sum(c[1] for c in comps), sum(c[2] for c in comps)))
    assert math.hypot(*total) > 0.0


@pytest.mark.parametrize("n", range(7))
def test_act_adds_in_member_order_bit_for_bit(make_percept, n):
    # act writes the sum out for up to four members: the floats must be the loop's, -0.0 too
    import random

    r = random.Random(n)
    p = make_percept()
    for _ in range(50):
        vecs = [(r.choice([-0.0, 0.0, r.uniform(-1e3, 1e3)]), r.uniform(-1, 1)) for _ in range(n)]
        gains = [r.choice([1.0, -0.5, r.uniform(-2, 2)]) for _ in range(n)]
        members = [(f"m{i}", const(v), g) for i, (v, g) in enumerate(zip(vecs, gains, strict=True))]
        a = Assemblage("a", members)
        vx = vy = 0.0
        for (x, y), g in zip(vecs, gains, strict=True):
            if g != 0.0:
                vx += g * x
                vy += g * y
        got = a.act(p)
        assert [v.hex() for v in got] == [vx.hex(), vy.hex()]
        a.record = []
        assert a.act(p) == got and len(a.record) == 2 * len(a.labels)
        a.record = None
        assert a.act(p) == got


def test_zero_gain_members_are_dropped(make_percept):
    a = Assemblage(
        "a", [("f", const((1.0, 0.0)), 1.0), ("z", boom, 0.0), ("g", const((0.0, 1.0)), 0.5)]
    )
    assert a.labels == ("f", "g")
    p = make_percept()
    assert a.act(p) == approx((1.0, 0.5))
    assert [c[0] for c in a.components(p)] == ["f", "g"]


def test_negative_gains_are_kept(make_percept):
    a = Assemblage("a", [("f", const((1.0, 0.0)), -1.0)])
    assert a.labels == ("f",)
    assert a.act(make_percept()) == approx((-1.0, 0.0))


def test_empty_assemblage_is_zero(make_percept):
    a = Assemblage("empty", [])
    assert a.act(make_percept()) == (0.0, 0.0)
    assert a.components(make_percept()) == []
    assert a.finished is False


def test_enter_requests_effects_in_order(make_percept):
    effects = [("pickup", {"kind": "can", "reach": 1.0}), ("drop", {}), ("end_agent", {})]
    a = Assemblage("a", [], effects)
    p = make_percept()
    a.enter(p)
    assert p.outbox == effects
    # act requests nothing
    a.act(p)
    assert p.outbox == effects


def test_enter_without_effects_requests_nothing(make_percept):
    p = make_percept()
    Assemblage("a", [("f", const((1.0, 0.0)), 1.0)]).enter(p)
    assert p.outbox == []


def test_effect_requests_order():
    fx = Effects(pickup="can", pickup_reach=2.0, drop=True, end_scenario=True, detonate=3.0)
    req = effect_requests(fx, "Boom")
    assert [r[0] for r in req] == ["pickup", "drop", "end_scenario", "detonate"]
    assert req[0] == ("pickup", {"kind": "can", "reach": 2.0})
    assert req[1] == ("drop", {})
    assert "Boom" in req[2][1]["reason"]
    assert req[3] == ("detonate", {"radius": 3.0})


def test_effect_requests_end_agent_and_none():
    assert effect_requests(Effects(), "x") == ()
    assert effect_requests(Effects(end_agent=True), "x") == (("end_agent", {}),)
    # detonation already destroys the agent itself: no separate end_agent
    assert effect_requests(Effects(end_agent=True, detonate=1.0), "x") == (
        ("detonate", {"radius": 1.0}),
    )
    assert effect_requests(Effects(detonate=0.0), "x") == (("detonate", {"radius": 0.0}),)


@pytest.mark.parametrize(
    "bad",
    [
        {"detonate": -1.0},
        {"pickup_reach": -0.1},
        {"bogus": 1},
        {"detonate": "2"},
        {"detonate": True},
    ],
)
def test_effects_validation(bad):
    with pytest.raises(ValidationError):
        Effects.model_validate(bad)


def test_build_custom(make_percept, ctx, schema):
    from ethogram.assemblages import SCHEMAS

    calls = []

    def context(i):
        calls.append(i)
        return ctx(i)

    goal = SCHEMAS.get("move_to_goal").params.model_validate({"goal": [3.0, 4.0]})
    ahead = SCHEMAS.get("move_ahead").params.model_validate({"direction": 180.0})
    stop = SCHEMAS.get("stop").params.model_validate({})
    a = build_custom(
        [("move_to_goal", goal, 2.0), ("stop", stop, 0.0), ("move_ahead", ahead, 1.0)],
        Effects(end_scenario=True),
        "custom",
        context,
    )
    assert a.labels == ("move_to_goal", "move_ahead")
    assert a.name == "custom"
    assert a.act(make_percept()) == approx((2 * 0.6 - 1.0, 2 * 0.8))
    assert [e[0] for e in a.effects] == ["end_scenario"]
    assert calls == [0, 2]  # each member's context is its place in the list
