"""From a validated mission to a running world: build the world spec, each agent's triggers,
assemblages and FSA, and run scenarios.

:class:`Runtime` builds everything once per seed (the obstacle field, the pymunk space, one set
of trigger and assemblage instances per agent) and runs any number of scenarios, each from a
reset world, so a learning session pays for construction once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any

from ethogram.assemblages import ASSEMBLAGES, Assemblage, Vector
from ethogram.assemblages.library import build_custom
from ethogram.missions.errors import Diagnostic, MissionSchemaError
from ethogram.missions.fsa import FSA, Behaviour, State, SubDone, Transition
from ethogram.missions.guards import DONE, Name, Node, parse_guard, render
from ethogram.missions.guards import names as guard_names
from ethogram.missions.learners import learner_specs
from ethogram.missions.loader import Mission
from ethogram.sim import rng
from ethogram.sim.errors import UserError
from ethogram.sim.loop import Outcome, TickObserver, run_ticks, tick_steps
from ethogram.sim.obstacles import CoverageError, Disc, PlacementError, Polygon, scatter
from ethogram.sim.params import BuildContext
from ethogram.sim.percept import Percept
from ethogram.sim.port import BackendUnavailable, WorldPort, make_world
from ethogram.sim.roads import Road
from ethogram.sim.world import (
    AgentSpec,
    FieldSpec,
    ObjectSpec,
    SensorSpec,
    WorldSpec,
)
from ethogram.triggers import TRIGGERS, All, Any_, Not, Trigger

__all__ = [
    "AgentController",
    "AgentResult",
    "Choose",
    "NeedsLearner",
    "RunResult",
    "Runtime",
    "placement_diagnostic",
    "world_spec",
]

#: Makes an agent's coordinator for a learner: ``choose(builder, learner_name)``.
Choose = Callable[[Any, str], Behaviour]


class NeedsLearner(UserError, ValueError):
    """A state hands its choice to a learner, and nothing was given to build it."""

    def __init__(self, learner: str, agent: str) -> None:
        self.learner = learner
        self.agent = agent
        super().__init__(
            f"agent {agent} runs a state that hands its choice to learner '{learner}': a "
            "learner chooses only in a learning session (ethogram learn), or after one in the "
            "exported policy.yaml (ethogram run OUT/policy.yaml)"
        )


# -- the world ------------------------------------------------------------------------------------
def world_spec(model: Any, seed: int, obstacle_reach: float = 5.0) -> WorldSpec:
    """The :class:`WorldSpec` a mission model describes (angles to radians, objects placed)."""
    w = model.world
    places = {k: (float(v[0]), float(v[1])) for k, v in w.places.items()}
    obstacles: list[Disc | Polygon] = [Disc(d.at[0], d.at[1], d.radius) for d in w.obstacles.discs]
    obstacles += [
        Polygon(tuple((float(x), float(y)) for x, y in ring)) for ring in w.obstacles.polygons
    ]
    fields = []
    f = w.obstacles.field
    if f is not None:
        (x0, y0), (x1, y1) = f.region
        fields.append(
            FieldSpec("field", (x0, y0, x1, y1), f.coverage, tuple(f.radius), f.gap, f.seed)
        )
    objects = []
    for gname, g in w.objects.items():
        target = None
        if g.deliver_to is not None:
            target = places[g.deliver_to] if isinstance(g.deliver_to, str) else tuple(g.deliver_to)
        if g.at is not None:
            spots = [tuple(p) for p in g.at]
        else:
            (rx0, ry0), (rx1, ry1) = g.region
            try:
                spots = scatter(
                    rng.stream(seed, "objects", gname),
                    (rx0, ry0, rx1, ry1),
                    g.count,
                    g.radius + 0.5,
                    obstacles,
                )
            except PlacementError as e:
                e.group = gname  # type: ignore[attr-defined]
                raise
        for i, (x, y) in enumerate(spots):
            objects.append(
                ObjectSpec(
                    f"{gname}.{i}",
                    g.class_,
                    (float(x), float(y)),
                    g.radius,
                    target,
                    g.deliver_radius,
                )
            )
    agents = []
    for name, a in model.agents.items():
        sensor = None
        if a.sensor is not None:
            s = a.sensor
            sensor = SensorSpec(s.range, s.noise, s.dropout, s.ghost, s.track)
        agents.append(
            AgentSpec(
                name,
                a.class_ or name,
                a.radius,
                a.max_speed,
                (float(a.start[0]), float(a.start[1])),
                math.radians(a.heading),
                a.mass,
                a.traction,
                sensor,
                a.drive,
                math.radians(a.turn_rate),
                a.acceleration,
            )
        )
    return WorldSpec(
        size=(float(w.size[0]), float(w.size[1])),
        dt=w.dt,
        substeps=w.substeps,
        walls=w.walls,
        obstacles=tuple(obstacles),
        fields=tuple(fields),
        roads=tuple(
            Road(k, tuple((float(x), float(y)) for x, y in r.points), r.width)
            for k, r in w.roads.items()
        ),
        places=tuple(places.items()),
        objects=tuple(objects),
        agents=tuple(agents),
        obstacle_reach=obstacle_reach,
    )


# -- agents ---------------------------------------------------------------------------------------
class AgentController:
    """Drives one agent: its behaviour (an FSA, or a Q coordinator) scaled to the agent's speed."""

    __slots__ = ("assemblages", "behaviour", "log", "name", "started", "triggers")

    def __init__(
        self,
        name: str,
        behaviour: Behaviour,
        log: list[Transition],
        triggers: dict[str, Trigger],
        assemblages: dict[str, Assemblage],
    ) -> None:
        self.name = name
        self.behaviour = behaviour
        self.log = log
        self.triggers = triggers
        self.assemblages = assemblages
        self.started = False

    def act(self, p: Percept) -> Vector | None:
        if not self.started:
            self.started = True
            self.behaviour.enter(p)
        v = self.behaviour.act(p)
        if v is None:  # its coordinator waits for a decision from outside (a Gymnasium agent)
            return None
        ms = p.max_speed
        return (v[0] * ms, v[1] * ms)

    @property
    def finished(self) -> bool:
        return self.behaviour.finished

    @property
    def state(self) -> str:
        """The active state's path (or the behaviour's name)."""
        b = self.behaviour
        return b.state_path if isinstance(b, FSA) else getattr(b, "state_path", b.name)

    def reset(self) -> None:
        """Prepare for a new scenario: the behaviour restarts, triggers forget everything."""
        self.started = False
        self.log.clear()
        for t in self.triggers.values():
            t.clear()


