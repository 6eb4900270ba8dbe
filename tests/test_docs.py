"""The docs stay true: the generated reference is current, and the outputs the getting-started
guide shows are what the commands print."""

from __future__ import annotations

from pathlib import Path

import pytest

import ethogram
from ethogram.reference import update
from ethogram.report import run_summary

DOCS = Path(__file__).parent.parent / "docs"


def test_mission_reference_is_generated_from_the_current_models() -> None:
    text = (DOCS / "missions.md").read_text()
    assert update(text) == text, "run: python -m ethogram.reference docs/missions.md"


def test_reference_lists_every_library_entry() -> None:
    from ethogram.assemblages import ASSEMBLAGES, SCHEMAS
    from ethogram.triggers import TRIGGERS

    text = (DOCS / "missions.md").read_text()
    for reg in (TRIGGERS, SCHEMAS, ASSEMBLAGES):
        for name in reg.names():
            assert f"#### `{name}`" in text


def test_getting_started_shows_the_real_run_output() -> None:
    guide = (DOCS / "getting-started.md").read_text()
    m = ethogram.load(DOCS / "first.yaml")
    summary = run_summary(ethogram.run(m), m.model.world.dt)
    assert summary.replace("\n\n", "\n") in guide.replace("\n\n", "\n")
    m2 = ethogram.load(
        DOCS / "first.yaml", ["agents.rover.max_speed=2", "world.places.shed=[26,4]"]
    )
    summary = run_summary(ethogram.run(m2), m2.model.world.dt)
    assert summary.replace("\n\n", "\n") in guide.replace("\n\n", "\n")
    r = ethogram.run("intercept", seed=1)
    assert run_summary(r, 0.1).replace("\n\n", "\n") in guide.replace("\n\n", "\n")


@pytest.mark.slow
def test_the_api_page_runs_as_shown() -> None:
    """docs/api.md is a doctest: every output on it is what the code gives."""
    import doctest

    import pytest

    pytest.importorskip("gymnasium")  # its Gymnasium section
    page = Path(__file__).parent.parent / "docs" / "api.md"
    result = doctest.testfile(
        str(page),
        module_relative=False,
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
    )
    assert result.attempted > 20
    assert result.failed == 0, "docs/api.md: see the doctest report above"


def test_getting_started_shows_the_real_stub_run() -> None:
    guide = (DOCS / "getting-started.md").read_text()
    stubs = ["NEAR=0:false,100:true", "CAN_INTERCEPT=true"]
    r = ethogram.run("intercept", seed=1, stubs=stubs)
    assert run_summary(r, 0.1).replace("\n\n", "\n") in guide.replace("\n\n", "\n")


def test_getting_started_shows_the_shipped_broken_mission_as_validate_reports_it() -> None:
    import subprocess
    import sys

    from limits import HANG_S

    guide = (DOCS / "getting-started.md").read_text()
    r = subprocess.run(
        [sys.executable, "-m", "ethogram", "validate", "broken.yaml"],
        cwd=DOCS,  # reads the file, writes nothing
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert r.returncode == 2
    assert "$ ethogram validate broken.yaml\n" + r.stderr + "$ echo $?\n2\n" in guide


def test_the_limits_the_mission_reference_quotes_are_the_code_s() -> None:
    """docs/missions.md writes the file limits and the budgets out by hand: each sentence holds
    the code's value (the node limit was quoted as 200,000 while the code used 50,000)."""
    import inspect

    from ethogram.experiments import MAX_SESSIONS
    from ethogram.missions import guards, source
    from ethogram.missions.check import MAX_Q_VALUES
    from ethogram.sim import obstacles

    text = " ".join((DOCS / "missions.md").read_text().split())  # sentences on one line
    jam = inspect.signature(obstacles.fill_region).parameters["max_failures"].default
    quoted = [
        f"a file that expands past {source.MAX_NODES:,} nodes",
        f"nests deeper than {source.MAX_DEPTH} levels",
        f"larger than {source.MAX_BYTES >> 20} MiB",
        f"holds at most {obstacles.MAX_FIELD_DISCS:,} discs",
        f"gives up after {obstacles.MAX_FIELD_DRAWS:,} draws, or {jam:,} rejected draws",
        f"at most {obstacles.MAX_PLACEMENT_TRIES:,} draws each and "
        f"{obstacles.MAX_PLACEMENT_DRAWS:,} in all",
        f"nests at most {guards.MAX_DEPTH} levels",
        f"names at most {guards.MAX_NAMES:,} triggers",
        f"holds at most {MAX_Q_VALUES:,} values",
        f"holds at most {MAX_SESSIONS:,} sessions",
    ]
    assert [q for q in quoted if q not in text] == []


def test_the_crowd_example_prints_what_viewing_shows() -> None:
    """docs/examples/swarm.yaml runs as docs/viewing.md says: its tally and first agent."""
    m = ethogram.load(DOCS / "examples" / "swarm.yaml")
    assert len(m.model.agents) == 60
    lines = run_summary(ethogram.run(m, seed=1), m.model.world.dt).splitlines()
    page = (DOCS / "viewing.md").read_text()
    assert "\n".join(lines[:19]) in page
    assert [line for line in lines if line.startswith("... and")] == [
        "... and 54 more agents (every agent: ethogram run --json)",
        "... and 52 more events (every event: ethogram run --json)",
    ]
