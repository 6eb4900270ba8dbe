"""The Percept: everything one agent knows at one tick.

Motor schemas and perceptual triggers are functions of a :class:`Percept` and nothing else: they
never see pymunk or the simulator's ground truth. What an agent knows:

- its own pose and motion (proprioception, exact): position ``x, y`` (m), ``heading`` (rad, the
  direction it last moved in, counter-clockwise from +x), velocity ``vx, vy`` (m/s), distance
  travelled ``odometer`` (m), what it is ``carrying``;
- what its range sensor reports this tick (:class:`Sensed`): other agents with noisy positions
  and velocities estimated from their tracks (``sensed``, found through the world's grid of
  agents, :mod:`ethogram.sim.sensing`), and objects such as cans to forage (``objects()``);
- the obstacles near it (:meth:`Percept.obstacles`), from whatever its world knows (the pymunk
  world: the prior map's grid index; :meth:`ethogram.sim.port.WorldPort.obstacles_near`);
- the map: named ``roads`` and ``places``;
- the clock: ``tick`` (since the run started), sim time ``t`` (s), ``dt`` (s per tick).

One Percept object per agent is reused and refreshed every tick; caches are cleared then.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ethogram.sim.roads import Road

#: The world's answer to "the obstacles near (x, y)": ``(qx, qy, d)`` tuples.
ObstaclesNear = Callable[[float, float], list[tuple[float, float, float]]]

__all__ = ["Percept", "Sensed"]


class Sensed:
    """One thing the sensor reports: an agent or an object, as seen this tick.

    ``x, y`` is the sensed position (m, with the sensor's noise), ``distance`` its distance from the
    observer's centre (m), ``radius`` its size (m), ``kind`` its class (``tank``, ``can``...).
    ``velocity`` is estimated from the track (the change of sensed position over the last
    ``track`` detections); it is ``None`` until the track is full. Objects do not move: their
    velocity is ``(0, 0)``. ``carrying`` is what a sensed agent visibly carries (the object's
    name and class, as its own Percept's ``carrying``), ``None`` for a ghost reading or an
    object.
    """

    __slots__ = (
        "_vel",
        "_vel_tick",
        "carrier",
        "detected",
        "distance",
        "ghost",
        "is_agent",
        "kind",
        "name",
        "radius",
        "tick",
        "track",
        "velocity_of",
        "x",
        "y",
    )

    def __init__(self, name: str, kind: str, radius: float, is_agent: bool, track: int) -> None:
        self.name = name
        self.kind = kind
        self.radius = radius
        self.is_agent = is_agent
        self.x = 0.0
        self.y = 0.0
        self.distance = math.inf
        self.detected = False
        self.tick = -1
        self.track: deque[tuple[float, float, float]] = deque(maxlen=max(2, track + 1))
        self._vel: tuple[float, float] | None = None
        self._vel_tick = -2
        #: The sensed agent's own Percept (None for an object): what it carries is visible.
        self.carrier: Percept | None = None
        #: This tick's report is a ghost reading (a sensor with ``ghost`` > 0), not the agent.
        self.ghost = False

    @property
    def carrying(self) -> tuple[str, str] | None:
        """What the sensed agent carries this tick (name, class), or ``None``: it carries
        nothing, it is an object, or the report is a ghost reading."""
        c = self.carrier
        if c is None or self.ghost:
            return None
        return c.carrying

    @property
    def velocity(self) -> tuple[float, float] | None:
        """Estimated velocity (m/s) from the oldest and newest track samples, or ``None``."""
        if not self.is_agent:
            return (0.0, 0.0)
        if self._vel_tick != self.tick:
            tr = self.track
            if len(tr) < tr.maxlen:  # a full window: short baselines amplify noise
                self._vel = None
            else:
                t0, x0, y0 = tr[0]
                t1, x1, y1 = tr[-1]
                span = t1 - t0
                self._vel = ((x1 - x0) / span, (y1 - y0) / span) if span > 0 else None
            self._vel_tick = self.tick
        return self._vel

    @property
    def last_speed(self) -> float | None:
        """Speed (m/s) over the last two detections, or ``None``: without the track's smoothing,
        so it tells at once that a target has stopped (noisy readings keep it above zero)."""
        if not self.is_agent:
            return 0.0
        tr = self.track
        if len(tr) < 2:
            return None
        t0, x0, y0 = tr[-2]
        t1, x1, y1 = tr[-1]
        return math.hypot(x1 - x0, y1 - y0) / (t1 - t0) if t1 > t0 else None

    def observe(self, x: float, y: float, distance: float, tick: int, t: float) -> None:
        """Record a detection: at ``(x, y)`` (m, world frame, as sensed), ``distance`` (m) from
        the observer, at ``tick`` and sim time ``t`` (s, the detection's time stamp; the track's
        velocity is measured against it). A world puts the record in the observer's
        ``percept.sensed`` too (the sensors of :mod:`ethogram.sim.sensing` do the same inline)."""
        self.x = x
        self.y = y
        self.distance = distance
        self.track.append((t, x, y))
        self.tick = tick
        self.detected = True

    def reset(self) -> None:
        """Forget every reading: the record looks as in a fresh world."""
        self.x = 0.0
        self.y = 0.0
        self.detected = False
        self.distance = math.inf
        self.tick = -1
        self.track.clear()
        self._vel = None
        self._vel_tick = -2
        self.ghost = False

    def __repr__(self) -> str:
        return f"Sensed({self.name!r}, x={self.x:.3f}, y={self.y:.3f}, detected={self.detected})"


class Percept:
    """What one agent knows at one tick (see the module docstring)."""

    __slots__ = (
        "_near",
        "_obstacles",
        "_obstacles_tick",
        "_sense_objects",
        "_sensed_objects",
        "agent",
        "carrying",
        "dt",
        "find",
        "heading",
        "index",
        "kind",
        "max_speed",
        "noise_key",
        "odometer",
        "outbox",
        "places",
        "radius",
        "roads",
        "sensed",
        "sensor_range",
        "stamp",
        "t",
        "tick",
        "velocity_of",
        "x",
        "y",
    )

    def __init__(
        self,
        *,
        agent: str,
        index: int,
        kind: str,
        radius: float,
        max_speed: float,
        dt: float,
        noise_key: int,
        sensor_range: float,
        obstacles_near: ObstaclesNear,
        roads: dict[str, Road],
        places: dict[str, tuple[float, float]],
        sense_objects: Any = None,
        velocity_of: Callable[[int], tuple[float, float]] | None = None,
    ) -> None:
        self.agent = agent
        self.index = index
        self.kind = kind
        self.radius = radius
        self.max_speed = max_speed
        self.dt = dt
        self.noise_key = noise_key
        self.sensor_range = sensor_range
        self._near = obstacles_near
        #: The world's answer to "agent i's own velocity" (None: it stands still).
        self.velocity_of = velocity_of
        self.roads = roads
        self.places = places
        self.tick = 0
        #: A tick counter that never restarts (not even when the world resets): per-tick caches
        #: key on it, so nothing computed in one scenario leaks into the next.
        self.stamp = 0
        self.t = 0.0
        self.x = 0.0
        self.y = 0.0
        self.heading = 0.0
        self.odometer = 0.0
        self.carrying: tuple[str, str] | None = None
        #: The agents the sensor reports this tick, by name, in file order. The records persist
        #: through the scenario (each keeps its target's track); the dict holds this tick's.
        self.sensed: dict[str, Sensed] = {}
        #: Effects the running assemblage requests this tick, applied by the world after all act.
        self.outbox: list[tuple[str, dict[str, Any]]] = []
        self._obstacles: list[tuple[float, float, float]] = []
        self._obstacles_tick = -1
        self._sensed_objects: dict[str, Sensed] | None = None
        self._sense_objects = sense_objects
        #: ``find(name)``: :meth:`lookup` as the tick calls it, ``sensed.get`` itself in a world
        #: without objects (the same answer, without a frame of its own). :attr:`sensed` is
        #: filled in place, never replaced.
        self.find: Callable[[str], Sensed | None] = (
            self.sensed.get if sense_objects is None else self.lookup
        )

    # -- own motion -------------------------------------------------------------------------
    @property
    def velocity(self) -> tuple[float, float]:
        """Own velocity in the world frame, m/s, as the world measures it (odometry, the body)."""
        f = self.velocity_of
        return (0.0, 0.0) if f is None else f(self.index)

    # -- sensing ----------------------------------------------------------------------------
    def lookup(self, name: str) -> Sensed | None:
        """The agent or object called ``name`` if the sensor detects it this tick, else ``None``."""
        s = self.sensed.get(name)
        if s is not None or self._sense_objects is None:
            return s
        return self.objects().get(name)

    def closest(self, kind: str) -> Sensed | None:
        """The nearest detected agent or object of class ``kind``, or ``None``."""
        best: Sensed | None = None
        for s in self.sensed.values():
            if s.kind == kind and (best is None or s.distance < best.distance):
                best = s
        if self._sense_objects is None:  # a world without objects
            return best
        for s in self.objects().values():
            if s.kind == kind and (best is None or s.distance < best.distance):
                best = s
        return best

    def agents(self) -> list[Sensed]:
        """All agents detected this tick, in file order."""
        return list(self.sensed.values())

    def objects(self) -> dict[str, Sensed]:
        """Objects (not agents) detected this tick, by name. Computed on first use in a tick."""
        objs = self._sensed_objects
        if objs is None:
            objs = self._sense_objects(self) if self._sense_objects is not None else {}
            self._sensed_objects = objs
        return objs

    def obstacles(self) -> list[tuple[float, float, float]]:
        """Nearest boundary points of the obstacles near the agent: ``(qx, qy, d)`` tuples.

        ``d`` is the distance (m) from the agent's centre to the obstacle's boundary. The list holds
        every obstacle within the world's obstacle reach (and possibly some farther ones); filter
        by ``d``. Computed once per tick, on first use.
        """
        if self._obstacles_tick == self.stamp:
            return self._obstacles
        out = self._near(self.x, self.y)
        self._obstacles = out
        self._obstacles_tick = self.stamp
        return out

    def request(self, effect: str, **params: Any) -> None:
        """Ask the world for an effect (``detonate``, ``end_agent``, ``end_scenario``, ``pickup``,
        ``drop``); the world applies requests after every agent has acted this tick."""
        self.outbox.append((effect, params))

    def __repr__(self) -> str:
        return (
            f"Percept({self.agent!r}, tick={self.tick}, x={self.x:.3f}, y={self.y:.3f}, "
            f"heading={math.degrees(self.heading):.1f}deg)"
        )
