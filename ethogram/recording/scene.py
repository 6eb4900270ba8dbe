"""The map's static furniture: bounds, grid, obstacles, walls, fields, roads, places,
objects and the legend, logged once."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ethogram.recording.behaviours import assemblages_under
from ethogram.recording.style import (
    AIM,
    ARROW_SECONDS,
    CENTRED,
    CHAR,
    DIM,
    FIELD,
    GRID,
    LEGEND_COLUMNS,
    OBSTACLE,
    PLACE,
    ROAD,
    SCHEMA_PALETTE,
    TEXT,
    WALL,
    Log,
    circle_points,
    legend_rows,
    nice_step,
    palette_colors,
    text_height,
    u32,
)
from ethogram.report import listed_agents


def log_grid(log: Log, w: float, h: float) -> None:
    """A faint metre grid over the map, numbered along its bottom and left edges."""
    step = nice_step(max(w, h))
    xs = np.arange(0.0, w + 1e-9, step)
    ys = np.arange(0.0, h + 1e-9, step)
    lines = [[[x, 0.0], [x, h]] for x in xs] + [[[0.0, y], [w, y]] for y in ys]
    log(
        "world/map/grid",
        "LineStrips2D",
        strips=lines,
        radii=[0.0008 * max(w, h)],
        colors=u32(GRID),
        static=True,
    )
    u = text_height(w, h)

    def num(v: float, last: bool) -> str:
        text = f"{v:g}"
        return f"{text} m" if last else text

    labels = [num(x, k == len(xs) - 1) for k, x in enumerate(xs)]
    labels += [num(y, k == len(ys) - 1) for k, y in enumerate(ys)]
    positions = [[x, -0.25 * u] for x in xs] + [[-1.6 * u, y + CENTRED * u] for y in ys]
    log(
        "world/map/grid/numbers",
        "Points2D",
        positions=positions,
        labels=labels,
        radii=[0.001],
        colors=u32(*[DIM] * len(labels)),
        show_labels=True,
        static=True,
    )


def log_geometry(log: Log, world: Any) -> None:
    """The world's bounds, obstacles, walls, obstacle fields, roads, places and the style of its
    free objects."""
    from ethogram.sim.obstacles import Disc, Polygon, Segment

    w, h = world.spec.size
    e = max(w, h)
    log(
        "world/map/bounds",
        "LineStrips2D",
        strips=[[[0, 0], [w, 0], [w, h], [0, h], [0, 0]]],
        colors=u32(0x808080FF),
        radii=[0.002 * e],
        static=True,
    )
    discs = [o for o in world.statics if isinstance(o, Disc)]
    if discs:
        log(
            "world/map/obstacles/discs",
            "Points2D",
            positions=[[d.x, d.y] for d in discs],
            radii=[d.r for d in discs],
            colors=u32(*[OBSTACLE] * len(discs)),
            static=True,
        )
    polys = [o for o in world.statics if isinstance(o, Polygon)]
    if polys:
        log(
            "world/map/obstacles/polygons",
            "LineStrips2D",
            strips=[[*p.ring, p.ring[0]] for p in polys],
            colors=u32(*[OBSTACLE] * len(polys)),
            radii=[0.15],
            static=True,
        )
    walls = [o for o in world.statics if isinstance(o, Segment)]
    if walls:
        log(
            "world/map/walls",
            "LineStrips2D",
            strips=[[s.a, s.b] for s in walls],
            radii=[s.radius for s in walls],
            colors=u32(*[WALL] * len(walls)),
            static=True,
        )
    for f in world.spec.fields:
        x0, y0, x1, y1 = f.region
        log(
            f"world/map/fields/{f.name}",
            "Boxes2D",
            mins=[[x0, y0]],
            sizes=[[x1 - x0, y1 - y0]],
            colors=u32(FIELD),
            labels=[f"{f.name}: {f.coverage:.0%} coverage"],
            static=True,
        )
    for r in world.spec.roads:
        log(
            f"world/map/roads/{r.name}",
            "LineStrips2D",
            strips=[list(r.points)],
            radii=[r.width / 2],
            colors=u32(ROAD),
            labels=[r.name],
            static=True,
        )
    if world.spec.places:
        log(
            "world/map/places",
            "Points2D",
            positions=[p for _, p in world.spec.places],
            labels=[n for n, _ in world.spec.places],
            radii=[max(0.25, 0.005 * e)],
            colors=u32(*[PLACE] * len(world.spec.places)),
            show_labels=True,
            static=True,
        )
    if world.objects:
        log(
            "world/map/objects",
            "Points2D.from_fields",
            radii=[0.3],
            colors=u32(0xE8A317FF),
            static=True,
        )


def _legend_columns(entries: Sequence[tuple[str, str, int]], u: float) -> list[float]:
    """Where each of the legend's columns starts (x, m): each as wide as its longest text."""
    rows = legend_rows(len(entries))
    x, out = 0.5 * u, []
    for c in range(LEGEND_COLUMNS):
        texts = [t for _, t, _ in entries[c * rows : (c + 1) * rows]]
        out.append(x)
        x += (max((len(t) for t in texts), default=0) * CHAR + 3.2) * u
    return out


