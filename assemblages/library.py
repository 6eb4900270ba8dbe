"""The standard assemblage library, with MissionLab's default gains.

A library assemblage is a template: its member schemas, each with a default gain and defaults for
its parameters. In a mission, ``use: GoTo`` picks a template and the other keys override its
parameters, MissionLab's ``%param`` style: ``<prefix>_gain`` for a member's gain and
``<prefix>_<parameter>`` for its parameters (``avoid_obstacle_sphere``), except the few promoted to
plain names (``goal``, ``target``, ``class``, ``road``). Every assemblage also takes the
:class:`~ethogram.assemblages.assemblage.Effects` keys.

Members as ``schema (prefix: default gain; parameter defaults)``:

- GoTo: move_to_goal (goal: 1.0), avoid_obstacles (avoid_obstacle: 1.0; sphere 3.0,
  margin 0.5), noise (wander: 0.0), avoid_agents (avoid_agent: 0.0)
- MoveTo: move_to_target (move_to: 1.0), avoid_obstacles (1.0; 3.0, 0.5), noise (0.0)
- Follow: move_to_target (1.0), avoid_obstacles (0.5; sphere 1.2, margin 0.3), noise (0.0)
- MoveAway: move_away (1.0), avoid_obstacles (0.33; sphere 0.5, margin 0.3), noise (0.1)
- Wander: noise (0.8; persistence 10), avoid_obstacles (0.5), move_to_free_space
  (free_space: 0.8), avoid_agents (0.0)
- Explore: noise (0.6; persistence 150), avoid_obstacles (1.0; sphere 1.5, margin 0.3),
  move_to_free_space (0.8), avoid_past (past: 1.0; cells 2.0, radius 8.0), avoid_agents (0.0)
- Intercept: move_to_intercept (intercept: 1.0), avoid_obstacles (0.5; sphere 1.2,
  margin 0.3), noise (0.0)
- FollowRoad: stay_on_path (road: 1.0), avoid_obstacles (0.5; sphere 1.2, margin 0.3),
  avoid_agents (0.0), noise (0.0)
- Stop: stop
- Terminate: stop; ends the agent (``end_agent: true``), may ``detonate`` and ``end_scenario``
- PickUp: stop; picks up the nearest object of class ``pickup``
- Drop: stop; puts down what the agent carries
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError, create_model, model_validator

from ethogram.assemblages.assemblage import Assemblage, Effects, effect_requests
from ethogram.assemblages.base import SCHEMAS
from ethogram.sim.params import BuildContext, ClassRef, Gain, Params, Targeted, param
from ethogram.sim.registry import Registry, current_source

__all__ = [
    "ASSEMBLAGES",
    "AssemblageKind",
    "Member",
    "assemblage_kind",
    "build_custom",
    "member_reach",
]

_TARGET_FIELDS = ("target", "class_")


@dataclass(frozen=True, slots=True)
class Member:
    """One member of a template: a motor ``schema``, the key ``prefix`` of its parameters in the
    assemblage, its default ``gain``, defaults for its parameters, and the parameters ``promote``d
    to plain (unprefixed) keys."""

    schema: str
    prefix: str
    gain: float
    defaults: Mapping[str, Any] = field(default_factory=dict)
    promote: tuple[str, ...] = ()


class AssemblageKind:
    """A registered assemblage template and its generated flat parameter model.

    ``params`` is made from the members' schemas when it is first needed (``make()``): a
    command pays for the models of the templates its mission uses, not the whole library's.
    A plugin's template makes it as it registers, so its mistakes show when it loads."""

    __slots__ = ("_made", "_make", "doc", "members", "name")

    def __init__(
        self, name: str, doc: str, members: tuple[Member, ...], make: Callable[[], type[Params]]
    ) -> None:
        self.name = name
        self.doc = doc
        self.members = members
        self._make = make
        self._made: type[Params] | None = None

    def __repr__(self) -> str:
        return f"AssemblageKind({self.name!r}, members={[m.schema for m in self.members]})"

    @property
    def params(self) -> type[Params]:
        """The flat parameter model: each member's ``<prefix>_gain``, its parameters under
        their keys, and the :class:`~ethogram.assemblages.assemblage.Effects` keys."""
        if self._made is None:
            made = self._make()
            if self._made is None:  # another thread may have made it meanwhile: one model
                self._made = made
        return self._made

    @property
    def summary(self) -> str:
        return self.doc.strip().splitlines()[0] if self.doc.strip() else ""

    def member_params(self, pr: Params) -> list[tuple[Member, Params, float]]:
        """Each member with its schema's validated parameters and its gain, from flat params."""
        values = dict(pr)  # the fields by name, as they are (a dump would compile a serializer)
        out = []
        for m in self.members:
            schema = SCHEMAS.get(m.schema)
            kw = {}
            for fname in schema.params.model_fields:
                shared = fname in _TARGET_FIELDS and issubclass(schema.params, Targeted)
                if shared or fname in m.promote:
                    kw[fname] = values[fname]
                else:
                    kw[fname] = values[_flat_key(m, fname, schema.params.model_fields[fname].alias)]
            out.append((m, schema.params.model_validate(kw), values[f"{m.prefix}_gain"]))
        return out

    def build(
        self,
        pr: Params,
        label: str,
        context: Callable[[int], BuildContext],
        members_params: Sequence[tuple[Member, Params, float]] | None = None,
    ) -> Assemblage:
        """The runnable assemblage for validated ``pr``; ``context(i)`` gives member ``i``'s
        build context. ``members_params``: :meth:`member_params` of ``pr`` if already known
        (a runtime builds the same assemblage for many agents)."""
        if members_params is None:
            members_params = self.member_params(pr)
        members = []
        for i, (m, mp, gain) in enumerate(members_params):
            if gain == 0.0:
                continue
            members.append((m.schema, SCHEMAS.get(m.schema).build(mp, context(i)), gain))
        assert isinstance(pr, Effects)
        return Assemblage(label, members, effect_requests(pr, label))

    def reach(self, pr: Params) -> float:
        """How far (m) beyond the agent's surface the members with a non-zero gain look."""
        return max(
            (member_reach(m.schema, mp) for m, mp, g in self.member_params(pr) if g != 0.0),
            default=0.0,
        )


