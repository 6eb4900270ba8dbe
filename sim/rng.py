"""Deterministic randomness derived from a run's seed.

Two kinds of randomness, both pure functions of the seed, so the same seed gives the same run in
any process, under any executor, whatever order things are evaluated in:

- **Streams** (:func:`stream`): a :class:`random.Random` seeded from the run seed and a name path,
  for one-off draws such as building an obstacle field or initialising a Q-table.
- **Counter-based draws** (:func:`uniform`, :func:`gauss`): a hash of a key and counters (the
  tick, an index). Per-tick noise (sensor noise, the noise schema's direction) uses these, so a
  value never depends on how many other draws happened before it; lazily evaluated triggers and a
  resumed run see the same numbers as an eager, uninterrupted one.

Keys come from :func:`key`, which hashes names with BLAKE2b (never Python's salted ``hash``).
"""

from __future__ import annotations

import hashlib
import math
import random

__all__ = ["gauss", "key", "mix64", "stream", "uniform"]

_MASK = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_C2 = 0xD1B54A32D192ED03
_TWO_PI = 2.0 * math.pi
_INV_2_53 = 1.0 / (1 << 53)


def key(*parts: int | str) -> int:
    """A 64-bit key from a path of names and numbers, stable across processes and platforms."""
    text = "\x1f".join(str(p) for p in parts).encode()
    return int.from_bytes(hashlib.blake2b(text, digest_size=8).digest(), "little")


def stream(*parts: int | str) -> random.Random:
    """A seeded :class:`random.Random` for a named stream: ``stream(seed, "field", "main")``."""
    return random.Random(key(*parts))


def mix64(z: int) -> int:
    """SplitMix64's finaliser: a bijective avalanche of a 64-bit integer."""
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9 & _MASK
    z = (z ^ (z >> 27)) * 0x94D049BB133111EB & _MASK
    return z ^ (z >> 31)


def uniform(k: int, counter: int, index: int = 0) -> float:
    """A uniform draw in [0, 1) that depends only on ``(k, counter, index)``."""
    z = mix64((k + (counter + 1) * _GOLDEN + index * _C2) & _MASK)
    return (z >> 11) * _INV_2_53


def gauss(k: int, counter: int, index: int = 0) -> float:
    """A standard normal draw (Box-Muller) that depends only on ``(k, counter, index)``."""
    u1 = uniform(k, counter, 2 * index)
    u2 = uniform(k, counter, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(_TWO_PI * u2)
