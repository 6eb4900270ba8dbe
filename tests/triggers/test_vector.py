"""TriggerVector: the first trigger is the highest bit; labels and values in trigger order."""

from __future__ import annotations

import itertools

import pytest

from ethogram.triggers import Constant, Trigger, TriggerVector


class Flag(Trigger):
    def __init__(self, value: bool) -> None:
        super().__init__()
        self.value = value

    def evaluate(self, p):
        return self.value


def test_two_bits_first_is_high(make_percept):
    p = make_percept()
    v = TriggerVector(["NEAR", "CAN_INTERCEPT"], [Constant(True), Constant(False)])
    s = v.bits(p)
    assert s == 2
    assert v.label(s) == "10"
    assert v.values(s) == {"NEAR": True, "CAN_INTERCEPT": False}
    assert v.size == 4
    assert len(v) == 2


@pytest.mark.parametrize("values", list(itertools.product([False, True], repeat=3)))
def test_three_bits_round_trip(make_percept, values):
    p = make_percept()
    v = TriggerVector(["a", "b", "c"], [Constant(x) for x in values])
    s = v.bits(p)
    assert s == values[0] * 4 + values[1] * 2 + values[2]
    assert v.label(s) == "".join("1" if x else "0" for x in values)
    assert v.values(s) == dict(zip("abc", values, strict=True))
    assert list(v.values(s)) == ["a", "b", "c"]
    assert 0 <= s < v.size == 8


def test_labels_and_values_of_every_state():
    v = TriggerVector(["x", "y"], [Constant(False), Constant(False)])
    assert [v.label(s) for s in range(v.size)] == ["00", "01", "10", "11"]
    assert v.values(1) == {"x": False, "y": True}
    assert v.values(3) == {"x": True, "y": True}


def test_bits_follow_the_tick(make_percept, tick):
    a, b = Flag(False), Flag(True)
    v = TriggerVector(["a", "b"], [a, b])
    p = make_percept()
    assert v.bits(p) == 1
    a.value, b.value = True, False
    assert v.bits(p) == 1  # cached within the tick
    tick(p)
    assert v.bits(p) == 2


def test_empty_vector(make_percept):
    v = TriggerVector([], [])
    assert v.bits(make_percept()) == 0
    assert v.size == 1
    assert v.label(0) == ""
    assert v.values(0) == {}


def test_one_name_per_trigger():
    with pytest.raises(ValueError):
        TriggerVector(["a"], [Constant(True), Constant(False)])


def test_reset_resets_each_trigger(make_percept, make_trigger, tick):
    w = make_trigger("Wait", seconds=0.5)
    v = TriggerVector(["wait", "now"], [w, Constant(True)])
    p = make_percept()
    v.reset(p)
    assert v.label(v.bits(p)) == "01"
    tick(p, 5)
    assert v.label(v.bits(p)) == "11"
    v.reset(p)
    assert v.label(v.bits(p)) == "01"
