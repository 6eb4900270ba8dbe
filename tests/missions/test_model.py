"""The mission model of one document (its unions hold only the library entries it names)
validates exactly as the whole library's model does: same instance, same messages."""

from __future__ import annotations

import functools
import json
import typing
from pathlib import Path
from typing import Any

import fuzzing
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ethogram.missions.check as check_module
from ethogram.missions import model as model_module
from ethogram.missions.errors import MissionError
from ethogram.missions.loader import bundled, bundled_path, loads
from ethogram.missions.source import load_text

BAD = sorted((Path(__file__).parents[1] / "bad_missions").glob("*.yaml"))


def _outcome(text: str, overrides: tuple[str, ...] = (), stubs: tuple[str, ...] = ()) -> Any:
    try:
        m = loads(text, "m.yaml", overrides, stubs)
    except MissionError as e:
        return ("error", str(e))
    dump = m.model.model_dump(mode="json", by_alias=True)
    return ("ok", json.dumps(dump, sort_keys=True, default=str), [str(w) for w in m.warnings])


def _both(
    monkeypatch: pytest.MonkeyPatch, text: str, overrides: tuple[str, ...] = (), stubs=()
) -> tuple[Any, Any]:
    """The outcome with the document's own model, then with the whole library's."""
    own = _outcome(text, overrides, stubs)
    whole = model_module.mission_model
    with monkeypatch.context() as mp:
        mp.setattr(check_module, "mission_model", lambda data=None: whole())
        return own, _outcome(text, overrides, stubs)


def _union_tags(model: type, field: str) -> set[str]:
    """The ``use`` tags of the union under ``dict[Name, union]`` field ``field``."""
    value = typing.get_args(model.model_fields[field].annotation)[1]
    union = typing.get_args(value)[0]
    return {m.__metadata__[0].tag for m in typing.get_args(union)}


def test_a_documents_model_holds_only_the_entries_it_names() -> None:
    data = load_text(bundled_path("intercept").read_text(), "intercept.yaml").data
    own = model_module.mission_model(data)
    assert _union_tags(own, "triggers") == {"Near", "CanIntercept", "AtGoal"}
    assert _union_tags(own, "assemblages") == {"Stop", "Intercept", "Terminate", "FollowRoad"}
    assert "Wait" in _union_tags(model_module.mission_model(), "triggers")


def test_an_unknown_or_missing_use_gets_the_whole_model() -> None:
    whole = model_module.mission_model()
    for decl in ({"use": "Nearr"}, {"distance": 2}, "Near", {"use": 3}):
        data = {"triggers": {"T": decl}}
        assert model_module.mission_model(data) is whole, decl
    assert model_module.mission_model({"triggers": ["Near"]}) is whole
    assert model_module.mission_model({"assemblages": {"A": {"schemas": "x"}}}) is whole


@pytest.mark.parametrize("name", bundled())
def test_bundled_missions_load_the_same(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    own, whole = _both(monkeypatch, bundled_path(name).read_text())
    assert own[0] == "ok"
    assert own == whole


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_missions_give_the_same_messages(monkeypatch: pytest.MonkeyPatch, path: Path) -> None:
    own, whole = _both(monkeypatch, path.read_text(errors="replace"))
    assert own == whole


@functools.cache
def _corpus() -> list[fuzzing.Seed]:
    return fuzzing.seeds()


@settings(
    max_examples=20,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(m=st.deferred(lambda: fuzzing.mutants(_corpus())))
def test_mutants_give_the_same_outcome(monkeypatch: pytest.MonkeyPatch, m: fuzzing.Mutant) -> None:
    own, whole = _both(monkeypatch, m.text, m.overrides, m.stubs)
    assert own == whole, f"{m.mutations}\n{m.text}"