def needed(model: Any, agent: str) -> tuple[set[str], set[str]]:
    """The names of the triggers and assemblages ``agent`` can ever use: those its FSA and the
    sub-FSAs its states run refer to, and those of every learner it is one of the agents of
    (state triggers, actions, reward guards), whether the learner drives it whole or chooses
    inside one of its states."""
    triggers: set[str] = set()
    assemblages: set[str] = set()
    fsas: set[str] = set()
    learners = learner_specs(model)
    seen: set[str] = set()

    def guard(value: Any) -> None:
        triggers.update(n.name for n in guard_names(parse_guard(value)) if n.name != DONE)

    def learner(name: str) -> None:
        spec = learners.get(name)
        if spec is None or name in seen:
            return
        seen.add(name)
        block = spec.block
        triggers.update(block.triggers)
        for a in block.actions:
            run(a)
        for item in getattr(block, "reward", None) or ():
            if item.if_ is not None:
                guard(item.if_)

    def run(name: Any) -> None:
        if name is None:
            return
        if not isinstance(name, str):
            learner(name.learn)
        elif name in model.assemblages:
            assemblages.add(name)
        elif name not in fsas:
            fsas.add(name)
            for st in model.fsa[name].states.values():
                run(st.run)
                for tr in st.go:
                    guard(tr.if_)
                if st.end is not None:
                    guard(st.end)

    run(model.agents[agent].fsa)
    for name, spec in learners.items():
        if agent in spec.agents:
            learner(name)
    return triggers, assemblages


