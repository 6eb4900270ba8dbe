"""Stubs: replacing triggers and assemblages by name (--stub), to test a mission's logic."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import ethogram
from ethogram.missions.errors import MissionError


def transitions(result, agent: str = "mine") -> list[tuple[int, str, str]]:
    return [(t["tick"], t["from"], t["to"]) for t in result.agents[agent].transitions]


def test_a_scripted_trigger_fires_on_its_tick() -> None:
    r = ethogram.run("intercept", seed=1, stubs=["NEAR=0:false,100:true"])
    assert transitions(r) == [(5, "WAIT", "INTERCEPT"), (100, "INTERCEPT", "TERMINATE")]
    assert r.outcome == "ended" and r.ticks == 101


def test_constant_stubs_drive_the_fsa_without_a_world() -> None:
    # CAN_INTERCEPT true from the start, NEAR never: the mine leaves WAIT at once and never ends
    r = ethogram.run("intercept", seed=1, ticks=50, stubs=["CAN_INTERCEPT=true", "NEAR=false"])
    assert transitions(r) == [(0, "WAIT", "INTERCEPT")]
    assert r.outcome == "timeout"


def test_an_assemblage_stub_replaces_what_a_state_runs() -> None:
    r = ethogram.run("intercept", seed=1, ticks=60, stubs=["INTERCEPT=Stop"])
    assert transitions(r)[0] == (5, "WAIT", "INTERCEPT")
    assert r.agents["mine"].distance == 0.0  # INTERCEPT now runs Stop
    assert r.agents["mine"].position == (50.0, 30.0)


def test_stubs_are_overrides_and_survive_in_the_mission() -> None:
    m = ethogram.load("intercept", stubs=["NEAR=true", "INTERCEPT=Stop"])
    assert m.overrides == ("triggers.NEAR={use: Immediate}", "assemblages.INTERCEPT={use: Stop}")
    assert m.model.triggers["NEAR"].use == "Immediate"
    again = ethogram.run(m.replace([]), seed=2)
    assert again == ethogram.run(m, seed=2)


def test_a_stubbed_session_learns_in_the_stubbed_world() -> None:
    # NEAR never true: TERMINATE never pays, nothing is ever rewarded
    res = ethogram.learn("intercept", seed=1, scenarios=5, stubs=["NEAR=false"])
    assert res.rewarded == 0


@pytest.mark.parametrize(
    ("stub", "message"),
    [
        (
            "NEER=true",
            "no trigger or assemblage called 'NEER' in the mission; did you mean 'NEAR'?",
        ),
        ("NEAR", "expected NAME=VALUE"),
        ("NEAR=maybe", "a trigger's stub is true, false or a script TICK:VALUE,..."),
        ("NEAR=0:false,x:true", "a trigger's stub is true, false or a script"),
        ("NEAR=5:false,2:true", "NEAR.at: expected increasing ticks, found [5, 2]"),
        ("INTERCEPT=Stopp", "library assemblage such as Stop; found 'Stopp'; did you mean 'Stop'?"),
        ("INTERCEPT=GoTo", "assemblages.INTERCEPT: missing required key 'goal'"),
    ],
)
def test_bad_stubs_name_the_flag(stub: str, message: str) -> None:
    with pytest.raises(MissionError) as e:
        ethogram.load("intercept", stubs=[stub])
    text = str(e.value)
    assert text.startswith(f"--stub {stub}: error: "), text
    assert message in text


def test_the_stub_flag_on_the_command_line(tmp_path: Path) -> None:
    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "ethogram", *args], cwd=tmp_path, capture_output=True, text=True
        )

    r = cli("run", "intercept", "--no-record", "--json", "--stub", "NEAR=0:false,40:true")
    assert r.returncode == 0, r.stderr
    assert '"tick": 40, "from": "INTERCEPT", "to": "TERMINATE"' in r.stdout
    r = cli("validate", "intercept", "--stub", "NEER=true")
    assert r.returncode == 2
    assert "did you mean 'NEAR'" in r.stderr
