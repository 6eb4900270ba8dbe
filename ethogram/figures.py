"""Figures (PNG, matplotlib): a learning session as in the paper's Figs. 2 and 3, an experiment's
study as in its Figs. 5 and 6.

- :func:`session_figure`: three panels over the scenarios of one session: the reward received
  (each scenario's, faint) and its running mean over ``window`` scenarios; the policy changes per
  scenario; every Q value; a dashed line at the scenario of convergence. Panels of several
  sessions can share their axes' ranges (:class:`Ranges`), so that they compare.
- :func:`study_figures`: scenarios to convergence, and the share of scenarios rewarded
  (successful intercepts), against the experiment's first numeric axis (obstacle coverage in
  the paper), mean and standard deviation over the trials as error bars cut at what the quantity
  can be (no fewer than 0 scenarios, no more than a session's length; 0 to 100 %); one line per
  value of the other axes.

Legends sit beside the panels, never over the data. ``ethogram plot DIR`` redraws them from a
learning output folder (``metrics.csv``) or an experiment folder (``results.csv``,
``sessions/``). matplotlib is imported only here, with the non-interactive Agg backend.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ethogram.errors import BadInput
from ethogram.learner.files import read_back

__all__ = [
    "Ranges",
    "experiment_figures",
    "human_value",
    "plot_folder",
    "read_metrics",
    "session_figure",
    "study_axis",
    "study_figures",
]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_metrics(path: Path) -> dict[str, list[Any]]:
    """A ``metrics.csv`` (one row per scenario) as columns."""
    rows = list(csv.DictReader(io.StringIO(read_back(path, "metrics table"), newline="")))
    if not rows:
        raise BadInput(f"{path}: no scenarios in it")
    cols: dict[str, list[Any]] = {k: [] for k in rows[0]}
    for r in rows:
        for k, v in r.items():
            cols[k].append(v)
    return cols


def seat_metrics(metrics: dict[str, list[Any]]) -> dict[str, dict[str, list[Any]]]:
    """A session's metrics by seat: ``{"": metrics}`` for a session of one learner and one
    agent (today's metrics.csv); with ``learner`` and ``agent`` columns (several learners or
    a team), ``{"LEARNER/AGENT": ...}``, each with its own rows and its learner's Q columns."""
    if "learner" not in metrics or "agent" not in metrics:
        return {"": metrics}
    keys = [f"{la}/{ag}" for la, ag in zip(metrics["learner"], metrics["agent"], strict=True)]
    out: dict[str, dict[str, list[Any]]] = {}
    for key in dict.fromkeys(keys):
        learner = key.split("/", 1)[0]
        rows = [i for i, k in enumerate(keys) if k == key]
        out[key] = {
            col: [values[i] for i in rows]
            for col, values in metrics.items()
            if not col.startswith("Q[") or col.startswith(f"Q[{learner}:")
        }
    return out


def _seat_slug(key: str) -> str:
    return "-" + key.replace("/", "-") if key else ""


def _running_mean(xs: Sequence[float], window: int) -> list[float]:
    out, acc = [], 0.0
    for i, x in enumerate(xs):
        acc += x
        if i >= window:
            acc -= xs[i - window]
        out.append(acc / min(i + 1, window))
    return out


def converged_at(metrics: dict[str, list[Any]]) -> int | None:
    """The scenario after which the policy never changed again (0: it never changed), or None
    if it still changed in the last scenario (as the learner counts it)."""
    changes = [int(c) for c in metrics["policy_changes"]]
    scenarios = [int(s) for s in metrics["scenario"]]
    last = max((s for s, c in zip(scenarios, changes, strict=True) if c), default=0)
    return None if scenarios and last == scenarios[-1] else last


@dataclass(frozen=True)
class Ranges:
    """Shared y ranges of session figures (reward, Q value), so that figures compare."""

    reward: tuple[float, float]
    q: tuple[float, float]

    @classmethod
    def of(cls, sessions: Sequence[dict[str, list[Any]]]) -> Ranges:
        """Ranges that hold every one of ``sessions`` (metrics columns)."""
        rewards = [float(r) for m in sessions for r in m["reward"]] or [0.0]
        qs = [float(v) for m in sessions for k in m if k.startswith("Q[") for v in m[k]] or [0.0]
        return cls(_padded(min(rewards), max(rewards)), _padded(min(0.0, min(qs)), max(qs)))


def _padded(lo: float, hi: float) -> tuple[float, float]:
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad


