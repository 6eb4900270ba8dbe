"""Warnings about a learning session: signs that the learner could not learn, each with the
``learn:`` options that would change it.

A session can look settled (its policy stopped changing) because nothing was ever learned: the
table was hardly updated, the learning rate decayed to nothing, no reward came, or an action was
never tried. These checks read what a session records (its metrics rows, the decisions per state
and action, the evaluation) and say so in words a user can act on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["EPSILON_OPTIONS", "Q_SCHEDULES", "LearnWarning", "session_warnings", "task_warnings"]

#: Below this, a learning rate or an exploration rate no longer does anything that matters.
FROZEN = 1e-3


@dataclass(frozen=True)
class LearnWarning:
    """One warning: a short ``code``, the sentence, and the options that would change it."""

    code: str
    message: str
    options: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.message} (change: {', '.join(self.options)})"


def _first_below(rows: Sequence[Any], name: str) -> int | None:
    for r in rows:
        v = r.schedules.get(name)
        if v is not None and v < FROZEN:
            return int(r.scenario)
    return None


#: The options that change how a Q-learner explores (epsilon-greedy).
EPSILON_OPTIONS = ("epsilon", "epsilon_decay", "epsilon_decay_on")

#: A Q-learner's decaying schedules: name, what it is, what its end means, its options.
Q_SCHEDULES: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("alpha", "the learning rate", "the table hardly changes", ("alpha_decay", "alpha_decay_on")),
    ("epsilon", "the exploration rate", "the learner hardly explores", EPSILON_OPTIONS[1:]),
)


def task_warnings(
    rows: Sequence[Any], evaluation: Any = None, explore: tuple[str, ...] = ()
) -> list[LearnWarning]:
    """The warnings any learner gets, whatever its kind: no reward in the session's second
    half, and an evaluation never rewarded. ``explore`` names the kind's options that make it
    explore more (none: the warnings name only the mission's own keys)."""
    out: list[LearnWarning] = []
    n = len(rows)
    if not n:
        return out
    last = [r for r in rows if r.scenario > n - n // 2] if n >= 2 else list(rows)
    if not any(r.rewarded for r in last):
        out.append(
            LearnWarning(
                "never-rewarded",
                f"no scenario was rewarded in the last {len(last)} of {n}: the learner has "
                "nothing to learn from",
                ("reward", "ticks", "scenarios", *explore[:1], "actions"),
            )
        )
    if evaluation is not None and evaluation.scenarios and not evaluation.rewarded:
        out.append(
            LearnWarning(
                "evaluation-unrewarded",
                f"the greedy policy was rewarded in none of {evaluation.scenarios} evaluation "
                "scenarios: it has not learned the task, whatever its convergence",
                ("reward", "scenarios", "ticks", "actions"),
            )
        )
    return out


def session_warnings(
    rows: Sequence[Any],
    learn: Any,
    states: Sequence[str],
    actions: Sequence[str],
    tries: Sequence[Sequence[int]] | None,
    updates: int,
    evaluation: Any = None,
    *,
    explore: tuple[str, ...] = EPSILON_OPTIONS,
    schedules: Sequence[tuple[str, str, str, tuple[str, ...]]] = Q_SCHEDULES,
) -> list[LearnWarning]:
    """A Q-learner's warnings for a session's ``rows`` (one per scenario, with ``scenario``,
    ``rewarded`` and its ``schedules``), its ``learn`` block, the decisions per state and
    action (``tries``, None if unknown), the number of table ``updates`` and its
    ``evaluation`` (or None). ``explore`` names the options that make it explore more and
    ``schedules`` its decaying rates (name, what it is, what its end means, its options): a
    kind built on the Q-learner that explores otherwise passes its own (see docs/plugins.md)."""
    out: list[LearnWarning] = []
    n = len(rows)
    if not n:
        return out
    # Under the paper's protocol, preset: general changes the options the first two signs name.
    general = ("preset",) if getattr(learn, "preset", None) == "paper" else ()
    if updates < n:
        out.append(
            LearnWarning(
                "few-updates",
                f"the table was updated {updates} times in {n} scenarios: an action that runs "
                "until the tick limit without a change of the trigger bits or a reward is never "
                "updated, so the learner cannot learn what it does there",
                ("decide", "action_timeout", "truncation", "reward[].decide", *general),
            )
        )
    half = n / 2
    for name, what, means, opts in schedules:
        at = _first_below(rows, name)
        if at is not None and at <= half:
            clock = getattr(learn, f"{name}_decay_on", None)
            per = f" (it decays once per {clock})" if clock else ""
            out.append(
                LearnWarning(
                    f"{name}-frozen",
                    f"{name} ({what}) fell below {FROZEN:g} by scenario {at} of {n}{per}: "
                    f"after that {means}",
                    (*opts, *general) if name == "alpha" else opts,
                )
            )
    task = task_warnings(rows, evaluation, explore)
    out += [w for w in task if w.code == "never-rewarded"]
    if tries is not None:
        untried = []
        for s, row in zip(states, tries, strict=True):
            if sum(row) == 0:
                continue
            missing = [a for a, c in zip(actions, row, strict=True) if c == 0]
            if missing:
                untried.append(f"{s} ({', '.join(missing)})")
        if untried:
            out.append(
                LearnWarning(
                    "untried-actions",
                    "visited states in which an action was never tried: "
                    + "; ".join(untried)
                    + ": their values are the initial random ones, so the policy there is a "
                    "guess",
                    (*explore, "scenarios"),
                )
            )
    for w in task:
        if w.code == "evaluation-unrewarded":
            out.append(
                LearnWarning(
                    w.code, w.message, ("reward", "scenarios", "preset", "decide", "truncation")
                )
            )
    return out
