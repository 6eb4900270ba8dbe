"""The convergence rule, policy extraction, visited states and reference-policy matching."""

from __future__ import annotations

import pytest

import ethogram
from ethogram.learner import LearnResult, ScenarioRow, Session
from ethogram.learner.session import convergence


def rows(changes: list[int]) -> list[ScenarioRow]:
    return [
        ScenarioRow(k + 1, 0.0, False, 10, 1, c, {"alpha": 1.0, "epsilon": 0.5}, "timeout", [0.0])
        for k, c in enumerate(changes)
    ]


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ([0, 0, 0, 0], 0),  # never changed: converged at once
        ([2, 0, 0, 0], 1),
        ([1, 0, 3, 0, 0], 3),  # the last scenario with a change
        ([0, 1, 0, 1, 0], 4),
        ([0, 0, 0, 1], None),  # changed in the final scenario: not converged
        ([5], None),
        ([0], 0),
    ],
)
def test_convergence_rule(changes: list[int], expected: int | None) -> None:
    assert convergence(rows(changes), len(changes)) == expected


def test_convergence_of_a_session_agrees_with_its_rows(kit) -> None:
    res = kit.session(kit.mini(), scenarios=30).run()
    changed = [r.scenario for r in res.rows if r.policy_changes]
    if changed and changed[-1] == 30:
        assert res.converged_at is None
    else:
        assert res.converged_at == (changed[-1] if changed else 0)
    assert [r.scenario for r in res.rows] == list(range(1, 31))


# -- policy extraction -------------------------------------------------------------------------
def test_policy_map_and_q_map(kit) -> None:
    s = kit.session(kit.mini())
    kit.force(s, [[0.1, 0.9], [0.5, 0.5], [0.7, 0.2], [0.3, 0.4]])
    res = s.result()
    assert res.policy == [1, 0, 0, 1]
    assert res.policy_map() == {"00": "STAY", "01": "GO", "10": "GO", "11": "STAY"}
    assert res.q_map() == {
        "00": {"GO": 0.1, "STAY": 0.9},
        "01": {"GO": 0.5, "STAY": 0.5},
        "10": {"GO": 0.7, "STAY": 0.2},
        "11": {"GO": 0.3, "STAY": 0.4},
    }
    d = res.as_dict()
    assert d["policy"] == res.policy_map() and d["q"] == res.q_map()
    assert (d["triggers"], d["actions"]) == (["LATE", "LATER"], ["GO", "STAY"])


def test_policy_map_with_bits_and_action(kit) -> None:
    s = kit.session(kit.mini("state: bits_and_action"))
    kit.force(s, [[1.0, 0.0], [0.0, 1.0]] * 4)
    assert s.result().policy_map() == {
        f"{b}/{a}": a for b in ("00", "01", "10", "11") for a in ("GO", "STAY")
    }


def test_result_q_is_a_copy(kit) -> None:
    s = kit.session(kit.mini())
    res = s.result()
    res.q[0][0] = 99.0
    assert s.learner.q.rows[0][0] != 99.0


def test_visits_count_decisions_per_state(kit) -> None:
    s = kit.session(kit.mini(), scenarios=5)
    kit.force(s, [[0.0, 1.0]] * 4)  # STAY: three decisions a scenario (00, 10, 11)...
    s.learner.epsilon = 0.0  # ...and no exploration
    res = s.run()
    assert res.visits == [5, 0, 5, 5]
    assert res.unvisited == ["01"]
    assert res.as_dict()["visits"] == {"00": 5, "01": 0, "10": 5, "11": 5}
    assert res.as_dict()["unvisited"] == ["01"]


@pytest.fixture(scope="module")
def intercept_result() -> LearnResult:
    return Session(ethogram.load("intercept"), 1).run()


def test_intercept_policy_and_matches(intercept_result: LearnResult) -> None:
    res = intercept_result
    pol = res.policy_map()
    assert set(pol) == {"00", "01", "10", "11"}
    assert pol["01"] == "INTERCEPT" and pol["11"] == "TERMINATE"
    assert res.rewarded > 100
    ref = {"00": "WAIT", "01": "INTERCEPT", "10": "TERMINATE", "11": "TERMINATE"}
    visited = [s for s, n in zip(res.states, res.visits, strict=True) if n]
    # lie_in_wait matches exactly when the learned policy agrees with it on every visited state
    agrees = all(pol[s] == ref[s] for s in visited)
    assert ("lie_in_wait" in res.matches) == agrees
    assert set(res.unvisited) == {s for s, n in zip(res.states, res.visits, strict=True) if not n}


def test_matches_ignore_unvisited_states(kit) -> None:
    reference = (
        "policies:",
        '  stay: {"00": STAY, "10": STAY, "11": STAY, "01": GO}',
        '  go: {"00": GO, "10": GO, "11": GO}',
        '  unseen: {"01": STAY}',
        '  partial: {"10": STAY}',
        '  wrong_late: {"00": STAY, "10": GO}',
    )
    s = kit.session(kit.mini(*reference), scenarios=3)
    kit.force(s, [[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [0.0, 1.0]])
    s.learner.epsilon = 0.0
    res = s.run()
    assert res.unvisited == ["01"]
    # "stay" says GO in 01, the learned policy STAY: 01 was never visited, so it still matches;
    # "unseen" names only an unvisited state: nothing to match it on.
    assert res.matches == ["stay", "partial"]


def test_matches_are_empty_before_any_visit(kit) -> None:
    s = kit.session(kit.mini('policies: {any: {"00": GO, "01": GO, "10": GO, "11": GO}}'))
    kit.force(s, [[1.0, 0.0]] * 4)
    assert s.result().matches == []


def test_a_visited_mismatch_is_no_match(kit) -> None:
    s = kit.session(kit.mini('policies: {go: {"00": GO, "10": GO, "11": GO}}'), scenarios=2)
    kit.force(s, [[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # STAY in 11
    s.learner.epsilon = 0.0
    res = s.run()
    assert res.visits[3] > 0
    assert res.matches == []
