"""``ethogram learn`` end to end, as a user runs it: a subprocess from a temporary folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest


def run(kit, tmp: Path, *args: str):
    return kit.ethogram("learn", *args, cwd=tmp)


@pytest.fixture(scope="module")
def no_args(kit, tmp_path_factory: pytest.TempPathFactory):
    """``ethogram learn`` with no arguments: the bundled intercept, 200 scenarios. (How long it
    takes is benchmarks/learning.py's business, never a test's.)"""
    cwd = tmp_path_factory.mktemp("noargs")
    r = kit.ethogram("learn", cwd=cwd)
    return r, cwd


def test_no_args_learns_the_bundled_intercept(no_args) -> None:
    r, cwd = no_args
    assert r.returncode == 0, r.stderr
    outs = list((cwd / "runs").iterdir())
    assert len(outs) == 1 and outs[0].name.startswith("intercept-")
    assert outs[0].name.endswith("-seed1")
    for name in ("session.json", "metrics.csv", "q.json", "policy.yaml"):
        assert (outs[0] / name).is_file()


def test_human_output_prints_the_table_and_the_summary(no_args) -> None:
    r, _ = no_args
    out = r.stdout
    assert "Q-table after 200 scenarios" in out
    for word in ("NEAR", "CAN_INTERCEPT", "WAIT", "INTERCEPT", "TERMINATE", "visits"):
        assert word in out
    starred = [line for line in out.splitlines() if " *" in line]
    assert len(starred) == 4  # one best action per state
    assert any("TERMINATE *" in line for line in starred)
    lines = out.splitlines()
    assert any(line.startswith("intercept: 200 scenarios, seed 1, ") for line in lines)
    assert any(line.startswith("rewarded in ") and " of 200 scenarios" in line for line in lines)
    (conv,) = [line for line in lines if line.startswith(("converged at", "not converged"))]
    assert "; the greedy policy was rewarded in " in conv and " of 20 fresh scenarios" in conv
    assert not any(line.startswith("warning:") for line in lines)  # the paper's task learns
    assert any(line.startswith("policy: 00 ") for line in lines)
    assert "outputs: runs/intercept-" in out
    assert "Traceback" not in r.stderr
    assert "scenario 200/200" in r.stderr  # progress goes to stderr, one line per tenth


@pytest.mark.slow
def test_json_output(kit, tmp_path: Path) -> None:
    r = run(kit, tmp_path, "--scenarios", "20", "--seed", "2", "--json", "--out", "o")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("policy", "q", "converged_at", "rewarded", "scenarios", "out"):
        assert key in d, key
    assert d["mission"] == "intercept" and d["seed"] == 2 and d["scenarios"] == 20
    assert set(d["policy"]) == {"00", "01", "10", "11"}
    assert set(d["policy"].values()) <= {"WAIT", "INTERCEPT", "TERMINATE"}
    assert set(d["q"]["11"]) == {"WAIT", "INTERCEPT", "TERMINATE"}
    assert d["converged_at"] is None or 0 <= d["converged_at"] < 20
    assert 0 <= d["rewarded"] <= 20
    assert d["out"] == "o" and (tmp_path / "o" / "q.json").is_file()
    q = json.loads((tmp_path / "o" / "q.json").read_text())
    assert q["q"] == d["q"] and q["policy"] == d["policy"]


@pytest.mark.slow
def test_a_mission_file_and_set(kit, tmp_path: Path) -> None:
    mission = tmp_path / "mini.yaml"
    mission.write_text(kit.mini_text())
    r = run(kit, tmp_path, str(mission), "--scenarios", "5", "--ticks", "40", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["mission"] == "mini" and d["actions"] == ["GO", "STAY"]
    assert set(d["policy"]) == {"00", "01", "10", "11"}
    r = run(
        kit,
        tmp_path,
        str(mission),
        "--scenarios",
        "5",
        "--ticks",
        "40",
        "--json",
        "--set",
        "learn.state=bits_and_action",
    )
    assert r.returncode == 0, r.stderr
    assert "10/STAY" in json.loads(r.stdout)["policy"]


@pytest.mark.slow
def test_resume_extends_with_scenarios(kit, tmp_path: Path) -> None:
    r = run(kit, tmp_path, "--scenarios", "10", "--seed", "4", "--out", "a", "--json")
    assert r.returncode == 0, r.stderr
    r = run(kit, tmp_path, "--resume", "a", "--scenarios", "30", "--json")
    assert r.returncode == 0, r.stderr
    resumed = json.loads(r.stdout)
    assert resumed["scenarios"] == 30
    r = run(kit, tmp_path, "--scenarios", "30", "--seed", "4", "--out", "b", "--json")
    whole = json.loads(r.stdout)
    for key in ("q", "policy", "converged_at", "rewarded", "visits"):
        assert resumed[key] == whole[key], key
    assert (tmp_path / "a" / "q.json").read_text() == (tmp_path / "b" / "q.json").read_text()


def test_resume_prints_the_missions_warnings(kit, tmp_path: Path) -> None:
    """A resumed session's mission comes from its checkpoint: its warnings are printed as
    when the session started."""
    text = kit.mini_text().replace(
        "  STAY: {use: Stop}\n", "  STAY: {use: Stop}\n  SPARE: {use: Stop}\n"
    )
    (tmp_path / "mini.yaml").write_text(text)
    warning = "warning: assemblages.SPARE: the assemblage is never used"
    r = run(kit, tmp_path, "mini.yaml", "--scenarios", "3", "--ticks", "40", "--out", "a")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count(warning) == 1, r.stderr
    r = run(kit, tmp_path, "--resume", "a", "--scenarios", "5", "--no-record")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count(warning) == 1, r.stderr


@pytest.fixture(scope="module")
def small_session(kit, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding a finished 3-scenario session, as ``s`` under the returned cwd."""
    cwd = tmp_path_factory.mktemp("small")
    r = kit.ethogram("learn", "--scenarios", "3", "--out", "s", "--json", cwd=cwd)
    assert r.returncode == 0, r.stderr
    return cwd


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--seed", "2"], "--seed"),
        (["--set", "learn.gamma=0.5"], "--set"),
        (["intercept"], "FILE_OR_NAME"),
        (["--ticks", "100"], "--ticks"),
        (["--out", "elsewhere"], "--out"),
    ],
)
def test_resume_refuses_options_the_checkpoint_fixes(kit, small_session, extra, named) -> None:
    before = (small_session / "s" / "session.json").read_text()
    r = run(kit, small_session, "--resume", "s", *extra)
    assert r.returncode == 2
    assert "--resume takes the mission and its options from the checkpoint" in r.stderr
    assert f"drop {named}" in r.stderr
    assert "Traceback" not in r.stderr
    assert (small_session / "s" / "session.json").read_text() == before