def _flat_key(m: Member, fname: str, alias: str | None) -> str:
    """A member parameter's key in the flat model: ``<prefix>_<name>`` (the alias if any)."""
    return f"{m.prefix}_{alias or fname}"


def member_reach(schema: str, pr: Params) -> float:
    return SCHEMAS.get(schema).reach(pr)


#: Every assemblage template by name (built-ins and plugins).
ASSEMBLAGES: Registry[AssemblageKind] = Registry("assemblage")


class _TargetedEffects(Targeted, Effects):
    pass


def assemblage_kind(
    name: str,
    doc: str,
    members: Sequence[Member],
    *,
    effect_defaults: Mapping[str, Any] | None = None,
    required: Mapping[str, Any] | None = None,
    source: str | None = None,
) -> AssemblageKind:
    """Define and register an assemblage template (see the module docstring).

    ``effect_defaults`` changes the defaults of :class:`Effects` keys (Terminate's ``end_agent``);
    ``required`` makes keys mandatory, as ``{key: (type, description)}``.
    """
    members = tuple(members)
    made: list[AssemblageKind] = []

    def make() -> type[Params]:
        return _flat_model(name, doc, members, made[0], effect_defaults, required)

    kind = AssemblageKind(name, inspect.cleandoc(doc), members, make)
    made.append(kind)
    ASSEMBLAGES.register(name, kind, source=source)
    if (source or current_source()) != "ethogram":
        kind.params  # noqa: B018  (a plugin's model now: its mistakes show as it loads)
    return kind


