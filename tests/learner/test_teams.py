"""Teams: a learner with several agents (the bundled ``roles`` mission), own tables or one
shared table, each agent's own exploration stream from the seed, reward scoped to the agent or
to the team, determinism and resume."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

import ethogram
from ethogram.learner import Session
from ethogram.missions.errors import MissionError
from ethogram.sim import rng

SHARE = "learn.learners.role.share=true"
AGENT_SCOPE = "learn.learners.role.reward.0.scope=agent"


def session(*overrides: str, seed: int = 1, scenarios: int = 6, **kw) -> Session:
    return Session(ethogram.load("roles", overrides), seed, scenarios=scenarios, evaluate=0, **kw)


def test_each_agent_has_its_own_table_drawn_from_the_seed() -> None:
    s = session()
    role = s.learners["role"]
    t1, t2 = role.tables_of("r1"), role.tables_of("r2")
    assert t1 is not t2 and not role.shared
    assert t1.q.rows != t2.q.rows  # (seed, "q-init", NAME, AGENT): each its own draw
    assert [seat.key for seat in s.seats] == ["role/r1", "role/r2"]
    again = session()
    assert again.learners["role"].tables_of("r2").q.rows == t2.q.rows


def test_a_shared_table_is_one_table_updated_by_every_agent() -> None:
    s = session(SHARE)
    role = s.learners["role"]
    assert role.tables_of("r1") is role.tables_of("r2") and role.shared
    table = role.tables_of("r1")
    alpha0 = table.alpha
    s.run_scenario(0)
    stats = [role.coordinators[a].stats for a in ("r1", "r2")]
    assert all(st.updates >= 1 for st in stats)  # both agents' decisions updated the table
    # its once-per-scenario schedules decayed once, not once per agent (preset: general)
    assert table.alpha == pytest.approx(alpha0 * table.alpha_decay)


def test_each_agent_explores_with_its_own_stream() -> None:
    s = session()
    role = s.learners["role"]
    a = role.explore(4, "r1").random()
    assert a == rng.stream(1, "explore", 4, "role", "r1").random()
    assert a != role.explore(4, "r2").random()
    s.run_scenario(4)
    used = {agent: role.coordinators[agent].rng for agent in ("r1", "r2")}
    assert used["r1"] is not used["r2"]


def _delivery(s: Session) -> tuple[float, float, str]:
    """One scenario in which r1 forages and r2 docks (both greedy on set tables): what each
    was paid, and the outcome."""
    role = s.learners["role"]
    for agent, best in (("r1", 0), ("r2", 1)):  # forager, docker in every state
        for row in role.tables_of(agent).q.rows:
            row[:] = [1.0 if i == best else 0.0 for i in range(len(row))]
    for L in s.learners.values():
        L.begin(None, learning=False)
    result = s.runtime.run(episode=0, ticks=s.ticks)
    role.finish(dict.fromkeys(role.agents, True))
    return (role.coordinators["r1"].stats.reward, role.coordinators["r2"].stats.reward, result)


def test_a_team_reward_pays_every_agent_an_agent_reward_only_the_earner() -> None:
    r1, r2, result = _delivery(session())
    assert result.outcome == "completed" and result.reason == "delivered 1 of 1 objects"
    ticks = result.ticks
    # r1 paid the forager's cost every tick and earned the delivery; r2 docked for free and
    # was paid the delivery as the team's
    assert r1 == pytest.approx(10 - 0.02 * ticks)
    assert r2 == pytest.approx(10.0)
    r1_agent, r2_agent, result_agent = _delivery(session(AGENT_SCOPE))
    assert result_agent.ticks == ticks
    assert r1_agent == pytest.approx(r1) and r2_agent == 0.0


def test_the_outputs_name_every_agent(tmp_path: Path) -> None:
    res = ethogram.learn("roles", seed=2, scenarios=4, evaluate=2, out=tmp_path)
    d = res.as_dict()["learners"]["role"]
    assert [a["agent"] for a in d["agents"]] == ["r1", "r2"]
    assert all(a["evaluation"]["scenarios"] == 2 for a in d["agents"])
    q = json.loads((tmp_path / "q.json").read_text())["learners"]["role"]
    assert q["shared"] is False and q["q"] is None  # own tables: one per agent
    assert list(q["agents"]) == ["r1", "r2"]
    assert all(set(q["agents"][a]["q"]) == {"00", "01", "10", "11"} for a in ("r1", "r2"))
    lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert lines[0].split(",")[:3] == ["scenario", "learner", "agent"]
    assert [ln.split(",")[:3] for ln in lines[1:3]] == [["1", "role", "r1"], ["1", "role", "r2"]]
    assert len(lines) == 1 + 4 * 2  # a row per scenario and agent


def test_a_shared_table_is_written_once(tmp_path: Path) -> None:
    ethogram.learn("roles", seed=2, scenarios=2, evaluate=0, out=tmp_path, overrides=[SHARE])
    q = json.loads((tmp_path / "q.json").read_text())["learners"]["role"]
    assert q["shared"] is True and set(q["q"]) == {"00", "01", "10", "11"}


def test_resume_of_a_team_continues_to_the_uninterrupted_result(tmp_path: Path) -> None:
    whole = session(scenarios=10)
    whole.run()
    part = session(scenarios=10, out=tmp_path, checkpoint_every=3)
    part.scenarios = 7
    part.run()
    again = Session.resume(tmp_path, 10)
    again.run()
    for agent in ("r1", "r2"):
        assert (
            again.learners["role"].tables_of(agent).q.rows
            == whole.learners["role"].tables_of(agent).q.rows
        )
    assert [[r.as_dict() for r in s.rows] for s in again.seats] == [
        [r.as_dict() for r in s.rows] for s in whole.seats
    ]


def test_a_shared_table_resumes_as_one_table(tmp_path: Path) -> None:
    part = session(SHARE, scenarios=8, out=tmp_path, checkpoint_every=2)
    part.scenarios = 4
    part.run()
    again = Session.resume(tmp_path, 8)
    role = again.learners["role"]
    assert role.tables_of("r1") is role.tables_of("r2")
    again.run()
    whole = session(SHARE, scenarios=8)
    whole.run()
    assert role.tables_of("r1").q.rows == whole.learners["role"].tables_of("r1").q.rows


def test_a_team_trigger_naming_a_teammate_is_refused() -> None:
    with pytest.raises(MissionError, match=r"learn\.learners\.role") as e:
        ethogram.load("roles", ["triggers.MATE_CARRYING={use: Detect, target: r2}"])
    assert "roles.yaml:" in str(e.value)


def test_the_evaluation_counts_the_team_pay_of_the_last_tick() -> None:
    # the delivery ends the scenario on the tick it is paid: the docker's share of it comes
    # after the world stopped, and the greedy evaluation counts it as learning does
    s = session()
    role = s.learners["role"]
    for agent, best in (("r1", 0), ("r2", 1)):
        for row in role.tables_of(agent).q.rows:
            row[:] = [1.0 if i == best else 0.0 for i in range(len(row))]
    s.evaluate(3)
    evs = {seat.agent: seat.evaluation for seat in s.seats}
    assert evs["r2"].returns == [10.0, 10.0, 10.0]
    assert all(o == "completed" for o in evs["r1"].outcomes)


def test_plot_draws_each_agent_of_a_team(tmp_path: Path) -> None:
    from ethogram.figures import plot_folder, read_metrics, seat_metrics

    ethogram.learn("roles", seed=2, scenarios=3, evaluate=0, out=tmp_path)
    seats = seat_metrics(read_metrics(tmp_path / "metrics.csv"))
    assert list(seats) == ["role/r1", "role/r2"]
    assert all(len(m["scenario"]) == 3 for m in seats.values())
    assert seats["role/r2"]["agent"] == ["r2"] * 3
    written = plot_folder(tmp_path)
    assert [p.name for p in written] == ["learning-role-r1.png", "learning-role-r2.png"]


def test_an_experiment_over_a_team(tmp_path: Path) -> None:
    from ethogram.experiments import Experiment

    grid = {"learn.learners.role.share": ["false", "true"]}
    res = ethogram.experiment(
        "roles", grid, trials=1, scenarios=3, seed=5, out=tmp_path, executor="serial"
    )
    header = next(csv.reader((tmp_path / "results.csv").read_text().splitlines()))
    assert "policy[role/r1:00]" in header and "policy[role/r2:11]" in header
    assert "Q[role/r2:10,docker]" in header
    assert len(res.rows) == 2 and all(set(r.policy) >= {"role/r1:00"} for r in res.rows)
    again = Experiment.resume(tmp_path)
    assert [r.policy for r in again.load_rows()] == [r.policy for r in res.rows]


LEARN_CHILD = """
import json, sys
import ethogram
res = ethogram.learn("roles", seed=int(sys.argv[1]), scenarios=12, evaluate=3)
print(json.dumps(res.as_dict()["learners"]))
"""


@pytest.mark.slow
def test_a_team_learns_the_same_in_two_processes() -> None:
    import subprocess
    import sys

    from limits import HANG_S

    outs = [
        subprocess.run(
            [sys.executable, "-c", LEARN_CHILD, "6"],
            capture_output=True,
            text=True,
            timeout=HANG_S,
            check=True,
            env={**__import__("os").environ, "PYTHONHASHSEED": str(h)},
        ).stdout
        for h in (1, 2)
    ]
    assert outs[0] == outs[1]
    here = ethogram.learn("roles", seed=6, scenarios=12, evaluate=3).as_dict()["learners"]
    assert json.loads(outs[0]) == json.loads(json.dumps(here))


@pytest.mark.slow
def test_a_team_experiment_is_the_same_under_every_executor(tmp_path: Path) -> None:
    tables = []
    grid = {"learn.learners.role.reward.0.scope": ["team", "agent"]}
    for executor in ("serial", "process"):
        out = tmp_path / executor
        ethogram.experiment(
            "roles", grid, trials=2, scenarios=8, seed=9, out=out, executor=executor, workers=2
        )
        table = list(csv.reader((out / "results.csv").read_text().splitlines()))
        wall = table[0].index("wall_s")
        tables.append([row[:wall] + row[wall + 1 :] for row in table])
    assert tables[0] == tables[1]


def test_a_team_recording_holds_every_agents_curves(tmp_path: Path) -> None:
    rerun_chunk = pytest.importorskip("rerun.chunk")
    path = tmp_path / "learn.rrd"
    res = ethogram.learn("roles", seed=2, scenarios=4, evaluate=0, record=path)
    store = list(rerun_chunk.RrdReader(str(path)).stream().collect().stream())
    rows: dict[str, int] = {}
    texts = []
    for c in store:
        if c.entity_path.startswith("/learn/") and not c.is_static:
            rows[c.entity_path] = rows.get(c.entity_path, 0) + c.to_record_batch().num_rows
        if c.entity_path == "/learn/q_table" and not c.is_static:
            texts += c.to_record_batch().column("TextDocument:text").to_pylist()
    for agent in ("r1", "r2"):
        for e in ("reward/reward", "reward/smoothed", "policy_changes/changes", "schedule/alpha"):
            assert rows.get(f"/learn/{e.split('/')[0]}/role/{agent}/{e.split('/')[1]}") == 4, e
        q = [e for e in rows if e.startswith(f"/learn/q/role/{agent}/")]
        assert len(q) == 4 * 2  # four states, two actions
    reward = next(
        c.to_record_batch().column("Scalars:scalars").to_pylist()
        for c in store
        if c.entity_path == "/learn/reward/role/r2/reward" and not c.is_static
    )
    assert [v[0] for v in reward] == [r.reward for r in res.seats[1].rows]
    last = texts[-1][0] if isinstance(texts[-1], list) else texts[-1]
    assert "Q-table of role/r1 after scenario 4" in last and "of role/r2" in last


@pytest.mark.parametrize(
    ("override", "messages"),
    [
        (
            "learn.learners.role.agents=[r1, r1]",
            ["learn.learners.role.agents[1]: the agent 'r1' is listed twice"],
        ),
        (
            "fsa.docker.states.DOCKED.run={learn: 3}",
            ["fsa.docker.states.DOCKED.run.learn: expected a string, found 3"],
        ),
        (
            "learn.learners.role.use=Sofmax",
            ["learn.learners.role.use: unknown kind of learner 'Sofmax' (known: QLearning)"],
        ),
    ],
)
def test_errors_in_the_team_keys(override: str, messages: list[str]) -> None:
    with pytest.raises(MissionError) as e:
        ethogram.load("roles", [override])
    text = str(e.value)
    assert "roles.yaml" in text or "--set" in text
    assert [str(d).split(": error: ", 1)[1] for d in e.value.diagnostics] == messages


@pytest.mark.parametrize(
    "overrides",
    [
        (SHARE,),  # one table for both agents
        (),  # a table each
        (SHARE, "learn.learners.role.preset=paper"),  # alpha per update, epsilon per scenario
    ],
)
def test_a_team_decays_its_schedules_once_per_scenario_not_once_per_agent(
    overrides: tuple[str, ...],
) -> None:
    s = session(*overrides, scenarios=5)
    role = s.learners["role"]
    tables = role.distinct()
    assert len(tables) == (1 if SHARE in overrides else 2)
    start = [(t.alpha, t.epsilon) for t in tables]
    updates = [t.updates for t in tables]
    per_update = tables[0].alpha_per_update
    for k in range(5):
        s.run_scenario(k)
    for t, (alpha0, eps0), u0 in zip(tables, start, updates, strict=True):
        assert not t.epsilon_per_update
        assert t.epsilon == pytest.approx(eps0 * t.epsilon_decay**5)  # 5 scenarios: 5 decays
        n = t.updates - u0 if per_update else 5  # per update: every agent's update counts
        assert t.alpha == pytest.approx(alpha0 * t.alpha_decay**n)
    if per_update:
        both = sum(role.coordinators[a].stats.updates for a in ("r1", "r2"))
        assert both > 0  # (the last scenario's: both agents update the one table)
    # the greedy evaluation decays nothing
    before = [(t.alpha, t.epsilon, t.updates) for t in tables]
    s.evaluate(2)
    assert [(t.alpha, t.epsilon, t.updates) for t in tables] == before


@pytest.mark.parametrize("overrides", [(SHARE,), ()])
def test_each_agent_of_a_team_explores_from_its_own_stream_of_the_seed(
    overrides: tuple[str, ...],
) -> None:
    s = session(*overrides, seed=3)
    role = s.learners["role"]
    role.begin(2)
    for agent in ("r1", "r2"):
        used = role.coordinators[agent].rng
        assert used.getstate() == rng.stream(3, "explore", 2, "role", agent).getstate()
    assert role.coordinators["r1"].rng is not role.coordinators["r2"].rng
