"""Every bundled mission validates, runs, and does what its header comment says."""

from __future__ import annotations

import pytest

import ethogram
from ethogram.missions.graph import to_dot, to_mermaid
from ethogram.missions.loader import bundled, bundled_path
from ethogram.missions.runtime import Runtime


def test_the_three_missions_are_bundled() -> None:
    assert {"intercept", "patrol", "forage"} <= set(bundled())


@pytest.mark.parametrize("name", bundled())
def test_bundled_mission_validates_runs_and_draws(name: str) -> None:
    m = ethogram.load(name)
    assert not m.warnings, m.warnings
    text = bundled_path(name).read_text()
    assert text.startswith("# yaml-language-server: $schema=")
    assert f"\n# {name}: " in text  # a header comment that says what it is
    r = Runtime(m).run(ticks=300)
    assert r.ticks > 0
    assert to_mermaid(m.model).startswith(("stateDiagram-v2", "---"))
    assert "digraph" in to_dot(m.model)


def test_intercept_seed_1_destroys_the_tank() -> None:
    r = ethogram.run("intercept", seed=1)
    assert r.outcome == "ended"
    assert not r.agents["tank"].alive
    assert r.agents["tank"].final_state == "STOPPED"  # it stopped when caught, as in the paper
    assert [t["to"] for t in r.agents["mine"].transitions] == ["INTERCEPT", "TERMINATE"]


@pytest.mark.parametrize("seed", range(1, 9))
def test_intercept_hand_drawn_fsa_succeeds_without_obstacles(seed: int) -> None:
    r = ethogram.run("intercept", seed=seed, overrides=["world.obstacles.field.coverage=0"])
    assert r.outcome == "ended" and not r.agents["tank"].alive


def test_patrol_robots_go_round_their_waypoints() -> None:
    r = ethogram.run("patrol", seed=3)
    assert r.outcome == "timeout"
    for name in ("alpha", "beta"):
        assert len(r.agents[name].transitions) >= 5  # more than a lap of four legs


def test_forage_brings_every_can_home() -> None:
    r = ethogram.run("forage", seed=1)
    assert r.outcome == "completed"
    assert r.reason == "delivered 5 of 5 objects"
    assert sum(e["kind"] == "delivered" for e in r.events) == 5
