"""Figures (PNG, matplotlib): a learning session as in the paper's Figs. 2 and 3, an experiment's
study as in its Figs. 5 and 6.

- :func:`session_figure`: three panels over the scenarios of one session: the reward received
  (faint) and its running mean over ``window`` scenarios; the policy changes per scenario; every
  Q value.
- :func:`study_figures`: scenarios to convergence, and the share of scenarios rewarded
  (successful intercepts), against the experiment's first numeric axis (obstacle coverage in
  the paper), mean and standard deviation over the trials as error bars; one line per value of
  the other axes.

``ethogram plot DIR`` redraws them from a learning output folder (``metrics.csv``) or an
experiment folder (``results.csv``, ``sessions/``). matplotlib is imported only here, with the
non-interactive Agg backend.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ethogram.errors import BadInput

__all__ = ["experiment_figures", "plot_folder", "read_metrics", "session_figure", "study_figures"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_metrics(path: Path) -> dict[str, list[Any]]:
    """A ``metrics.csv`` (one row per scenario) as columns."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise BadInput(f"{path}: no scenarios in it")
    cols: dict[str, list[Any]] = {k: [] for k in rows[0]}
    for r in rows:
        for k, v in r.items():
            cols[k].append(v)
    return cols


def _running_mean(xs: Sequence[float], window: int) -> list[float]:
    out, acc = [], 0.0
    for i, x in enumerate(xs):
        acc += x
        if i >= window:
            acc -= xs[i - window]
        out.append(acc / min(i + 1, window))
    return out


def session_figure(metrics: dict[str, list[Any]], path: Path, title: str, window: int = 10) -> Path:
    """Draw one session (columns of ``metrics.csv``) to ``path``: reward, policy changes, Q."""
    plt = _plt()
    sc = [int(s) for s in metrics["scenario"]]
    reward = [float(r) for r in metrics["reward"]]
    changes = [int(c) for c in metrics["policy_changes"]]
    qcols = [k for k in metrics if k.startswith("Q[")]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(8, 8), sharex=True, layout="constrained")
    a1.plot(sc, reward, color="tab:blue", alpha=0.3, lw=0.8, label="reward")
    a1.plot(sc, _running_mean(reward, window), color="tab:blue", lw=2, label=f"mean of {window}")
    a1.set_ylabel("reinforcement")
    a1.legend(loc="lower right", fontsize=8)
    a2.bar(sc, changes, color="tab:red", width=1.0)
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
    a3.set_ylabel("Q value")
    a3.set_xlabel("scenario")
    a3.legend(loc="upper left", fontsize=7, ncol=3)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _number(v: str) -> float | None:
    try:
        return float(v)
    except ValueError:
        return None


def study_figures(summary: Sequence[dict[str, Any]], keys: Sequence[str], out: Path) -> list[Path]:
    """Figs. 5 and 6 from per-cell summaries (dicts as in ``summary.csv``): convergence and
    success against the first axis whose values are all numbers, error bars one standard
    deviation over the trials. Returns the files written (none without a numeric axis)."""
    x_key = next((k for k in keys if all(_number(str(r[k])) is not None for r in summary)), None)
    if x_key is None:
        return []
    others = [k for k in keys if k != x_key]
    plt = _plt()
    pct = x_key.endswith("coverage")

    def x_of(r: dict[str, Any]) -> float:
        x = float(r[x_key])
        return 100 * x if pct else x

    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in summary:
        groups.setdefault(tuple(str(r[k]) for k in others), []).append(r)
    written = []
    for name, ylabel in (
        ("convergence", "scenarios to convergence"),
        ("success", "successful intercepts (% of scenarios)"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
        for group, rs in groups.items():
            rs = sorted(rs, key=x_of)
            label = ", ".join(f"{k}={v}" for k, v in zip(others, group, strict=True)) or None
            if name == "convergence":
                pre = f"{label}: " if label else ""
                line = ax.errorbar(
                    [x_of(r) for r in rs],
                    [r["censored_mean"] for r in rs],
                    yerr=[r["censored_std"] for r in rs],
                    marker="o",
                    capsize=4,
                    label=pre + "all sessions (never converged = its length)",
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
                for r in rs:  # how many sessions settled
                    ax.annotate(
                        f"{r['converged']}/{r['sessions']}",
                        (x_of(r), r["censored_mean"]),
                        textcoords="offset points",
                        xytext=(5, 6),
                        fontsize=7,
                        color="gray",
                    )
            else:
                ax.errorbar(
                    [x_of(r) for r in rs],
                    [100 * r["success_mean"] for r in rs],
                    yerr=[100 * r["success_std"] for r in rs],
                    marker="o",
                    capsize=4,
                    label=label,
                )
                ax.set_ylim(bottom=0)
        ax.set_xlabel(f"{x_key} (%)" if pct else x_key)
        ax.set_ylabel(ylabel)
        n = max(r["sessions"] for r in summary)
        ax.set_title(f"{ylabel} against {x_key}: mean and s.d. of {n} trials", fontsize=9)
        ax.grid(alpha=0.3)
        if others or name == "convergence":
            ax.legend(fontsize=7)
        out.mkdir(parents=True, exist_ok=True)
        p = out / f"study-{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def plot_folder(folder: Path) -> list[Path]:
    """Redraw the figures of a learning output folder or an experiment folder; returns them."""
    if (folder / "experiment.json").is_file():
        return _plot_experiment(folder)
    if (folder / "metrics.csv").is_file():
        title = folder.name
        sess = folder / "session.json"
        if sess.is_file():
            with sess.open() as f:
                st = json.load(f)
            title = f"{st['mission']['name']}, seed {st['seed']}"
        return [
            session_figure(read_metrics(folder / "metrics.csv"), folder / "learning.png", title)
        ]
    raise BadInput(
        f"{folder}: neither a learning output folder (metrics.csv) nor an experiment folder "
        "(experiment.json)"
    )


def _plot_experiment(folder: Path) -> list[Path]:
    from ethogram.experiments import Experiment

    exp = Experiment.resume(folder)
    failures = []
    if (folder / "failures.json").is_file():
        failures = json.loads((folder / "failures.json").read_text())
    return experiment_figures(exp, exp.result(exp.load_rows(), failures), folder)


def experiment_figures(exp: Any, res: Any, folder: Path) -> list[Path]:
    """Draw an experiment's figures into ``folder/figures``: the study (Figs. 5 and 6) from
    ``res``'s summary, and each cell's first session (Figs. 2 and 3) from ``sessions/``."""
    from ethogram.experiments import summary_rows

    figs = folder / "figures"
    written = study_figures(summary_rows(res), [a.key for a in exp.axes], figs)
    # one session per cell, its first trial, as the paper's Figs. 2 and 3
    for cell, values in enumerate(exp.cells):
        m = folder / "sessions" / f"cell{cell:03d}-trial01.csv"
        if m.is_file():
            label = ", ".join(f"{a.key}={v}" for a, v in zip(exp.axes, values, strict=True))
            title = f"{exp.mission.name}: {label}, trial 1"
            png = figs / f"session-cell{cell:03d}-trial01.png"
            written.append(session_figure(read_metrics(m), png, title))
    return written