class _Plan:
    """What the builders of one runtime work out alike for every agent, worked out once: what
    an agent with a given FSA needs, the salt keys, library assemblages' member parameters and
    the parsed guards (so building a thousand agents costs a thousand times the closures, not a
    thousand times the validation)."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self._reach: float | None = None
        self._needs: dict[tuple[str, bool], tuple[set[str], set[str]]] = {}
        self._salts: dict[tuple[str | int, ...], int] = {}
        self._members: dict[str, list[Any]] = {}
        self._guards: dict[int, tuple[Node, str]] = {}
        self.learners = learner_specs(model)
        self._of: dict[str, tuple[str, ...]] = {}
        for name, spec in self.learners.items():
            for a in spec.agents:
                self._of[a] = (*self._of.get(a, ()), name)

    @property
    def reach(self) -> float:
        """:func:`obstacle_reach` of the model."""
        if self._reach is None:
            self._reach = obstacle_reach(self.model)
        return self._reach

    def learners_of(self, agent: str) -> tuple[str, ...]:
        """The learners ``agent`` is one of the agents of."""
        return self._of.get(agent, ())

    def needs(self, agent: str) -> tuple[set[str], set[str]]:
        key = (self.model.agents[agent].fsa, self.learners_of(agent))
        if key not in self._needs:
            self._needs[key] = needed(self.model, agent)
        return self._needs[key]

    def salt(self, *parts: str | int) -> int:
        k = self._salts.get(parts)
        if k is None:
            k = self._salts[parts] = rng.key(*parts)
        return k

    def members(self, name: str, kind: Any, decl: Any) -> list[Any]:
        """A library assemblage's members with their validated parameters and gains."""
        m = self._members.get(name)
        if m is None:
            m = self._members[name] = kind.member_params(decl)
        return m

    def guard(self, tr: Any) -> tuple[Node, str]:
        """A transition's parsed guard and its label."""
        g = self._guards.get(id(tr))
        if g is None:
            node = parse_guard(tr.if_)
            g = self._guards[id(tr)] = (node, tr.if_ if isinstance(tr.if_, str) else render(node))
        return g


class _Builder:
    """Builds one agent's triggers, assemblages and FSAs from the mission model.

    Only what the agent can use is built (:func:`needed`), in the mission's order; anything else
    asked for by name (:meth:`trigger`, :meth:`assemblage`) is built then.
    """

    def __init__(
        self,
        model: Any,
        agent: str,
        places: dict[str, tuple[float, float]],
        roads: dict[str, Road],
        plan: _Plan | None = None,
        choose: Choose | None = None,
    ) -> None:
        self.model = model
        #: Builds what a state handing its choice to a learner runs (see :class:`Runtime`).
        self.choose = choose
        self.agent = agent
        self.places = places
        self.roads = roads
        self.plan = plan if plan is not None else _Plan(model)
        self.log: list[Transition] = []
        use_t, use_a = self.plan.needs(agent)
        self.triggers = {
            name: self._trigger(name, d) for name, d in model.triggers.items() if name in use_t
        }
        self.assemblages = {
            name: self._assemblage(name, d)
            for name, d in model.assemblages.items()
            if name in use_a
        }
        self._stop: Assemblage | None = None
        self._learners: dict[str, Behaviour] = {}

    def trigger(self, name: str) -> Trigger:
        """The agent's instance of the named trigger."""
        t = self.triggers.get(name)
        if t is None:
            t = self.triggers[name] = self._trigger(name, self.model.triggers[name])
        return t

    def assemblage(self, name: str) -> Assemblage:
        """The agent's instance of the named assemblage."""
        a = self.assemblages.get(name)
        if a is None:
            a = self.assemblages[name] = self._assemblage(name, self.model.assemblages[name])
        return a

    def ctx(self, *salt: str | int) -> BuildContext:
        return BuildContext(self.agent, self.places, self.roads, self.plan.salt(*salt))

    def _trigger(self, name: str, decl: Any) -> Trigger:
        return TRIGGERS.get(decl.use).make(decl, self.ctx("triggers", name))

    def _assemblage(self, name: str, decl: Any) -> Assemblage:
        def context(i: int) -> BuildContext:
            return self.ctx("assemblages", name, i)

        use = getattr(decl, "use", None)
        if use is None:
            return build_custom([(m.use, m, m.gain) for m in decl.schemas], decl, name, context)
        kind = ASSEMBLAGES.get(use)
        return kind.build(decl, name, context, self.plan.members(name, kind, decl))

    def stop(self) -> Assemblage:
        if self._stop is None:
            self._stop = Assemblage("Stop", [])
        return self._stop

    def behaviour(self, run: Any, prefix: str) -> Behaviour:
        """What a state's ``run`` names: an assemblage, a fresh sub-FSA, Stop, or the agent's
        coordinator for a learner (``{learn: NAME}``)."""
        if run is None:
            return self.stop()
        if not isinstance(run, str):
            return self.learner(run.learn)
        if run in self.model.assemblages:
            return self.assemblage(run)
        return self.fsa(run, prefix)

    def learner(self, name: str) -> Behaviour:
        """The agent's coordinator for learner ``name`` (one per agent and learner, whatever
        number of states hand it their choice), made by the runtime's ``choose``."""
        c = self._learners.get(name)
        if c is None:
            if self.choose is None:
                raise NeedsLearner(name, self.agent)
            c = self._learners[name] = self.choose(self, name)
        return c

    def fsa(self, name: str, prefix: str = "") -> FSA:
        spec = self.model.fsa[name]
        fsa = FSA(name, prefix, self.log)
        for sname, st in spec.states.items():
            sub = f"{prefix}{sname}/"
            fsa.states[sname] = State(sname, self.behaviour(st.run, sub), st.final)
        for sname, st in spec.states.items():
            state = fsa.states[sname]
            transitions = []
            for tr in st.go:
                guard, label = self.plan.guard(tr)
                transitions.append((self.guard(guard, state), fsa.states[tr.to], label))
            end = None
            if st.end is not None:
                node = parse_guard(st.end)
                label = st.end if isinstance(st.end, str) else render(node)
                end = (self.guard(node, state), label)
            state.set_transitions(transitions, end)
        fsa.start = fsa.states[spec.start]
        return fsa

    def guard(self, node: Node, state: State | None) -> Trigger:
        """The trigger a guard stands for (``state``: where it sits, for ``DONE``)."""
        if isinstance(node, Name):
            if node.name == DONE:
                assert state is not None and isinstance(state.behaviour, FSA)
                return SubDone(state.behaviour)
            return self.trigger(node.name)
        items = [self.guard(n, state) for n in node.items]
        if node.op == "not":
            return Not(items[0])
        return All(items) if node.op == "and" else Any_(items)

    def controller(self, behaviour: Behaviour) -> AgentController:
        return AgentController(self.agent, behaviour, self.log, self.triggers, self.assemblages)