def _flat_model(
    name: str,
    doc: str,
    members: Sequence[Member],
    kind: AssemblageKind,
    effect_defaults: Mapping[str, Any] | None,
    required: Mapping[str, Any] | None,
) -> type[Params]:
    """The flat parameter model of the template ``kind`` (see :func:`assemblage_kind`)."""
    targeted = any(issubclass(SCHEMAS.get(m.schema).params, Targeted) for m in members)
    fields: dict[str, Any] = {}
    for m in members:
        schema = SCHEMAS.get(m.schema)
        fields[f"{m.prefix}_gain"] = (
            Gain,
            param(m.gain, f"gain of the {m.schema} member"),
        )
        for fname, finfo in schema.params.model_fields.items():
            if fname in _TARGET_FIELDS and issubclass(schema.params, Targeted):
                continue
            key = fname if fname in m.promote else _flat_key(m, fname, finfo.alias)
            if key in fields:
                continue
            fi = copy.copy(finfo)
            if key != fname:
                fi.alias = fi.validation_alias = fi.serialization_alias = None
            if fname in m.defaults:
                fi.default = m.defaults[fname]
            fi.description = f"{m.schema}: {finfo.description}" if finfo.description else None
            fields[key] = (finfo.annotation, fi)
    for key, value in (effect_defaults or {}).items():
        fi = copy.copy(Effects.model_fields[key])
        fi.default = value
        fields[key] = (Effects.model_fields[key].annotation, fi)
    for key, (typ, desc) in (required or {}).items():
        fields[key] = (typ, param(..., desc))
    base = _TargetedEffects if targeted else Effects

    def _members_valid(pr: Params) -> Params:
        # A member schema's own cross-field rules (avoid_past's radius against its cells) hold
        # for the flat parameters too: checked when the file is, not when the run is built.
        try:
            kind.member_params(pr)
        except ValidationError as e:
            raise ValueError("; ".join(_plain(err) for err in e.errors())) from None
        return pr

    return create_model(
        f"{name}Params",
        __base__=base,
        __doc__=doc,
        __validators__={"_members_valid": model_validator(mode="after")(_members_valid)},
        **fields,
    )


def _plain(err: Any) -> str:
    msg = str(err.get("msg", ""))
    return msg.removeprefix("Value error, ")


def build_custom(
    schemas: Sequence[tuple[str, Params, float]],
    fx: Effects,
    label: str,
    context: Callable[[int], BuildContext],
) -> Assemblage:
    """An assemblage from an explicit list of ``(schema name, params, gain)``."""
    members = [
        (name, SCHEMAS.get(name).build(pr, context(i)), gain)
        for i, (name, pr, gain) in enumerate(schemas)
        if gain != 0.0
    ]
    return Assemblage(label, members, effect_requests(fx, label))


_AVOID_CLOSE = {"sphere": 1.2, "safety_margin": 0.3}
_AVOID_WIDE = {"sphere": 3.0, "safety_margin": 0.5}

