"""The JSON Schema of mission files: shipped, current, and agreeing with the loader."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ethogram.missions.loader import bundled, bundled_path
from ethogram.missions.model import json_schema
from ethogram.missions.source import load_text

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).parent.parent
BAD = Path(__file__).parent / "bad_missions"
#: Bad missions whose problem a JSON Schema cannot express: a non-finite number (JSON Schema
#: numbers include them), guard syntax, policy state keys (checked against the triggers).
BEYOND_A_SCHEMA = {
    "25_nan_value",
    "26_inf_value",
    "45_guard_dangling_and",
    "89_learn_policy_bad_state",
}


@pytest.fixture(scope="module")
def validator():
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def data(path: Path):
    """A mission as the loader reads it (YAML 1.2: 'yes' stays a string)."""
    return load_text(path.read_text(), str(path)).data


def test_the_shipped_schema_is_the_generated_one() -> None:
    shipped = json.loads((ROOT / "missions" / "mission.schema.json").read_text())
    assert shipped == json_schema(), (
        "regenerate: ethogram schema --out missions/mission.schema.json"
    )


def test_bundled_missions_point_at_it_and_pass(validator) -> None:
    for name in bundled():
        path = bundled_path(name)
        assert path is not None
        first = path.read_text().splitlines()[0]
        assert first == "# yaml-language-server: $schema=mission.schema.json"
        assert (path.parent / "mission.schema.json").is_file()  # installed beside them
        errors = [e.message for e in validator.iter_errors(data(path))]
        assert errors == [], name
    assert not list(validator.iter_errors(data(ROOT / "docs" / "first.yaml")))


def test_broken_missions_fail_it(validator) -> None:
    """Every bad mission whose problems are all types, ranges, unknown or missing keys."""
    checked = 0
    for path in sorted(BAD.glob("*.yaml")):
        text = path.read_text()
        expect = re.findall(r"# expect: \d+:\d+: error: (.*)", text)
        kinds = r"unknown key|expected (a|an|one of|true|false)|missing|required"
        if not expect or not all(re.search(kinds, e) for e in expect):
            continue
        if path.stem in BEYOND_A_SCHEMA:
            continue
        try:
            doc = data(path)
        except Exception:  # not YAML we accept at all
            continue
        assert list(validator.iter_errors(doc)), f"{path.name} passes the schema"
        checked += 1
    assert checked >= 20


def test_the_schema_command(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "ethogram", "schema"], cwd=tmp_path, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == json_schema()
    r = subprocess.run(
        [sys.executable, "-m", "ethogram", "schema", "--out", "s.json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and json.loads((tmp_path / "s.json").read_text()) == json_schema()
