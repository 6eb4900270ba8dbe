"""Plugins: an installed package adds a motor schema, a trigger and an assemblage through the
``ethogram.plugins`` entry point; ``--plugin MODULE`` loads one explicitly; clashes and broken
plugins are errors naming them; a mission file alone never imports code."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from limits import HANG_S

HERE = Path(__file__).parent / "plugins"

ORBIT = """\
mission: orbit
ticks: 200
world: {size: [60, 60]}
agents:
  rover: {start: [30, 20], max_speed: 1.0, fsa: loop}
triggers:
  LATE: {use: AfterTicks, ticks: 120}
assemblages:
  ORBIT: {use: Circle, centre: [30, 30], radius: 10}
fsa:
  loop:
    start: RUN
    states:
      RUN: {run: ORBIT, go: [{if: LATE, to: HALT}]}
      HALT: {final: true}
"""


def _can_build_here() -> bool:
    """A setuptools that can build wheels by itself (69 and newer) is installed."""
    if importlib.util.find_spec("setuptools") is None:
        return False
    from importlib.metadata import version

    return int(version("setuptools").split(".")[0]) >= 69


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/plugins/ethogram_demo installed with pip into a folder of its own. pip builds in
    the folder it is given (build/, an .egg-info), so it builds a copy: nothing lands in the
    source tree."""
    target = tmp_path_factory.mktemp("site")
    src = tmp_path_factory.mktemp("src") / "ethogram_demo"
    shutil.copytree(
        HERE / "ethogram_demo", src, ignore=shutil.ignore_patterns("build", "*.egg-info")
    )
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target)]
    if _can_build_here():
        cmd.append("--no-build-isolation")  # build with the setuptools we have: no download
    r = subprocess.run([*cmd, str(src)], capture_output=True, text=True, timeout=HANG_S)
    assert r.returncode == 0, r.stderr
    assert (target / "ethogram_demo").is_dir()
    return target