def log_legend(log: Log, entries: Sequence[tuple[str, str, int]], w: float, h: float) -> None:
    """The map's legend, below it in columns: per entry a symbol (``disc``, ``dot``,
    ``arrow``, ``line``, ``ring``, ``tick``) in its colour and a text."""
    u = text_height(w, h)
    size = 0.6 * u
    rows = legend_rows(len(entries))
    starts = _legend_columns(entries, u)
    marks, arrows, lines, texts = [], [], [], []
    for k, (symbol, text, color) in enumerate(entries):
        col, row = divmod(k, rows)
        x = starts[col]
        y = -2.6 * u - 1.45 * u * row
        if symbol in ("disc", "dot"):
            marks.append(((x, y), size / 1.5 if symbol == "disc" else size / 3, color))
        elif symbol == "arrow":
            arrows.append(((x - size, y), color))
        elif symbol == "ring":
            lines.append((circle_points(size / 1.2, 24) + np.array([x, y]), color))
        else:  # a line, a heading's tick
            lines.append((np.array([[x - size, y], [x + size, y]]), color))
        # a label hangs below its point: this one's centre is level with the symbol
        texts.append(((x + 2.2 * size + CHAR * u * len(text) / 2, y + CENTRED * u), text))
    base = "world/map/legend"
    if marks:
        log(
            f"{base}/marks",
            "Points2D",
            positions=[p for p, _, _ in marks],
            radii=[r for _, r, _ in marks],
            colors=u32(*[c for _, _, c in marks]),
            static=True,
        )
    if arrows:
        log(
            f"{base}/arrows",
            "Arrows2D",
            origins=[p for p, _ in arrows],
            vectors=[[2 * size, 0.0]] * len(arrows),
            radii=[0.12 * size],
            colors=u32(*[c for _, c in arrows]),
            static=True,
        )
    if lines:
        log(
            f"{base}/lines",
            "LineStrips2D",
            strips=[p for p, _ in lines],
            radii=[0.1 * size],
            colors=u32(*[c for _, c in lines]),
            static=True,
        )
    log(
        f"{base}/texts",
        "Points2D",
        positions=[p for p, _ in texts],
        labels=[t for _, t in texts],
        radii=[0.001],
        colors=u32(*[TEXT] * len(texts)),
        show_labels=True,
        static=True,
    )


def schema_palette(runtime: Any) -> dict[str, int]:
    """A colour per motor schema the agents' assemblages hold, in name order."""
    members = sorted(
        {n for c in runtime.controllers for a in assemblages_under(c.behaviour) for n in a.labels}
    )
    return {n: SCHEMA_PALETTE[i % len(SCHEMA_PALETTE)] for i, n in enumerate(members)}


def legend_entries(runtime: Any) -> list[tuple[str, str, int]]:
    """The map's legend: (symbol, text, colour) per entry, for what the map shows."""
    from ethogram.missions.fsa import FSA

    world = runtime.world
    colors = palette_colors(len(world.agents))
    out = []
    kinds = [
        f"FSA {c.behaviour.name}" if isinstance(c.behaviour, FSA) else "learner"
        for c in runtime.controllers
    ]
    if listed_agents(len(kinds)) == len(kinds):
        for i, (ag, kind) in enumerate(zip(world.agents, kinds, strict=True)):
            out.append(("disc", f"{ag.name} ({kind})", int(colors[i])))
    else:  # a crowd: its agents by what runs them, the first one's colour for each
        members: dict[str, list[int]] = {}
        for i, kind in enumerate(kinds):
            members.setdefault(kind, []).append(i)
        for kind, idx in members.items():
            names = [world.agents[i].name for i in idx]
            which = names[0] if len(names) == 1 else f"{names[0]} ... {names[-1]}"
            many = "" if len(names) == 1 else f": {len(names)} agents"
            out.append(("disc", f"{which}{many} ({kind}, a colour each)", int(colors[idx[0]])))
    out.append(("arrow", f"command ({ARROW_SECONDS:g} s of travel)", TEXT))
    out += [("arrow", name, col) for name, col in schema_palette(runtime).items() if name != "stop"]
    out.append(("tick", "heading", 0xFFFFFFD0))
    if any(a.aims for c in runtime.controllers for a in assemblages_under(c.behaviour)):
        out.append(("dot", "aim point", AIM))
    if any(ag.spec.sensor is not None for ag in world.agents):
        out.append(("ring", "sensor range", 0xA0A0A0FF))
    out.append(("line", "trail (faint: older)", 0xA0A0A0FF))
    if world.statics:
        out.append(("disc", "obstacle", OBSTACLE))
    if world.spec.places:
        out.append(("dot", "place", PLACE))
    if world.objects:
        out.append(("dot", "object", 0xE8A317FF))
    return out
