"""Each FSA drawn as a graph from its layout (:mod:`ethogram.missions.layout`), in plain 2D
primitives: boxes, line strips, arrows and labels."""

from __future__ import annotations

from typing import Any

import numpy as np

from ethogram.recording.behaviours import used_fsas
from ethogram.recording.style import TEXT, u32

#: The FSA graph panel's width over its height, as the blueprint lays it out.
_GRAPH_ASPECT = 2.4


def fsa_layouts(runtime: Any) -> dict[str, Any]:
    """The layout of each FSA the agents run (see :mod:`ethogram.missions.layout`), made once
    per process for each FSA."""
    from ethogram.missions.layout import fsa_shape, layouts

    model = runtime.mission.model
    names = used_fsas(runtime)
    found = layouts([fsa_shape(model, f) for f in names], aspect=_GRAPH_ASPECT)
    return dict(zip(names, found, strict=True))


def graph_drawing(lay: Any) -> list[tuple[str, str, dict[str, Any]]]:
    """An FSA's layout as static 2D primitives, ``(path under graph/<fsa>, archetype, fields)``:
    the y flip (layouts point y up), the states' boxes (final states doubled), their names, the
    start's dot, the transitions' lines and arrowheads and their guards."""
    from ethogram.missions.layout import ARROW

    out: list[tuple[str, str, dict[str, Any]]] = []
    out.append(("", "Transform3D", {"translation": [0, lay.height, 0], "scale": [1, -1, 1]}))
    names = list(lay.boxes)
    boxes = [lay.boxes[n] for n in names]
    out.append(
        (
            "/states",
            "Boxes2D",
            {
                "centers": [[b.x, b.y] for b in boxes],
                "half_sizes": [[b.w / 2, b.h / 2] for b in boxes],
                "colors": u32(*[0xB8B8B8FF] * len(boxes)),
                "radii": [0.8],
            },
        )
    )
    finals = [lay.boxes[n] for n in names if n in lay.finals]
    if finals:
        out.append(
            (
                "/finals",
                "Boxes2D",
                {
                    "centers": [[b.x, b.y] for b in finals],
                    "half_sizes": [[b.w / 2 - 3, b.h / 2 - 3] for b in finals],
                    "colors": u32(*[0xB8B8B8FF] * len(finals)),
                    "radii": [0.6],
                },
            )
        )
    out.append(
        (
            "/names",
            "Points2D",
            {
                # a label hangs below its point: centred in the box
                "positions": [[b.x, b.y + 13.0] for b in boxes],
                "labels": [lay.labels[n] for n in names],
                "radii": [0.01],
                "colors": u32(*[TEXT] * len(boxes)),
                "show_labels": True,
            },
        )
    )
    out.append(
        (
            "/start",
            "Points2D",
            {"positions": [list(lay.start_at)], "radii": [3.5], "colors": u32(TEXT)},
        )
    )
    strips, origins, vectors = [], [], []
    for e in lay.edges:
        pts = np.asarray(e.points, dtype=np.float64)
        # the last ARROW points of the line are the arrowhead
        seg = np.diff(pts, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        cut = ARROW
        j = len(seg) - 1
        while j > 0 and length[j] < cut:
            cut -= length[j]
            j -= 1
        direction = seg[j] / (length[j] or 1.0)
        tip = pts[-1]
        head = max(min(ARROW, float(np.sum(length))), 1.0)
        base = tip - direction * head
        strips.append([*pts[: j + 1].tolist(), base.tolist()])
        origins.append(base.tolist())
        vectors.append((direction * head).tolist())
    edge = 0x8C8C8CFF
    if strips:
        out.append(
            (
                "/transitions",
                "LineStrips2D",
                {"strips": strips, "radii": [0.7], "colors": u32(*[edge] * len(strips))},
            )
        )
        out.append(
            (
                "/arrowheads",
                "Arrows2D",
                {
                    "origins": origins,
                    "vectors": vectors,
                    "radii": [1.4],
                    "colors": u32(*[edge] * len(origins)),
                },
            )
        )
    guards = [e for e in lay.edges if e.label and e.label_at is not None]
    if guards:
        out.append(
            (
                "/guards",
                "Points2D",
                {
                    "positions": [[e.label_at[0], e.label_at[1] + 13.0] for e in guards],
                    "labels": [e.label for e in guards],
                    "radii": [0.01],
                    "colors": u32(*[0xE6C86EFF] * len(guards)),
                    "show_labels": True,
                },
            )
        )
    return out
