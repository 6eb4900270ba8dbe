"""The broken-mission corpus: every file in tests/bad_missions/ holds one realistic mistake.

Each file starts with comment lines; every ``# expect: LINE:COL: error: PATH: MESSAGE`` line is a
diagnostic the validator must print (as ``<file>:LINE:COL: ...``). The errors printed must be
exactly the expected ones, in file order (warnings are not checked). The validator must exit with
code 2 and never print a traceback or an internal error.

A file whose expectation is the intended output rather than today's ends with a
``# Known validator issue`` comment describing what is printed now.
"""

from __future__ import annotations

import contextlib
import functools
import io
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ethogram.cli import main
from ethogram.missions.errors import MissionError
from ethogram.missions.loader import load

CORPUS = Path(__file__).resolve().parent.parent / "bad_missions"
FILES = sorted(CORPUS.glob("*.yaml"))
MIN_FILES = 25
EXPECT = "# expect: "
_NAME = re.compile(r"^\d\d_[a-z0-9_]+\.yaml$")
_DIAG = re.compile(r"^\d+:\d+: error: \S")


def expectations(path: Path) -> list[str]:
    """The ``# expect:`` lines of the file's leading comment block."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        if line.startswith(EXPECT):
            out.append(line[len(EXPECT) :].strip())
    return out


@functools.cache
def validate(path: Path) -> tuple[int | str | None, str, str]:
    """``ethogram validate PATH`` in-process: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(["validate", str(path)])
        except SystemExit as e:  # argparse; never expected here
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def error_lines(path: Path, stderr: str) -> list[str]:
    """The printed errors about ``path``, without the ``path:`` prefix."""
    prefix = f"{path}:"
    return [
        line[len(prefix) :]
        for line in stderr.splitlines()
        if line.startswith(prefix) and ": error: " in line
    ]


def test_corpus_is_big_enough() -> None:
    assert len(FILES) >= MIN_FILES, f"{CORPUS} has {len(FILES)} files, fewer than {MIN_FILES}"


def test_corpus_files_are_well_formed() -> None:
    numbers = []
    for path in FILES:
        assert _NAME.match(path.name), f"{path.name}: expected NN_short_name.yaml"
        numbers.append(path.name[:2])
        exp = expectations(path)
        assert exp, f"{path.name}: no '# expect:' line in the leading comments"
        for e in exp:
            assert _DIAG.match(e), f"{path.name}: '{e}' is not 'LINE:COL: error: ...'"
    assert len(numbers) == len(set(numbers)), "two corpus files share a number"


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_mission(path: Path) -> None:
    expected = expectations(path)
    rc, out, err = validate(path)
    assert "Traceback" not in err and "internal error" not in err, err
    assert rc == 2, f"exit code {rc}, expected 2\nstdout: {out}\nstderr: {err}"
    got = error_lines(path, err)
    missing = [e for e in expected if e not in got]
    extra = [g for g in got if g not in expected]
    report = (
        f"\nmissing: {missing}\nunexpected: {extra}\nstderr:\n{err}" if missing or extra else ""
    )
    assert not missing, f"expected diagnostics not printed{report}"
    assert not extra, f"errors printed that the file does not expect{report}"
    assert got == expected, f"errors not in file order\ngot:      {got}\nexpected: {expected}"
    n = len(expected)
    assert f"{path}: {n} error{'s' if n != 1 else ''}" in err.splitlines()


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_loader_raises_mission_error(path: Path) -> None:
    """A broken mission never becomes a Mission, and fails with MissionError only."""
    with pytest.raises(MissionError) as info:
        load(path)
    assert info.value.errors, "a MissionError without errors"


def _command() -> list[str]:
    script = Path(sys.executable).with_name("ethogram")
    if script.is_file():
        return [str(script)]
    found = shutil.which("ethogram")
    return [found] if found else [sys.executable, "-m", "ethogram"]


def test_validate_command_end_to_end() -> None:
    names = ["03_python_tag", "13_string_for_number", "79_several_errors"]
    paths = [CORPUS / f"{n}.yaml" for n in names]
    assert all(p.is_file() for p in paths)
    proc = subprocess.run(
        [*_command(), "validate", *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    for p in paths:
        for e in expectations(p):
            assert f"{p}:{e}" in lines, f"{p.name}: '{e}' not printed\n{proc.stderr}"
    assert f"{len(paths)} of {len(paths)} missions have errors" in lines
