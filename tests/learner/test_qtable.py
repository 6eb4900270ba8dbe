"""QTable and QLearner: initialisation, greedy choice, Watkins's update against hand-computed
values, discounting, absorbing ends, the alpha and epsilon schedules, exploration."""

from __future__ import annotations

import random
from collections import Counter

import pytest

from ethogram.learner import QLearner, QTable

# -- QTable ----------------------------------------------------------------------------------


def test_uniform_is_row_by_row_from_the_rng_in_low_high() -> None:
    q = QTable.uniform(5, 3, random.Random(7), 1.0, 2.0)
    r = random.Random(7)
    expected = [[1.0 + 1.0 * r.random() for _ in range(3)] for _ in range(5)]
    assert q.rows == expected
    assert (q.n_states, q.n_actions) == (5, 3)
    assert all(1.0 <= v < 2.0 for v in q.flat())


def test_uniform_default_range_is_the_papers_zero_one() -> None:
    q = QTable.uniform(64, 4, random.Random(3))
    vals = q.flat()
    assert all(0.0 <= v < 1.0 for v in vals)
    assert len(set(vals)) == len(vals)
    assert min(vals) < 0.1 and max(vals) > 0.9  # spread over the range, not a constant


def test_uniform_is_reproducible_and_depends_on_the_seed() -> None:
    a = QTable.uniform(4, 3, random.Random(11))
    b = QTable.uniform(4, 3, random.Random(11))
    c = QTable.uniform(4, 3, random.Random(12))
    assert a == b
    assert [v.hex() for v in a.flat()] == [v.hex() for v in b.flat()]
    assert a != c


def test_uniform_negative_range() -> None:
    q = QTable.uniform(10, 2, random.Random(0), -1.0, 1.0)
    assert all(-1.0 <= v < 1.0 for v in q.flat())
    assert any(v < 0 for v in q.flat()) and any(v > 0 for v in q.flat())


@pytest.mark.parametrize(
    ("row", "best"),
    [
        ([1.0, 1.0, 0.0], 0),
        ([0.0, 2.0, 2.0], 1),
        ([3.0, 3.0, 3.0], 0),
        ([0.0, 0.0, 0.5], 2),
        ([-1.0, -0.5, -0.5], 1),
    ],
)
def test_best_ties_go_to_the_first_action(row: list[float], best: int) -> None:
    q = QTable([row])
    assert q.best(0) == best
    assert q.max(0) == max(row)
    assert q.policy() == [best]


def test_policy_is_the_greedy_action_of_every_state() -> None:
    q = QTable([[0.1, 0.9], [0.5, 0.5], [0.7, 0.2]])
    assert q.policy() == [1, 0, 0]


@pytest.mark.parametrize(("alpha", "expected"), [(1.0, 10.63), (0.5, 5.565), (0.0, 0.5)])
def test_update_watkins_hand_computed(alpha: float, expected: float) -> None:
    # Q=0.5, r=10, gamma=0.9, max Q(s')=0.7: target 10.63.
    q = QTable([[0.5, 0.2], [0.7, 0.1]])
    target = 10 + 0.9 * q.max(1)
    q.update(0, 0, target, alpha)
    assert q.rows[0][0] == pytest.approx(expected, abs=1e-12)
    assert q.rows[0][1] == 0.2 and q.rows[1] == [0.7, 0.1]


def test_copy_is_independent_and_equal() -> None:
    q = QTable([[0.1, 0.2], [0.3, 0.4]])
    c = q.copy()
    assert c == q and c is not q
    c.update(0, 0, 5.0, 1.0)
    assert q.rows[0][0] == 0.1
    assert c != q


def test_flat_is_state_major() -> None:
    assert QTable([[1, 2, 3], [4, 5, 6]]).flat() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


# -- QLearner.update ---------------------------------------------------------------------------


