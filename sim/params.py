"""Typed parameters for library entries (motor schemas, triggers, assemblages) and world items.

Every entry declares its parameters as a pydantic model derived from :class:`Params`: types,
units, defaults and bounds in one place. The mission loader validates files with these models,
``ethogram schema`` prints them as JSON Schema and the reference docs list them, so the three
cannot drift apart.

Conventions:

- Numbers are strict: ``2`` and ``2.0`` are numbers, ``"2"`` and ``true`` are not; infinities
  and NaN are rejected.
- Booleans are strict too (:data:`Flag`): only ``true`` and ``false``, never ``"yes"``, ``"off"``
  or ``1``.
- Units go in ``json_schema_extra={"unit": ...}`` through :func:`param`; distances are metres,
  speeds metres per second, times seconds, angles degrees in files (radians inside).
- References to named things (an agent, a place, a road, a class) carry a :class:`Ref` marker in
  their metadata, so the loader can check them against the mission and suggest close names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, WithJsonSchema, model_validator
from pydantic_core import PydanticCustomError

if TYPE_CHECKING:
    from ethogram.sim.roads import Road

__all__ = [
    "MAX_COUNT",
    "MAX_DISTANCE",
    "MAX_DURATION",
    "MAX_GAIN",
    "MAX_MAGNITUDE",
    "MAX_RADIUS",
    "MAX_SPEED",
    "MAX_TICKS",
    "MIN_RADIUS",
    "Angle",
    "BuildContext",
    "ClassRef",
    "Coordinate",
    "Count",
    "Distance",
    "Duration",
    "Flag",
    "Fraction",
    "Gain",
    "Length",
    "Location",
    "Name",
    "NonNegative",
    "Params",
    "Positive",
    "Radius",
    "Real",
    "Ref",
    "Speed",
    "Targeted",
    "TickCount",
    "Vec2",
    "bounded",
    "param",
]


@dataclass(frozen=True, slots=True)
class Ref:
    """Marks a string parameter as the name of something defined elsewhere in the mission.

    ``kind`` is one of ``agent``, ``place``, ``road``, ``class``, ``target`` (an agent or an
    object) or ``trigger``. ``point_ok`` says a literal ``[x, y]`` is accepted instead of a name.
    """

    kind: str
    point_ok: bool = False


# -- limits ---------------------------------------------------------------------------------------
# Every number a mission holds is finite and within a range the physics and the geometry honour;
# docs/missions.md ("Limits") says why each is where it is.

#: Any number without a narrower range: beyond it, squares and sums lose all precision.
MAX_MAGNITUDE = 1e12
#: Coordinates and distances, m (100 km: ten times the largest world).
MAX_DISTANCE = 100_000.0
#: Radii of bodies and obstacles, m. The smallest is the contact slop (0.01 m): a smaller body
#: would sink into what it touches.
MIN_RADIUS = 0.01
MAX_RADIUS = 1000.0
#: Speeds, m/s.
MAX_SPEED = 1000.0
#: Durations, s (about 116 days).
MAX_DURATION = 10_000_000.0
#: Gains of motor schemas (MissionLab's are between 0 and 2; the sum is clipped to 1 anyway).
MAX_GAIN = 1000.0
#: Tick limits of a run or a scenario.
MAX_TICKS = 10_000_000
#: Counts in ticks of filters and timers (debounce, persistence).
MAX_COUNT = 1_000_000


def bounded(
    kind: type = float,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> Any:
    """A strict, finite number type with bounds (shown in messages, JSON Schema and docs)."""
    if kind is int:
        return Annotated[int, Field(strict=True, ge=ge, gt=gt, le=le, lt=lt)]
    return Annotated[float, Field(strict=True, allow_inf_nan=False, ge=ge, gt=gt, le=le, lt=lt)]


Real = bounded(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)
Positive = bounded(gt=0, le=MAX_MAGNITUDE)
NonNegative = bounded(ge=0, le=MAX_MAGNITUDE)
Fraction = bounded(ge=0, le=1)
Count = bounded(int, ge=0, le=10**9)
#: A position's coordinate, m.
Coordinate = bounded(ge=-MAX_DISTANCE, le=MAX_DISTANCE)
#: A distance that may be 0 (a tolerance, a margin), m.
Distance = bounded(ge=0, le=MAX_DISTANCE)
#: A distance that must be positive (a range, a width), m.
Length = bounded(gt=0, le=MAX_DISTANCE)
#: The radius of a body or an obstacle, m.
Radius = bounded(ge=MIN_RADIUS, le=MAX_RADIUS)
#: A speed, m/s.
Speed = bounded(gt=0, le=MAX_SPEED)
#: A time, s.
Duration = bounded(ge=0, le=MAX_DURATION)
#: The gain of a motor schema.
Gain = bounded(ge=-MAX_GAIN, le=MAX_GAIN)
#: An angle, degrees.
Angle = bounded(ge=-360, le=360)
#: A tick of a run (0 is the first).
TickCount = bounded(int, ge=0, le=MAX_TICKS)
Name = Annotated[str, Field(strict=True, min_length=1)]
#: A boolean: only ``true`` or ``false`` (pydantic's lax mode would take ``"yes"``, ``"off"``, 1).
Flag = Annotated[bool, Field(strict=True)]
Vec2 = tuple[Coordinate, Coordinate]


def _location(v: Any) -> tuple[float, float] | str:
    if isinstance(v, str) and v:
        return v
    if (
        isinstance(v, (list, tuple))
        and len(v) == 2
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
        and all(-MAX_DISTANCE <= c <= MAX_DISTANCE for c in v)  # False for nan
    ):
        return (float(v[0]), float(v[1]))
    raise PydanticCustomError(
        "location",
        f"expected a position [x, y] (m, each within +-{MAX_DISTANCE:g}) or a place name",
    )


#: A position: ``[x, y]`` in metres or the name of a place of the world.
Location = Annotated[
    Any,
    PlainValidator(_location),
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
                {"type": "string", "minLength": 1},
            ],
            "description": "a position [x, y] in m, or the name of a place",
        }
    ),
    Ref("place", True),
]
ClassRef = Annotated[str, Field(strict=True, min_length=1), Ref("class")]


def param(
    default: Any = ...,
    description: str = "",
    unit: str | None = None,
    *,
    null: bool = True,
    **kw: Any,
) -> Any:
    """A parameter field with a description and an optional unit shown in docs and JSON Schema.

    ``null=False`` for a key that may be left out (default ``None``: not given) but, written,
    must hold a value: the JSON Schema then has no ``null`` for it, as the checks refuse one."""
    extra: Any = {"unit": unit} if unit else None
    if not null:

        def extra(schema: dict[str, Any]) -> None:
            kept = [s for s in schema.pop("anyOf", ()) if s.get("type") != "null"]
            if len(kept) == 1:
                schema.update(kept[0])
            elif kept:
                schema["anyOf"] = kept
            if unit:
                schema["unit"] = unit

    return Field(default, description=description, json_schema_extra=extra, **kw)


class Params(BaseModel):
    """Base of every parameter model: unknown keys are errors, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, defer_build=True)


