"""The learn checks: what the ``learn:`` block says is consistent with the rest of the mission.

- The block holds one learner (``agent``, ``triggers``, ``actions``, ``reward``) or several by
  name (``learners``), not both, and nothing missing.
- Per learner (:func:`_check_learner`): its state triggers and actions are known and listed
  once, reward actions and policy actions are among its actions, reward guards check, the
  decision rule has what it needs (``on_change_or_timeout`` and ``action_timeout``), the
  Q-table is not larger than :data:`MAX_Q_VALUES`, ``q_init`` is ``[low, high]`` and policy
  states have one bit per trigger.
- Per named learner (:func:`_check_team`): ``agent`` or ``agents``, each known and once, and no
  state trigger that senses one of its own agents.
- States that hand their choice to a learner (``run: {learn: NAME}``,
  :func:`_check_learned_states`): the learner exists, every agent that runs the state is one of
  its agents, it does not choose among actions that run the state itself, each of its agents
  runs such a state, and no agent is driven whole by two learners.
"""

from __future__ import annotations

from typing import Any

from ethogram.missions.check.guards import check_guard
from ethogram.missions.check.names import Names, Used, check_refs, library_hint
from ethogram.missions.check.paths import model_at
from ethogram.missions.check.report import Path_, Report
from ethogram.missions.errors import describe
from ethogram.missions.model import PRESETS, mission_model
from ethogram.sim.registry import did_you_mean

__all__ = ["MAX_Q_VALUES", "check_learn"]

#: Most values a Q-table may hold (2^16 states of 16 triggers with 4 actions): a session keeps
#: a copy of the table per scenario for its metrics.
MAX_Q_VALUES = 1 << 18

#: The keys of a learn block that holds one learner, with what each holds.
_SINGLE = {
    "agent": "the name of the agent that learns",
    "triggers": "a list of 1 to 16 trigger names (the state, first is the highest bit)",
    "actions": "a list of at least 2 actions (assemblages or FSAs)",
    "reward": "a list of reward terms",
}


def check_learn(report: Report, nm: Names, used: Used) -> None:
    """The learn block: its one learner, or its learners by name (and who they choose for)."""
    src = report.src
    learn = src.data.get("learn")
    if not isinstance(learn, dict):
        return
    # a key written with no value (``triggers:``, ``--set learn.triggers=``) is not a learner's
    single = [k for k in _SINGLE if learn.get(k) is not None]
    learners = learn.get("learners")
    if learners is not None and single:
        report.at_key(
            ("learn", single[0]),
            "learn holds either one learner (agent, triggers, actions, reward) or several "
            "by name (learners), not both: move these keys into an entry of learners",
            code="learn",
        )
    elif learners is None:
        for k in _SINGLE:
            if k in learn and learn[k] is None:
                report.at(("learn", k), f"expected {_SINGLE[k]}, found null")
        missing = [k for k in _SINGLE if k not in learn]
        if missing:
            report.at_key(
                ("learn",),
                f"learn needs {', '.join(missing)} (one learner), or learners (several by name)",
                code="missing",
            )
        _check_learner(report, nm, used, learn, ("learn",))
    if isinstance(learners, dict):
        for name, entry in learners.items():
            if isinstance(entry, dict):
                base = ("learn", "learners", name)
                model = model_at(base, src.data, mission_model(src.data))
                check_refs(report, model, entry, base, nm)
                _check_team(report, nm, entry, base)
                _check_share(report, entry, base)
                _check_learner(report, nm, used, entry, base)
    _check_learned_states(report, nm)


def _check_team(report: Report, nm: Names, entry: dict[str, Any], base: Path_) -> None:
    """A learner's agent or agents: one of the two, each known, none twice, and no state
    trigger of the learner that targets one of them (it would sense itself)."""
    agent, agents = entry.get("agent"), entry.get("agents")
    if (agent is None) == (agents is None):
        report.at_key(
            base,
            "a learner needs agent (one agent) or agents (a team), not "
            + ("both" if agent is not None else "neither"),
            code="learn",
        )
    team = [agent] if isinstance(agent, str) else []
    if isinstance(agents, list):
        for i, a in enumerate(agents):
            if not isinstance(a, str):
                continue
            p = (*base, "agents", i)
            if a in team:
                report.at(p, f"the agent '{a}' is listed twice", code="duplicate")
            elif a not in nm.agents and "agent" not in nm.bad:
                report.unknown(p, "agent", a, nm.agents)
            team.append(a)
    data = report.src.data
    decls = data.get("triggers") if isinstance(data.get("triggers"), dict) else {}
    trig = entry.get("triggers") if isinstance(entry.get("triggers"), list) else []
    for i, t in enumerate(trig):
        d = decls.get(t) if isinstance(t, str) else None
        target = d.get("target") if isinstance(d, dict) else None
        if isinstance(target, str) and target in team:
            report.at(
                (*base, "triggers", i),
                f"the trigger '{t}' senses agent '{target}', which is one of this learner's "
                f"agents: for '{target}' it would sense itself (give the trigger a class, "
                "or a learner of its own)",
                code="learn",
            )


