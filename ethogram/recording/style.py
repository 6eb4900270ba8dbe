"""How recordings look: colours, sizes and the label metrics every drawing shares."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: Command and schema vectors (m/s) are drawn as the distance they cover in this many seconds.
ARROW_SECONDS = 3.0

# 0xRRGGBBAA colours
PALETTE = [
    0x1F77B4FF,
    0xD62728FF,
    0x2CA02CFF,
    0xFF7F0EFF,
    0x9467BDFF,
    0x8C564BFF,
    0xE377C2FF,
    0x17BECFFF,
]
#: The schema vectors' colours, one per schema of the mission (in name order): lighter than
#: the agents' own, which the command arrow and the body use.
SCHEMA_PALETTE = [
    0x8FD18FFF,
    0xFFB04CFF,
    0xC39BD3FF,
    0x7FD7E6FF,
    0xF2D16BFF,
    0xF49AC2FF,
    0xB0B0B0FF,
    0xB5CF6BFF,
]
OBSTACLE = 0x6E6E6EFF
WALL = 0x404040FF
ROAD = 0xC8B48CFF
FIELD = 0xA0A0A080
TRUE = 0x2CA02CFF
FALSE = 0x505050FF
TEXT = 0xD8D8D8FF  # labels on the dark background
DIM = 0x9A9A9AFF  # the grid's numbers, guards
GRID = 0xFFFFFF14
PLACE = 0xE0E0E0FF
AIM = 0xFF00FFFF
#: A sensor range at least this share of the map's smaller side is drawn cut to the map, every
#: few ticks as the agent moves; a smaller one is drawn whole, once.
BIG_SENSOR = 0.25


def circle_points(r: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.c_[r * np.cos(a), r * np.sin(a)]


def u32(*colors: int) -> np.ndarray:
    """Colours as 0xRRGGBBAA in a uint32 array (a plain list of ints is ambiguous to rerun)."""
    return np.array(colors, dtype=np.uint32)


def palette_colors(n: int) -> np.ndarray:
    return np.array([PALETTE[i % len(PALETTE)] for i in range(n)], dtype=np.uint32)


#: The 2D views' background (0xRRGGBB), the viewer's own dark grey.
BACKGROUND = [18, 18, 18]

#: A logging function: ``log(path, archetype, static=..., **fields)`` (see Sink.log).
Log = Callable[..., None]


def text_height(w: float, h: float) -> float:
    """About how tall a label is on the map, in metres, as the map view first opens."""
    return max(w, h) / 42


#: The viewer hangs a label below its point (5 points, then the text, about 16 points high):
#: a point this many label heights above where a label's centre should be, and a character's
#: width in label heights.
CENTRED, CHAR = 0.95, 0.42


def label_offset(i: int, radius: float, u: float) -> float:
    """Where agent ``i``'s label hangs (y, m, from its centre; the viewer draws a label below
    its point): the even agents' above their disc, the odd ones' below, further out by pairs,
    so the labels of agents side by side do not cover each other or the agents."""
    ring = 1.5 * u * (i // 2)
    return radius + 1.8 * u + ring if i % 2 == 0 else -(radius + 0.25 * u + ring)


def nice_step(extent: float) -> float:
    """A grid step of 1, 2 or 5 times a power of ten giving 4 to 10 lines over ``extent``."""
    for power in range(-2, 6):
        for m in (1, 2, 5):
            step = m * 10.0**power
            if extent / step <= 10:
                return step
    return extent


def legend_rows(n: int) -> int:
    """How many rows the map's legend of ``n`` entries takes (in three columns)."""
    return -(-n // LEGEND_COLUMNS)


#: The legend's columns.
LEGEND_COLUMNS = 3
