"""Not / All / Any_ / Constant / Debounce: logic, eager evaluation of stateful children, reset."""

from __future__ import annotations

import itertools

import pytest

from ethogram.triggers import All, Any_, Constant, Debounce, Not, Trigger


class Flag(Trigger):
    """A stateless trigger whose value is set by the test; counts evaluations."""

    def __init__(self, value: bool) -> None:
        super().__init__()
        self.value = value
        self.calls = 0
        self.resets = 0

    def evaluate(self, p):
        self.calls += 1
        return self.value

    def reset(self, p):
        super().reset(p)
        self.resets += 1


class Ticks(Trigger):
    """A stateful trigger: counts the ticks it has seen since reset; true from the second."""

    stateful = True

    def __init__(self) -> None:
        super().__init__()
        self.seen = 0

    def evaluate(self, p):
        self.seen += 1
        return self.seen >= 2

    def reset(self, p):
        super().reset(p)
        self.seen = 0


def test_constant(make_percept):
    p = make_percept()
    assert Constant(True)(p) is True
    assert Constant(False)(p) is False
    assert not Constant(True).stateful


@pytest.mark.parametrize("v", [True, False])
def test_not(make_percept, v):
    assert Not(Flag(v))(make_percept()) is (not v)
    assert Not(Not(Flag(v)))(make_percept()) is v


@pytest.mark.parametrize("values", list(itertools.product([True, False], repeat=3)))
def test_all_and_any_truth_tables(make_percept, values):
    p = make_percept()
    assert All([Flag(v) for v in values])(p) is all(values)
    assert Any_([Flag(v) for v in values])(p) is any(values)


def test_empty_all_and_any(make_percept):
    p = make_percept()
    assert All([])(p) is True
    assert Any_([])(p) is False


def test_stateful_propagates(make_percept):
    assert not Not(Flag(True)).stateful
    assert Not(Ticks()).stateful
    assert All([Flag(True), Ticks()]).stateful
    assert not All([Flag(True), Flag(False)]).stateful
    assert Any_([Flag(True), Not(Ticks())]).stateful
    assert All([Any_([Flag(False), Ticks()])]).stateful
    assert Debounce(Flag(True), 2).stateful


def test_all_evaluates_every_child_when_one_is_stateful(make_percept, tick):
    first, counter = Flag(False), Ticks()
    t = All([first, counter])
    p = make_percept()
    for _ in range(3):
        assert t(p) is False
        tick(p)
    assert counter.seen == 3  # seen every tick although the first child was false
    first.value = True
    assert t(p) is True


def test_any_evaluates_every_child_when_one_is_stateful(make_percept, tick):
    first, counter = Flag(True), Ticks()
    t = Any_([first, counter])
    p = make_percept()
    for _ in range(3):
        assert t(p) is True
        tick(p)
    assert counter.seen == 3
    first.value = False
    assert t(p) is True  # the counter is past 2 now


def test_nested_stateful_child_is_evaluated(make_percept, tick):
    counter = Ticks()
    t = All([Flag(False), Any_([Flag(True), Not(counter)])])
    p = make_percept()
    for _ in range(4):
        t(p)
        tick(p)
    assert counter.seen == 4


def test_debounce_inside_all_sees_each_tick(make_percept, tick):
    gate, always = Flag(False), Flag(True)
    deb = Debounce(always, 3)
    t = All([gate, deb])
    p = make_percept()
    for _ in range(3):
        assert t(p) is False
        tick(p)
    gate.value = True
    assert t(p) is True  # the filter counted the three ticks the gate was closed


def test_stateless_all_and_any_short_circuit(make_percept):
    a, b = Flag(False), Flag(True)
    All([a, b])(make_percept())
    assert (a.calls, b.calls) == (1, 0)
    c, d = Flag(True), Flag(False)
    Any_([c, d])(make_percept())
    assert (c.calls, d.calls) == (1, 0)


def test_children_are_cached_per_tick_once(make_percept, tick):
    shared = Flag(True)
    t = Any_([All([shared, Ticks()]), Not(shared)])
    p = make_percept()
    t(p)
    t(p)
    assert shared.calls == 1
    tick(p)
    t(p)
    assert shared.calls == 2


def test_reset_reaches_every_child(make_percept, tick):
    a, b, counter = Flag(True), Flag(False), Ticks()
    t = Not(Any_([All([a, counter]), Debounce(b, 2)]))
    p = make_percept()
    for _ in range(3):
        t(p)
        tick(p)
    assert counter.seen == 3
    t.reset(p)
    assert counter.seen == 0
    assert (a.resets, b.resets) == (1, 1)
    assert t.children()[0].children()[0].children() == (a, counter)


def test_debounce_filter(make_percept, tick):
    f = Flag(True)
    d = Debounce(f, 2)
    p = make_percept()
    seq = []
    for v in (True, True, True, False, True, True):
        f.value = v
        seq.append(d(p))
        tick(p)
    assert seq == [False, True, True, False, False, True]
    assert d.children() == (f,)
    d.reset(p)
    assert d.count == 0
    assert d(p) is False


class Inverted:
    """A mixin whose ``__call__`` a trigger takes from outside the Trigger classes."""

    def __call__(self, p):
        return not Trigger.__call__(self, p)


class InvertedFlag(Inverted, Flag):
    pass


def test_check_is_what_calling_the_trigger_gives(make_percept, tick):
    """``t.check(p)``, the tick path's call, runs the trigger's own ``__call__`` (the cache,
    an override, one inherited from a mixin) and answers what ``t(p)`` answers."""
    p = make_percept()
    cached, inverted = Flag(True), InvertedFlag(True)
    assert cached.check(p) is True and cached.calls == 1
    assert cached(p) is True and cached.check(p) is True and cached.calls == 1  # cached
    assert inverted.check(p) is False and inverted(p) is False
    for t in (Constant(True), Not(Flag(True)), All([Flag(True), Flag(False)])):
        assert t.check(p) == t(p)
    tick(p)
    cached.value = False
    assert cached.check(p) is False and cached.calls == 2
