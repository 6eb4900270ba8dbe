"""The mission file format as pydantic models: one model validates files and emits the JSON Schema.

The reference for users is docs/missions.md; this module is its source of truth. Library
entries (triggers, assemblages, motor schemas) enter the model as discriminated unions on their
``use`` key, generated from the registries, so a plugin's entries are validated and described
exactly like the built-ins. :func:`mission_model` builds (and caches) the model for the current
registries.

Units: metres, seconds, metres per second; angles in degrees.
"""

# No ``from __future__ import annotations`` here: the models' annotations are objects as the
# classes are made, so pydantic has no strings to compile and evaluate for each field at import.

import functools
import math
from collections.abc import Callable
from typing import Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationInfo,
    WithJsonSchema,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ethogram.assemblages import ASSEMBLAGES, SCHEMAS, Effects
from ethogram.missions.coordinators import COORDINATORS, coordinator_kind
from ethogram.sim.drive import DRIVES
from ethogram.sim.geometry import EPS
from ethogram.sim.params import (
    MAX_RADIUS,
    MAX_TICKS,
    Angle,
    Distance,
    Flag,
    Fraction,
    Gain,
    Length,
    Location,
    Name,
    Radius,
    Ref,
    Speed,
    Vec2,
    bounded,
    param,
)
from ethogram.sim.port import WORLDS
from ethogram.sim.registry import did_you_mean
from ethogram.triggers import TRIGGERS

__all__ = [
    "GUARD_SCHEMA",
    "PRESETS",
    "AgentModel",
    "FSAModel",
    "MissionBase",
    "StateModel",
    "WorldModel",
    "json_schema",
    "mission_model",
]