class Targeted(Params):
    """Parameters that pick what to look at: a named agent or object, or the closest of a class.

    Give exactly one of ``target`` (a name) and ``class`` (a class of agents or objects).
    """

    target: Annotated[str | None, Ref("target")] = param(
        None, "name of the agent or object to look at"
    )
    class_: Annotated[str | None, Ref("class")] = param(
        None, "look at the closest sensed agent or object of this class", alias="class"
    )

    @model_validator(mode="after")
    def _one_target(self) -> Targeted:
        if (self.target is None) == (self.class_ is None):
            found = "neither" if self.target is None else "both"
            raise ValueError(f"give exactly one of 'target' (a name) and 'class', found {found}")
        return self

    def selector(self) -> tuple[bool, str]:
        """What these parameters pick, as ``(by_class, key)``: the sensed thing of a Percept
        ``p`` is ``p.closest(key)`` of the class when ``by_class``, else ``p.find(key)`` of the
        target's name (:meth:`Percept.lookup`, as the tick calls it). (Written out where it is
        used, so that a trigger or a schema calling it every tick runs straight into the
        Percept's own functions, without a function of its own around them.)"""
        if self.target is not None:
            return False, self.target
        assert self.class_ is not None
        return True, self.class_


@dataclass(frozen=True, slots=True)
class BuildContext:
    """What a library entry's builder knows besides its parameters: the agent it is built for,
    the world's named places and roads, and ``salt``, a stable key for this instance (counter-based
    noise mixes it in, so two noise schemas of one agent draw different directions)."""

    agent: str
    places: Mapping[str, tuple[float, float]]
    roads: Mapping[str, Road]
    salt: int = 0

    def point(self, loc: tuple[float, float] | str) -> tuple[float, float]:
        """A location as coordinates: a literal ``[x, y]`` or a named place."""
        if isinstance(loc, str):
            return self.places[loc]
        return (float(loc[0]), float(loc[1]))

    def road(self, name: str) -> Road:
        return self.roads[name]