def ethogram(
    site: Path | None, *args: str, cwd: Path, extra: str = ""
) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    paths = [str(p) for p in (site, extra) if p]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return subprocess.run(
        [sys.executable, "-m", "ethogram", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )


@pytest.fixture
def orbit(tmp_path: Path) -> Path:
    p = tmp_path / "orbit.yaml"
    p.write_text(ORBIT)
    return p


@pytest.mark.slow
def test_an_installed_plugin_is_used_by_a_mission(site: Path, orbit: Path) -> None:
    r = ethogram(site, "validate", str(orbit), cwd=orbit.parent)
    assert r.returncode == 0, r.stderr
    r = ethogram(site, "run", str(orbit), "--no-record", "--json", cwd=orbit.parent)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    rover = d["agents"]["rover"]
    assert rover["transitions"] == [{"tick": 120, "from": "RUN", "to": "HALT", "trigger": "LATE"}]
    # it circled: about 12 m at 1 m/s, ending near the 10 m circle around (30, 30)
    x, y = rover["position"]
    assert rover["distance"] == pytest.approx(12.0, abs=0.2)
    assert 8.0 < ((x - 30) ** 2 + (y - 30) ** 2) ** 0.5 < 11.0


@pytest.mark.slow
def test_plugin_entries_get_the_built_ins_checks_and_docs(site: Path, orbit: Path) -> None:
    r = ethogram(site, "validate", str(orbit), "--set", "triggers.LATE.tiks=3", cwd=orbit.parent)
    assert r.returncode == 2
    assert "triggers.LATE: unknown key 'tiks'; did you mean 'ticks'?" in r.stderr
    r = ethogram(
        site, "validate", str(orbit), "--set", "assemblages.ORBIT.radius=-1", cwd=orbit.parent
    )
    assert r.returncode == 2
    assert "assemblages.ORBIT.radius: expected a number > 0.0, found -1" in r.stderr
    r = ethogram(site, "reference", cwd=orbit.parent)
    assert r.returncode == 0
    assert (
        "### `AfterTicks`\n\n*From plugin 'demo' (ethogram_demo, from ethogram-demo 0.1.0).*"
        in (r.stdout)
    )
    assert "### `circle`" in r.stdout and "### `Circle`" in r.stdout
    # the coordinator kinds, a plugin's with its keys and source, and the world backends
    coordinators = r.stdout.split("## Coordinators\n", 1)[1].split("## World backends\n")[0]
    assert "### `FSA`" in coordinators and "### `QLearning`" in coordinators
    softmax = coordinators.split("### `Softmax`\n", 1)[1]
    assert softmax.startswith("\n*From plugin 'demo'")
    assert "| `temperature` | number (> 0, <= 10^12) |  | 1 | the softmax temperature" in softmax
    worlds = r.stdout.split("## World backends\n", 1)[1]
    assert "| `pymunk` |" in worlds and "| `irsim` |" in worlds
    r = ethogram(site, "schema", cwd=orbit.parent)
    assert "AfterTicksTrigger" in json.loads(r.stdout)["$defs"]


def test_without_the_plugin_the_names_are_unknown(orbit: Path) -> None:
    r = ethogram(None, "validate", str(orbit), cwd=orbit.parent)
    assert r.returncode == 2
    assert "triggers.LATE.use: unknown trigger 'AfterTicks'" in r.stderr
    assert "assemblages.ORBIT.use: unknown assemblage 'Circle'" in r.stderr


def test_a_mission_file_cannot_import_code(tmp_path: Path) -> None:
    # a dotted module path where a library name goes is just an unknown name: nothing is imported
    marker = tmp_path / "imported"
    (tmp_path / "evil.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    p = tmp_path / "m.yaml"
    p.write_text(ORBIT.replace("use: AfterTicks", "use: evil.Trigger"))
    r = ethogram(None, "validate", str(p), cwd=tmp_path, extra=str(tmp_path))
    assert r.returncode == 2
    assert "unknown trigger 'evil.Trigger'" in r.stderr
    assert not marker.exists()


@pytest.mark.slow
def test_an_explicit_plugin_module(site: Path, orbit: Path) -> None:
    text = ORBIT.replace("LATE: {use: AfterTicks, ticks: 120}", "LATE: {use: Always}")
    orbit.write_text(text)
    loose = str(HERE / "loose")
    r = ethogram(
        site,
        "--plugin",
        "ethogram_loose",
        "run",
        str(orbit),
        "--no-record",
        "--json",
        cwd=orbit.parent,
        extra=loose,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["ticks"] == 1
    # after the command works too
    r = ethogram(
        site, "validate", str(orbit), "--plugin", "ethogram_loose", cwd=orbit.parent, extra=loose
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_clash_with_a_built_in_names_both(site: Path, orbit: Path) -> None:
    r = ethogram(
        site,
        "--plugin",
        "ethogram_clash",
        "validate",
        str(orbit),
        cwd=orbit.parent,
        extra=str(HERE / "loose"),
    )
    assert r.returncode == 2
    assert r.stderr.strip() == (
        "ethogram validate: error: trigger 'Near' from --plugin ethogram_clash clashes with "
        "'Near' from ethogram"
    )


def test_a_missing_plugin_module(orbit: Path) -> None:
    r = ethogram(None, "--plugin", "no_such_plugin", "validate", str(orbit), cwd=orbit.parent)
    assert r.returncode == 2
    assert "--plugin no_such_plugin: cannot import 'no_such_plugin'" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_plugins_broken_assemblage_fails_as_the_plugin_loads(tmp_path: Path) -> None:
    """A built-in template makes its flat parameter model on first use; a plugin's makes it
    as it registers, so a template naming no known schema is the plugin's error at once."""
    (tmp_path / "broken_template.py").write_text(
        "from ethogram.assemblages import Member, assemblage_kind\n"
        "assemblage_kind('Hover', 'Hover in place.', [Member('no_such_schema', 'hover', 1.0)])\n"
    )
    r = ethogram(
        None,
        "--plugin",
        "broken_template",
        "validate",
        "intercept",
        cwd=tmp_path,
        extra=str(tmp_path),
    )
    assert r.returncode == 2, r.stderr
    assert "--plugin broken_template: failed to load" in r.stderr and "no_such_schema" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_mission_makes_the_models_of_the_templates_it_uses_only(tmp_path: Path) -> None:
    code = (
        "import ethogram\n"
        "from ethogram.assemblages import ASSEMBLAGES\n"
        "ethogram.load('intercept')\n"
        "print(sorted(n for n, k in ASSEMBLAGES.items() if k._made is not None))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[0] == "['FollowRoad', 'Intercept', 'Stop', 'Terminate']"


@pytest.mark.slow
def test_a_resumed_session_loads_the_plugins_it_was_started_with(tmp_path: Path) -> None:
    from ethogram.missions.loader import bundled_path

    text = bundled_path("intercept").read_text()
    mission = tmp_path / "intercept-plus.yaml"
    # a trigger only the plugin knows: the mission cannot be read without it
    mission.write_text(text.replace("triggers:\n", "triggers:\n  ALWAYS: {use: Always}\n", 1))
    loose = str(HERE / "loose")
    learn = ("--plugin", "ethogram_loose", "learn", str(mission), "--scenarios", "4", "--out", "o")
    r = ethogram(None, *learn, "--no-record", cwd=tmp_path, extra=loose)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "o" / "session.json").read_text())["plugins"] == [
        "ethogram_loose"
    ]
    r = ethogram(None, "learn", "--resume", "o", "--scenarios", "6", cwd=tmp_path, extra=loose)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "o" / "session.json").read_text())["done"] == 6


def _softmax_roles(tmp_path: Path) -> Path:
    from ethogram.missions.loader import bundled_path

    text = bundled_path("roles").read_text()
    p = tmp_path / "roles-softmax.yaml"
    p.write_text(
        text.replace(
            "      preset: general\n",
            "      use: Softmax\n      temperature: 2.0\n      preset: general\n",
            1,
        )
    )
    return p


@pytest.mark.slow
def test_an_installed_plugin_adds_a_coordinator(site: Path, tmp_path: Path) -> None:
    mission = _softmax_roles(tmp_path)
    r = ethogram(
        site, "validate", str(mission), "--set", "learn.learners.role.temprature=3", cwd=tmp_path
    )
    assert r.returncode == 2
    assert "learn.learners.role: unknown key 'temprature'; did you mean 'temperature'?" in r.stderr
    learn = ("learn", str(mission), "--no-record", "--evaluate", "2")
    r = ethogram(site, *learn, "--scenarios", "6", "--out", "a", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)["learners"]["role"]
    assert [a["agent"] for a in d["agents"]] == ["r1", "r2"]
    state = json.loads((tmp_path / "a" / "session.json").read_text())["learners"]["role"]
    assert [t["temperature"] for t in state] == [pytest.approx(2.0 * 0.99**6)] * 2
    # interrupted after 3 scenarios and resumed: the same tables as 6 scenarios at once
    r = ethogram(site, *learn, "--scenarios", "3", "--out", "b", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = ethogram(site, "learn", "--resume", "b", "--scenarios", "6", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    qa, qb = (json.loads((tmp_path / f / "q.json").read_text()) for f in ("a", "b"))
    assert qa["learners"] == qb["learners"]
    # without the plugin the kind is unknown, with the names it could be
    r = ethogram(None, "validate", str(mission), cwd=tmp_path)
    assert r.returncode == 2
    assert "unknown" in r.stderr and "'Softmax'" in r.stderr and "QLearning" in r.stderr


def _bandit_roles(tmp_path: Path) -> Path:
    """The bundled roles mission with its learner a ``Bandit`` (the demo plugin's kind that
    keeps no Q-table): one action per scenario, by UCB1 over mean returns."""
    from ethogram.missions.loader import bundled_path

    text = bundled_path("roles").read_text()
    start, end = text.index("    role:\n"), text.index("      policies:")
    end = text.index("\n", text.index("switch:", end)) + 1
    learner = (
        "    role:\n      use: Bandit\n      agents: [r1, r2]\n"
        "      triggers: [MATE_CARRYING, HOLDING]\n      actions: [forager, docker]\n"
        "      reward:\n"
        "        - {action: forager, if: HOLDING and AT_HOME, value: 10, scope: team}\n"
        "        - {action: forager, value: -0.02, decide: false}\n"
        "        - {if: LATE, value: -10, end: true}\n"
    )
    p = tmp_path / "roles-bandit.yaml"
    p.write_text(text[:start] + learner + text[end:])
    return p


@pytest.mark.slow
def test_a_coordinator_without_a_q_table_shows_what_it_learned_everywhere(
    site: Path, tmp_path: Path
) -> None:
    mission = _bandit_roles(tmp_path)
    learn = ("learn", str(mission), "--evaluate", "2", "--scenarios", "6")
    r = ethogram(site, *learn, "--out", "a", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "nan" not in r.stderr
    assert "best_mean" in r.stderr  # the progress line shows its schedule, not alpha/epsilon
    role = json.loads(r.stdout)["learners"]["role"]
    for agent in role["agents"]:
        assert agent["q"] is None
        learned = agent["learned"]
        assert set(learned) == {"choice", "mean_return", "runs"}
        assert sum(learned["runs"].values()) == 6
        assert set(agent["policy"].values()) == {learned["choice"]}
        assert "epsilon" not in " ".join(agent["warnings"])
    out = tmp_path / "a"
    q = json.loads((out / "q.json").read_text())["learners"]["role"]
    assert q["q"] is None
    assert {a: d["learned"]["choice"] for a, d in q["agents"].items()} == {
        a["agent"]: a["learned"]["choice"] for a in role["agents"]
    }
    head = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    assert head[8:] == ["best_mean", "outcome"]  # its schedule; no alpha, epsilon or Q columns
    assert (out / "policy.yaml").exists()
    r = ethogram(None, "plot", str(out), cwd=tmp_path)  # its schedule where Q values would be
    assert r.returncode == 0, r.stderr
    assert (out / "learning-role-r1.png").exists() and (out / "learning-role-r2.png").exists()
    r = ethogram(None, "validate", str(out / "policy.yaml"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr  # the exported mission runs without the plugin
    # the recording holds its schedule per agent and no Q plots
    rerun_chunk = pytest.importorskip("rerun.chunk")
    paths = {
        c.entity_path
        for c in rerun_chunk.RrdReader(str(out / "learning.rrd")).stream().collect().stream()
    }
    assert {"/learn/schedule/role/r1/best_mean", "/learn/schedule/role/r2/best_mean"} <= paths
    assert not [
        p for p in paths if p.startswith("/learn/q/") or p == "/learn/schedule/role/r1/alpha"
    ]
    # the summary: what it learned, in its own words; no Q-table
    r = ethogram(site, *learn, "--no-record", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "learned after 6 scenarios" in r.stdout and "Q-table" not in r.stdout
    assert "mean_return" in r.stdout and "choice" in r.stdout
    # resumed after 3 scenarios: the same as 6 at once
    r = ethogram(
        site,
        "learn",
        str(mission),
        "--evaluate",
        "2",
        "--scenarios",
        "3",
        "--out",
        "b",
        "--no-record",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    r = ethogram(site, "learn", "--resume", "b", "--scenarios", "6", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    qb = json.loads((tmp_path / "b" / "q.json").read_text())["learners"]["role"]
    assert qb["agents"] == q["agents"]
    # an experiment over it: each agent's policy in its row, no Q columns
    grid = ("--grid", "learn.learners.role.exploration=0.5,2", "--trials", "1")
    r = ethogram(
        site,
        "experiment",
        str(mission),
        *grid,
        "--scenarios",
        "3",
        "--executor",
        "serial",
        "--out",
        "x",
        "--no-record",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    head = (tmp_path / "x" / "results.csv").read_text().splitlines()[0].split(",")
    assert "policy[role/r1:00]" in head and "policy[role/r2:11]" in head
    assert not [c for c in head if c.startswith('"Q[') or c.startswith("Q[")]


def test_installed_plugins_are_looked_for_where_importlib_metadata_finds_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A command reads every distribution's metadata only when some entry_points.txt on the
    path names the group (ethogram.plugins: _declared); where it cannot tell, it reads them.
    pydantic's own group is looked for in the same pass."""
    from ethogram import plugins

    both = (plugins.GROUP, plugins.PYDANTIC_GROUP)
    site = tmp_path / "site"
    (site / "other-1.0.dist-info").mkdir(parents=True)
    (site / "other-1.0.dist-info" / "entry_points.txt").write_text("[console_scripts]\nx = y\n")
    (site / "plain.egg-info").write_text("Name: plain\n")  # an egg-info file: no entry points
    monkeypatch.setattr(sys, "path", [str(site), str(tmp_path / "missing")])
    assert plugins._declared(both) == set()
    demo = site / "ethogram_demo-0.1.dist-info"
    demo.mkdir()
    (demo / "entry_points.txt").write_text('[ethogram.plugins]\ndemo = "ethogram_demo"\n')
    assert plugins._declared(both) == {plugins.GROUP}
    demo.rename(site / "ETHOGRAM_DEMO-0.1.EGG-INFO")
    assert plugins._declared(both) == {plugins.GROUP}
    (site / "ETHOGRAM_DEMO-0.1.EGG-INFO" / "entry_points.txt").unlink()
    assert plugins._declared(both) == set()
    checker = site / "checker-2.0.dist-info"
    checker.mkdir()
    (checker / "entry_points.txt").write_text("[pydantic]\nchecker = checker.plugin:plugin\n")
    assert plugins._declared(both) == {plugins.PYDANTIC_GROUP}
    (checker / "entry_points.txt").unlink()
    (tmp_path / "packages.zip").write_bytes(b"")
    monkeypatch.setattr(sys, "path", [str(site), str(tmp_path / "packages.zip")])
    assert plugins._declared(both) == set(both)  # a zip on the path: importlib.metadata reads it

    class Finder:
        @staticmethod
        def find_distributions(*_a: object) -> list[object]:
            return []

    monkeypatch.setattr(sys, "path", [str(site)])
    monkeypatch.setattr(sys, "meta_path", [*sys.meta_path, Finder])
    assert plugins._declared(both) == set(both)  # another finder: ask importlib.metadata


def test_pydantic_is_spared_its_search_only_before_it_has_searched(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With no pydantic plugin declared, pydantic gets the empty set of plugins its own search
    would find; what it found already, or a search under way, is left as it is."""
    from pydantic.plugin import _loader

    from ethogram import plugins

    monkeypatch.setattr(_loader, "_plugins", None)
    plugins._no_pydantic_plugins()
    assert _loader._plugins == {} and list(_loader.get_plugins()) == []
    found = {"x": object()}
    monkeypatch.setattr(_loader, "_plugins", found)
    plugins._no_pydantic_plugins()
    assert _loader._plugins is found
    monkeypatch.setattr(_loader, "_plugins", None)
    monkeypatch.setattr(_loader, "_loading_plugins", True)
    plugins._no_pydantic_plugins()
    assert _loader._plugins is None
