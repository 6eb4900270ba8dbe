"""RewardSpec: terms selected by action and guard, summed per tick, the positive flag, the
term that ends the scenario; and the same through a mission's learn block."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from ethogram.learner import RewardSpec, RewardTerm
from ethogram.triggers import Constant

YES, NO = Constant(True), Constant(False)
P = object()  # Constant guards never look at the percept


def term(action: int | None, guard: object, value: float, end: bool = False) -> RewardTerm:
    return RewardTerm(action, guard, value, end, f"{value:g}")  # type: ignore[arg-type]


def test_the_papers_term_pays_only_for_its_action_while_its_guard_holds() -> None:
    spec = RewardSpec([term(2, YES, 10.0, end=True)])
    total, positive, ender, _ = spec(P, 2)  # type: ignore[arg-type]
    assert (total, positive) == (10.0, True)
    assert ender is spec.terms[0]
    assert spec(P, 0)[:3] == (0.0, False, None)  # type: ignore[arg-type]
    assert spec(P, 1)[:3] == (0.0, False, None)  # type: ignore[arg-type]
    off = RewardSpec([term(2, NO, 10.0, end=True)])
    assert off(P, 2)[:3] == (0.0, False, None)  # type: ignore[arg-type]


def test_a_term_without_action_pays_whatever_runs_and_without_guard_every_tick() -> None:
    spec = RewardSpec([term(None, None, -0.01)])
    for a in range(3):
        assert spec(P, a)[:3] == (-0.01, False, None)  # type: ignore[arg-type]


def test_terms_that_hold_are_summed() -> None:
    spec = RewardSpec(
        [
            term(None, None, -1.0),
            term(1, None, -0.5),
            term(1, YES, 3.0),
            term(1, NO, 100.0),
            term(0, YES, 7.0),
        ]
    )
    assert spec(P, 1)[:3] == (1.5, True, None)  # type: ignore[arg-type]
    assert spec(P, 0)[:3] == (6.0, True, None)  # type: ignore[arg-type]
    assert spec(P, 2)[:3] == (-1.0, False, None)  # type: ignore[arg-type]


def test_positive_flag_is_about_a_positive_term_not_the_total() -> None:
    spec = RewardSpec([term(None, None, 1.0), term(None, None, -5.0)])
    total, positive, _, _ = spec(P, 0)  # type: ignore[arg-type]
    assert total == -4.0 and positive is True
    only_costs = RewardSpec([term(None, None, -1.0), term(None, None, 0.0)])
    assert only_costs(P, 0)[1] is False  # type: ignore[arg-type]


def test_the_first_paying_ending_term_is_returned() -> None:
    a = term(None, NO, 1.0, end=True)
    b = term(None, YES, -2.0, end=True)
    c = term(None, YES, 4.0, end=True)
    spec = RewardSpec([a, b, c])
    total, positive, ender, _ = spec(P, 0)  # type: ignore[arg-type]
    assert total == 2.0 and positive
    assert ender is b  # a did not pay; a negative term ends the scenario too


def test_a_non_ending_term_never_ends() -> None:
    spec = RewardSpec([term(None, YES, 5.0)])
    assert spec(P, 0)[2] is None  # type: ignore[arg-type]


def test_a_guard_sees_the_percept() -> None:
    seen = []

    class Guard:
        def __call__(self, p: object) -> bool:
            seen.append(p)
            return bool(p.flag)  # type: ignore[attr-defined]

    spec = RewardSpec([term(None, Guard(), 2.0)])
    assert spec(SimpleNamespace(flag=True), 0)[0] == 2.0  # type: ignore[arg-type]
    assert spec(SimpleNamespace(flag=False), 0)[0] == 0.0  # type: ignore[arg-type]
    assert len(seen) == 2


# -- through a mission -------------------------------------------------------------------------


def test_session_builds_the_terms_from_the_learn_block(kit) -> None:
    s = kit.session(
        kit.mini(
            reward=(
                "{action: GO, if: LATER, value: 5, end: true}",
                "{if: not LATE, value: -0.5}",
                "{value: -1}",
            )
        )
    )
    terms = s.coordinator.reward.terms
    assert [(t.action, t.value, t.end) for t in terms] == [
        (kit.GO, 5.0, True),
        (None, -0.5, False),
        (None, -1.0, False),
    ]
    assert terms[0].guard is not None and terms[2].guard is None
    assert terms[0].label == "5 for GO if LATER"
    assert terms[1].label == "-0.5 if not LATE"


def test_mission_rewards_are_summed_per_tick(kit) -> None:
    # STAY everywhere: -1 each tick, and -0.5 more while LATE is false (ticks 0-9).
    s = kit.session(kit.mini(reward=("{if: not LATE, value: -0.5}", "{value: -1}")))
    kit.force(s, [[0.0, 1.0]] * 4)
    rec = kit.record(s)
    r = s.run_scenario(0, learning=False, explore=False)
    assert r.ticks == 40
    assert [rec.rewards[t] for t in range(40)] == [-1.5] * 10 + [-1.0] * 30
    st = s.coordinator.stats
    assert st.reward == pytest.approx(-45.0)
    assert st.rewarded is False  # no positive term paid


def test_mission_reward_by_action(kit) -> None:
    # GO pays 2 each tick, STAY costs 1: GO until tick 10, then STAY.
    s = kit.session(kit.mini(reward=("{action: GO, value: 2}", "{action: STAY, value: -1}")))
    kit.force(s, [[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    rec = kit.record(s)
    s.run_scenario(0, learning=False, explore=False)
    assert [rec.rewards[t] for t in range(40)] == [2.0] * 10 + [-1.0] * 30
    assert s.coordinator.stats.rewarded is True
    assert s.coordinator.stats.reward == pytest.approx(-10.0)


def test_an_ending_term_ends_the_scenario_when_it_pays(kit) -> None:
    s = kit.session(kit.mini(reward=("{action: GO, if: LATE, value: 5, end: true}",)))
    kit.force(s, [[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])  # STAY, then GO at tick 10
    r = s.run_scenario(0, learning=False, explore=False)
    assert r.outcome == "ended"
    assert r.ticks == 11  # paid on tick 10, the run stops after it
    assert "5 for GO if LATE" in r.reason
    assert s.coordinator.stats.reward == 5.0 and s.coordinator.stats.rewarded


def test_the_same_term_without_end_runs_to_the_tick_limit(kit) -> None:
    s = kit.session(kit.mini(reward=("{action: GO, if: LATE, value: 5}",)))
    kit.force(s, [[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])
    r = s.run_scenario(0, learning=False, explore=False)
    assert (r.outcome, r.ticks) == ("timeout", 40)
    assert s.coordinator.stats.reward == 5.0 * 30


def test_only_terms_with_an_action_or_a_guard_are_events() -> None:
    # A per-tick cost is not "a reward received": it must not make the learner decide each tick.
    assert RewardSpec([term(None, None, -0.01)])(P, 0).event is False  # type: ignore[arg-type]
    assert RewardSpec([term(0, None, 1.0)])(P, 0).event is True  # type: ignore[arg-type]
    assert RewardSpec([term(None, YES, -2.0)])(P, 0).event is True  # type: ignore[arg-type]
    assert RewardSpec([term(None, YES, 0.0)])(P, 0).event is False  # type: ignore[arg-type]
