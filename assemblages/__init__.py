"""Motor schemas (pure functions of a Percept), their registry, assemblages as weighted sums, and
the standard assemblage library (GoTo, MoveTo, Follow, MoveAway, Wander, Intercept, FollowRoad,
Stop, Terminate, PickUp, Drop)."""

from ethogram.assemblages import schemas as _schemas  # noqa: F401  (registers the schemas)
from ethogram.assemblages.assemblage import Assemblage, Effects, effect_requests
from ethogram.assemblages.base import SCHEMAS, ZERO, MotorSchema, SchemaFn, Vector, motor_schema
from ethogram.assemblages.library import ASSEMBLAGES, AssemblageKind, Member, assemblage_kind

__all__ = [
    "ASSEMBLAGES",
    "SCHEMAS",
    "ZERO",
    "Assemblage",
    "AssemblageKind",
    "Effects",
    "Member",
    "MotorSchema",
    "SchemaFn",
    "Vector",
    "assemblage_kind",
    "effect_requests",
    "motor_schema",
]