#: The columns of metrics.csv that are not a learner's schedules or values.
_ROW_COLUMNS = frozenset(
    {"scenario", "learner", "agent", "reward", "rewarded", "ticks", "decisions"}
    | {"policy_changes", "outcome"}
)


def _schedule_columns(metrics: dict[str, list[Any]]) -> list[str]:
    """A session's schedule columns (its learner's ``Learned.schedules``) that hold numbers."""
    return [
        k
        for k, vs in metrics.items()
        if k not in _ROW_COLUMNS and not k.startswith("Q[") and vs and all(v != "" for v in vs)
    ]


def session_figure(
    metrics: dict[str, list[Any]],
    path: Path,
    title: str,
    window: int = 10,
    ranges: Ranges | None = None,
) -> Path:
    """Draw one session (columns of ``metrics.csv``) to ``path``: reward, policy changes, Q,
    with the scenario of convergence marked; ``ranges`` fixes the reward and Q axes."""
    plt = _plt()
    sc = [int(s) for s in metrics["scenario"]]
    reward = [float(r) for r in metrics["reward"]]
    changes = [int(c) for c in metrics["policy_changes"]]
    qcols = [k for k in metrics if k.startswith("Q[")]
    fig, (a1, a2, a3) = plt.subplots(
        3, 1, figsize=(9, 8), sharex=True, layout="constrained", height_ratios=[2, 1, 3]
    )
    a1.plot(sc, reward, ".", color="tab:blue", alpha=0.35, ms=3, label="each scenario")
    a1.plot(sc, _running_mean(reward, window), color="tab:blue", lw=2, label=f"mean of {window}")
    a1.set_ylabel("reward")
    a2.bar(sc, changes, color="tab:red", width=1.0, label="policy changes")
    a2.set_ylabel("policy changes")
    a2.yaxis.get_major_locator().set_params(integer=True)
    cmap = plt.get_cmap("tab20")
    for i, k in enumerate(qcols):
        a3.plot(
            sc,
            [float(v) for v in metrics[k]],
            lw=1.2,
            color=cmap(i % 20),
            label="Q(" + k[2:-1].replace(",", ", ") + ")",
        )
    schedules = [] if qcols else _schedule_columns(metrics)
    for i, k in enumerate(schedules):  # a learner without values: what it tracks instead
        a3.plot(sc, [float(v) for v in metrics[k]], lw=1.5, color=cmap(2 * i % 20), label=k)
    a3.set_ylabel("Q value" if qcols or not schedules else " and ".join(schedules))
    a3.set_xlabel("scenario")
    if ranges is not None:
        a1.set_ylim(*ranges.reward)
        if qcols:
            a3.set_ylim(*ranges.q)
    conv = converged_at(metrics)
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
        ax.set_xlim(0, max(sc[-1], 1) + 1)
        if conv:
            ax.axvline(conv, color="0.35", ls="--", lw=1)
    if conv:
        a1.axvline(conv, color="0.35", ls="--", lw=1, label=f"converged (scenario {conv})")
    for ax in (a1, a2, a3):  # beside the panel, never over the data
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=11, wrap=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _number(v: str) -> float | None:
    try:
        return float(v)
    except ValueError:
        return None


def human_key(key: str) -> str:
    """A grid key as a reader says it: ``world.obstacles.field.coverage`` -> ``obstacle
    coverage``, else its last part."""
    parts = key.split(".")
    if parts[-1] == "coverage" and "obstacles" in parts:
        return "obstacle coverage"
    return parts[-1].replace("_", " ")


def human_value(key: str, value: str) -> str:
    """A grid value as a reader says it: ``0.15`` of an obstacle coverage -> ``15 %``."""
    x = _number(str(value))
    if key.endswith("coverage") and x is not None:
        return f"{100 * x:g} %"
    return str(value)


def _cell_title(values: dict[str, str]) -> str:
    return ", ".join(f"{human_key(k)} {human_value(k, v)}" for k, v in values.items())


def _cell_slug(values: dict[str, str]) -> str:
    """A cell's values for a file name: ``coverage-0.15``, ``start-40_30`` (for ``[40, 30]``)."""

    def part(text: str) -> str:
        return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("_") or "_"

    return "-".join(f"{part(k.split('.')[-1])}-{part(str(v))}" for k, v in values.items())


