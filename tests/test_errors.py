"""The error tree: every exception class ethogram defines derives from one root, through the
user-input branch (exit code 2) or the internal-fault branch (exit code 1), and the command line
maps each branch to its exit code with one handler."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import ethogram
from ethogram import cli
from ethogram.api import FolderTaken, ResumeConflict
from ethogram.errors import BadInput, EthogramError, InternalError, RecordingError, UserError
from ethogram.experiments import GridError
from ethogram.learner.files import FileError
from ethogram.learner.session import CheckpointError
from ethogram.missions.errors import (
    Diagnostic,
    MissionError,
    MissionNotFound,
    MissionSchemaError,
    MissionSyntaxError,
    Origin,
)
from ethogram.missions.guards import GuardSyntaxError
from ethogram.missions.runtime import NeedsLearner
from ethogram.plugins import PluginError
from ethogram.sim.obstacles import CoverageError, PlacementError
from ethogram.sim.port import BackendUnavailable
from ethogram.sim.registry import RegistryClash, UnknownEntry
from ethogram.sim.world import SimulationDiverged
from ethogram.streams import SinkFailed

PACKAGES = [
    "ethogram",
    "ethogram.sim",
    "ethogram.assemblages",
    "ethogram.triggers",
    "ethogram.missions",
    "ethogram.learner",
]
#: Modules that need an optional extra; where it is missing they cannot be imported.
OPTIONAL = {"ethogram.sim.irsim", "ethogram.gym", "ethogram.pettingzoo"}


def _modules() -> list[str]:
    names = []
    for pkg in PACKAGES:
        names.append(pkg)
        path = importlib.import_module(pkg).__path__
        # subpackages too (ethogram.recording, ethogram.missions.check)
        names += [m.name for m in pkgutil.walk_packages(path, pkg + ".")]
    return sorted(n for n in set(names) if not n.endswith(".__main__"))


def _exception_classes() -> dict[str, type[BaseException]]:
    """Every exception class defined in an ethogram module, by ``module.name``."""
    found: dict[str, type[BaseException]] = {}
    for name in _modules():
        try:
            module = importlib.import_module(name)
        except ImportError as e:  # an optional extra that is not installed
            if name in OPTIONAL and not (e.name or "").startswith("ethogram"):
                continue
            raise
        for value in vars(module).values():
            if (
                inspect.isclass(value)
                and issubclass(value, BaseException)
                and value.__module__.startswith("ethogram")
            ):
                found[f"{value.__module__}.{value.__qualname__}"] = value
    return found


def test_every_exception_class_of_the_package_is_in_the_tree() -> None:
    classes = _exception_classes()
    assert len(classes) >= 25  # the walk found the package (not an empty path)
    outside = sorted(n for n, c in classes.items() if not issubclass(c, EthogramError))
    assert outside == [], "derive these from ethogram.errors.UserError or InternalError"
    for name, c in classes.items():
        if c not in (EthogramError, UserError, InternalError):
            assert issubclass(c, UserError) != issubclass(c, InternalError), name


USER_ERRORS = [
    BadInput,
    RecordingError,
    PluginError,
    GridError,
    ResumeConflict,
    FolderTaken,
    cli.UsageError,
    MissionError,
    MissionNotFound,
    MissionSyntaxError,
    MissionSchemaError,
    CheckpointError,
    FileError,
    UnknownEntry,
    RegistryClash,
    GuardSyntaxError,
    CoverageError,
    PlacementError,
    NeedsLearner,
    BackendUnavailable,
]
INTERNAL_ERRORS = [SimulationDiverged, SinkFailed]


@pytest.mark.parametrize("cls", USER_ERRORS, ids=lambda c: c.__name__)
def test_user_errors_exit_2(cls: type[EthogramError]) -> None:
    assert issubclass(cls, UserError) and issubclass(cls, EthogramError)
    assert cls.exit_code == 2


@pytest.mark.parametrize("cls", INTERNAL_ERRORS, ids=lambda c: c.__name__)
def test_internal_errors_exit_1(cls: type[EthogramError]) -> None:
    assert issubclass(cls, InternalError) and not issubclass(cls, UserError)
    assert cls.exit_code == 1


def test_the_builtin_bases_users_catch_stay() -> None:
    """Code that catches the built-in kinds goes on catching them."""
    assert issubclass(UnknownEntry, KeyError)
    for cls in (RegistryClash, GuardSyntaxError, CoverageError, PlacementError, NeedsLearner):
        assert issubclass(cls, ValueError), cls
    assert issubclass(FileError, OSError)
    assert issubclass(BackendUnavailable, ImportError)
    assert issubclass(SimulationDiverged, ArithmeticError)
    assert issubclass(CheckpointError, MissionError)  # resume faults were MissionErrors
    e = FileError("/x/y", "cannot write it: disk full", 28)
    assert (e.errno, e.filename, str(e)) == (28, "/x/y", "/x/y: cannot write it: disk full")


def test_the_names_are_importable_from_the_top() -> None:
    assert ethogram.EthogramError is EthogramError
    assert ethogram.UserError is UserError
    assert ethogram.InternalError is InternalError
    assert ethogram.MissionError is MissionError
    assert ethogram.BadInput is BadInput


def _diagnostic(message: str) -> Diagnostic:
    return Diagnostic(Origin("m.yaml", 3, 5), ("world", "dt"), message)


# What each branch prints and exits with, raised from inside a command.
CASES = [
    (cli.UsageError("--fsa: no FSA 'x'"), 2, ["ethogram graph: error: --fsa: no FSA 'x'"]),
    (
        MissionSchemaError([_diagnostic("expected a number"), _diagnostic("and more")]),
        2,
        [
            "m.yaml:3:5: error: world.dt: and more",
            "m.yaml:3:5: error: world.dt: expected a number",
        ],
    ),
    (
        CheckpointError("out/session.json", "checkpoint version 7 is not 1"),
        2,
        ["out/session.json: error: checkpoint version 7 is not 1"],
    ),
    (
        FileError("out", "another command is writing it", 11),
        2,
        ["ethogram graph: error: out: another command is writing it"],
    ),
    (
        UnknownEntry("trigger", "Nera", ["Near", "Never"]),
        2,
        ["ethogram graph: error: unknown trigger 'Nera'; did you mean 'Near'?"],
    ),
    (GridError("one", "two"), 2, ["ethogram graph: error: one", "ethogram graph: error: two"]),
    (GuardSyntaxError("bad guard\nhere", ()), 2, ["ethogram graph: error: bad guard\\nhere"]),
    (
        SimulationDiverged("agent mine at tick 3: position nan"),
        1,
        ["ethogram graph: error: agent mine at tick 3: position nan"],
    ),
    (
        ZeroDivisionError("division by zero"),
        1,
        [
            "ethogram: internal error: ZeroDivisionError: division by zero (run again with "
            "--debug for the traceback)"
        ],
    ),
]


@pytest.mark.parametrize(("error", "code", "lines"), CASES, ids=lambda v: type(v).__name__)
def test_the_command_line_maps_each_branch_to_its_exit_code(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    error: BaseException,
    code: int,
    lines: list[str],
) -> None:
    def fails(args: object) -> int:
        raise error

    monkeypatch.setattr(cli, "cmd_graph", fails)  # the parser takes the function when built
    monkeypatch.chdir(tmp_path)
    assert cli.main(["graph", "intercept"]) == code
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == lines


def test_debug_shows_the_traceback_of_an_internal_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def fails(args: object) -> int:
        raise SimulationDiverged("agent mine at tick 3: position nan")

    monkeypatch.setattr(cli, "cmd_graph", fails)
    assert cli.main(["--debug", "graph", "intercept"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and err.rstrip().endswith("position nan")
