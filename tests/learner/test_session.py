"""Sessions: determinism across processes, checkpoint and resume to exactly the uninterrupted
result, the output files, crash safety under SIGKILL."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from limits import HANG_S

import ethogram
from ethogram.learner import Session, atomic_write
from ethogram.learner.files import LOCK_NAME
from ethogram.learner.qtable import QTable
from ethogram.missions.errors import MissionError
from ethogram.sim import rng

COLUMNS = [
    "scenario",
    "reward",
    "rewarded",
    "ticks",
    "decisions",
    "policy_changes",
    "alpha",
    "epsilon",
    "outcome",
]


def hexes(q: list[list[float]]) -> list[list[str]]:
    return [[v.hex() for v in row] for row in q]


def same_session(a: Session, b: Session) -> None:
    """Two sessions ended in exactly the same state."""
    assert hexes(a.learner.q.rows) == hexes(b.learner.q.rows)
    assert a.learner.alpha.hex() == b.learner.alpha.hex()
    assert a.learner.epsilon.hex() == b.learner.epsilon.hex()
    assert a.learner.updates == b.learner.updates
    assert a.visits == b.visits
    assert [r.as_dict() for r in a.rows] == [r.as_dict() for r in b.rows]


# -- determinism -------------------------------------------------------------------------------
def test_the_initial_table_comes_from_the_seed(kit) -> None:
    s = kit.session(kit.mini("q_init: [1, 2]"), seed=9)
    expected = QTable.uniform(4, 2, rng.stream(9, "q-init"), 1.0, 2.0)
    assert s.learner.q == expected
    assert all(1.0 <= v < 2.0 for v in s.learner.q.flat())
    assert kit.session(kit.mini(), seed=9).learner.q != kit.session(kit.mini(), seed=10).learner.q


def test_same_seed_same_table_in_process(kit) -> None:
    a = kit.session(kit.mini(), seed=3)
    b = kit.session(kit.mini(), seed=3)
    a.run()
    b.run()
    same_session(a, b)
    c = kit.session(kit.mini(), seed=4)
    c.run()
    assert c.learner.q != a.learner.q


SCRIPT = """
import json, sys
import ethogram
res = ethogram.learn("intercept", seed=7, scenarios=30)
print(json.dumps([[v.hex() for v in row] for row in res.q]))
"""


@pytest.mark.slow
def test_same_seed_same_table_across_processes(tmp_path: Path, kit) -> None:
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", SCRIPT], cwd=tmp_path, stdout=subprocess.PIPE, text=True
        ),
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ethogram",
                "learn",
                "intercept",
                "--seed",
                "7",
                "--scenarios",
                "30",
                "--json",
                "--out",
                str(tmp_path / "cli"),
            ],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        ),
    ]
    outs = [p.communicate(timeout=HANG_S)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    from_api = json.loads(outs[0])
    from_cli = json.loads(outs[1])
    here = Session(ethogram.load("intercept"), 7, scenarios=30).run()
    assert from_api == hexes(here.q)
    # JSON floats round-trip exactly: the CLI's table is the same to the last bit
    cli_q = [[from_cli["q"][s][a] for a in here.actions] for s in here.states]
    assert hexes(cli_q) == hexes(here.q)
    q_json = json.loads((tmp_path / "cli" / "q.json").read_text())
    assert hexes([[q_json["q"][s][a] for a in here.actions] for s in here.states]) == hexes(here.q)


# -- checkpoint and resume ---------------------------------------------------------------------
class Crash(Exception):
    pass


def test_resume_after_an_interruption_gives_the_uninterrupted_result(tmp_path: Path, kit) -> None:
    m = kit.mini(reward=("{action: GO, if: LATER, value: 5}", "{action: STAY, value: -0.1}"))
    whole = kit.session(m, seed=5, scenarios=30)
    whole_res = whole.run()

    def crash_at_13(row, _session) -> None:
        if row.scenario == 13:
            raise Crash

    out = tmp_path / "s"
    s = Session(m, 5, scenarios=30, ticks=40, out=out, checkpoint_every=5)
    with pytest.raises(Crash):
        s.run(crash_at_13)
    state = json.loads((out / "session.json").read_text())
    assert state["done"] == 10  # the last checkpoint before the crash
    resumed = Session.resume(out)
    assert len(resumed.rows) == 10 and resumed.scenarios == 30
    res = resumed.run()
    same_session(resumed, whole)
    assert res.converged_at == whole_res.converged_at
    assert res.policy == whole_res.policy and res.matches == whole_res.matches
    # the outputs are the uninterrupted session's
    other = tmp_path / "whole"
    again = Session(m, 5, scenarios=30, ticks=40, out=other)
    again.run()
    for name in ("q.json", "metrics.csv", "policy.yaml"):
        assert (out / name).read_text() == (other / name).read_text(), name


class _CrashInside:
    """A recorder whose observer of scenario ``k`` raises at tick 30 (the scenario's decisions at
    ticks 10 and 20 have updated the table by then)."""

    def __init__(self, k: int) -> None:
        self.k = k

    def observer(self, k: int) -> _CrashInside | None:
        return self if k == self.k else None

    def on_tick(self, world) -> None:  # type: ignore[no-untyped-def]
        if world.tick == 30:
            raise Crash

    def after(self, k, row, result, replayed) -> None:  # type: ignore[no-untyped-def]
        pass


def test_a_scenario_interrupted_inside_leaves_the_learners_as_before_it(kit) -> None:
    """What a scenario cut short did to the tables and schedules is undone (the learners' state
    before it, kept as a copy, is put back), so a checkpoint taken then resumes to the
    uninterrupted result."""
    m = kit.mini()
    s = kit.session(m, seed=4, scenarios=10)
    with pytest.raises(Crash):
        s.run(recorder=_CrashInside(6))
    before = kit.session(m, seed=4, scenarios=6)
    before.run()
    assert s.ran == 6
    assert s._state() == before._state()
    assert s.learner.q.rows == before.learner.q.rows
    whole = kit.session(m, seed=4, scenarios=10)
    whole.run()
    assert s.run().q == whole.result().q


def test_resume_extends_a_finished_session(tmp_path: Path, kit) -> None:
    m = kit.mini()
    Session(m, 2, scenarios=10, ticks=40, out=tmp_path / "a").run()
    res = Session.resume(tmp_path / "a", scenarios=25).run()
    assert res.scenarios == 25 and [r.scenario for r in res.rows] == list(range(1, 26))
    whole = kit.session(m, seed=2, scenarios=25)
    whole.run()
    assert hexes(res.q) == hexes(whole.learner.q.rows)
    assert json.loads((tmp_path / "a" / "session.json").read_text())["done"] == 25


def test_api_learn_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "api"
    first = ethogram.learn("intercept", seed=4, scenarios=12, out=out)
    assert first.scenarios == 12 and first.out == out
    res = ethogram.resume(out, scenarios=30)
    whole = ethogram.learn("intercept", seed=4, scenarios=30)
    assert hexes(res.q) == hexes(whole.q)
    assert res.converged_at == whole.converged_at and res.rewarded == whole.rewarded


def test_resume_to_fewer_scenarios_than_done_is_refused(tmp_path: Path) -> None:
    """--resume DIR --scenarios N with N below what is done cannot shorten a session: it is an
    error that names both numbers, and the checkpoint is untouched (a later resume still works)."""
    out = tmp_path / "r"
    first = ethogram.learn("intercept", seed=1, scenarios=10, out=out)
    before = (out / "session.json").read_bytes()
    with pytest.raises(MissionError, match=r"--scenarios 5 is fewer than the 10 scenarios"):
        ethogram.resume(out, scenarios=5)
    assert (out / "session.json").read_bytes() == before
    again = ethogram.resume(out)
    assert again.rows == first.rows


def test_resume_without_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match=r"no session\.json here"):
        Session.resume(tmp_path)


def test_resume_from_a_damaged_checkpoint(tmp_path: Path) -> None:
    (tmp_path / "session.json").write_text('{"version": 1, "mission"')
    with pytest.raises(MissionError, match="cannot read the checkpoint"):
        Session.resume(tmp_path)
    (tmp_path / "session.json").write_text('{"version": 99}')
    with pytest.raises(MissionError, match="checkpoint version 99"):
        Session.resume(tmp_path)


def test_a_mission_without_learn_block(kit) -> None:
    from ethogram.missions.loader import loads

    text = kit.MINI[: kit.MINI.index("learn:")]
    with pytest.raises(MissionError, match="has no 'learn' block"):
        Session(loads(text), 1)


# -- the output files --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("outputs") / "run"
    s = Session(
        ethogram.load("intercept", overrides=["world.obstacles.field.coverage=0"]),
        1,
        scenarios=60,
        out=out,
    )
    seen: dict[int, int | None] = {}

    def peek(row, _s) -> None:  # what the checkpoint holds after each scenario
        p = out / "session.json"
        seen[row.scenario] = json.loads(p.read_text())["done"] if p.exists() else None

    res = s.run(peek)
    return s, res, out, seen


def test_outputs_exist(outputs) -> None:
    _, _, out, _ = outputs
    for name in ("session.json", "metrics.csv", "q.json", "policy.yaml"):
        assert (out / name).is_file(), name
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert leftovers == [LOCK_NAME]  # no temporary files left behind; the folder's lock stays


def test_checkpoints_every_25_scenarios(outputs) -> None:
    _, _, out, seen = outputs
    assert seen[1] is None and seen[25] is None  # progress runs before the checkpoint
    assert seen[26] == 25 and seen[50] == 25 and seen[51] == 50 and seen[60] == 50
    assert json.loads((out / "session.json").read_text())["done"] == 60  # and at the end


def test_metrics_csv_columns_and_rows(outputs) -> None:
    s, res, out, _ = outputs
    rows = list(csv.reader(io.StringIO((out / "metrics.csv").read_text())))
    qcols = [f"Q[{st},{a}]" for st in res.states for a in res.actions]
    assert rows[0] == [*COLUMNS, *qcols]
    assert "Q[00,WAIT]" in rows[0] and "Q[11,TERMINATE]" in rows[0] and len(qcols) == 12
    assert len(rows) == 61
    for line, r in zip(rows[1:], res.rows, strict=True):
        assert int(line[0]) == r.scenario
        assert float(line[1]) == r.reward
        assert line[2] in ("0", "1") and bool(int(line[2])) == r.rewarded
        assert [int(v) for v in line[3:6]] == [r.ticks, r.decisions, r.policy_changes]
        assert (float(line[6]), float(line[7])) == (r.alpha, r.epsilon)
        assert line[8] == r.outcome and line[8] in ("ended", "completed", "timeout")
        assert [float(v) for v in line[9:]] == r.q  # exact: written with repr
    last = [float(v) for v in rows[-1][9:]]
    assert last == s.learner.q.flat()
    assert sum(int(line[2]) for line in rows[1:]) == res.rewarded


def test_q_json(outputs) -> None:
    _, res, out, _ = outputs
    q = json.loads((out / "q.json").read_text())
    assert q["triggers"] == ["NEAR", "CAN_INTERCEPT"]
    assert q["actions"] == ["WAIT", "INTERCEPT", "TERMINATE"]
    assert q["states"] == ["00", "01", "10", "11"]
    assert q["q"] == res.q_map() and q["policy"] == res.policy_map()
    assert q["converged_at"] == res.converged_at


def test_session_json(outputs) -> None:
    s, res, out, _ = outputs
    state = json.loads((out / "session.json").read_text())
    assert state["version"] == 1
    assert state["seed"] == 1 and state["scenarios"] == 60 and state["ticks"] == 300
    assert state["mission"]["name"] == "intercept"
    assert state["mission"]["overrides"] == ["world.obstacles.field.coverage=0"]
    assert "learn:" in state["mission"]["text"]
    assert state["learner"]["q"] == s.learner.q.rows
    assert state["visits"] == res.visits
    assert len(state["rows"]) == 60


@pytest.mark.parametrize("name", ["intercept", "roles"])  # one seat; several seats
def test_each_checkpoint_is_what_json_and_csv_write_of_it(tmp_path: Path, name: str) -> None:
    """A checkpoint makes only its new rows' texts (Session.checkpoint): every session.json
    and metrics.csv written is still exactly what json.dumps and a csv.writer write of what
    they hold, with every row so far, however many checkpoints came before."""
    out = tmp_path / "s"
    s = Session(ethogram.load(name), 3, scenarios=12, ticks=60, out=out, checkpoint_every=5)
    seen: dict[str, set[str]] = {"session.json": set(), "metrics.csv": set()}

    def peek(_row, _s) -> None:
        for f, texts in seen.items():
            if (out / f).exists():
                texts.add((out / f).read_text())

    s.run(peek)
    for f, texts in seen.items():
        texts.add((out / f).read_text())
    assert len(seen["session.json"]) == 3 and len(seen["metrics.csv"]) == 3  # 5, 10, 12 rows
    for text in seen["session.json"]:
        state = json.loads(text)
        assert json.dumps(state) == text
        seats = state.get("seats") or [state]
        assert {len(seat["rows"]) for seat in seats} == {state["done"]}
    for text in seen["metrics.csv"]:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(csv.reader(io.StringIO(text)))
        assert buf.getvalue() == text
    resumed = tmp_path / "r"
    Session(ethogram.load(name), 3, scenarios=7, ticks=60, out=resumed, checkpoint_every=5).run()
    Session.resume(resumed, scenarios=12, checkpoint_every=5).run()
    for f in ("session.json", "metrics.csv"):
        assert (resumed / f).read_text() == (out / f).read_text(), f


def test_atomic_write_keeps_the_old_file_when_the_write_fails(tmp_path: Path, monkeypatch) -> None:
    p = tmp_path / "f.json"
    atomic_write(p, "old")

    def boom(*_a) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write(p, "new")
    monkeypatch.undo()
    assert p.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["f.json"]


# -- crash safety ------------------------------------------------------------------------------
@pytest.mark.slow
def test_sigkill_then_resume_gives_the_uninterrupted_result(tmp_path: Path, kit) -> None:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    cmd = [sys.executable, "-m", "ethogram", "learn", "intercept", "--seed", "3"]
    cmd += ["--scenarios", "1500"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": cwd}
    victim = subprocess.Popen([*cmd, "--out", str(killed)], **quiet)
    reference = subprocess.Popen([*cmd, "--out", str(whole)], **quiet)
    try:
        deadline = time.monotonic() + HANG_S
        done = 0
        while done < 50:
            assert time.monotonic() < deadline, (
                f"no checkpoint with done >= 50 within {HANG_S:.0f} s"
            )
            assert victim.poll() is None, "the session ended before it could be killed"
            # atomic writes: whenever it exists, session.json is a whole document
            with contextlib.suppress(FileNotFoundError):
                done = json.loads((killed / "session.json").read_text())["done"]
            time.sleep(0.005)
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=HANG_S)
    finally:
        if victim.poll() is None:
            victim.kill()
    state = json.loads((killed / "session.json").read_text())
    assert 50 <= state["done"] < 1500 and state["done"] % 25 == 0
    assert not (killed / "q.json").exists()  # the final outputs come at the end only
    r = kit.ethogram("learn", "--resume", str(killed), "--json", cwd=cwd)
    assert r.returncode == 0, r.stderr
    assert reference.wait(timeout=HANG_S) == 0
    assert json.loads((killed / "q.json").read_text()) == json.loads((whole / "q.json").read_text())
    assert (killed / "q.json").read_text() == (whole / "q.json").read_text()
    assert (killed / "metrics.csv").read_text() == (whole / "metrics.csv").read_text()
    assert json.loads(r.stdout)["scenarios"] == 1500


@pytest.mark.parametrize("mission", ["intercept", "roles"])
def test_a_learner_whose_choice_cannot_be_transitions_exports_no_policy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, mission: str
) -> None:
    # a kind whose policy() is None (its choice is no function of the trigger bits): the
    # session runs, evaluates and writes every output but policy.yaml, and says so
    import dataclasses

    from ethogram.learner.learners import QLearning
    from ethogram.missions.coordinators import COORDINATORS
    from ethogram.report import learn_summary

    class NoExport(QLearning):
        def policy(self, agent: str) -> None:  # type: ignore[override]
            return None

    kind = COORDINATORS.get("QLearning")
    monkeypatch.setitem(
        COORDINATORS._entries, "QLearning", dataclasses.replace(kind, factory=NoExport)
    )
    res = ethogram.learn(mission, scenarios=3, evaluate=1, out=tmp_path / "o")
    assert sorted(p.name for p in (tmp_path / "o").iterdir() if p.suffix != ".lock") == [
        "metrics.csv",
        "q.json",
        "session.json",
    ]
    assert not res.exportable
    seat = res.seats[0]
    assert seat.seat_dict()["policy"] is None and seat.q  # its values are still shown
    lines = learn_summary(seat).splitlines()
    assert "policy: none as transitions (this kind of learner does not export one)" in lines
    assert lines[-1].endswith("(q.json, metrics.csv, session.json)")