def _check_share(report: Report, entry: dict[str, Any], base: Path_) -> None:
    """A warning for ``share: true`` on a learner of one agent: there is no other agent to
    share its table with, so the key changes nothing (a team was probably meant)."""
    if entry.get("share") is not True:
        return
    agents = entry.get("agents")
    one = "agent" in entry and agents is None
    if isinstance(agents, list) and len({a for a in agents if isinstance(a, str)}) == 1:
        one = True
    if one:
        report.at(
            (*base, "share"),
            "share has no effect on a learner of one agent (it shares a table among the "
            "agents of a team: give agents a list of two or more)",
            severity="warning",
            code="learn",
        )


def _check_learned_states(report: Report, nm: Names) -> None:
    """States that hand their choice to a learner: the learner exists, every agent that runs
    the state is one of its agents, and every agent of a learner that states name runs one."""
    data = report.src.data
    fsas = data.get("fsa") if isinstance(data.get("fsa"), dict) else {}
    learn = data.get("learn") if isinstance(data.get("learn"), dict) else {}
    entries = learn.get("learners")
    if isinstance(entries, dict):
        teams = {}
        for name, e in entries.items():
            if isinstance(e, dict):
                a = e.get("agents") if e.get("agents") is not None else [e.get("agent")]
                teams[name] = (
                    list(dict.fromkeys(x for x in a if isinstance(x, str)))  # once each
                    if isinstance(a, list)
                    else []
                )
    elif isinstance(learn.get("agent"), str):
        teams = {learn["agent"]: [learn["agent"]]}
    else:
        teams = {}

    def actions_of(name: str) -> list[str]:
        e = entries.get(name) if isinstance(entries, dict) else learn
        acts = e.get("actions") if isinstance(e, dict) else None
        return [a for a in acts if isinstance(a, str)] if isinstance(acts, list) else []

    # Which FSAs each agent can run: its own and what runs under it (the learned states'
    # actions included); an agent a learner drives whole runs that learner's actions.
    referenced: dict[str, list[Path_]] = {}

    def states_of(f: Any) -> dict[str, Any]:
        states = f.get("states") if isinstance(f, dict) else None
        return states if isinstance(states, dict) else {}

    for fname, f in fsas.items():
        for sname, st in states_of(f).items():
            run = st.get("run") if isinstance(st, dict) else None
            if isinstance(run, dict) and isinstance(run.get("learn"), str):
                referenced.setdefault(run["learn"], []).append(
                    ("fsa", fname, "states", sname, "run", "learn")
                )

    def reach(roots: list[str]) -> tuple[set[str], set[str]]:
        seen_f: set[str] = set()
        seen_l: set[str] = set()
        todo = list(roots)
        while todo:
            x = todo.pop()
            if x in fsas and x not in seen_f:
                seen_f.add(x)
                for st in states_of(fsas[x]).values():
                    run = st.get("run") if isinstance(st, dict) else None
                    if isinstance(run, str):
                        todo.append(run)
                    elif (
                        isinstance(run, dict)
                        and isinstance(run.get("learn"), str)
                        and run["learn"] not in seen_l
                    ):
                        seen_l.add(run["learn"])
                        todo += actions_of(run["learn"])
        return seen_f, seen_l

    agents = data.get("agents") if isinstance(data.get("agents"), dict) else {}
    whole = {a: n for n, team in teams.items() if n not in referenced for a in team}
    runs: dict[str, set[str]] = {}
    uses: dict[str, set[str]] = {}
    for a, decl in agents.items():
        root = (
            actions_of(whole[a])
            if a in whole
            else [decl.get("fsa")]
            if isinstance(decl, dict)
            else []
        )
        runs[a], uses[a] = reach([r for r in root if isinstance(r, str)])
    for name, paths in referenced.items():
        for p in paths:
            if name not in teams:
                if "fsa" not in nm.bad:
                    report.unknown(p, "learner", name, list(teams))
                continue
            fname = p[1]
            strangers = [a for a in agents if fname in runs.get(a, ()) and a not in teams[name]]
            if strangers:
                report.at(
                    p,
                    f"agent {', '.join(strangers)} runs this state, but learner '{name}' "
                    f"learns for {', '.join(teams[name]) or 'no agent'}: a state hands its "
                    "choice only to a learner of every agent that runs it",
                    code="learn",
                )
            if name in actions_of(name) or fname in reach(actions_of(name))[0]:
                report.at(
                    p,
                    f"learner '{name}' chooses among actions that run this state itself",
                    code="graph",
                )
        for a in teams.get(name, []):
            if a in agents and name not in uses.get(a, set()):
                base = ("learn", "learners", name) if isinstance(entries, dict) else ("learn",)
                report.at_key(
                    base,
                    f"learner '{name}' chooses in states of FSA "
                    f"{', '.join(sorted({q[1] for q in paths}))}, "
                    f"but its agent '{a}' never runs one: a learner that states name chooses "
                    "only there",
                    code="learn",
                )
    drivers: dict[str, list[str]] = {}
    for n, team in teams.items():
        if n not in referenced:
            for a in team:
                drivers.setdefault(a, []).append(n)
    for a, ns in drivers.items():
        if len(ns) > 1:
            report.at_key(
                ("learn", "learners", ns[1]),
                f"agent '{a}' is driven whole by learners {', '.join(ns)}: one at most "
                "(or hand each a state with run: {learn: NAME})",
                code="learn",
            )