def study_axis(summary: Sequence[dict[str, Any]], keys: Sequence[str]) -> tuple[str, str, float]:
    """The study's x axis: the first grid key whose values are all numbers, its label and the
    factor its values are drawn with (100 for a coverage, drawn in %). Raises
    :class:`LookupError` if no key is numeric."""
    x_key = next((k for k in keys if all(_number(str(r[k])) is not None for r in summary)), None)
    if x_key is None:
        raise LookupError("no numeric axis")
    pct = x_key.endswith("coverage")
    return x_key, f"{human_key(x_key)} (%)" if pct else human_key(x_key), 100.0 if pct else 1.0


def _error(mean: float, std: float, lo: float, hi: float) -> tuple[float, float]:
    """An error bar of ``std`` about ``mean`` cut at what the quantity can be: (below, above)."""
    return mean - max(lo, mean - std), min(hi, mean + std) - mean


def study_figures(summary: Sequence[dict[str, Any]], keys: Sequence[str], out: Path) -> list[Path]:
    """Figs. 5 and 6 from per-cell summaries (dicts as in ``summary.csv``): convergence and
    success against the first axis whose values are all numbers, error bars one standard
    deviation over the trials cut at what the quantity can be. Cells without a finished
    session (every trial failed) have no point. Returns the files written (none without a
    numeric axis or a finished session)."""
    summary = [r for r in summary if r["sessions"]]
    if not summary:
        return []
    try:
        x_key, x_label, scale = study_axis(summary, keys)
    except LookupError:
        return []
    others = [k for k in keys if k != x_key]
    plt = _plt()

    def x_of(r: dict[str, Any]) -> float:
        return scale * float(r[x_key])

    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in summary:
        groups.setdefault(tuple(str(r[k]) for k in others), []).append(r)
    n = max(r["sessions"] for r in summary)
    length = max((r.get("scenarios") or 0) for r in summary) or None
    written = []
    for name, ylabel in (
        ("convergence", "scenarios to convergence"),
        ("success", "successful intercepts (% of scenarios)"),
    ):
        fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
        for group, rs in groups.items():
            rs = sorted(rs, key=x_of)
            label = _cell_title(dict(zip(others, group, strict=True)))
            pre = f"{label}: " if label else ""
            xs = [x_of(r) for r in rs]
            if name == "convergence":
                cap = float(length) if length else float("inf")
                ys = [r["censored_mean"] for r in rs]
                err = [
                    _error(y, r["censored_std"] or 0.0, 0.0, cap)
                    for y, r in zip(ys, rs, strict=True)
                ]
                line = ax.errorbar(
                    xs,
                    ys,
                    yerr=list(zip(*err, strict=True)),
                    marker="o",
                    capsize=4,
                    label=pre + "all sessions (never converged: counted at its length)",
                )
                pts = [r for r in rs if r["converged_mean"] is not None]
                ax.plot(
                    [x_of(r) for r in pts],
                    [r["converged_mean"] for r in pts],
                    ls="--",
                    marker=".",
                    color=line[0].get_color(),
                    alpha=0.6,
                    label=pre + "converged sessions only",
                )
                for x, y, (_, up), r in zip(xs, ys, err, rs, strict=True):
                    ax.annotate(  # above the error bar, clear of the markers
                        f"{r['converged']}/{r['sessions']}",
                        (x, y + up),
                        textcoords="offset points",
                        xytext=(0, 5),
                        ha="center",
                        fontsize=8,
                        color=line[0].get_color(),
                    )
            else:
                ys = [100 * r["success_mean"] for r in rs]
                err = [
                    _error(y, 100 * r["success_std"], 0.0, 100.0)
                    for y, r in zip(ys, rs, strict=True)
                ]
                ax.errorbar(
                    xs,
                    ys,
                    yerr=list(zip(*err, strict=True)),
                    marker="o",
                    capsize=4,
                    label=label or "successful intercepts",
                )
        ax.set_xlabel(x_label)
        ax.set_ylabel(ylabel)
        ax.set_xticks(sorted({x_of(r) for r in summary}))
        if name == "convergence":
            ax.set_ylim(0, (length or ax.get_ylim()[1]) * 1.1)
            note = "n/m above a point: the sessions of m that converged"
            ax.plot([], [], " ", label=note)
        else:
            ax.set_ylim(0, 105)
        ax.set_title(
            f"{ylabel} against {x_label.replace(' (%)', '')}\n"
            f"(mean and s.d. of {n} trials per point)",
            fontsize=11,
        )
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        order = sorted(
            range(len(labels)), key=lambda i: "converged" in labels[i] or "n/m" in labels[i]
        )
        fig.legend(  # below the plot, off the data; the lines with error bars first
            [handles[i] for i in order],
            [labels[i] for i in order],
            loc="outside lower center",
            fontsize=8,
            frameon=False,
        )
        out.mkdir(parents=True, exist_ok=True)
        p = out / f"study-{name}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)
    return written