class Strict(BaseModel):
    """Unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, defer_build=True)


# -- limits (docs/missions.md, "Limits", says why) -----------------------------------------------
#: The smallest and largest side of the world, m.
MIN_WORLD, MAX_WORLD = 1.0, 10_000.0
#: The shortest tick, s: the physics divides by the step, and 1 ms is a 1 kHz control loop.
MIN_DT = 0.001
#: Agent masses (kg) and drive forces (N).
MIN_MASS, MAX_MASS = 0.001, 1e6
MIN_FORCE, MAX_FORCE = 0.001, 1e9
#: Detections a sensor keeps per target to estimate its velocity.
MAX_TRACK = 1000
#: Objects one group may scatter (each is sensed by a scan every tick).
MAX_OBJECTS = 10_000
#: Scenarios of one learning session.
MAX_SCENARIOS = 1_000_000
#: Rewards per tick and initial Q values.
MAX_VALUE = 1e6
#: Seeds are 64-bit: 0 to 2**63 - 1.
MAX_SEED = 2**63 - 1
#: A differential base's fastest turn (deg/s: ten turns a second) and largest acceleration
#: (m/s^2: a hundred g).
MAX_TURN_RATE = 3600.0
MAX_ACCELERATION = 1000.0

Side = bounded(ge=MIN_WORLD, le=MAX_WORLD)
Mass = bounded(ge=MIN_MASS, le=MAX_MASS)
Force = bounded(ge=MIN_FORCE, le=MAX_FORCE)
Value = bounded(ge=-MAX_VALUE, le=MAX_VALUE)
Seed = bounded(int, ge=0, le=MAX_SEED)
Gap = bounded(ge=0, le=MAX_RADIUS)
Step = bounded(ge=MIN_DT, le=1)
ObjectCount = bounded(int, ge=1, le=MAX_OBJECTS)
TurnRate = bounded(gt=0, le=MAX_TURN_RATE)
Acceleration = bounded(gt=0, le=MAX_ACCELERATION)
Drive = Literal["holonomic", "differential"]
assert DRIVES == ("holonomic", "differential")


# -- world ---------------------------------------------------------------------------------------
class SensorModel(Strict):
    """A range sensor for other agents and objects."""

    range: Length = param(50.0, "detection radius", unit="m")
    noise: Distance = param(0.0, "standard deviation of the noise on sensed positions", unit="m")
    dropout: Fraction = param(0.0, "probability per tick and target of missing it")
    ghost: Fraction = param(
        0.0, "probability per tick and missed target of a false reading within range"
    )
    track: int = param(
        5, "detections kept to estimate a target's velocity", ge=1, le=MAX_TRACK, strict=True
    )


class AgentModel(Strict):
    """An agent: a circular robot driven by its FSA."""

    class_: Name | None = param(
        None, "the agent's class, as others sense it (default: its name)", alias="class"
    )
    radius: Radius = param(0.5, "body radius", unit="m")
    max_speed: Speed = param(1.0, "top speed; schema magnitude 1 is this speed", unit="m/s")
    start: Vec2 = param(..., "start position [x, y]", unit="m")
    heading: Angle = param(0.0, "start heading, counter-clockwise from +x", unit="deg")
    mass: Mass = param(1.0, "body mass", unit="kg")
    traction: Force = param(
        50.0, "the drive's maximum force (acceleration = traction/mass)", unit="N"
    )
    sensor: SensorModel | None = param(None, "range sensor (none: the agent senses nothing)")
    fsa: Annotated[Name, Ref("fsa")] = param(..., "the FSA the agent runs (a key of fsa)")
    drive: Drive = param(
        "holonomic",
        "the base: holonomic (moves along any command at once) or differential (turns to "
        "move: turn_rate, acceleration)",
    )
    turn_rate: TurnRate = param(
        90.0, "a differential base's fastest turn (drive: differential)", unit="deg/s"
    )
    acceleration: Acceleration = param(
        2.0,
        "a differential base's largest change of forward speed, braking too (drive: differential)",
        unit="m/s^2",
    )

    @field_validator("turn_rate", "acceleration")
    @classmethod
    def _differential_only(cls, v: float, info: ValidationInfo) -> float:
        # only a value the file gives is checked (defaults are not validated), at its own key
        if info.data.get("drive") == "holonomic":
            raise ValueError(
                f"{info.field_name} limits a differential base: add 'drive: differential', or "
                "remove it (a holonomic base moves along any command at once)"
            )
        return v


class FieldModel(Strict):
    """An obstacle field: random non-overlapping discs filling a share of a box."""

    region: tuple[Vec2, Vec2] = param(..., "the box [[x0, y0], [x1, y1]] the discs fill", unit="m")
    coverage: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=0.6)] = param(
        ..., "share of the region's area covered (0 to 0.6)"
    )
    radius: tuple[Radius, Radius] = param((0.5, 1.5), "disc radii [min, max]", unit="m")
    gap: Gap = param(0.0, "smallest free gap between discs", unit="m")
    seed: Seed | None = param(None, "fix the field whatever the run's seed")

    @field_validator("region")
    @classmethod
    def _box(cls, v: tuple[Vec2, Vec2]) -> tuple[Vec2, Vec2]:
        (x0, y0), (x1, y1) = v
        if not (x0 < x1 and y0 < y1):
            raise ValueError("expected [[x0, y0], [x1, y1]] with x0 < x1 and y0 < y1")
        return v

    @field_validator("radius")
    @classmethod
    def _radii(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] > v[1]:
            raise ValueError("expected [min, max] with min <= max")
        return v


class DiscModel(Strict):
    at: Vec2 = param(..., "centre", unit="m")
    radius: Radius = param(..., "radius", unit="m")


class ObstaclesModel(Strict):
    """Static obstacles."""

    field: FieldModel | None = param(None, "a coverage field (MissionLab's fill_region)")
    discs: list[DiscModel] = param([], "explicit discs")
    polygons: list[Annotated[list[Vec2], Field(min_length=3)]] = param(
        [], "explicit polygons, each a list of at least 3 vertices (convex or not)", unit="m"
    )


class RoadModel(Strict):
    """A road: a polyline in its direction of travel, and a width."""

    points: Annotated[list[Vec2], Field(min_length=2)] = param(..., "centreline", unit="m")
    width: Length = param(4.0, "full width", unit="m")

    @model_validator(mode="before")
    @classmethod
    def _points_only(cls, v: Any) -> Any:
        return {"points": v} if isinstance(v, list) else v

    @field_validator("points")
    @classmethod
    def _distinct(cls, v: list[tuple[float, float]]) -> list[tuple[float, float]]:
        # Repeated points are dropped (ethogram.sim.roads.Road): two distinct ones must remain.
        x0, y0 = v[0]
        if all(math.hypot(x - x0, y - y0) < EPS for x, y in v):
            raise ValueError("expected at least two distinct points")
        return v


class ObjectsModel(Strict):
    """A group of objects agents can sense, pick up and deliver."""

    class_: Name = param(..., "the objects' class", alias="class")
    at: list[Vec2] | None = param(None, "explicit positions", unit="m")
    count: int | None = param(
        None, "how many to scatter at random in region", ge=1, le=MAX_OBJECTS, strict=True
    )
    region: tuple[Vec2, Vec2] | None = param(None, "the box to scatter them in", unit="m")
    radius: Radius = param(0.3, "size", unit="m")
    deliver_to: Location | None = param(None, "where they count as delivered when dropped")
    deliver_radius: Length = param(2.0, "how close to deliver_to", unit="m")

    @field_validator("region")
    @classmethod
    def _box(cls, v: tuple[Vec2, Vec2] | None) -> tuple[Vec2, Vec2] | None:
        return FieldModel._box(v) if v is not None else v

    @model_validator(mode="after")
    def _placement(self) -> "ObjectsModel":
        if (self.at is None) == (self.count is None):
            raise ValueError("give either 'at' (positions) or 'count' with 'region'")
        if self.count is not None and self.region is None:
            raise ValueError("'count' needs a 'region' to scatter the objects in")
        return self


class WorldModel(Strict):
    """The world the agents live in."""

    size: tuple[Side, Side] = param(..., "width and height; the world is [0, w] x [0, h]", unit="m")
    dt: Step = param(0.1, "seconds per tick", unit="s")
    substeps: int = param(1, "physics sub-steps per tick", ge=1, le=100, strict=True)
    walls: Flag = param(True, "solid walls along the world's edges")
    backend: Name = param(
        "pymunk",
        "the world that runs the mission: a registered backend (pymunk, irsim; plugins add "
        "more; docs/robots.md)",
    )
    obstacles: ObstaclesModel = param(ObstaclesModel(), "static obstacles")
    roads: dict[Name, RoadModel] = param({}, "named roads")
    places: dict[Name, Vec2] = param({}, "named positions", unit="m")
    objects: dict[Name, ObjectsModel] = param({}, "named groups of objects")

    @field_validator("backend")
    @classmethod
    def _backend(cls, v: str) -> str:
        if v not in WORLDS:
            known = ", ".join(WORLDS.names())
            raise ValueError(
                f"expected a world backend (one of {known}), found '{v}'"
                f"{did_you_mean(v, WORLDS.names())}"
            )
        why = WORLDS.get(v).missing()
        if why is not None:
            raise ValueError(f"found '{v}': {why}")
        return v


# -- FSA -----------------------------------------------------------------------------------------
#: JSON Schema of a guard: a trigger expression string, or not / and / or of guards (nested
#: guards are described loosely; the loader checks them fully).
GUARD_SCHEMA: dict[str, Any] = {
    "description": "a trigger name, an expression such as 'NEAR and not CAN_INTERCEPT', "
    "or {not: guard}, {and: [guards]}, {or: [guards]}",
    "anyOf": [
        {"type": "string", "minLength": 1},
        {
            "type": "object",
            "properties": {"not": {}},
            "required": ["not"],
            "additionalProperties": False,
        },
        {
            "type": "object",
            "properties": {"and": {"type": "array", "minItems": 1}},
            "required": ["and"],
            "additionalProperties": False,
        },
        {
            "type": "object",
            "properties": {"or": {"type": "array", "minItems": 1}},
            "required": ["or"],
            "additionalProperties": False,
        },
    ],
}
_GUARD_JSON = GUARD_SCHEMA
#: Guards are parsed (with positions inside expression strings) by ethogram.missions.guards.
Guard = Annotated[Any, WithJsonSchema(_GUARD_JSON)]


class TransitionModel(Strict):
    """One rule: when the guard holds, go to the target state."""

    if_: Guard = param(..., "the guard (see GUARD_SCHEMA)", alias="if")
    to: Name = param(..., "the state to go to")


class LearnRef(Strict):
    """A state that hands its choice to a learner: ``run: {learn: NAME}``."""

    learn: Name = param(
        ...,
        "the learner that picks what the state runs while it is active (a key of "
        "learn.learners, or the agent of a single learn block)",
    )


class StateModel(Strict):
    """A state: what it runs and its ordered transitions (the first true one wins)."""

    run: Name | LearnRef | None = param(
        None,
        "an assemblage or an FSA (a sub-FSA) to run (default: Stop), or {learn: NAME}: a "
        "learner picks among its actions while the state is active",
    )
    go: list[TransitionModel] = param([], "transitions, checked in order each tick")
    final: Flag = param(False, "a final state: the FSA has finished when it gets here")
    end: Guard | None = param(
        None,
        "end the run (outcome 'ended') on a tick this state runs while this guard holds, once "
        "its assemblage has acted (as a learner's reward with end: true does)",
    )


class FSAModel(Strict):
    """A finite-state automaton of assemblages."""

    start: Name = param(..., "the start state")
    states: Annotated[dict[Name, StateModel], Field(min_length=1)] = param(..., "the states")


class EndModel(Strict):
    """Conditions that end a run as completed (any one suffices)."""

    destroyed: list[Name] = param([], "every one of these agents has been destroyed")
    delivered: ObjectCount | Literal["all"] | None = param(
        None, "this many objects (or all) have been delivered"
    )

    @field_validator("delivered", mode="before")
    @classmethod
    def _count_or_all(cls, v: Any) -> Any:
        # One message for the union (pydantic would give one per branch, with its labels).
        if v is None or v == "all":
            return v
        if isinstance(v, int) and not isinstance(v, bool):
            if 1 <= v <= MAX_OBJECTS:
                return v
            raise PydanticCustomError(
                "int_or_all", "expected an integer from 1 to {n} or 'all'", {"n": MAX_OBJECTS}
            )
        raise PydanticCustomError("int_or_all", "expected an integer or 'all'")


# -- learn ---------------------------------------------------------------------------------------
Decay = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)]


class RewardItem(Strict):
    """One term of the reward: ``value`` for each tick the ``action`` runs while ``if`` holds."""

    action: Name | None = param(None, "an action of learn.actions (default: any action)")
    if_: Guard | None = param(None, "a guard over triggers (default: always)", alias="if")
    value: Value = param(..., "reward per tick (negative for a penalty or a cost)")
    end: Flag = param(False, "end the scenario when this reward is given")
    scope: Literal["agent", "team"] = param(
        "agent",
        "agent: paid to the agent whose action and guard earned it; team: paid to every agent "
        "of the learner (delivered on the next tick, to each agent whose choice is pending)",
    )
    decide: Flag | None = param(
        None,
        "whether a tick this term paid on is followed by a decision (default: true for a term "
        "with an action or an if, false for one that pays on every tick whatever runs)",
    )


#: The learn-block presets: values for the options a file does not set. ``paper`` is the
#: protocol of Martinson, Stoytchev and Arkin (2002), the fields' own defaults; ``general`` suits
#: tasks whose actions can run for long without a change of the trigger bits (docs/learning.md).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "general": {
        "decide": "on_change_or_timeout",
        "action_timeout": 100,
        "truncation": "bootstrap",
        "terminal": "absorbing",
        "alpha_decay_on": "scenario",
    },
}


class QOptions(Strict):
    """The options of a Q-learner: its reward and the semantics of its updates."""

    preset: Literal["paper", "general"] = param(
        "paper",
        "defaults for the options below: paper (the paper's protocol, each option's own "
        "default) or general (decide on_change_or_timeout, action_timeout 100, truncation "
        "bootstrap, terminal absorbing, alpha_decay_on scenario); a key the file sets wins",
    )
    reward: Annotated[list[RewardItem], Field(min_length=1)] = param(..., "the reward terms")
    state: Literal["bits", "bits_and_action"] = param(
        "bits",
        "the Q state: trigger bits alone (the paper) or with the running action "
        "(MissionLab's QLEARN)",
    )
    decide: Literal["on_change", "on_change_or_timeout", "every_tick"] = param(
        "on_change",
        "when to query the table: when the trigger bits change or a reward "
        "arrives (the paper), also after action_timeout ticks (MissionLab), or every tick",
    )
    action_timeout: int | None = param(
        None,
        "ticks after which on_change_or_timeout decides again",
        ge=1,
        le=MAX_TICKS,
        strict=True,
    )
    gamma: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, lt=1)] = param(
        0.9, "discount factor"
    )
    alpha: Decay = param(1.0, "initial learning rate")
    alpha_decay: Decay = param(0.99, "alpha is multiplied by this at each decay step")
    epsilon: Fraction = param(0.5, "initial exploration rate (epsilon-greedy)")
    epsilon_decay: Decay = param(0.99, "epsilon is multiplied by this at each decay step")
    alpha_decay_on: Literal["update", "scenario"] = param(
        "update", "when alpha decays: at each table update (the paper) or once per scenario"
    )
    epsilon_decay_on: Literal["update", "scenario"] = param(
        "scenario", "when epsilon decays: once per scenario, or at each table update"
    )
    q_init: tuple[Value, Value] = param((0.0, 1.0), "Q values start uniform in [low, high)")
    terminal: Literal["paper", "absorbing"] = param(
        "paper",
        "paper: after the final action the agent stays in its state, so the last "
        "update bootstraps from it (Q can exceed the largest reward); absorbing: no bootstrap",
    )
    discount: Literal["per_decision", "per_tick"] = param(
        "per_decision",
        "gamma once per decision (the paper), or gamma^ticks between decisions "
        "with rewards discounted per tick (semi-MDP)",
    )
    truncation: Literal["drop", "bootstrap"] = param(
        "drop",
        "at the tick limit, where the bits have not changed and no reward arrived: no update "
        "(the paper queries the table only then), or update the running action bootstrapping "
        "from the state reached (the limit is not an end of the task)",
    )
    exit: Literal["absorbing", "bootstrap", "drop"] = param(
        "absorbing",
        "a learned state left through one of its go: transitions ends the learner's episode "
        "there: absorbing: the pending decision is updated with the reward since, no "
        "bootstrap (MAXQ's subtask end); bootstrap: from the state the bits show at the exit; "
        "drop: no update",
    )
    policies: dict[Name, dict[str, Name]] = param(
        {}, "named reference policies (state bits -> action), to name what was learned"
    )

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, v: Any) -> Any:
        if isinstance(v, dict):
            name = v.get("preset", "paper")
            values = PRESETS.get(name) if isinstance(name, str) else None
            if values:
                return {**values, **v}
        return v

    # Cross-key rules (action_timeout with on_change_or_timeout, q_init's order) are checked in
    # missions/check/learn.py, so their errors point at the key that is wrong.


#: Agents one learner may drive.
MAX_TEAM = 1000


class LearnerBase(Strict):
    """What every learner declares: the agents it chooses for and what it perceives and runs.

    A learner that no FSA state hands its choice to (``run: {learn: NAME}``) drives its agents
    whole, in place of their FSAs; otherwise it chooses only inside those states.
    """

    agent: Annotated[Name, Ref("agent")] | None = param(
        None, "the agent that learns (or give agents)"
    )
    agents: Annotated[list[Name], Field(min_length=1, max_length=MAX_TEAM)] | None = param(
        None, "a team: the agents that learn, each with its own exploration"
    )
    share: Flag = param(False, "one table for all the agents (default: each agent its own table)")
    triggers: Annotated[list[Name], Field(min_length=1, max_length=16)] = param(
        ..., "the triggers that form the state, in bit order (first is the highest bit)"
    )
    actions: Annotated[list[Name], Field(min_length=2)] = param(
        ..., "what it may run: assemblages or FSAs"
    )


class QLearnerModel(LearnerBase, QOptions):
    """A named Q-learner (an entry of ``learn.learners``)."""

    use: Literal["QLearning"] = param("QLearning", "the kind of learner (a registered coordinator)")


class LearnModel(QOptions):
    """A learning session (``ethogram learn``): its length and evaluation, and either its one
    learner written in the block itself (``agent``, ``triggers``, ``actions``, ``reward`` and
    the Q-learning options: the agent's whole FSA is learned) or several learners by name
    (``learners``)."""

    agent: Annotated[Name, Ref("agent")] | None = param(
        None, "the agent that learns (a single learner; or give learners)", null=False
    )
    triggers: Annotated[list[Name], Field(min_length=1, max_length=16)] | None = param(
        None,
        "the triggers that form the state, in bit order (first is the highest bit)",
        null=False,
    )
    actions: Annotated[list[Name], Field(min_length=2)] | None = param(
        None, "what it may run: assemblages or FSAs", null=False
    )
    reward: Annotated[list[RewardItem], Field(min_length=1)] | None = param(
        None, "the reward terms", null=False
    )
    learners: Annotated[dict[Name, Any], Field(min_length=1)] | None = param(
        None,
        "several learners by name, each with agent or agents, triggers, actions, reward and "
        "its options (instead of agent, triggers, actions and reward here)",
    )
    scenarios: int = param(
        200, "scenarios (episodes) per session", ge=1, le=MAX_SCENARIOS, strict=True
    )
    ticks: int = param(300, "tick limit of a scenario", ge=1, le=MAX_TICKS, strict=True)
    evaluate: int = param(
        20,
        "after the session, run the greedy policy (no exploration, no updates) on this many "
        "fresh scenarios, each a world of its own seed; 0: no evaluation",
        ge=0,
        le=MAX_SCENARIOS,
        strict=True,
    )


coordinator_kind(
    "QLearning",
    QLearnerModel,
    "ethogram.learner.learners:QLearning",
    "a Q-table over the trigger vector (Watkins), learned from the reward terms",
)


class MissionBase(Strict):
    """Keys of a mission file other than the library-dependent ones."""

    mission: Name = param(..., "the mission's name")
    description: str = param("", "what the mission is about")
    ticks: int = param(1000, "tick limit of a run", ge=1, le=MAX_TICKS, strict=True)
    seed: Seed = param(0, "default seed of a run (--seed overrides it)")
    world: WorldModel = param(..., "the world")
    agents: Annotated[dict[Name, AgentModel], Field(min_length=1)] = param(..., "the agents")
    fsa: Annotated[dict[Name, FSAModel], Field(min_length=1)] = param(..., "named FSAs")
    end: EndModel | None = param(None, "extra conditions that complete a run")
    learn: LearnModel | None = param(
        None,
        "learning (ethogram learn): one agent's transitions with a Q-table, or several "
        "learners by name (learners), some choosing inside FSA states (run: {learn: NAME})",
    )


# -- library unions ------------------------------------------------------------------------------
def _use_field(kind: str, name: str, summary: str) -> tuple[Any, Any]:
    return (Literal[name], Field(..., description=f"{kind} {name}: {summary}"))


def _tagged_union(models: dict[str, type[BaseModel]], tag: Callable[[Any], str | None]) -> Any:
    """The union of ``models`` told apart by ``tag``; ``Any`` when there is none (a document's
    own model for a document without such entries: it never validates one)."""
    if not models:
        return Any
    union = Union[tuple(Annotated[m, Tag(t)] for t, m in models.items())]  # noqa: UP007
    return Annotated[union, Discriminator(tag)]


def _use_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        u = v.get("use")
        return u if isinstance(u, str) else None
    return getattr(v, "use", None)


def _learner_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        u = v.get("use", "QLearning")
        return u if isinstance(u, str) else None
    return getattr(v, "use", "QLearning")


def _assemblage_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        if "use" in v:
            u = v["use"]
            return u if isinstance(u, str) else None
        return "__custom__" if "schemas" in v else None
    return getattr(v, "use", "__custom__")


#: The ``use`` names a mission model's unions accept: triggers, assemblages (``"__custom__"``
#: for a written-out sum), motor schemas (a written-out sum's members), learner kinds.
_Kinds = tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...], tuple[str, ...]]


@functools.lru_cache(maxsize=64)
def _mission_model(key: _Kinds) -> type[BaseModel]:
    trig_names, asm_names, schema_names, learner_names = key
    trig = {
        name: create_model(
            f"{name}Trigger",
            __base__=kind.params,
            __doc__=kind.summary,
            use=_use_field("trigger", name, kind.summary),
        )
        for name, kind in ((n, TRIGGERS.get(n)) for n in trig_names)
    }
    asm = {
        name: create_model(
            f"{name}Assemblage",
            __base__=kind.params,
            __doc__=kind.summary,
            use=_use_field("assemblage", name, kind.summary),
        )
        for name, kind in ((n, ASSEMBLAGES.get(n)) for n in asm_names if n != "__custom__")
    }
    if "__custom__" in asm_names:
        members = {
            name: create_model(
                f"{name}Member",
                __base__=s.params,
                __doc__=s.summary,
                use=_use_field("motor schema", name, s.summary),
                gain=(Gain, param(1.0, "the member's weight in the sum")),
            )
            for name, s in ((n, SCHEMAS.get(n)) for n in schema_names)
        }
        member_union = _tagged_union(members, _use_tag)
        asm["__custom__"] = create_model(
            "CustomAssemblage",
            __base__=Effects,
            __doc__="An assemblage written out: an explicit weighted sum of motor schemas.",
            schemas=(
                Annotated[list[member_union], Field(min_length=1)],
                param(
                    ..., "the members: each a motor schema with 'use', 'gain' and its parameters"
                ),
            ),
        )
    trigger_union = _tagged_union(trig, _use_tag)
    asm_union = _tagged_union(asm, _assemblage_tag)
    kinds = {name: COORDINATORS.get(name).params for name in learner_names}
    learner_union = _tagged_union(kinds, _learner_tag)
    learn = create_model(
        "Learn",
        __base__=LearnModel,
        __doc__=LearnModel.__doc__,
        learners=(
            Annotated[dict[Name, learner_union], Field(min_length=1)] | None,
            LearnModel.model_fields["learners"],
        ),
    )
    return create_model(
        "Mission",
        __base__=MissionBase,
        __doc__="An ethogram mission file.",
        triggers=(dict[Name, trigger_union], param({}, "named perceptual triggers")),
        assemblages=(dict[Name, asm_union], param({}, "named behavioural assemblages")),
        learn=(learn | None, MissionBase.model_fields["learn"]),
    )


def _all_kinds() -> _Kinds:
    return (
        tuple(TRIGGERS.names()),
        (*ASSEMBLAGES.names(), "__custom__"),
        tuple(SCHEMAS.names()),
        tuple(n for n, kind in COORDINATORS.items() if kind.params is not None),
    )


def _kinds_used(data: Any, every: _Kinds) -> _Kinds | None:
    """The ``use`` names the library entries of the document ``data`` name, union by union (in
    the registries' order), or None when any entry's is missing, unknown or not where a mapping
    should be: such a document is validated by the whole model, whose messages list every name."""
    if not isinstance(data, dict):
        return None
    trig_all, asm_all, schema_all, learner_all = (set(names) for names in every)
    trig: set[str] = set()
    asm: set[str] = set()
    schemas: set[str] = set()
    learners: set[str] = set()

    def entries(value: Any) -> Any:
        return value.values() if isinstance(value, dict) else None

    decls = entries(data.get("triggers", {}))
    if decls is None:
        return None
    for d in decls:
        u = d.get("use") if isinstance(d, dict) else None
        if not isinstance(u, str) or u not in trig_all:
            return None
        trig.add(u)
    decls = entries(data.get("assemblages", {}))
    if decls is None:
        return None
    for d in decls:
        if not isinstance(d, dict):
            return None
        tag = _assemblage_tag(d)
        if tag is None or tag not in asm_all:
            return None
        asm.add(tag)
        if tag == "__custom__":
            members = d["schemas"]
            if not isinstance(members, list):
                return None
            for m in members:
                u = m.get("use") if isinstance(m, dict) else None
                if not isinstance(u, str) or u not in schema_all:
                    return None
                schemas.add(u)
    learn = data.get("learn")
    if isinstance(learn, dict) and "learners" in learn:
        decls = entries(learn["learners"])
        if decls is None:
            return None
        for d in decls:
            tag = _learner_tag(d) if isinstance(d, dict) else None
            if tag is None or tag not in learner_all:
                return None
            learners.add(tag)
    elif learn is not None and not isinstance(learn, dict):
        return None
    used = (trig, asm, schemas, learners)
    return tuple(  # type: ignore[return-value]
        tuple(n for n in names if n in u) for names, u in zip(every, used, strict=True)
    )


def mission_model(data: Any = None) -> type[BaseModel]:
    """The pydantic model of a mission file for the entries registered now.

    Given the parsed document ``data``, the model of that document: its unions hold only the
    library entries the document names, so its validator compiles in a fraction of the time
    the whole library's takes (a command pays for the entries its mission uses) and validates
    the document exactly as the whole model does (each entry is checked by its own entry's
    model either way). A document with an entry whose ``use`` is missing or unknown gets the
    whole model, and its messages."""
    every = _all_kinds()
    if data is not None:
        used = _kinds_used(data, every)
        if used is not None:
            return _mission_model(used)
    return _mission_model(every)


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a mission file, generated from :func:`mission_model`,
    the model the loader validates with (so the two cannot drift). Editors use it through a
    ``# yaml-language-server: $schema=...`` line. It checks types, keys and ranges; names,
    guards and the FSA graph are checked by ``ethogram validate`` only."""
    schema = mission_model().model_json_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        **schema,
    }