def test_resume_of_a_folder_without_session(kit, tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    r = run(kit, tmp_path, "--resume", "empty")
    assert r.returncode == 2
    assert "no session.json here: nothing to resume" in r.stderr


def test_a_mission_without_learn_block_exits_2(kit, tmp_path: Path) -> None:
    r = run(kit, tmp_path, "patrol")
    assert r.returncode == 2
    assert "mission 'patrol' has no learn: block" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "runs").exists()


def test_out_holding_a_session_exits_2(kit, small_session) -> None:
    before = (small_session / "s" / "q.json").read_text()
    r = run(kit, small_session, "--scenarios", "3", "--out", "s")
    assert r.returncode == 2
    assert "--out s already holds a session" in r.stderr
    assert "--resume s" in r.stderr
    assert (small_session / "s" / "q.json").read_text() == before


def test_a_broken_learn_block_exits_2_with_the_diagnostic(kit, tmp_path: Path) -> None:
    mission = tmp_path / "bad.yaml"
    mission.write_text(kit.mini_text("decide: on_change_or_timeout"))
    r = run(kit, tmp_path, str(mission))
    assert r.returncode == 2
    assert "on_change_or_timeout needs action_timeout" in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_numbers_exit_2(kit, tmp_path: Path) -> None:
    for args in (["--scenarios", "0"], ["--scenarios", "x"], ["--ticks", "-1"]):
        r = run(kit, tmp_path, *args)
        assert r.returncode == 2, args
        assert "Traceback" not in r.stderr


def test_running_a_mission_with_a_learned_state_is_an_error_at_that_state(
    kit, tmp_path: Path
) -> None:
    mission = Path(__file__).with_name("learned_state.yaml")
    (tmp_path / "m.yaml").write_text(mission.read_text())
    r = kit.ethogram("run", "m.yaml", "--no-record", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "m.yaml:29:21: error: fsa.hunt.states.ENGAGE.run: agent mine runs a state that hands "
        "its choice to learner 'engage': a learner chooses only in a learning session (ethogram "
        "learn), or after one in the exported policy.yaml (ethogram run OUT/policy.yaml)"
    ]


def test_a_crowd_team_prints_its_first_agents(kit, tmp_path: Path) -> None:
    """A team of more than 12 agents prints the first 6 seats, then says how many it left out
    (--json has them all)."""
    names = [f"b{i}" for i in range(14)]
    agents = "\n".join(
        f"  {n}: {{start: [{5 + 5 * i}, 50], fsa: idle}}" for i, n in enumerate(names)
    )
    (tmp_path / "team.yaml").write_text(
        f"""\
mission: team
ticks: 20
world: {{size: [100, 100]}}
agents:
{agents}
triggers:
  LATE: {{use: Timeout, seconds: 1.0}}
assemblages:
  GO: {{use: GoTo, goal: [95, 50]}}
  STAY: {{use: Stop}}
fsa:
  idle: {{start: S, states: {{S: {{run: STAY, final: true}}}}}}
learn:
  scenarios: 2
  ticks: 20
  evaluate: 1
  learners:
    crowd:
      agents: [{", ".join(names)}]
      share: true
      triggers: [LATE]
      actions: [GO, STAY]
      reward:
        - {{action: GO, if: LATE, value: 1}}
"""
    )
    r = run(kit, tmp_path, "team.yaml", "--out", "o", "--no-record")
    assert r.returncode == 0, r.stderr
    shown = [line for line in r.stdout.splitlines() if line.startswith("learner crowd, agent")]
    assert shown == [f"learner crowd, agent b{i}" for i in range(6)]
    assert "... and 8 more agents of learner crowd" in r.stdout
    r = run(kit, tmp_path, "team.yaml", "--out", "j", "--no-record", "--json")
    assert len(json.loads(r.stdout)["learners"]["crowd"]["agents"]) == 14