def learner(**kw: object) -> QLearner:
    """Q(0) = [0.5, 0.2], Q(1) = [0.7, 0.1], Q(2) = [0.3, 0.4]."""
    return QLearner(q=QTable([[0.5, 0.2], [0.7, 0.1], [0.3, 0.4]]), **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize(("alpha", "expected"), [(1.0, 10.63), (0.5, 5.565)])
def test_learner_update_per_decision(alpha: float, expected: float) -> None:
    L = learner(alpha=alpha)
    L.update(0, 0, 10.0, 5, 1)  # ticks do not matter per decision
    assert L.q.rows[0][0] == pytest.approx(expected, abs=1e-12)


def test_learner_update_per_tick_discounts_gamma_to_the_ticks() -> None:
    L = learner(per_tick=True)
    L.update(0, 0, 10.0, 3, 1)
    assert L.q.rows[0][0] == pytest.approx(10 + 0.9**3 * 0.7, abs=1e-12)  # 10.5103
    L2 = learner(per_tick=True)
    L2.update(0, 0, 10.0, 1, 1)
    assert L2.q.rows[0][0] == pytest.approx(10.63, abs=1e-12)


def test_learner_update_absorbing_uses_the_reward_alone() -> None:
    L = learner()
    L.update(0, 0, 10.0, 1, None)
    assert L.q.rows[0][0] == 10.0
    L = learner(alpha=0.5)
    L.update(0, 0, 10.0, 4, None)
    assert L.q.rows[0][0] == pytest.approx(5.25, abs=1e-12)


def test_learner_update_bootstraps_from_its_own_state() -> None:
    # "paper" terminal semantics: s' = s; max Q(s) is read before the update.
    L = learner()
    L.update(1, 0, 10.0, 1, 1)
    assert L.q.rows[1][0] == pytest.approx(10 + 0.9 * 0.7, abs=1e-12)


def test_alpha_decays_at_each_update_by_default() -> None:
    L = learner(alpha=1.0, alpha_decay=0.5)
    assert (L.alpha_per_update, L.epsilon_per_update) == (True, False)
    L.update(0, 0, 10.0, 1, 1)
    assert L.q.rows[0][0] == pytest.approx(10.63)  # the update used alpha before decaying
    assert L.alpha == 0.5
    L.update(2, 1, 1.0, 1, None)
    assert L.q.rows[2][1] == pytest.approx(0.4 + 0.5 * (1.0 - 0.4))
    assert L.alpha == 0.25
    assert L.updates == 2
    assert L.epsilon == 0.5  # per scenario: untouched by updates
    L.end_scenario()
    assert L.alpha == 0.25
    assert L.epsilon == 0.5 * 0.99


def test_epsilon_per_update_and_alpha_per_scenario() -> None:
    L = learner(alpha_per_update=False, epsilon_per_update=True, epsilon=0.8, epsilon_decay=0.5)
    for _ in range(3):
        L.update(0, 0, 1.0, 1, 1)
    assert L.alpha == 1.0
    assert L.epsilon == 0.8 * 0.5 * 0.5 * 0.5
    L.end_scenario()
    assert L.alpha == 0.99
    assert L.epsilon == 0.1


def test_end_scenario_decays_each_per_scenario_schedule_once() -> None:
    L = learner(alpha_per_update=False, alpha_decay=0.9, epsilon_decay=0.8)
    a, e = 1.0, 0.5
    for _ in range(4):
        L.end_scenario()
        a *= 0.9
        e *= 0.8
    assert (L.alpha, L.epsilon) == (a, e)
    assert L.updates == 0


def test_update_returns_whether_the_greedy_action_changed() -> None:
    L = learner()
    assert L.q.best(0) == 0
    assert L.update(0, 1, 10.0, 1, None) is True  # Q(0, 1) = 10 > 0.5
    assert L.q.best(0) == 1
    assert L.update(0, 1, 20.0, 1, None) is False  # still action 1
    assert L.update(0, 0, 0.0, 1, None) is False  # lowering a non-greedy action
    assert L.update(0, 1, -5.0, 1, None) is True  # back to action 0


def test_update_to_a_tie_keeps_the_first_action() -> None:
    L = QLearner(q=QTable([[0.5, 0.2]]))
    # Q(0, 1) becomes exactly 0.5: tied with action 0, which stays greedy.
    assert L.update(0, 1, 0.5, 1, None) is False
    assert L.q.best(0) == 0


# -- QLearner.choose ---------------------------------------------------------------------------


def test_choose_without_rng_is_greedy_even_with_epsilon_one() -> None:
    L = learner(epsilon=1.0)
    for s, best in enumerate([0, 0, 1]):
        assert L.choose(s, None) == (best, False)


def test_choose_with_epsilon_zero_is_greedy() -> None:
    L = learner(epsilon=0.0)
    r = random.Random(0)
    assert all(L.choose(2, r) == (1, False) for _ in range(200))


def test_choose_with_epsilon_one_explores_uniformly() -> None:
    L = QLearner(q=QTable([[0.0, 1.0, 0.0, 0.0]]), epsilon=1.0)
    r = random.Random(5)
    picks = [L.choose(0, r) for _ in range(4000)]
    assert all(explored for _, explored in picks)
    counts = Counter(a for a, _ in picks)
    assert set(counts) == {0, 1, 2, 3}
    assert all(850 < n < 1150 for n in counts.values()), counts


def test_choose_epsilon_half_explores_about_half_the_time() -> None:
    L = QLearner(q=QTable([[0.0, 1.0]]), epsilon=0.5)
    r = random.Random(9)
    picks = [L.choose(0, r) for _ in range(4000)]
    explored = sum(e for _, e in picks)
    assert 1800 < explored < 2200
    # greedy picks are always the best action; explored ones are uniform over both
    assert all(a == 1 for a, e in picks if not e)


def test_choose_is_reproducible_from_the_rng() -> None:
    L = learner(epsilon=0.5)
    a = [L.choose(0, r) for r in [random.Random(4)] for _ in range(50)]
    b = [L.choose(0, r) for r in [random.Random(4)] for _ in range(50)]
    assert a == b


def test_state_and_restore_round_trip_exactly() -> None:
    import json

    L = learner(alpha_decay=0.97)
    for i in range(5):
        L.update(i % 3, i % 2, 1.0 / 3.0, 1, (i + 1) % 3)
    L.end_scenario()
    state = json.loads(json.dumps(L.state()))
    M = learner()
    M.restore(state)
    assert M.q == L.q
    assert (M.alpha, M.epsilon, M.updates) == (L.alpha, L.epsilon, L.updates)
