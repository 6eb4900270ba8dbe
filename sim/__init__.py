"""The world: the port every world implements and its registry of backends, the pymunk world
(agents, obstacles and obstacle fields, roads, sensors), the IR-SIM world, drives, the Percept an
agent sees each tick, and the tick loop. Nothing here knows about missions."""

# The names below load on first use (PEP 562), so importing one light module of the layer
# (``ethogram.sim.errors``, ``ethogram.sim.rng``) does not import pymunk and shapely.
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ethogram.sim.drive import DifferentialDrive
    from ethogram.sim.loop import Controller, Outcome, TickObserver, run_ticks
    from ethogram.sim.obstacles import (
        CoverageError,
        Disc,
        ObstacleIndex,
        Polygon,
        Segment,
        fill_region,
    )
    from ethogram.sim.percept import Percept, Sensed
    from ethogram.sim.port import WORLDS, WorldPort, make_world, world_backend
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

_WHERE = {
    "DifferentialDrive": "drive",
    "Controller": "loop",
    "Outcome": "loop",
    "TickObserver": "loop",
    "run_ticks": "loop",
    "CoverageError": "obstacles",
    "Disc": "obstacles",
    "ObstacleIndex": "obstacles",
    "Polygon": "obstacles",
    "Segment": "obstacles",
    "fill_region": "obstacles",
    "Percept": "percept",
    "Sensed": "percept",
    "WORLDS": "port",
    "WorldPort": "port",
    "make_world": "port",
    "world_backend": "port",
    "Road": "roads",
    "RoadPoint": "roads",
    "AgentSpec": "world",
    "AgentState": "world",
    "Event": "world",
    "FieldSpec": "world",
    "ObjectSpec": "world",
    "SensorSpec": "world",
    "World": "world",
    "WorldSpec": "world",
}

__all__ = [
    "WORLDS",
    "AgentSpec",
    "AgentState",
    "Controller",
    "CoverageError",
    "DifferentialDrive",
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
    "WorldPort",
    "WorldSpec",
    "fill_region",
    "make_world",
    "run_ticks",
    "world_backend",
]


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'ethogram.sim' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"ethogram.sim.{module}"), name)
    globals()[name] = value
    return value