def _check_learner(
    report: Report, nm: Names, used: Used, learn: dict[str, Any], base: Path_
) -> None:
    """One learner's names: state triggers, actions, reward guards, policies."""
    trig = learn.get("triggers")
    if isinstance(trig, list):
        seen: set[str] = set()
        for i, t in enumerate(trig):
            if not isinstance(t, str):
                continue
            p = (*base, "triggers", i)
            used.triggers.add(t)
            if t in seen:
                report.at(p, f"the trigger '{t}' is listed twice", code="duplicate")
            seen.add(t)
            if t not in nm.triggers and "trigger" not in nm.bad:
                report.unknown(p, "trigger", t, nm.triggers)
    acts = learn.get("actions")
    actions: list[str] = []
    if isinstance(acts, list):
        for i, a in enumerate(acts):
            if not isinstance(a, str):
                continue
            p = (*base, "actions", i)
            if a in actions:
                report.at(p, f"the action '{a}' is listed twice", code="duplicate")
            if a in nm.assemblages:
                used.assemblages.add(a)
                actions.append(a)
            elif a in nm.fsas:
                used.fsas.add(a)
                actions.append(a)
            elif not {"assemblage", "fsa"} & nm.bad:
                report.unknown(
                    p,
                    "assemblage or FSA",
                    a,
                    nm.assemblages + nm.fsas,
                    otherwise=library_hint("assemblages", a),
                )
    # Names below are checked against the actions that exist, so one misspelt action does not
    # turn every correct use of another into an error.
    listed = [a for a in acts if isinstance(a, str)] if isinstance(acts, list) else []
    if len(actions) < len(listed):  # an unknown action was reported: its uses would only echo it
        listed = []
    reward = learn.get("reward")
    if isinstance(reward, list):
        for i, item in enumerate(reward):
            if not isinstance(item, dict):
                continue
            p = (*base, "reward", i)
            a = item.get("action")
            if isinstance(a, str) and listed and a not in listed:
                _not_an_action(report, (*p, "action"), a, base, actions)
            if item.get("if") is not None:
                check_guard(report, item["if"], (*p, "if"), nm, used)
    preset = learn.get("preset", "paper")
    given = {**PRESETS.get(preset if isinstance(preset, str) else "", {}), **learn}
    if given.get("decide") == "on_change_or_timeout" and given.get("action_timeout") is None:
        report.at(
            (*base, "decide"),
            "on_change_or_timeout needs action_timeout (ticks after which to decide again)",
            code="missing",
        )
    _check_table_size(report, learn, base)
    q = learn.get("q_init")
    if (
        isinstance(q, list)
        and len(q) == 2
        and all(isinstance(v, (int, float)) for v in q)
        and q[0] > q[1]
    ):
        report.at(
            (*base, "q_init"),
            f"expected [low, high] with low <= high, found {describe(q)}",
            code="invalid",
        )
    pol = learn.get("policies")
    k = len(trig) if isinstance(trig, list) else 0
    if isinstance(pol, dict) and k:
        for pname, table in pol.items():
            if not isinstance(table, dict):
                continue
            for state, act in table.items():
                p = (*base, "policies", pname, state)
                if len(state) != k or set(state) - {"0", "1"}:
                    report.at_key(
                        p,
                        f"expected a state of {k} bits such as '{'0' * k}', found '{state}'",
                        code="invalid",
                    )
                if isinstance(act, str) and listed and act not in listed:
                    _not_an_action(report, p, act, base, actions)


def _check_table_size(report: Report, learn: dict[str, Any], base: Path_) -> None:
    """The Q-table of a learner over ``learn``'s triggers and actions holds at most
    :data:`MAX_Q_VALUES` values."""
    trig, acts = learn.get("triggers"), learn.get("actions")
    if not (isinstance(trig, list) and isinstance(acts, list) and trig and acts):
        return
    k, n = len(trig), len(acts)
    with_action = learn.get("state") == "bits_and_action"
    if k > 16:  # the model reports the list as too long
        return
    values = 2**k * n * (n if with_action else 1)
    if values > MAX_Q_VALUES:
        states = f"2^{k} x {n}" if with_action else f"2^{k}"
        report.at(
            (*base, "triggers"),
            f"the Q-table would hold {states} states x {n} actions = {values:,} values, "
            f"more than the {MAX_Q_VALUES:,} a session may hold: learn over fewer triggers "
            "or actions",
            code="limit",
        )


def _not_an_action(report: Report, path: Path_, name: str, base: Path_, actions: list[str]) -> None:
    """Report ``name`` at ``path`` (a reward's or a policy's action): not one of the actions of
    the learner at ``base``."""
    dotted = ".".join(str(p) for p in base)
    report.at(
        path,
        f"'{name}' is not one of {dotted}.actions{did_you_mean(name, actions)}",
        code="unknown-name",
    )
