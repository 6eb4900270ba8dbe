"""The Python API (ethogram.load, run, learn, resume, experiment) as a user calls it: the same
behaviours, refusals and messages as the command line, which calls it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ethogram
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
