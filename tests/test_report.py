"""The learn command's Q-table printed without rich is what rich prints, character for character."""

from __future__ import annotations

import io
import random
from types import SimpleNamespace

import pytest
from rich.console import Console

from ethogram.report import policy_table, policy_text

NAMES = ["NEAR", "CAN_INTERCEPT", "X", "A_RATHER_LONG_TRIGGER_NAME", "visits", "running", "Q"]
ACTIONS = ["WAIT", "INTERCEPT", "TERMINATE", "GO", "A", "SOME_VERY_LONG_ACTION_NAME_INDEED"]


def _table(rng: random.Random) -> SimpleNamespace:
    """A random learn result: 0 to 3 triggers, 1 to 4 actions, bits alone or with the running
    action, Q values from tiny to huge and negative, visits from 0 to millions."""
    k = rng.randint(0, 3)
    triggers = rng.sample(NAMES, k)
    actions = rng.sample(ACTIONS, rng.randint(1, 4))
    bits = [format(i, f"0{k}b") if k else "" for i in range(2**k)]
    with_action = rng.random() < 0.3
    states = [f"{b}/{a}" for b in bits for a in actions] if with_action else bits
    scale = rng.choice([1.0, 100.0, 1e6])
    return SimpleNamespace(
        scenarios=rng.choice([1, 20, 200, 123456]),
        triggers=triggers,
        actions=actions,
        states=states,
        q=[[rng.uniform(-scale, scale) for _ in actions] for _ in states],
        policy=[rng.randrange(len(actions)) for _ in states],
        visits=[rng.choice([0, 7, 153, 2_000_000]) for _ in states],
        learned={},
    )


def _rich(res: SimpleNamespace, width: int) -> str:
    out = io.StringIO()
    Console(file=out, width=width).print(policy_table(res))
    return out.getvalue()


@pytest.mark.parametrize("seed", range(60))
def test_the_plain_table_is_what_rich_prints(seed: int) -> None:
    rng = random.Random(seed)
    res = _table(rng)
    for width in (40, 56, 80, 200, rng.randint(30, 120)):
        text = policy_text(res, width)
        if text is not None:
            assert text + "\n" == _rich(res, width)


def test_the_bundled_intercept_table_is_plain_at_80_columns() -> None:
    res = _table(random.Random(0))
    res.triggers, res.actions = ["NEAR", "CAN_INTERCEPT"], ["WAIT", "INTERCEPT", "TERMINATE"]
    res.states = ["00", "01", "10", "11"]
    res.q = [[0.5, 1.25, -3.0]] * 4
    res.policy, res.visits = [0, 1, 1, 2], [217, 189, 0, 153]
    text = policy_text(res, 80)
    assert text is not None and text + "\n" == _rich(res, 80)


@pytest.mark.parametrize(
    "change",
    [
        {"q": []},  # a learner without Q values: what it learned, through rich
        {"triggers": ["[bold]NEAR"]},  # markup
        {"triggers": [":smile:"]},  # an emoji code
        {"triggers": ["NÄHE"]},  # not ASCII: rich measures it by its cells
    ],
)
def test_what_only_rich_can_print_is_left_to_it(change: dict) -> None:
    res = _table(random.Random(1))
    res.triggers, res.actions, res.states = ["T"], ["A", "B"], ["0", "1"]
    res.q, res.policy, res.visits = [[1.0, 2.0], [3.0, 4.0]], [1, 1], [1, 2]
    for key, value in change.items():
        setattr(res, key, value)
    assert policy_text(res, 80) is None


def test_a_table_wider_than_the_console_is_left_to_rich() -> None:
    res = _table(random.Random(2))
    res.triggers, res.actions, res.states = ["T" * 60], ["A" * 30], ["0", "1"]
    res.q, res.policy, res.visits = [[1.0], [2.0]], [0, 0], [1, 2]
    assert policy_text(res, 80) is None
    assert policy_text(res, 200) is not None
