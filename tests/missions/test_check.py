"""Checking missions: types, names and graphs in one pass, suggestions, warnings, valid edge cases
(ethogram.missions.check and the loader on top of it)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from ethogram.cli import main
from ethogram.missions.check import check, describe
from ethogram.missions.errors import Diagnostic, MissionError, MissionSchemaError
from ethogram.missions.loader import bundled, bundled_path, load, loads
from ethogram.missions.source import load_file, load_text
from ethogram.sim.registry import did_you_mean

BUNDLED = ["forage", "guard", "harvest", "intercept", "patrol", "roles", "seek"]

#: A cut-down intercept mission: valid, and without warnings.
BASE = """\
mission: small_intercept
world:
  size: [100, 100]
  roads:
    main: {points: [[0, 70], [100, 70]], width: 4}
agents:
  tank:
    start: [5, 70]
    sensor: {range: 5}
    fsa: drive
  mine:
    max_speed: 2.0
    start: [50, 30]
    sensor: {range: 80}
    fsa: hunt
triggers:
  NEAR: {use: Near, target: tank, distance: 2.0}
  CAN_INTERCEPT: {use: CanIntercept, target: tank}
  CAUGHT: {use: Near, target: mine, distance: 2.0}
assemblages:
  WAIT: {use: Stop}
  INTERCEPT: {use: Intercept, target: tank}
  TERMINATE: {use: Terminate, detonate: 2.0, end_scenario: true}
  DRIVE: {use: FollowRoad, road: main}
fsa:
  hunt:
    start: WAIT
    states:
      WAIT:
        run: WAIT
        go: [{if: CAN_INTERCEPT, to: INTERCEPT}]
      INTERCEPT:
        run: INTERCEPT
        go:
          - {if: NEAR, to: TERMINATE}
          - {if: not CAN_INTERCEPT, to: WAIT}
      TERMINATE: {run: TERMINATE, final: true}
  drive:
    start: DRIVE
    states:
      DRIVE:
        run: DRIVE
        go: [{if: CAUGHT, to: STOPPED}]
      STOPPED: {run: WAIT, final: true}
