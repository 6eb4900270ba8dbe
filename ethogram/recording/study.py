"""An experiment's study as a recording: its two charts (the paper's Figs. 5 and 6) drawn in
2D against the grid's value, and the cells' log."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from ethogram.recording.record import new_recording_id, open_stream
from ethogram.recording.style import (
    BACKGROUND,
    CENTRED,
    CHAR,
    DIM,
    PALETTE,
    TEXT,
    Log,
    nice_step,
    u32,
)

# rerun.blueprint's names, as plain data: only ethogram.streams imports rerun
from ethogram.streams import BLUEPRINT as rrb

#: A study chart's plot area (chart units, y up), and where its axis titles and legend go.
_CHART_W, _CHART_H = 100.0, 60.0


def _study_blueprint(series: int = 1) -> Any:
    """Two charts side by side (drawn in 2D: rerun's plots have no error bars and run along
    a timeline) above the cells' log."""
    below = 14.0 + 4.0 * series  # axis numbers and title, the legend
    bounds = rrb.VisualBounds2D(x_range=[-16, _CHART_W + 4], y_range=[-13, _CHART_H + below])

    def chart(name: str, title: str) -> Any:
        return rrb.Spatial2DView(
            origin="/study",
            contents=f"/study/{name}/**",
            name=title,
            visual_bounds=bounds,
            background=BACKGROUND,
        )

    charts = rrb.Horizontal(
        chart("convergence", "scenarios to convergence"),
        chart("intercepts", "successful intercepts"),
    )
    return rrb.Blueprint(
        rrb.Vertical(charts, rrb.TextLogView(origin="/log", name="cells"), row_shares=[3, 1]),
        collapse_panels=True,
    )


@dataclass(frozen=True)
class _Series:
    """One line of a chart: its name, colour, points (x, mean, s.d.), a text above each point
    (or none) and whether it is drawn light (a secondary line)."""

    name: str
    color: int
    points: list[tuple[float, float, float]]
    notes: list[str] | None = None
    light: bool = False


def _chart(
    log: Log,
    base: str,
    series: Sequence[_Series],
    x_ticks: Sequence[tuple[float, str]],
    y_max: float,
    x_title: str,
    y_title: str,
) -> None:
    """A chart in 2D primitives at ``base`` (static): frame, grid, numbered axes, their titles,
    each series' line and markers with error bars of one s.d. cut at 0 and ``y_max`` (what the
    quantity can be), the notes above the points and a legend below."""
    log(base, "Transform3D", translation=[0, _CHART_H, 0], scale=[1, -1, 1], static=True)
    xs = [x for x, _ in x_ticks]
    lo, hi = min(xs), max(xs)

    def cx(x: float) -> float:
        return _CHART_W / 2 if hi == lo else 5 + (_CHART_W - 10) * (x - lo) / (hi - lo)

    def cy(y: float) -> float:
        return _CHART_H * max(0.0, min(y, y_max)) / y_max

    step = nice_step(y_max) if y_max > 0 else 1.0
    y_ticks = [k * step for k in range(int(y_max / step + 1e-9) + 1)]
    grid = [[[0, cy(y)], [_CHART_W, cy(y)]] for y in y_ticks[1:]]
    log(
        f"{base}/grid",
        "LineStrips2D",
        strips=grid,
        radii=[0.08],
        colors=u32(0xFFFFFF18),
        static=True,
    )
    frame = [[0, 0], [_CHART_W, 0], [_CHART_W, _CHART_H], [0, _CHART_H], [0, 0]]
    log(
        f"{base}/frame",
        "LineStrips2D",
        strips=[frame],
        radii=[0.15],
        colors=u32(0x909090FF),
        static=True,
    )
    text_h = 2.4  # a label's height in chart units, as the chart first opens
    numbers = [([cx(x), -0.6], t) for x, t in x_ticks]
    numbers += [([-4.0, cy(y) + CENTRED * text_h], f"{y:g}") for y in y_ticks]
    titles = [
        ([_CHART_W / 2, -0.6 - 1.3 * text_h], x_title),
        ([_CHART_W / 2, _CHART_H + 3.6 * text_h], f"↑ {y_title}"),
    ]
    log(
        f"{base}/numbers",
        "Points2D",
        positions=[p for p, _ in numbers + titles],
        labels=[t for _, t in numbers + titles],
        radii=[0.01],
        colors=u32(*([DIM] * len(numbers) + [TEXT] * len(titles))),
        show_labels=True,
        static=True,
    )
    legend_y = -0.6 - 3.9 * text_h
    for k, s in enumerate(series):
        path = f"{base}/series/{k}"
        pts = [(cx(x), cy(m)) for x, m, _ in s.points]
        width = 0.18 if s.light else 0.3
        color = _lighter(s.color) if s.light else s.color | 0xFF
        if len(pts) > 1:
            log(
                f"{path}/line",
                "LineStrips2D",
                strips=[pts],
                radii=[width],
                colors=u32(color),
                static=True,
            )
        log(
            f"{path}/points",
            "Points2D",
            positions=pts,
            radii=[0.6 if s.light else 0.9],
            colors=u32(*[color] * len(pts)),
            static=True,
        )
        if not s.light:
            bars = []
            for x, m, sd in s.points:
                a, b, x0 = cy(m - sd), cy(m + sd), cx(x)
                bars += [[[x0, a], [x0, b]], [[x0 - 1, a], [x0 + 1, a]], [[x0 - 1, b], [x0 + 1, b]]]
            log(
                f"{path}/error_bars",
                "LineStrips2D",
                strips=bars,
                radii=[0.15],
                colors=u32(*[color] * len(bars)),
                static=True,
            )
        if s.notes:
            at = [[cx(x), cy(m + sd) + 1.0 + CENTRED * text_h] for x, m, sd in s.points]
            log(
                f"{path}/notes",
                "Points2D",
                positions=at,
                labels=s.notes,
                radii=[0.01],
                colors=u32(*[color] * len(at)),
                show_labels=True,
                static=True,
            )
        y = legend_y - 1.6 * text_h * k
        log(
            f"{path}/legend",
            "LineStrips2D",
            strips=[[[2, y], [6, y]]],
            radii=[width],
            colors=u32(color),
            static=True,
        )
        log(
            f"{path}/legend/text",
            "Points2D",
            positions=[[8 + CHAR * text_h * len(s.name) / 2, y + CENTRED * text_h]],
            labels=[s.name],
            radii=[0.01],
            colors=u32(TEXT),
            show_labels=True,
            static=True,
        )