assemblage_kind(
    "GoTo",
    """Go to a fixed goal, avoiding obstacles.

    move_to_goal toward ``goal`` (gain 1.0), avoid_obstacles (1.0; sphere 3.0 m, margin 0.5 m),
    noise (``wander_gain`` 0.0, persistence 10 ticks), avoid_agents (``avoid_agent_gain`` 0.0).
    Pair with ``AtGoal`` to leave the state on arrival.
    """,
    [
        Member("move_to_goal", "goal", 1.0, promote=("goal",)),
        Member("avoid_obstacles", "avoid_obstacle", 1.0, _AVOID_WIDE),
        Member("noise", "wander", 0.0),
        Member("avoid_agents", "avoid_agent", 0.0),
    ],
)
assemblage_kind(
    "MoveTo",
    """Move to the sensed ``target`` or the closest sensed thing of a ``class``.

    move_to_target (``move_to_gain`` 1.0), avoid_obstacles (1.0; sphere 3.0 m, margin 0.5 m),
    noise (0.0). Pair with ``Near`` to act on arrival.
    """,
    [
        Member("move_to_target", "move_to", 1.0),
        Member("avoid_obstacles", "avoid_obstacle", 1.0, _AVOID_WIDE),
        Member("noise", "wander", 0.0),
    ],
)
assemblage_kind(
    "Follow",
    """Follow a sensed ``target`` (or the closest of a ``class``), keeping close to obstacles.

    As MoveTo with avoid_obstacles at 0.5 (sphere 1.2 m, margin 0.3 m).
    """,
    [
        Member("move_to_target", "move_to", 1.0),
        Member("avoid_obstacles", "avoid_obstacle", 0.5, _AVOID_CLOSE),
        Member("noise", "wander", 0.0),
    ],
)
assemblage_kind(
    "MoveAway",
    """Move away from a sensed ``target`` or from everything of a ``class``.

    move_away (1.0; sphere 10 m), avoid_obstacles (0.33; sphere 0.5 m, margin 0.3 m), noise (0.1).
    """,
    [
        Member("move_away", "move_away", 1.0),
        Member("avoid_obstacles", "avoid_obstacle", 0.33, {"sphere": 0.5, "safety_margin": 0.3}),
        Member("noise", "wander", 0.1),
    ],
)
assemblage_kind(
    "Wander",
    """Wander: a persistent random direction, kept clear of obstacles and toward free space.

    noise (``wander_gain`` 0.8, persistence 10 ticks), avoid_obstacles (0.5; sphere 3.0 m,
    margin 0.5 m), move_to_free_space (``free_space_gain`` 0.8; probe 3.0 m), avoid_agents (0.0).
    MissionLab's Wander, with its defaults: a random walk that stays near where it started
    (about 10 m from it after 2 minutes at 1 m/s). To search a region use Explore.
    """,
    [
        Member("noise", "wander", 0.8),
        Member("avoid_obstacles", "avoid_obstacle", 0.5, _AVOID_WIDE),
        Member("move_to_free_space", "free_space", 0.8),
        Member("avoid_agents", "avoid_agent", 0.0),
    ],
)
assemblage_kind(
    "Explore",
    """Explore: cover ground, avoiding obstacles and the places already visited.

    noise (``wander_gain`` 0.6, ``wander_persistence`` 150 ticks), avoid_obstacles (1.0; sphere
    1.5 m, margin 0.3 m), move_to_free_space (``free_space_gain`` 0.8; probe 3.0 m), avoid_past
    (``past_gain`` 1.0; cells 2.0 m, radius 8.0 m, saturation 10 ticks), avoid_agents (0.0).
    Where Wander (MissionLab's) is a random walk that stays near its start, Explore keeps a
    heading (free space straight ahead, a direction held for 150 ticks) and turns away from
    where it has been: in two minutes at 1 m/s in a 20 m world it crosses the world and comes
    within 5 m of nearly all of it, where Wander gets 10 m from its start and near half of it
    (the coverage tables in docs/missions.md say what each parameter does).
    """,
    [
        Member("noise", "wander", 0.6, {"persistence": 150}),
        Member("avoid_obstacles", "avoid_obstacle", 1.0, {"sphere": 1.5, "safety_margin": 0.3}),
        Member("move_to_free_space", "free_space", 0.8),
        Member("avoid_past", "past", 1.0, {"cell": 2.0, "radius": 8.0}),
        Member("avoid_agents", "avoid_agent", 0.0),
    ],
)
assemblage_kind(
    "Intercept",
    """Intercept a moving ``target``: head for where it can be met, avoiding obstacles.

    move_to_intercept (``intercept_gain`` 1.0; aim ``collision_course``), avoid_obstacles (0.5;
    sphere 1.2 m, margin 0.3 m), noise (0.0). With no intercept point the agent moves straight
    along its heading (the paper's INTERCEPT).
    """,
    [
        Member("move_to_intercept", "intercept", 1.0),
        Member("avoid_obstacles", "avoid_obstacle", 0.5, _AVOID_CLOSE),
        Member("noise", "wander", 0.0),
    ],
)
assemblage_kind(
    "FollowRoad",
    """Drive along a ``road`` in the order of its points, stopping at its end.

    stay_on_path (``road_gain`` 1.0), avoid_obstacles (0.5; sphere 1.2 m, margin 0.3 m),
    avoid_agents (0.0), noise (0.0).
    """,
    [
        Member("stay_on_path", "road", 1.0, promote=("road",)),
        Member("avoid_obstacles", "avoid_obstacle", 0.5, _AVOID_CLOSE),
        Member("avoid_agents", "avoid_agent", 0.0),
        Member("noise", "wander", 0.0),
    ],
)
assemblage_kind("Stop", "Stand still (the zero vector).", [Member("stop", "stop", 1.0)])
assemblage_kind(
    "Terminate",
    """End the agent: it stops and no longer acts (``end_agent``, default true).

    ``detonate: R`` blows it up, destroying every agent whose surface is within R m;
    ``end_scenario: true`` ends the run. The paper's TERMINATE does both.
    """,
    [Member("stop", "stop", 1.0)],
    effect_defaults={"end_agent": True},
)
assemblage_kind(
    "PickUp",
    """Stop and pick up the nearest free object of class ``pickup`` within ``pickup_reach`` m.""",
    [Member("stop", "stop", 1.0)],
    required={"pickup": (ClassRef, "the class of object to pick up")},
)
assemblage_kind(
    "Drop",
    """Stop and put down what the agent carries; near its delivery point it counts as delivered.""",
    [Member("stop", "stop", 1.0)],
    effect_defaults={"drop": True},
)