def _mission_note(mission: Any) -> str:
    """What a title should say of a mission's world: its obstacle fields' coverage."""
    fields = getattr(mission.model.world.obstacles, "field", None) if mission else None
    if fields is None:
        return ""
    many = fields if isinstance(fields, (list, tuple)) else [fields]
    cover = ", ".join(f"{100 * f.coverage:g} %" for f in many if hasattr(f, "coverage"))
    return f", obstacle coverage {cover}" if cover else ""


def plot_folder(folder: Path) -> list[Path]:
    """Redraw the figures of a learning output folder or an experiment folder; returns them."""
    if (folder / "experiment.json").is_file():
        return _plot_experiment(folder)
    if (folder / "metrics.csv").is_file():
        title = folder.name
        sess = folder / "session.json"
        if sess.is_file():
            st = json.loads(read_back(sess, "checkpoint"))
            title = f"{st['mission']['name']}, seed {st['seed']}{_session_note(st)}"
        seats = seat_metrics(read_metrics(folder / "metrics.csv"))
        return [
            session_figure(
                m,
                folder / f"learning{_seat_slug(key)}.png",
                f"{title}, {key}" if key else title,
                ranges=Ranges.of(list(seats.values())) if len(seats) > 1 else None,
            )
            for key, m in seats.items()
        ]
    raise BadInput(
        f"{folder}: neither a learning output folder (metrics.csv) nor an experiment folder "
        "(experiment.json)"
    )


def _session_note(state: dict[str, Any]) -> str:
    """The obstacle coverage of a checkpointed session's mission (its text and overrides)."""
    try:
        from ethogram.missions.loader import load_source
        from ethogram.missions.source import load_text

        m = state["mission"]
        mission = load_source(load_text(m["text"], m["path"]), m["path"], m.get("overrides", ()))
    except Exception:  # an old or foreign checkpoint: the title goes without it
        return ""
    return _mission_note(mission)


def _plot_experiment(folder: Path) -> list[Path]:
    from ethogram.experiments import Experiment

    exp = Experiment.resume(folder)
    failures = []
    if (folder / "failures.json").is_file():
        failures = json.loads(read_back(folder / "failures.json", "failures file"))
    return experiment_figures(exp, exp.result(exp.load_rows(), failures), folder)


def experiment_figures(exp: Any, res: Any, folder: Path) -> list[Path]:
    """Draw an experiment's figures into ``folder/figures``: the study (Figs. 5 and 6) from
    ``res``'s summary, and per cell one session (Figs. 2 and 3) from ``sessions/``: its first
    trial that was rewarded at all (a session never rewarded shows no learning), else its
    first. The sessions' reward and Q axes share their ranges, so the cells compare."""
    from ethogram.experiments import summary_rows

    figs = folder / "figures"
    rows = summary_rows(res)
    for r in rows:
        r.setdefault("scenarios", exp.scenarios or _learn_length(exp))
    written = study_figures(rows, [a.key for a in exp.axes], figs)
    chosen = []
    for cell, values in enumerate(exp.cells):
        trials = sorted((r for r in res.rows if r.cell == cell), key=lambda r: r.trial)
        pick = next((r for r in trials if r.rewarded), trials[0] if trials else None)
        if pick is None:
            continue
        m = folder / "sessions" / f"cell{cell:03d}-trial{pick.trial:02d}.csv"
        if m.is_file():
            keyed = dict(zip((a.key for a in exp.axes), values, strict=True))
            for seat, sm in seat_metrics(read_metrics(m)).items():
                chosen.append((keyed, pick, seat, sm))
    ranges = Ranges.of([m for _, _, _, m in chosen])
    for keyed, pick, seat, metrics in chosen:
        title = (
            f"{exp.mission.name}: {_cell_title(keyed)}, trial {pick.trial}"
            + (f", {seat}" if seat else "")
            + f" (rewarded in {pick.rewarded} of {pick.scenarios} scenarios)"
        )
        png = figs / f"session-{_cell_slug(keyed)}-trial{pick.trial}{_seat_slug(seat)}.png"
        written.append(session_figure(metrics, png, title, ranges=ranges))
    return written


def _learn_length(exp: Any) -> int | None:
    learn = getattr(exp.mission.model, "learn", None)
    return int(learn.scenarios) if learn is not None else None