def _lighter(color: int) -> int:
    """A colour halfway to white (0xRRGGBBAA), opaque."""
    r, g, b = (color >> 24) & 0xFF, (color >> 16) & 0xFF, (color >> 8) & 0xFF
    r, g, b = ((c + 0xFF) // 2 for c in (r, g, b))
    return r << 24 | g << 16 | b << 8 | 0xFF


def record_study(res: Any, path: Path) -> Path:
    """An experiment's study (the paper's Figs. 5 and 6) as a recording: two charts against the
    experiment's first numeric axis (obstacle coverage, in %, in the paper): the scenarios to
    convergence (every session, one that never converged counted at its length, with the
    sessions that converged above each point; and the converged ones only) and the successful
    intercepts (% of scenarios rewarded), mean and error bars of one standard deviation cut at
    what the quantity can be; one line per value of the other axes. The cells' values and
    results are in the text log, a row per cell on the ``cell`` timeline."""
    from ethogram.figures import human_value, study_axis

    keys = [a.key for a in res.axes]
    rows = [{**c.values, "sessions": c.sessions} for c in res.summary]
    try:
        x_key, x_label, scale = study_axis(rows, keys)
    except LookupError:  # no numeric axis: the cells in a row, by number
        x_key, x_label, scale = "", "cell", 1.0
    others = [k for k in keys if k != x_key]
    length = max((r.scenarios for r in res.rows), default=0)
    groups: dict[tuple[str, ...], list[Any]] = {}
    for c in res.summary:
        groups.setdefault(tuple(c.values[k] for k in others), []).append(c)
    sink = open_stream(
        new_recording_id("experiment", res.mission, res.seed),
        path,
        blueprint_=partial(_study_blueprint, 2 * len(groups)),
        name=f"experiment {res.mission} (seed {res.seed})",
    )

    def x_of(c: Any) -> float:
        return scale * float(c.values[x_key]) if x_key else float(c.cell)

    convergence, intercepts = [], []
    for k, (group, cells) in enumerate(groups.items()):
        cells = sorted(cells, key=x_of)
        name = ", ".join(f"{o.rsplit('.', 1)[-1]} {v}" for o, v in zip(others, group, strict=True))
        pre = f"{name}: " if name else ""
        color = PALETTE[k % len(PALETTE)]
        done = [c for c in cells if c.censored_mean is not None]
        convergence.append(
            _Series(
                pre + "every session (never converged: counted at its length)",
                color,
                [(x_of(c), c.censored_mean, c.censored_std or 0.0) for c in done],
                notes=[f"{c.converged}/{c.sessions}" for c in done],
            )
        )
        conv = [c for c in cells if c.converged_mean is not None]
        convergence.append(
            _Series(
                pre + "converged sessions only; n/m: the sessions of m that converged",
                color,
                [(x_of(c), c.converged_mean, 0.0) for c in conv],
                light=True,
            )
        )
        intercepts.append(
            _Series(
                pre + "successful intercepts",
                color,
                [(x_of(c), 100 * c.success_mean, 100 * c.success_std) for c in done],
            )
        )
    xs = sorted({x_of(c) for c in res.summary})
    if x_key:
        ticks = [(x, human_value(x_key, f"{x / scale:g}")) for x in xs]
    else:
        ticks = [(x, f"{x:g}") for x in xs]
    y_conv = (
        float(length)
        if length
        else max((p[1] + p[2] for s in convergence for p in s.points), default=1.0)
    )
    n = res.trials
    _chart(
        sink.log,
        "study/convergence",
        convergence,
        ticks,
        y_conv,
        x_label,
        f"scenarios to convergence (mean, s.d. of {n} trials)",
    )
    _chart(
        sink.log,
        "study/intercepts",
        intercepts,
        ticks,
        100.0,
        x_label,
        f"successful intercepts, % of scenarios (mean, s.d. of {n} trials)",
    )
    for c in res.summary:
        sink.set_time("cell", sequence=c.cell)
        values = ", ".join(f"{k}={v}" for k, v in c.values.items())
        what = (
            f"{c.converged}/{c.sessions} converged, {100 * c.success_mean:.1f} % intercepts"
            if c.sessions
            else f"no session finished ({c.failed} failed)"
        )
        sink.log("log", "TextLog", text=f"cell {c.cell}: {values}: {what}")
    sink.close()
    return path