def obstacle_reach(model: Any) -> float:
    """How far from an agent's centre anything in the mission looks for obstacles (m)."""
    reach = 0.0
    for decl in model.assemblages.values():
        use = getattr(decl, "use", None)
        if use is None:
            from ethogram.assemblages import SCHEMAS

            r = max(
                (SCHEMAS.get(m.use).reach(m) for m in decl.schemas if m.gain != 0.0), default=0.0
            )
        else:
            r = ASSEMBLAGES.get(use).reach(decl)
        reach = max(reach, r)
    radius = max(a.radius for a in model.agents.values())
    return max(1.0, reach + radius)


# -- results --------------------------------------------------------------------------------------
@dataclass
class AgentResult:
    """One agent at the end of a run."""

    name: str
    final_state: str
    alive: bool
    active: bool
    transitions: list[dict[str, Any]]
    distance: float
    position: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "final_state": self.final_state,
            "alive": self.alive,
            "active": self.active,
            "transitions": self.transitions,
            "distance": self.distance,
            "position": list(self.position),
        }


@dataclass
class RunResult:
    """The result of one run of a mission (``ethogram run --json`` prints :meth:`as_dict`)."""

    mission: str
    seed: int
    episode: int
    ticks: int
    outcome: str
    reason: str
    agents: dict[str, AgentResult]
    events: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "mission": self.mission,
            "seed": self.seed,
            "ticks": self.ticks,
            "outcome": self.outcome,
            "reason": self.reason,
            "agents": {n: a.as_dict() for n, a in self.agents.items()},
            "events": self.events,
        }