"""


def edit(*pairs: tuple[str, str], base: str = BASE) -> str:
    text = base
    for old, new in pairs:
        assert text.count(old) == 1, f"{old!r} is not in the text exactly once"
        text = text.replace(old, new)
    return text


def run_check(text: str) -> tuple[object, list[Diagnostic]]:
    return check(load_text(text, "m.yaml"))


def lines(diags: list[Diagnostic], severity: str = "error") -> list[str]:
    """Diagnostics of one severity as printed, sorted as MissionError sorts them."""
    return [str(d) for d in MissionError(diags).diagnostics if d.severity == severity]


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


# -- bundled missions -----------------------------------------------------------------------------
def test_bundled_missions_are_listed() -> None:
    assert bundled() == BUNDLED


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_mission_validates_without_problems(name: str) -> None:
    path = bundled_path(name)
    assert path is not None and path.is_file()
    model, diags = check(load_file(path))
    assert model is not None
    assert [str(d) for d in diags] == []
    m = load(name)
    assert m.name == name
    assert m.warnings == ()


def test_validate_command_accepts_the_bundled_missions() -> None:
    rc, out, err = cli("validate", *BUNDLED)
    assert rc == 0, err
    assert err == ""
    assert [line.split(": ok, ")[0].rsplit("/", 1)[-1] for line in out.splitlines()] == [
        f"{n}.yaml" for n in BUNDLED
    ]


def test_base_mission_is_valid() -> None:
    model, diags = run_check(BASE)
    assert model is not None
    assert diags == []


# -- one pass -------------------------------------------------------------------------------------
SEVERAL = edit(
    ("  size: [100, 100]\n", "  size: [100, 100]\n  dt: 0\n"),
    ("    sensor: {range: 80}\n", "    sensor: {range: far, dropout: 2}\n"),
    ("    fsa: drive\n", "    fsa: drvie\n"),
    (
        "  CAN_INTERCEPT: {use: CanIntercept, target: tank}\n",
        "  CAN_INTERCEPT: {use: CanIntercept, target: tnak}\n",
    ),
    ("  WAIT: {use: Stop}\n", "  WAIT: {use: Stpo}\n"),
    (
        "        go: [{if: CAN_INTERCEPT, to: INTERCEPT}]\n",
        "        go: [{if: CAN_INTERCEPT or, to: INTERCEPT}]\n",
    ),
    ("          - {if: NEAR, to: TERMINATE}\n", "          - {if: NEER, to: TERMINTE}\n"),
    ("      STOPPED: {run: WAIT, final: true}\n", "      STOPPED: {run: WAIT}\n"),
)


def test_check_reports_every_problem_in_one_pass() -> None:
    model, diags = run_check(SEVERAL)
    assert model is None
    assert lines(diags) == [
        "m.yaml:4:7: error: world.dt: expected a number >= 0.001, found 0",
        "m.yaml:11:10: error: agents.tank.fsa: unknown FSA 'drvie'; did you mean 'drive'?",
        "m.yaml:15:21: error: agents.mine.sensor.range: expected a number, found 'far' (a string)",
        "m.yaml:15:35: error: agents.mine.sensor.dropout: expected a number <= 1.0, found 2",
        "m.yaml:19:46: error: triggers.CAN_INTERCEPT.target: unknown agent 'tnak'; "
        "did you mean 'tank'?",
        "m.yaml:22:15: error: assemblages.WAIT.use: unknown assemblage 'Stpo'; "
        "did you mean 'Stop'?",
        "m.yaml:32:35: error: fsa.hunt.states.WAIT.go[0].if: expected a trigger name in the guard "
        "'CAN_INTERCEPT or', found the end",
        "m.yaml:36:18: error: fsa.hunt.states.INTERCEPT.go[0].if: unknown trigger 'NEER'; "
        "did you mean 'NEAR'?",
        "m.yaml:36:28: error: fsa.hunt.states.INTERCEPT.go[0].to: unknown target state 'TERMINTE'; "
        "did you mean 'TERMINATE'?",
        "m.yaml:38:7: error: fsa.hunt.states.TERMINATE: the state is unreachable from the start "
        "state 'WAIT'",
        "m.yaml:45:7: error: fsa.drive.states.STOPPED: the state has no way out: give it "
        "transitions ('go') or mark it 'final: true'",
    ]


def test_loader_raises_one_error_with_everything_in_file_order() -> None:
    with pytest.raises(MissionSchemaError) as info:
        loads(SEVERAL, "m.yaml")
    errors = info.value.errors
    assert len(errors) == 11
    positions = [(d.origin.line, d.origin.col) for d in errors]
    assert positions == sorted(positions)
    assert (
        str(info.value).splitlines()[0]
        == "m.yaml:4:7: error: world.dt: expected a number >= 0.001, found 0"
    )


def test_validate_command_prints_every_problem_and_exits_2(tmp_path: Path) -> None:
    p = tmp_path / "several.yaml"
    p.write_text(SEVERAL, encoding="utf-8")
    rc, out, err = cli("validate", str(p))
    assert rc == 2
    assert out == ""
    printed = err.splitlines()
    assert printed[-1] == f"{p}: 11 errors"
    assert all(line.startswith(f"{p}:") for line in printed)
    assert "Traceback" not in err


def test_type_errors_do_not_hide_name_and_graph_errors() -> None:
    text = edit(
        ("    max_speed: 2.0\n", "    max_speed: fast\n"),
        ("    start: WAIT\n", "    start: WIAT\n"),
    )
    assert lines(run_check(text)[1]) == [
        "m.yaml:12:16: error: agents.mine.max_speed: expected a number, found 'fast' (a string)",
        "m.yaml:27:12: error: fsa.hunt.start: unknown start state 'WIAT'; did you mean 'WAIT'?",
    ]


def test_check_of_a_document_that_is_not_a_mapping() -> None:
    model, diags = run_check("just a string\n")
    assert model is None
    assert [(d.code, str(d)) for d in diags] == [
        (
            "type",
            "m.yaml:1:1: error: expected a mission (a mapping with mission, world, agents, fsa), "
            "found 'just a string' (a string)",
        )
    ]


# -- did you mean ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("triggers:\n", "trigers:\n", "unknown key 'trigers'; did you mean 'triggers'?"),
        (
            "    sensor: {range: 80}\n",
            "    sensr: {range: 80}\n",
            "unknown key 'sensr'; did you mean 'sensor'?",
        ),
        (
            "{use: CanIntercept,",
            "{use: CanIntercep,",
            "unknown trigger 'CanIntercep'; did you mean 'CanIntercept'?",
        ),
        (
            "{use: FollowRoad,",
            "{use: FolowRoad,",
            "unknown assemblage 'FolowRoad'; did you mean 'FollowRoad'?",
        ),
        ("road: main}\nfsa", "road: mainn}\nfsa", "unknown road 'mainn'; did you mean 'main'?"),
        ("    fsa: hunt\n", "    fsa: Hunt\n", "unknown FSA 'Hunt'; did you mean 'hunt'?"),
        (
            "{use: Near, target: mine,",
            "{use: Near, target: mien,",
            "unknown agent 'mien'; did you mean 'mine'?",
        ),
        ("to: STOPPED}", "to: STOPED}", "unknown target state 'STOPED'; did you mean 'STOPPED'?"),
        (
            "    start: DRIVE\n",
            "    start: DRIV\n",
            "unknown start state 'DRIV'; did you mean 'DRIVE'?",
        ),
        ("{if: CAUGHT,", "{if: CAUHGT,", "unknown trigger 'CAUHGT'; did you mean 'CAUGHT'?"),
        # known issue: suggest() folds case, so the FSA 'drive' hides the assemblage 'DRIVE'
        (
            "        run: DRIVE\n",
            "        run: DRIV\n",
            "unknown assemblage or FSA 'DRIV'; did you mean 'DRIVE'?",
        ),
        (
            "{use: CanIntercept, target: tank}",
            "{use: CanIntercept, target: tank, method: nearest}",
            "expected one of 'nearest_point' or 'collision_course', found 'nearest' (a string); "
            "did you mean 'nearest_point'?",
        ),
    ],
)
def test_did_you_mean(old: str, new: str, expected: str) -> None:
    _, diags = run_check(edit((old, new)))
    messages = [d.message for d in diags if d.severity == "error"]
    assert expected in messages, messages


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "{use: Near, target: tank,",
            "{use: Teleport, target: tank,",
            "unknown trigger 'Teleport'",
        ),
        ("    fsa: hunt\n", "    fsa: zzz\n", "unknown FSA 'zzz'"),
        ("{if: CAUGHT,", "{if: BANANA,", "unknown trigger 'BANANA'"),
    ],
)
def test_no_suggestion_when_nothing_is_close(old: str, new: str, expected: str) -> None:
    _, diags = run_check(edit((old, new)))
    assert expected in [d.message for d in diags]


def test_few_allowed_keys_are_listed_when_none_is_close() -> None:
    _, diags = run_check(edit(("{if: CAUGHT, to: STOPPED}", "{if: CAUGHT, to: STOPPED, xyz: 1}")))
    assert "unknown key 'xyz'; expected one of: if, to" in [d.message for d in diags]


def test_many_allowed_keys_point_at_the_reference() -> None:
    """A library entry with more keys than fit a line: the message says where they are."""
    _, diags = run_check(
        edit(
            (
                "INTERCEPT: {use: Intercept, target: tank}",
                "INTERCEPT: {use: Intercept, target: tank, xyz: 1}",
            )
        )
    )
    (msg,) = [d.message for d in diags if "xyz" in d.message]
    assert msg.startswith("unknown key 'xyz'; `ethogram reference` lists the ")
    assert msg.endswith(" keys of Intercept")


def test_did_you_mean_helper() -> None:
    assert did_you_mean("Nera", ["Near", "Never"]) == "; did you mean 'Near'?"
    assert did_you_mean("near", ["Near"]) == "; did you mean 'Near'?"
    assert did_you_mean("xyz", ["Near"]) == ""
    assert did_you_mean("x", []) == ""


# -- warnings -------------------------------------------------------------------------------------
UNUSED = edit(
    (
        "  CAUGHT: {use: Near, target: mine, distance: 2.0}\n",
        "  CAUGHT: {use: Near, target: mine, distance: 2.0}\n  SPARE_TRIGGER: {use: Immediate}\n",
    ),
    ("  WAIT: {use: Stop}\n", "  WAIT: {use: Stop}\n  SPARE: {use: Wander}\n"),
    (
        "      STOPPED: {run: WAIT, final: true}\n",
        "      STOPPED: {run: WAIT, final: true}\n"
        "  spare:\n    start: S\n    states: {S: {final: true}}\n",
    ),
)


def test_unused_entries_are_warnings_that_do_not_fail_validation() -> None:
    m = loads(UNUSED, "m.yaml")
    assert [(w.severity, w.code, str(w)) for w in m.warnings] == [
        (
            "warning",
            "unused",
            "m.yaml:20:3: warning: triggers.SPARE_TRIGGER: the trigger is never used",
        ),
        (
            "warning",
            "unused",
            "m.yaml:23:3: warning: assemblages.SPARE: the assemblage is never used",
        ),
        ("warning", "unused", "m.yaml:47:3: warning: fsa.spare: the FSA is never used"),
    ]
    assert sorted(m.model.fsa) == ["drive", "hunt", "spare"]


def test_validate_command_prints_warnings_and_exits_0(tmp_path: Path) -> None:
    p = tmp_path / "unused.yaml"
    p.write_text(UNUSED, encoding="utf-8")
    rc, out, err = cli("validate", str(p))
    assert rc == 0
    assert out.startswith(f"{p}: ok, ")
    assert [line.split(": warning: ")[1] for line in err.splitlines()] == [
        "triggers.SPARE_TRIGGER: the trigger is never used",
        "assemblages.SPARE: the assemblage is never used",
        "fsa.spare: the FSA is never used",
    ]


def test_a_place_outside_the_world_is_only_a_warning() -> None:
    m = loads(edit(("  roads:\n", "  places:\n    far: [500, 5]\n  roads:\n")), "m.yaml")
    assert [str(w) for w in m.warnings] == [
        "m.yaml:5:10: warning: world.places.far: the place (500, 5) is outside the world "
        "[0, 100] x [0, 100]"
    ]


def test_moving_more_than_half_the_radius_per_physics_step_is_a_warning() -> None:
    m = loads(edit(("  size: [100, 100]\n", "  size: [100, 100]\n  dt: 0.5\n")), "m.yaml")
    tail = "more than half its radius: thin obstacles may be crossed; raise world.substeps"
    assert [str(w) for w in m.warnings] == [
        f"m.yaml:8:3: warning: agents.tank.max_speed: moves 0.5 m per physics step, {tail}",
        f"m.yaml:13:16: warning: agents.mine.max_speed: moves 1 m per physics step, {tail}",
    ]
    text = edit(("  size: [100, 100]\n", "  size: [100, 100]\n  dt: 0.5\n  substeps: 4\n"))
    assert loads(text, "m.yaml").warnings == ()


def test_a_sub_fsa_counts_as_used() -> None:
    text = edit(
        (
            "      STOPPED: {run: WAIT, final: true}\n",
            "      STOPPED: {run: WAIT, final: true}\n  outer:\n    start: IN\n    states:\n"
            "      IN: {run: hunt, go: [{if: DONE, to: OUT}]}\n      OUT: {final: true}\n",
        ),
        ("    fsa: hunt\n", "    fsa: outer\n"),
    )
    m = loads(text, "m.yaml")
    assert m.warnings == ()


# -- valid edge cases -----------------------------------------------------------------------------
def test_yaml11_boolean_words_are_ordinary_names() -> None:
    """``on``, ``off``, ``yes``, ``no``, ``y``, ``n`` are strings in YAML 1.2: fine as names."""
    text = edit(
        ("  mine:\n", "  on:\n"),
        ("    max_speed: 2.0\n", "    class: n\n    max_speed: 2.0\n"),
        ("    fsa: hunt\n", "    fsa: off\n"),
        ("  hunt:\n    start: WAIT\n", "  off:\n    start: yes\n"),
        ("      WAIT:\n        run: WAIT\n", "      yes:\n        run: OFF\n"),
        ("          - {if: not CAN_INTERCEPT, to: WAIT}\n", "          - {if: not NO, to: yes}\n"),
        (
            "  CAN_INTERCEPT: {use: CanIntercept, target: tank}\n",
            "  NO: {use: CanIntercept, class: n}\n",
        ),
        ("go: [{if: CAN_INTERCEPT, to: INTERCEPT}]", "go: [{if: NO, to: INTERCEPT}]"),
        ("  WAIT: {use: Stop}\n", "  OFF: {use: GoTo, goal: y}\n  WAIT: {use: Stop}\n"),
        ("  roads:\n", "  places:\n    y: [50, 30]\n  roads:\n"),
        ("target: mine,", "target: on,"),
    )
    m = loads(text, "m.yaml")
    assert m.warnings == ()
    assert sorted(m.model.agents) == ["on", "tank"]
    assert m.model.agents["on"].class_ == "n"
    assert m.model.agents["on"].fsa == "off"
    assert m.model.fsa["off"].start == "yes"
    assert "NO" in m.model.triggers
    assert m.model.world.places["y"] == (50.0, 30.0)


def test_done_guard_in_a_state_running_a_sub_fsa() -> None:
    text = edit(
        (
            "      STOPPED: {run: WAIT, final: true}\n",
            "      STOPPED: {run: WAIT, final: true}\n  outer:\n    start: IN\n    states:\n"
            "      IN: {run: hunt, go: [{if: DONE or NEAR, to: OUT}]}\n      OUT: {final: true}\n",
        ),
        ("    fsa: hunt\n", "    fsa: outer\n"),
    )
    assert run_check(text)[1] == []


def test_guard_mappings_nest_with_strings() -> None:
    text = edit(
        (
            "          - {if: not CAN_INTERCEPT, to: WAIT}\n",
            "          - if: {or: [{not: CAN_INTERCEPT}, {and: [NEAR, 'not CAUGHT']}]}\n"
            "            to: WAIT\n",
        ),
    )
    assert run_check(text)[1] == []


def test_yaml12_numbers_reach_the_model() -> None:
    text = edit(
        ("mission: small_intercept\n", "mission: small_intercept\nseed: 0x10\nticks: 010\n")
    )
    m = loads(text)
    assert (m.model.seed, m.model.ticks) == (16, 10)


def test_integers_are_strict() -> None:
    text = edit(("mission: small_intercept\n", "mission: small_intercept\nticks: 1e3\n"))
    assert lines(run_check(text)[1]) == [
        "m.yaml:2:8: error: ticks: expected an integer, found 1000.0"
    ]


def test_booleans_are_not_numbers() -> None:
    text = edit(("    max_speed: 2.0\n", "    max_speed: true\n"))
    assert lines(run_check(text)[1]) == [
        "m.yaml:12:16: error: agents.mine.max_speed: expected a number, found true"
    ]


def test_only_true_and_false_are_accepted_as_booleans() -> None:
    """Known issue: boolean fields are not strict, so pydantic turns the strings 'yes', 'off',
    'true' and the number 1 into booleans although the file format has only true and false."""
    accepted = []
    for text in ["yes", "off", "1", "'true'"]:
        src = edit(("  size: [100, 100]\n", f"  size: [100, 100]\n  walls: {text}\n"))
        errors = lines(run_check(src)[1])
        if not (
            len(errors) == 1
            and errors[0].startswith(
                "m.yaml:4:10: error: world.walls: expected true or false, found "
            )
        ):
            accepted.append(text)
    assert accepted == [], f"walls: {accepted} accepted as booleans"


def test_a_trigger_may_target_an_object_by_name() -> None:
    """Known issue: objects are named '<group>.<i>' (world.objects.cans -> cans.0, cans.1...) and a
    target is 'the agent or object to look at', but the check accepts only agent names."""
    text = edit(
        ("  roads:\n", "  objects:\n    cans: {class: can, at: [[30, 30], [60, 30]]}\n  roads:\n"),
        ("{use: CanIntercept, target: tank}", "{use: CanIntercept, target: cans.1}"),
    )
    assert lines(run_check(text)[1]) == []


@pytest.mark.parametrize("name", ["2FAST", "DONE", "and", "or", "not", "class", "my-trigger"])
def test_bad_trigger_names(name: str) -> None:
    text = edit(
        (
            "  CAUGHT: {use: Near,",
            f"  '{name}': {{use: Near, target: mine, distance: 1}}\n  CAUGHT: {{use: Near,",
        )
    )
    errors = [d for d in run_check(text)[1] if d.severity == "error"]
    assert [(d.code, d.path, d.origin.line) for d in errors] == [
        ("bad-name", ("triggers", name), 19)
    ]


# -- describe -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "null"),
        (True, "true"),
        (False, "false"),
        ("far", "'far' (a string)"),
        ("x" * 50, "'" + "x" * 37 + "...' (a string)"),
        (3, "3"),
        (-0.5, "-0.5"),
        (float("nan"), "nan"),
        (float("inf"), "inf"),
        ([1, 2], "[1, 2] (a list of 2)"),
        ([1, 2, 3, 4, 5], "a list of 5"),
        ({"a": 1}, "a mapping"),
        ({}, "an empty mapping"),
    ],
)
def test_describe(value: object, text: str) -> None:
    assert describe(value) == text


def test_a_library_name_used_undeclared_says_how_to_declare_it() -> None:
    """``run: Stop`` or ``if: AtGoal`` names a library kind, not one of the mission's own
    assemblages or triggers: the message says to declare one with ``use:``."""
    text = edit(
        (
            "        run: WAIT\n        go: [{if: CAN_INTERCEPT",
            "        run: Stop\n        go: [{if: AtGoal",
        ),
    )
    _, diags = run_check(text)
    assert lines(diags) == [
        "m.yaml:30:14: error: fsa.hunt.states.WAIT.run: unknown assemblage or FSA 'Stop'; 'Stop' "
        "is a library assemblage: declare one under 'assemblages' with 'use: Stop' (for example "
        "assemblages: {STOP: {use: Stop}}) and use its name here",
        "m.yaml:31:19: error: fsa.hunt.states.WAIT.go[0].if: unknown trigger 'AtGoal'; 'AtGoal' is "
        "a library trigger: declare one under 'triggers' with 'use: AtGoal' (for example "
        "triggers: {ATGOAL: {use: AtGoal}}) and use its name here",
    ]


def test_a_near_miss_of_a_declared_name_still_suggests_it() -> None:
    _, diags = run_check(
        edit(
            ("        run: WAIT\n        go: [{if: CAN", "        run: Wait\n        go: [{if: CAN")
        )
    )
    assert lines(diags) == [
        "m.yaml:30:14: error: fsa.hunt.states.WAIT.run: unknown assemblage or FSA 'Wait'; "
        "did you mean 'WAIT'?"
    ]


LEARNERS = """\
learn:
  learners:
    solo:
      agents: [mine]
      share: true
      triggers: [NEAR, CAN_INTERCEPT]
      actions: [WAIT, INTERCEPT, TERMINATE]
      reward: [{action: TERMINATE, if: NEAR, value: 10}]
    also:
      agent: tank
      share: false
      triggers: [CAUGHT]
      actions: [DRIVE, WAIT]
      reward: [{action: WAIT, if: CAUGHT, value: 1}]
"""


def test_share_on_a_learner_of_one_agent_is_a_warning() -> None:
    """``share: true`` with one agent changes nothing: a warning at the key (a team was
    probably meant); ``share: false`` says nothing."""
    _, diags = run_check(BASE + LEARNERS)
    assert lines(diags) == []
    assert lines(diags, "warning") == [
        "m.yaml:49:14: warning: learn.learners.solo.share: share has no effect on a learner of "
        "one agent (it shares a table among the agents of a team: give agents a list of two or "
        "more)"
    ]
