"""The world port: the pymunk world conforms, worlds come from a registry by name, a plugin adds
one, and a bad or missing backend is a precise error."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from limits import HANG_S

import ethogram
from ethogram.missions.errors import MissionError
from ethogram.missions.runtime import Runtime
from ethogram.sim.port import WORLDS, BackendUnavailable, WorldPort, make_world, world_backend
from ethogram.sim.world import World

PORT_MEMBERS = [n for n in dir(WorldPort) if not n.startswith("_") or n in ("__init__",)] + list(
    WorldPort.__annotations__
)


def test_the_pymunk_world_provides_every_member_of_the_port() -> None:
    rt = Runtime(ethogram.load("intercept"))
    assert type(rt.world) is World
    missing = [n for n in PORT_MEMBERS if n != "__init__" and not hasattr(rt.world, n)]
    assert missing == []


def test_the_percept_asks_its_world_for_velocity_and_obstacles() -> None:
    rt = Runtime(ethogram.load("intercept"))
    world = rt.world
    world.begin_tick()
    world.command(0, 1.0, 0.0)
    world.step()
    world.begin_tick()
    p = world.percept(0)
    assert p.velocity == world.velocity(0) != (0.0, 0.0)
    p.x, p.y = 50.0, 50.0
    assert p.obstacles() == world.obstacles_near(50.0, 50.0) != []


def test_effects_are_an_explicit_table_of_the_library_effects() -> None:
    world = Runtime(ethogram.load("forage")).world
    assert sorted(world.effects) == ["detonate", "drop", "end_agent", "end_scenario", "pickup"]
    world.agents[0].percept.request("no_such_effect")
    with pytest.raises(KeyError):
        world.apply_effects()


class Traced(World):
    """A world of another body for the tests: pymunk's, counting its steps."""

    steps = 0

    def _advance(self) -> None:
        Traced.steps += 1
        super()._advance()


@pytest.fixture
def traced() -> Iterator[None]:
    world_backend("traced", Traced, "the pymunk world, counting steps")
    Traced.steps = 0
    try:
        yield
    finally:
        WORLDS.unregister("traced")


def test_a_registered_backend_runs_the_mission_and_gives_the_same_result(traced: None) -> None:
    base = Runtime(ethogram.load("intercept")).run().as_dict()
    rt = Runtime(ethogram.load("intercept", ["world.backend=traced"]))
    assert type(rt.world) is Traced
    assert rt.run().as_dict() == base
    assert Traced.steps == base["ticks"]


def test_the_default_backend_is_pymunk() -> None:
    m = ethogram.load("intercept")
    assert m.model.world.backend == "pymunk"
    assert isinstance(make_world("pymunk", Runtime(m).spec, 1), World)


