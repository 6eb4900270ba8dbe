"""End-to-end tests of the ``ethogram`` command, run as a user would: a subprocess, from a folder
that is not the source tree."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from limits import HANG_S

from ethogram.missions.loader import bundled

BAD = Path(__file__).parent / "bad_missions"


def ethogram(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ethogram", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )


def test_help_lists_the_commands(tmp_path: Path) -> None:
    r = ethogram("--help", cwd=tmp_path)
    assert r.returncode == 0
    for cmd in ("validate", "run", "graph"):
        assert cmd in r.stdout


def test_a_bare_ethogram_prints_the_help_as_a_usage_error(tmp_path: Path) -> None:
    r = ethogram(cwd=tmp_path)
    assert r.returncode == 2  # no command: a usage error, as for a missing argument
    assert r.stdout.startswith("usage: ethogram") and "COMMAND" in r.stdout and not r.stderr


def test_the_help_says_what_each_argument_takes(tmp_path: Path) -> None:
    def text(*args: str) -> str:  # the help, its lines joined
        return " ".join(ethogram(*args, cwd=tmp_path).stdout.split())

    names = ", ".join(bundled())
    assert f"a mission file (.yaml) or a bundled mission's name ({names})" in text("run", "--help")
    assert "--bind ADDR the address --serve listens on (default 127.0.0.1" in text("run", "--help")
    assert "default mermaid" in text("graph", "--help")
    assert "(run.rrd, learning.rrd, experiment.rrd)" in text("view", "--help")


def test_validate_bundled_missions_by_name(tmp_path: Path) -> None:
    r = ethogram("validate", "intercept", "patrol", "forage", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count(": ok, mission ") == 3
    assert "intercept.yaml: ok, mission 'intercept': 2 agents" in r.stdout


def test_validate_reports_errors_with_positions_and_exit_2(tmp_path: Path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text(
        "mission: m\nworld: {size: [10, 10]}\nagents:\n  a: {start: [1, 1], fsa: f, radus: 1}\n"
        "fsa:\n  f: {start: A, states: {A: {final: true}}}\n"
    )
    r = ethogram("validate", str(f), cwd=tmp_path)
    assert r.returncode == 2
    assert f"{f}:4:30: error: agents.a: unknown key 'radus'; did you mean 'radius'?" in r.stderr
    assert "Traceback" not in r.stderr


def test_unknown_mission_name_suggests_the_bundled_one(tmp_path: Path) -> None:
    r = ethogram("run", "interecpt", cwd=tmp_path)
    assert r.returncode == 2
    assert "did you mean 'intercept'?" in r.stderr


def test_run_intercept_seed_1_ends_with_the_tank_destroyed(tmp_path: Path) -> None:
    r = ethogram("run", "intercept", "--seed", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "intercept (seed 1): ended after" in r.stdout
    assert "WAIT -> INTERCEPT  [CAN_INTERCEPT]" in r.stdout
    assert "INTERCEPT -> TERMINATE  [NEAR]" in r.stdout
    assert "destroyed tank" in r.stdout


def test_run_json_has_the_documented_fields(tmp_path: Path) -> None:
    r = ethogram("run", "intercept", "--seed", "1", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"mission", "seed", "ticks", "outcome", "agents"} <= set(d)
    assert d["mission"] == "intercept" and d["seed"] == 1 and d["outcome"] == "ended"
    for a in d["agents"].values():
        assert {"final_state", "transitions", "distance", "position"} <= set(a)
        for t in a["transitions"]:
            assert set(t) == {"tick", "from", "to", "trigger"}
    assert d["agents"]["tank"]["alive"] is False
    mine = d["agents"]["mine"]
    assert [t["to"] for t in mine["transitions"]] == ["INTERCEPT", "TERMINATE"]


def test_ticks_flag_limits_the_run(tmp_path: Path) -> None:
    r = ethogram("run", "intercept", "--ticks", "40", "--json", cwd=tmp_path)
    d = json.loads(r.stdout)
    assert d["ticks"] == 40 and d["outcome"] == "timeout"


@pytest.mark.slow
def test_set_overrides_a_value_by_its_dotted_path(tmp_path: Path) -> None:
    base = json.loads(ethogram("run", "intercept", "--json", cwd=tmp_path).stdout)
    moved = json.loads(
        ethogram(
            "run", "intercept", "--json", "--set", "agents.mine.start=[60, 30]", cwd=tmp_path
        ).stdout
    )
    assert moved["agents"]["mine"]["position"] != base["agents"]["mine"]["position"]
    r = ethogram(
        "run", "intercept", "--set", "world.obstacles.field.coverage=0.3", "--json", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    ("flag", "message"),
    [
        (
            "world.obstacles.field.coverage=0.9",
            "--set world.obstacles.field.coverage=0.9: error: world.obstacles.field.coverage: "
            "expected a number <= 0.6, found 0.9",
        ),
        (
            "world.obstacles.field.covrage=0.1",
            "world.obstacles.field: unknown key 'covrage'; did you mean 'coverage'?",
        ),
        ("agents.mine.start.5=1", "index 5 is out of range"),
        ("nothing", "expected KEY=VALUE"),
    ],
)
def test_bad_overrides_exit_2_with_a_precise_message(
    tmp_path: Path, flag: str, message: str
) -> None:
    r = ethogram("run", "intercept", "--set", flag, cwd=tmp_path)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["run", "intercept", "--ticks", "0"],
        ["run", "intercept", "--seed", "x"],
        ["run", "intercept", "--nope"],
        ["graph", "intercept", "--format", "svg"],
        ["graph", "intercept", "--fsa", "hnut"],
        ["frobnicate"],
    ],
)
def test_bad_flags_exit_2(tmp_path: Path, args: list[str]) -> None:
    r = ethogram(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert "error" in r.stderr


def test_graph_fsa_suggests_a_close_name(tmp_path: Path) -> None:
    r = ethogram("graph", "intercept", "--fsa", "hnut", cwd=tmp_path)
    assert "did you mean 'hunt'?" in r.stderr


@pytest.mark.slow
def test_graph_mermaid_and_dot(tmp_path: Path) -> None:
    r = ethogram("graph", "intercept", cwd=tmp_path)
    assert r.returncode == 0
    assert r.stdout.startswith("stateDiagram-v2")
    assert "hunt_INTERCEPT --> hunt_TERMINATE : 1. NEAR" in r.stdout
    assert "hunt_TERMINATE --> [*]" in r.stdout
    r = ethogram("graph", "intercept", "--format", "dot", "--fsa", "drive", cwd=tmp_path)
    assert r.returncode == 0
    assert r.stdout.startswith('digraph "intercept"')
    assert "drive_STOPPED [shape=doublecircle" in r.stdout
    assert '[label="1. CAUGHT"]' in r.stdout


@pytest.mark.slow
def test_internal_fault_is_one_line_and_debug_shows_the_traceback(tmp_path: Path) -> None:
    # Provoke a fault that no input can cause: a child process whose Runtime.run raises.
    code = (
        "import sys, ethogram.missions.runtime as r\n"
        "def boom(*a, **k): raise RuntimeError('simulated fault')\n"
        "r.Runtime.run = boom\n"
        "from ethogram.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    # --debug before the command or after it
    for debug in ([], ["--debug", "run", "intercept"], ["run", "intercept", "--debug"]):
        args = [sys.executable, "-c", code, *(debug or ["run", "intercept", "--no-record"])]
        p = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S)
        assert p.returncode == 1
        if debug:
            assert "Traceback" in p.stderr and "simulated fault" in p.stderr
        else:
            lines = p.stderr.strip().splitlines()
            assert lines == [
                "ethogram: internal error: RuntimeError: simulated fault (run again with --debug "
                "for the traceback)"
            ]


def test_plugin_flags_before_and_after_the_command_all_load(tmp_path: Path) -> None:
    code = (
        "import sys, ethogram.plugins as pl\n"
        "pl.load_plugins = lambda mods=(), **k: print('load', list(mods)) or []\n"
        "from ethogram.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    args = ["--plugin", "a", "validate", "intercept", "--plugin", "b", "--plugin=c"]
    p = subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert p.returncode == 0, p.stderr
    assert "load ['a', 'b', 'c']" in p.stdout.splitlines()


@pytest.mark.parametrize(
    "args", [["run", "patrol", "--no-record"], ["learn", "intercept", "--scenarios", "3"]]
)
def test_a_run_that_diverges_stops_with_exit_1_naming_agent_tick_and_value(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
) -> None:
    """No mission reaches a diverging physics (the model bounds it), so a NaN is put into the
    first agent's body at the 5th step, as an unstable solver would: the run stops before
    anything uses it, with one line (exit 1) naming the agent, the tick and the value."""
    import pymunk

    from ethogram.cli import main
    from ethogram.sim.world import World

    # the world's physics step (World._advance: pymunk's Space.step, or chipmunk's own step
    # called straight)
    step, steps = World._advance, [0]

    def diverging(world: World) -> None:
        step(world)
        steps[0] += 1
        if steps[0] == 5:
            body = next(b for b in world.space.bodies if b.body_type == pymunk.Body.DYNAMIC)
            body.position = (float("nan"), body.position.y)

    monkeypatch.setattr(World, "_advance", diverging)
    monkeypatch.chdir(tmp_path)
    out = ["--no-record", "--out", str(tmp_path / "l")] if args[0] == "learn" else []
    assert main([*args, *out]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    last = err.strip().splitlines()[-1]
    first = "alpha" if args[1] == "patrol" else "tank"
    assert last.startswith(f"ethogram {args[0]}: error: agent '{first}' at tick 5: "), last
    assert "its position became (nan, " in last and "the physics diverged" in last, last


def test_a_file_name_holding_a_line_break_keeps_each_message_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The name is escaped like a --set value: every line still starts with file:line:col."""
    from ethogram.cli import main

    broken = tmp_path / "a\nb.yaml"
    broken.write_text((Path(__file__).parent.parent / "docs" / "broken.yaml").read_text())
    assert main(["validate", str(broken)]) == 2
    lines = capsys.readouterr().err.splitlines()
    name = str(broken).replace("\n", "\\n")
    assert len(lines) > 2 and all(line.startswith(name + ":") for line in lines), lines
    assert lines[0].startswith(f"{name}:20:38: error: ") and lines[-1] == f"{name}: 3 errors"
    assert main(["validate", str(tmp_path / "no\nsuch.yaml")]) == 2
    assert capsys.readouterr().err.splitlines()[0].startswith(f"{tmp_path}/no\\nsuch.yaml: error:")


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "intercept", "--no-record"],
        ["learn", "intercept", "--no-record", "--scenarios", "2", "--out", "o"],
    ],
)
def test_unrecorded_commands_leave_the_recording_stack_unloaded(tmp_path: Path, argv) -> None:
    """Without a recording, a command imports neither rerun nor numpy (the recording's writer
    needs them; a run does not): their import is most of a short command's start-up."""
    code = (  # at exit: the command's own process ends in main (ethogram.cli: _exit_now)
        "import atexit, sys\n"
        "from ethogram.cli import main\n"
        "stack = ('numpy', 'rerun', 'pyarrow', 'matplotlib')\n"
        "atexit.register(lambda: print(sorted(m for m in stack if m in sys.modules)))\n"
        f"sys.argv = ['ethogram', *{argv!r}]\n"
        "sys.exit(main())\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.parametrize(
    ("argv", "work"),
    [
        (["run", "intercept", "--no-record"], "ethogram.api.run"),
        (["learn", "intercept", "--no-record", "--out", "o"], "ethogram.api.learn"),
        (["learn", "--resume", "o"], "ethogram.api.learn"),
        (["experiment", "intercept", "--grid", "seed=1", "--out", "e"], "ethogram.api.experiment"),
    ],
)
def test_the_collector_runs_again_before_a_command_works(tmp_path: Path, argv, work) -> None:
    """A command's own process pauses the garbage collector while it starts (ethogram.cli:
    _StartUp) and runs it again, with what start-up made frozen, before the command's work: a
    long session never runs without it, whichever way it starts."""
    module, _, name = work.rpartition(".")
    code = (
        "import gc, importlib, sys\n"
        "from ethogram.cli import main\n"
        f"api = importlib.import_module({module!r})\n"
        "def work(*a, **k):\n"
        "    print(gc.isenabled(), gc.get_freeze_count() > 0)\n"
        "    raise SystemExit(0)\n"
        f"setattr(api, {name!r}, work)\n"
        f"sys.argv = ['ethogram', *{argv!r}]\n"
        "main()\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["True", "True"]


def test_a_recordings_writer_forked_during_start_up_runs_its_collector(tmp_path: Path) -> None:
    """The recording's writer process is forked while the command starts (streams.prestart),
    when the collector is paused; a child keeps its parent's collector state, and the writer
    runs as long as the command: it must have its collector on."""
    code = (
        "import gc, sys\n"
        "import ethogram.streams as streams\n"
        "write = streams._write\n"
        "def _write(*a):\n"
        "    with open('writer-gc.txt', 'w') as f:\n"
        "        f.write(str(gc.isenabled()))\n"
        "    return write(*a)\n"
        "streams._write = _write\n"
        "from ethogram.cli import main\n"
        "sys.argv = ['ethogram', 'run', 'intercept', '--ticks', '5', '--record', 'r.rrd']\n"
        "sys.exit(main())\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "writer-gc.txt").read_text() == "True"
    assert (tmp_path / "r.rrd").is_file()


@pytest.mark.parametrize(
    ("argv", "code"),
    [
        (["validate", "intercept"], 0),
        (["validate", "nosuch"], 2),
        (["run", "patrol", "--ticks", "3", "--no-record"], 0),
    ],
)
@pytest.mark.parametrize("other", [None, "profiler", "thread"])
def test_a_commands_own_process_ends_without_the_teardown(
    tmp_path: Path, argv: list[str], code: int, other: str | None
) -> None:
    """Its work done, a command's own process ends at once (ethogram.cli: _exit_now): its
    output complete, its exit code kept, the atexit functions run, but not the teardown that
    frees every object (an object's __del__ at exit shows it). Under a profiler or a tracer,
    which write their results after the program, or with another thread still running, the
    interpreter exits as usual."""
    script = (
        "import atexit, os, sys, types\n"
        "class Teardown:\n"
        "    def __del__(self, write=os.write):\n"
        "        write(1, b'teardown\\n')\n"
        "def later():  # a module made after start-up (gc.freeze keeps what it made)\n"
        "    print('atexit', flush=True)\n"
        "    probe = sys.modules['probe'] = types.ModuleType('probe')\n"
        "    probe.kept = Teardown()\n"
        "atexit.register(later)\n"
        f"if {other == 'profiler'}:\n"
        "    sys.setprofile(lambda *a: None)\n"
        f"if {other == 'thread'}:\n"
        "    import threading, time\n"
        "    threading.Thread(target=time.sleep, args=(0.5,)).start()\n"
        "from ethogram.cli import main\n"
        f"sys.argv = ['ethogram', *{argv!r}]\n"
        "sys.exit(main())\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", script],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert p.returncode == code, p.stderr
    out = p.stdout.splitlines()
    assert out[-1] == ("teardown" if other else "atexit")
    assert "atexit" in out
    if argv[0] == "validate":
        assert (
            out[0].endswith(
                ": ok, mission 'intercept': 2 agents, 4 triggers, 5 assemblages, 2 FSAs"
            )
            if code == 0
            else "nosuch: 1 error" in p.stderr
        )
    else:
        assert out[0].startswith("patrol (seed ") and "tick limit 3 reached" in out[0]


def test_main_given_argv_leaves_the_callers_collector_alone() -> None:
    import gc

    from ethogram.cli import main

    frozen = gc.get_freeze_count()
    assert main(["validate", "intercept"]) == 0
    assert gc.isenabled() and gc.get_freeze_count() == frozen
