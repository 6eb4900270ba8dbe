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

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, WithJsonSchema, model_validator
from pydantic_core import PydanticCustomError

if TYPE_CHECKING:
    from ethogram.sim.roads import Road

__all__ = [
    "BuildContext",
    "ClassRef",
    "Count",
    "Flag",
    "Fraction",
    "Location",
    "Name",
    "NonNegative",
    "Params",
    "Positive",
    "Real",
    "Ref",
    "Targeted",
    "Vec2",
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


Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Fraction = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]
Count = Annotated[int, Field(strict=True, ge=0)]
Name = Annotated[str, Field(strict=True, min_length=1)]
#: A boolean: only ``true`` or ``false`` (pydantic's lax mode would take ``"yes"``, ``"off"``, 1).
Flag = Annotated[bool, Field(strict=True)]
Vec2 = tuple[Real, Real]


def _location(v: Any) -> tuple[float, float] | str:
    if isinstance(v, str) and v:
        return v
    if (
        isinstance(v, (list, tuple))
        and len(v) == 2
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
        and all(math.isfinite(c) for c in v)
    ):
        return (float(v[0]), float(v[1]))
    raise PydanticCustomError("location", "expected a position [x, y] (m) or a place name")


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


def param(default: Any = ..., description: str = "", unit: str | None = None, **kw: Any) -> Any:
    """A parameter field with a description and an optional unit shown in docs and JSON Schema."""
    extra = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **kw)


class Params(BaseModel):
    """Base of every parameter model: unknown keys are errors, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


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