def test_an_unknown_backend_is_an_error_at_the_key_listing_the_known_ones(tmp_path: Path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text(
        "mission: m\nworld:\n  size: [10, 10]\n  backend: pymnk\nagents:\n"
        "  a: {start: [1, 1], fsa: f}\nfsa:\n  f: {start: A, states: {A: {final: true}}}\n"
    )
    with pytest.raises(MissionError) as e:
        ethogram.load(f)
    known = ", ".join(WORLDS.names())
    assert str(e.value).splitlines() == [
        f"{f}:4:12: error: world.backend: expected a world backend (one of {known}), found "
        "'pymnk'; did you mean 'pymunk'?"
    ]


def test_a_backend_whose_module_is_missing_says_how_to_install_it() -> None:
    world_backend(
        "faraway",
        "ethogram_no_such_module:World",
        "a world that is not installed",
        requires="ethogram_no_such_module",
        install="pip install 'ethogram[faraway]'",
    )
    try:
        with pytest.raises(MissionError) as e:
            ethogram.load("intercept", ["world.backend=faraway"])
        assert (
            "world.backend: found 'faraway': the world backend 'faraway' needs the module "
            "'ethogram_no_such_module', which is not installed: pip install 'ethogram[faraway]'"
        ) in str(e.value)
        with pytest.raises(BackendUnavailable):
            WORLDS.get("faraway").load()
    finally:
        WORLDS.unregister("faraway")


def test_a_backend_of_another_release_than_it_is_written_for_says_which() -> None:
    """The installed release is read from the package's metadata (nothing is imported): a
    backend written for another release names both; the release it is written for passes."""
    from importlib import metadata

    have = metadata.version("pymunk")
    world_backend(
        "elsewhen",
        "ethogram.sim.world:World",
        "pymunk's world, for a pymunk that is not installed",
        requires="pymunk",
        install="pip install 'pymunk==0.1.*'",
        distribution="pymunk",
        version="0.1",
    )
    try:
        assert WORLDS.get("elsewhen").missing() == (
            f"the world backend 'elsewhen' is written for pymunk 0.1, found pymunk {have}: "
            "pip install 'pymunk==0.1.*'"
        )
        with pytest.raises(MissionError) as e:
            ethogram.load("intercept", ["world.backend=elsewhen"])
        assert f"is written for pymunk 0.1, found pymunk {have}" in str(e.value)
    finally:
        WORLDS.unregister("elsewhen")
    major_minor = ".".join(have.split(".")[:2])
    fits = world_backend(
        "elsewhen",
        "ethogram.sim.world:World",
        "pymunk's world",
        requires="pymunk",
        distribution="pymunk",
        version=major_minor,
    )
    try:
        assert fits.missing() is None
    finally:
        WORLDS.unregister("elsewhen")


HIDE_IRSIM = (
    "import sys; sys.modules['irsim'] = None; from ethogram.cli import main; "
    "sys.exit(main(sys.argv[1:]))"
)


@pytest.mark.slow
@pytest.mark.parametrize("command", ["run", "validate"])
def test_irsim_without_the_extra_is_one_line_exit_2(tmp_path: Path, command: str) -> None:
    # the module is hidden from this process (as where the extra was never installed)
    r = subprocess.run(
        [sys.executable, "-c", HIDE_IRSIM, command, "intercept", "--set", "world.backend=irsim"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert lines[0] == (
        "--set world.backend=irsim: error: world.backend: found 'irsim': the world backend "
        "'irsim' needs the module 'irsim', which is not installed: pip install 'ethogram[irsim]'"
    )
    assert lines[1:] == ([] if command == "run" else ["intercept: 1 error"])


@pytest.mark.slow
def test_a_broken_irsim_install_is_one_line_exit_2(tmp_path: Path) -> None:
    # an 'irsim' that is found but whose import fails (a dependency of it missing)
    (tmp_path / "shadow" / "irsim").mkdir(parents=True)
    (tmp_path / "shadow" / "irsim" / "__init__.py").write_text("import loguru_gone_missing\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "shadow")}
    r = subprocess.run(
        [sys.executable, "-m", "ethogram", "run", "intercept", "--set", "world.backend=irsim"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [
        "--set world.backend=irsim: error: world.backend: found 'irsim': the world backend "
        "'irsim' needs the module 'irsim', which is installed but cannot be imported "
        "(ModuleNotFoundError: No module named 'loguru_gone_missing'): "
        "pip install 'ethogram[irsim]'"
    ]


PLUGIN = '''\
from ethogram.sim.port import world_backend
from ethogram.sim.world import World


class Quiet(World):
    """pymunk's world under another name."""


world_backend("quiet", Quiet, "pymunk's world under another name")
'''


def test_a_plugin_adds_a_backend_the_cli_runs(tmp_path: Path) -> None:
    (tmp_path / "quietworld.py").write_text(PLUGIN)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    args = [sys.executable, "-m", "ethogram", "--plugin", "quietworld", "run", "intercept"]
    r = subprocess.run(
        [*args, "--no-record", "--set", "world.backend=quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert "ended after 256 ticks" in r.stdout
    r = subprocess.run(
        [*args, "--no-record", "--set", "world.backend=quite"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )
    assert r.returncode == 2
    assert "found 'quite'; did you mean 'quiet'?" in r.stderr


def test_a_detection_observed_with_its_time_stamp_gives_the_track_velocity() -> None:
    from ethogram.sim.percept import Sensed

    s = Sensed("tank", "tank", 1.0, True, track=1)
    s.observe(0.0, 0.0, 5.0, tick=0, t=0.0)
    assert s.velocity is None  # one detection: no velocity yet
    s.observe(1.0, 0.5, 4.0, tick=5, t=0.5)
    assert (s.x, s.y, s.distance, s.tick, s.detected) == (1.0, 0.5, 4.0, 5, True)
    assert s.velocity == (2.0, 1.0)