# -- the runtime ----------------------------------------------------------------------------------
class Runtime:
    """A mission built for one seed: a world and one controller per agent, ready to run.

    ``choose(builder, learner)`` makes an agent's coordinator for one of the mission's learners
    (a learning session passes its own, :mod:`ethogram.learner`): with it, the agents of a
    learner that no state names are driven whole by their coordinators, and states that hand
    their choice to a learner run theirs. Without it every agent runs its FSA as drawn, and a
    state that hands its choice to a learner is an error (:class:`NeedsLearner`).

    ``plan``: another runtime's :attr:`plan` of the same mission (what its builders work out
    from the mission alone, whatever the seed), so that runtimes of many seeds of one mission
    (a session's evaluation) work it out once.
    """

    def __init__(
        self,
        mission: Mission,
        seed: int | None = None,
        choose: Choose | None = None,
        *,
        plan: _Plan | None = None,
    ) -> None:
        model = mission.model
        self.mission = mission
        self.seed = int(model.seed if seed is None else seed)
        #: What the builders work out from the mission alone (see ``plan`` above).
        self.plan = plan if plan is not None and plan.model is model else _Plan(model)
        plan = self.plan
        try:
            self.spec = world_spec(model, self.seed, plan.reach)
            self.world: WorldPort = make_world(model.world.backend, self.spec, self.seed)
        except (CoverageError, PlacementError) as e:
            # Validation built the world with the mission's seed; another seed can jam.
            raise MissionSchemaError([placement_diagnostic(mission.source, e, self.seed)]) from None
        except BackendUnavailable as e:  # validation found it; a worker elsewhere may not
            path = ("world", "backend")
            d = Diagnostic(mission.source.origin(path), path, str(e), code="backend")
            raise MissionSchemaError([d]) from None
        places = dict(self.spec.places)
        roads = {r.name: r for r in self.spec.roads}
        self.builders = {
            name: _Builder(model, name, places, roads, plan, choose) for name in model.agents
        }
        whole = {
            a: spec.name
            for spec in plan.learners.values()
            if spec.whole and choose is not None
            for a in spec.agents
        }
        self.controllers = [
            b.controller(b.learner(whole[name]) if name in whole else b.fsa(model.agents[name].fsa))
            for name, b in self.builders.items()
        ]
        self.end_when = _end_condition(model)

    def controller(self, agent: str) -> AgentController:
        return self.controllers[list(self.builders).index(agent)]

    def run(
        self, episode: int = 0, ticks: int | None = None, observer: TickObserver | None = None
    ) -> RunResult:
        """Run one scenario from the start positions; ``ticks`` defaults to the mission's."""
        self.start(episode)
        outcome = run_ticks(
            self.world,
            self.controllers,
            self._limit(ticks),
            end_when=self.end_when,
            observer=observer,
        )
        return self.result(outcome, episode)

    def start(self, episode: int = 0) -> None:
        """Put the world back at its start for scenario ``episode`` (its noise keyed on the seed
        and ``episode``) and every controller with it (behaviours restart, triggers forget):
        what :meth:`run` does first, and what a caller that drives the ticks itself with
        :meth:`steps` does before."""
        self.world.reset(episode)
        for c in self.controllers:
            c.reset()

    def steps(
        self, ticks: int | None = None, observer: TickObserver | None = None
    ) -> Generator[int, None, Outcome]:
        """The ticks of the scenario :meth:`start` began, as a generator
        (:func:`ethogram.sim.loop.tick_steps`): it yields the index of an agent whose
        coordinator waits for a decision from outside, and returns the :class:`Outcome` (the
        same end rules as :meth:`run`; ``ticks`` defaults to the mission's)."""
        return tick_steps(
            self.world,
            self.controllers,
            self._limit(ticks),
            end_when=self.end_when,
            observer=observer,
        )

    def _limit(self, ticks: int | None) -> int:
        return int(self.mission.model.ticks if ticks is None else ticks)

    def result(self, outcome: Outcome, episode: int = 0) -> RunResult:
        agents = {}
        for ag, c in zip(self.world.agents, self.controllers, strict=True):
            agents[ag.name] = AgentResult(
                name=ag.name,
                final_state=c.state,
                alive=ag.alive,
                active=ag.active,
                transitions=[{"tick": t, "from": a, "to": b, "trigger": g} for t, a, b, g in c.log],
                distance=ag.percept.odometer,
                position=(ag.x, ag.y),
            )
        return RunResult(
            mission=self.mission.name,
            seed=self.seed,
            episode=episode,
            ticks=outcome.ticks,
            outcome=outcome.outcome,
            reason=outcome.reason,
            agents=agents,
            events=[e.as_dict() for e in self.world.events],
        )


def placement_diagnostic(src: Any, e: CoverageError | PlacementError, seed: int) -> Diagnostic:
    """The diagnostic of a field that cannot be filled or objects that cannot be scattered with
    ``seed``, at the key to change (the field's coverage, the group's count)."""
    if isinstance(e, CoverageError):
        path: tuple[str | int, ...] = ("world", "obstacles", "field", "coverage")
    else:
        path = ("world", "objects", str(getattr(e, "group", "")), "count")
    return Diagnostic(src.origin(path), path, f"with seed {seed}: {e}", code="placement")


def _end_condition(model: Any) -> Callable[[WorldPort], str | None] | None:
    end = model.end
    if end is None:
        return None
    destroyed = list(end.destroyed)
    delivered = end.delivered
    total = sum(len(g.at) if g.at is not None else g.count for g in model.world.objects.values())

    def check(world: WorldPort) -> str | None:
        if destroyed and all(not world.agent(n).alive for n in destroyed):
            return "destroyed: " + ", ".join(destroyed)
        if delivered is not None:
            need = total if delivered == "all" else delivered
            if world.delivered >= need:
                return f"delivered {world.delivered} of {total} objects"
        return None

    return check
