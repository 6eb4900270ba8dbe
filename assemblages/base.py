"""Motor schemas as registry entries.

A motor schema is a vector field over what the robot perceives: a pure function from a
:class:`~ethogram.sim.Percept` to a vector ``(x, y)``. Magnitudes are fractions of the agent's top
speed (1 is full speed); an assemblage sums its schemas' vectors times their gains, the sum is
clipped to length 1 and scaled by the agent's ``max_speed``.

An entry pairs a parameter model (:class:`~ethogram.sim.params.Params`) with a *builder* that
binds validated parameters once and returns the per-tick function, so the tick does no parameter
lookups. ``reach`` says how far beyond the agent's surface the schema looks for obstacles (m);
the world's obstacle index is built to answer that.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from ethogram.sim.params import BuildContext, Params
from ethogram.sim.percept import Percept
from ethogram.sim.registry import Registry

__all__ = ["SCHEMAS", "ZERO", "MotorSchema", "SchemaFn", "Vector", "motor_schema"]

Vector = tuple[float, float]
SchemaFn = Callable[[Percept], Vector]
ZERO: Vector = (0.0, 0.0)

P = TypeVar("P", bound=Params)


@dataclass(frozen=True, slots=True)
class MotorSchema:
    """A registered motor schema: its ``name``, parameter model, builder and documentation."""

    name: str
    params: type[Params]
    build: Callable[[Params, BuildContext], SchemaFn]
    doc: str
    reach: Callable[[Params], float]

    @property
    def summary(self) -> str:
        return self.doc.strip().splitlines()[0] if self.doc.strip() else ""


#: Every motor schema by name (built-ins and plugins).
SCHEMAS: Registry[MotorSchema] = Registry("motor schema")


def _no_reach(_: Params) -> float:
    return 0.0


def motor_schema(
    name: str,
    params: type[P],
    *,
    reach: Callable[[P], float] | None = None,
    source: str | None = None,
) -> Callable[[Callable[[P, BuildContext], SchemaFn]], Callable[[P, BuildContext], SchemaFn]]:
    """Register the decorated builder as motor schema ``name`` with parameter model ``params``.

    The builder's docstring is the schema's documentation: say what it computes (the formula),
    its parameters with units and defaults, and when to use it.
    """

    def deco(
        build: Callable[[P, BuildContext], SchemaFn],
    ) -> Callable[[P, BuildContext], SchemaFn]:
        SCHEMAS.register(
            name,
            MotorSchema(
                name=name,
                params=params,
                build=build,  # type: ignore[arg-type]
                doc=inspect.cleandoc(build.__doc__ or ""),
                reach=reach or _no_reach,  # type: ignore[arg-type]
            ),
            source=source,
        )
        return build

    return deco
