"""The world: a pymunk space, agents, obstacles and obstacle fields, roads, sensors, the Percept an
agent sees each tick, and the tick loop. Nothing here knows about missions."""

from ethogram.sim.loop import Controller, Outcome, TickObserver, run_ticks
from ethogram.sim.obstacles import CoverageError, Disc, ObstacleIndex, Polygon, Segment, fill_region
from ethogram.sim.percept import Percept, Sensed
from ethogram.sim.roads import Road, RoadPoint
from ethogram.sim.world import (
    AgentSpec,
    AgentState,
    Event,
    FieldSpec,
    ObjectSpec,
    SensorSpec,
    World,
    WorldSpec,
)

__all__ = [
    "AgentSpec",
    "AgentState",
    "Controller",
    "CoverageError",
    "Disc",
    "Event",
    "FieldSpec",
    "ObjectSpec",
    "ObstacleIndex",
    "Outcome",
    "Percept",
    "Polygon",
    "Road",
    "RoadPoint",
    "Segment",
    "Sensed",
    "SensorSpec",
    "TickObserver",
    "World",
    "WorldSpec",
    "fill_region",
    "run_ticks",
]
