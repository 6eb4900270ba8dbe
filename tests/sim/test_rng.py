"""ethogram.sim.rng: stable keys, counter-based draws, seeded streams."""

from __future__ import annotations

import math
import random
import statistics

import pytest

from ethogram.sim import rng


def test_key_is_stable_across_versions():
    # Computed once with BLAKE2b (8-byte digest, little endian) of "0\x1ffield\x1fmain".
    # A change of hash, separator or byte order changes every seeded run: it must be deliberate.
    assert rng.key(0, "field", "main") == 12033308354421890079
    assert rng.key(42, "sensor", "mine", "tank") == 10272143513519161491


def test_key_is_64_bit_and_separates_paths():
    keys = {rng.key(seed, "agent", name) for seed in range(20) for name in ("a", "b", "tank")}
    assert len(keys) == 60
    assert all(0 <= k < 2**64 for k in keys)
    assert rng.key("a", "b") != rng.key("b", "a")
    assert rng.key(1, "x") != rng.key(1, "x", 0)


def test_uniform_values_are_pinned():
    k = rng.key("abc")
    assert rng.uniform(k, 0) == 0.9952137241093726
    assert rng.uniform(k, 5, 3) == 0.46620796062297587


def test_uniform_in_unit_interval_and_roughly_flat():
    k = rng.key(7, "flat")
    xs = [rng.uniform(k, t, i) for t in range(5000) for i in range(4)]
    assert all(0.0 <= x < 1.0 for x in xs)
    assert abs(statistics.fmean(xs) - 0.5) < 0.01
    # Ten equal bins each hold about a tenth of the draws.
    counts = [0] * 10
    for x in xs:
        counts[int(x * 10)] += 1
    assert all(abs(c / len(xs) - 0.1) < 0.01 for c in counts)


def test_uniform_extreme_keys_and_counters_stay_in_range():
    for k in (0, 1, 2**64 - 1, 2**63):
        for counter in (0, 1, 2**40, 2**64 - 1):
            for index in (0, 1, 7, 2**32):
                x = rng.uniform(k, counter, index)
                assert 0.0 <= x < 1.0


def test_uniform_independent_of_call_order():
    k = rng.key(3, "order")
    cells = [(t, i) for t in range(50) for i in range(3)]
    forward = {c: rng.uniform(k, *c) for c in cells}
    shuffled = cells[:]
    random.Random(1).shuffle(shuffled)
    # Interleave unrelated draws: they must not disturb anything.
    backward = {}
    for c in shuffled:
        rng.uniform(rng.key("other"), c[0] + 1000, 5)
        backward[c] = rng.uniform(k, *c)
    assert forward == backward


def test_uniform_depends_on_every_argument():
    k = rng.key(1)
    base = rng.uniform(k, 10, 2)
    assert rng.uniform(k + 1, 10, 2) != base
    assert rng.uniform(k, 11, 2) != base
    assert rng.uniform(k, 10, 3) != base
    # Neighbouring counters and indices do not collide on a grid of draws.
    grid = {rng.uniform(k, t, i) for t in range(100) for i in range(10)}
    assert len(grid) == 1000


def test_gauss_is_roughly_standard_normal():
    k = rng.key(11, "gauss")
    xs = [rng.gauss(k, t, i) for t in range(10000) for i in range(2)]
    assert len(xs) == 20000
    assert all(math.isfinite(x) for x in xs)
    assert abs(statistics.fmean(xs)) < 0.03
    assert abs(statistics.pstdev(xs) - 1.0) < 0.03
    # Tails: about 31.7 % beyond one sigma, 4.6 % beyond two.
    beyond1 = sum(abs(x) > 1.0 for x in xs) / len(xs)
    beyond2 = sum(abs(x) > 2.0 for x in xs) / len(xs)
    assert abs(beyond1 - 0.3173) < 0.02
    assert abs(beyond2 - 0.0455) < 0.01


def test_gauss_is_deterministic_and_index_separated():
    k = rng.key(5)
    assert rng.gauss(k, 3, 0) == rng.gauss(k, 3, 0)
    assert rng.gauss(k, 3, 0) != rng.gauss(k, 3, 1)
    assert rng.gauss(k, 3, 1) != rng.gauss(k, 4, 1)


@pytest.mark.parametrize("parts", [(0,), (1, "field", "main"), (99, "q", "init")])
def test_stream_reproducible(parts):
    a = rng.stream(*parts)
    b = rng.stream(*parts)
    xs = [a.random() for _ in range(100)]
    assert xs == [b.random() for _ in range(100)]
    assert rng.stream(*parts).uniform(2.0, 3.0) == rng.stream(*parts).uniform(2.0, 3.0)


def test_stream_depends_on_name_path():
    a = [rng.stream(1, "field", "a").random() for _ in range(3)]
    b = [rng.stream(1, "field", "b").random() for _ in range(3)]
    c = [rng.stream(2, "field", "a").random() for _ in range(3)]
    assert a != b
    assert a != c
    assert rng.stream(1, "x").random() == 0.5787867481116963


def test_mix64_is_a_64_bit_avalanche():
    assert rng.mix64(0) == 0
    outs = {rng.mix64(i) for i in range(1, 2000)}
    assert len(outs) == 1999
    assert all(0 <= z < 2**64 for z in outs)
    # Flipping one input bit flips about half of the output bits.
    flips = [bin(rng.mix64(12345) ^ rng.mix64(12345 ^ (1 << b))).count("1") for b in range(64)]
    assert 24 < statistics.fmean(flips) < 40
