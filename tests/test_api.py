"""The Python API (ethogram.load, run, learn, resume, experiment) as a user calls it: the same
behaviours, refusals and messages as the command line, which calls it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ethogram
from ethogram.api import FolderTaken, ResumeConflict
from ethogram.errors import BadInput
from ethogram.learner.session import CheckpointError


@pytest.mark.parametrize(
    ("state", "message"),
    [
        ({"version": 1}, "the checkpoint is damaged (no 'done')"),
        ({"version": 1, "done": "x"}, "the checkpoint is damaged (ValueError: invalid literal"),
        ({"version": 1, "done": 3, "mission": 5}, "the checkpoint is damaged (TypeError:"),
        ([1, 2], "cannot read the checkpoint: not a JSON object"),
        ({"version": 9}, "checkpoint version 9 is not 1"),
    ],
)
def test_a_damaged_checkpoint_is_the_users_input(tmp_path: Path, state, message) -> None:
    (tmp_path / "session.json").write_text(json.dumps(state))
    with pytest.raises(CheckpointError) as e:
        ethogram.resume(tmp_path)
    assert e.value.exit_code == 2
    assert str(e.value).startswith(f"{tmp_path / 'session.json'}: error: {message}")


# -- learning: resume and output folders, as the command line has them ---------------------------
@pytest.fixture
def small_session(tmp_path: Path) -> Path:
    out = tmp_path / "s"
    ethogram.learn("intercept", seed=1, scenarios=3, evaluate=0, out=out)
    return out


@pytest.mark.parametrize(
    ("given", "named"),
    [
        ({"seed": 2}, "seed"),
        ({"seed": 0}, "seed"),  # a seed of 0 is a seed given
        ({"overrides": ["learn.gamma=0.5"]}, "overrides"),
        ({"stubs": ["NEAR=true"]}, "stubs"),
        ({"mission": "intercept"}, "mission"),
        ({"ticks": 100}, "ticks"),
        ({"out": "elsewhere"}, "out"),
        ({"learners": ["main"]}, "learners"),
        ({"seed": 2, "ticks": 100}, "seed, ticks"),
    ],
)
def test_learn_resume_refuses_the_options_the_checkpoint_fixes(
    small_session: Path, given: dict, named: str
) -> None:
    before = (small_session / "session.json").read_text()
    with pytest.raises(ResumeConflict) as e:
        ethogram.learn(resume=small_session, scenarios=5, **given)
    assert str(e.value) == (
        f"resume takes the mission and its options from the checkpoint; drop {named}"
    )
    assert e.value.exit_code == 2
    assert (small_session / "session.json").read_text() == before


def test_learn_resume_continues_to_the_uninterrupted_result(
    small_session: Path, tmp_path: Path
) -> None:
    res = ethogram.learn(resume=small_session, scenarios=6)
    whole = ethogram.learn("intercept", seed=1, scenarios=6, evaluate=0)
    assert res.q_map() == whole.q_map() and len(res.rows) == 6


def test_learn_refuses_an_out_that_holds_a_session(small_session: Path) -> None:
    before = (small_session / "q.json").read_text()
    with pytest.raises(FolderTaken) as e:
        ethogram.learn("intercept", scenarios=2, out=small_session)
    assert str(e.value) == (
        f"out={small_session} already holds a session: resume it with resume={small_session}, "
        "or choose another folder"
    )
    assert (small_session / "q.json").read_text() == before


def test_a_mission_without_learn_block_makes_no_folder(tmp_path: Path) -> None:
    made = []

    def folder(mission: ethogram.api.Mission, seed: int) -> Path:
        made.append(seed)
        return tmp_path / "o"

    with pytest.raises(BadInput, match="mission 'patrol' has no learn: block"):
        ethogram.learn("patrol", out=folder)
    assert made == [] and not (tmp_path / "o").exists()


def test_a_folder_maker_gets_the_mission_and_the_seed(tmp_path: Path) -> None:
    res = ethogram.learn(
        "intercept",
        seed=4,
        scenarios=2,
        evaluate=0,
        out=lambda m, seed: tmp_path / f"{m.name}-{seed}",
    )
    assert (tmp_path / "intercept-4" / "session.json").is_file()
    assert res.seed == 4


def test_an_interrupted_session_keeps_what_ran(tmp_path: Path) -> None:
    """Ctrl-C in a session: the API checkpoints the scenarios that ran (not only every 25th),
    and a resume ends where an uninterrupted session does."""

    def stop_after_3(row: object, session: object) -> None:
        if row.scenario == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ethogram.learn(
            "intercept", seed=2, scenarios=8, evaluate=0, out=tmp_path / "o", progress=stop_after_3
        )
    assert json.loads((tmp_path / "o" / "session.json").read_text())["done"] == 3
    res = ethogram.resume(tmp_path / "o")
    whole = ethogram.learn("intercept", seed=2, scenarios=8, evaluate=0)
    assert res.q_map() == whole.q_map()


def test_started_sees_the_session_before_its_first_scenario(small_session: Path) -> None:
    seen = []
    ethogram.resume(small_session, scenarios=4, started=lambda s: seen.append((s.ran, s.scenarios)))
    assert seen == [(3, 4)]


# -- experiments: resume with the stored settings only, as the command line --------------------
COVERAGE = "world.obstacles.field.coverage"


@pytest.fixture
def small_experiment(tmp_path: Path) -> Path:
    out = tmp_path / "e"
    ethogram.experiment(
        "intercept", {COVERAGE: [0]}, trials=1, scenarios=4, seed=3, executor="serial", out=out
    )
    return out


@pytest.mark.parametrize(
    ("given", "named"),
    [
        ({"seed": 4}, "seed"),
        ({"trials": 2}, "trials"),
        ({"grid": {COVERAGE: [0, 0.1]}}, "grid"),
        ({"grid": ["learn.gamma=0.5"]}, "grid"),
        ({"overrides": ["learn.gamma=0.5"]}, "overrides"),
        ({"scenarios": 5}, "scenarios"),
        ({"mission": "forage"}, "mission"),
        ({"seed": 4, "ticks": 50}, "seed, ticks"),
    ],
)
def test_experiment_resume_refuses_other_settings(
    small_experiment: Path, given: dict, named: str
) -> None:
    before = (small_experiment / "results.csv").read_text()
    with pytest.raises(ResumeConflict) as e:
        ethogram.experiment(out=small_experiment, resume=True, executor="serial", **given)
    assert str(e.value) == (
        f"resume: the experiment in {small_experiment} was started with other settings "
        f"({named}); give only out={small_experiment} resume=True to continue it as it was"
    )
    assert e.value.exit_code == 2
    assert (small_experiment / "results.csv").read_text() == before


def test_experiment_resume_accepts_the_settings_it_was_started_with(
    small_experiment: Path,
) -> None:
    before = (small_experiment / "results.csv").read_text()
    res = ethogram.experiment(
        "intercept",
        {COVERAGE: [0]},
        trials=1,
        seed=3,
        scenarios=4,
        out=small_experiment,
        resume=True,
        executor="serial",
    )
    assert len(res.rows) == 1
    assert (small_experiment / "results.csv").read_text() == before


def test_experiment_refuses_an_out_that_holds_one(small_experiment: Path) -> None:
    with pytest.raises(FolderTaken) as e:
        ethogram.experiment("intercept", {COVERAGE: [0]}, trials=1, out=small_experiment)
    assert str(e.value) == (
        f"out={small_experiment} already holds an experiment: continue it with resume=True, "
        "or choose another folder"
    )


def test_the_command_line_words_the_same_refusals_with_its_flags(tmp_path: Path) -> None:
    from ethogram.cli import _flag

    e = ResumeConflict("experiment", tmp_path, ["grid", "overrides"])
    assert e.describe(_flag) == (
        f"--resume: the experiment in {tmp_path} was started with other settings (--grid, "
        f"--set); give only --out {tmp_path} --resume to continue it as it was"
    )
    e = ResumeConflict("session", tmp_path, ["mission", "learners"])
    assert e.describe(_flag) == (
        "--resume takes the mission and its options from the checkpoint; drop FILE_OR_NAME, "
        "--learner"
    )
    assert FolderTaken("session", tmp_path).describe(_flag) == (
        f"--out {tmp_path} already holds a session: resume it with --resume {tmp_path}, or "
        "choose another folder"
    )


def test_a_bad_replay_selection_is_the_users_input(tmp_path: Path) -> None:
    with pytest.raises(BadInput) as e:
        ethogram.learn("intercept", scenarios=2, record=tmp_path / "l.rrd", record_scenarios="x")
    assert str(e.value) == (
        "record_scenarios: expected first, last, every:N, all or none, found 'x'"
    )
