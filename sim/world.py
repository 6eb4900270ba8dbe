"""The world: a pymunk space with agents, static obstacles, roads, places and objects.

How agents move: each agent is a dynamic circle body (infinite moment, so it never spins) pulled
by a kinematic *control body* through a ``PivotJoint`` with ``max_bias = 0`` and a bounded
``max_force`` (the agent's traction). The command is the control body's velocity; the solver
drags the agent after it with at most ``traction`` newtons, so contacts stay correct and nothing
tunnels (setting a dynamic body's velocity between steps sinks it into walls; kinematic agents
pass through them; see stack-notes, section 1.1).

Determinism: fixed ``dt``; ``collision_slop`` set for metres; the solver mode pinned to
``BASELINE``; static shapes added in a fixed order (walls, explicit obstacles, then each field's
discs as generated from the seed); agents added in file order. The same spec and seed give the
same run, bit for bit, in any process. :meth:`World.reset` removes the agents' bodies and adds
fresh ones, so every scenario starts from the same physical state whatever ran before (a test
checks this against a freshly built world).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import pymunk
import pymunk.batch

from ethogram.sim import rng
from ethogram.sim.drive import DifferentialDrive
from ethogram.sim.errors import InternalError
from ethogram.sim.geometry import Point, clip_norm
from ethogram.sim.obstacles import Disc, Obstacle, ObstacleIndex, Polygon, Segment, fill_region
from ethogram.sim.percept import Percept, Sensed
from ethogram.sim.roads import Road
from ethogram.sim.sensing import SCAN_ALL, AgentGrid, AgentSensor, sense_agents

__all__ = [
    "AgentSpec",
    "AgentState",
    "Event",
    "FieldSpec",
    "ObjectSpec",
    "SensorSpec",
    "SimulationDiverged",
    "World",
    "WorldSpec",
    "fill_fields",
]


class SimulationDiverged(InternalError, ArithmeticError):
    """A run produced a non-finite value (a command or a position): it stops rather than hand
    it to the physics. The message names the agent, the tick and the value."""


#: Collision categories: agents and static obstacles.
AGENT = 0b01
OBSTACLE = 0b10


def _body_calls() -> tuple[Callable[[Any], Any], Callable[[Any], Any], Callable[[Any, Any], None]]:
    """How the tick reads a body's position and velocity and sets a velocity, given its handle
    (:func:`_handle`): chipmunk's own functions, as pymunk's properties call them, without the
    ``Vec2d`` a property builds per read (two thirds of a read's cost) and the frame around the
    call; pymunk's properties where its C layer is not where pymunk 7 keeps it."""
    try:
        from pymunk._chipmunk_cffi import lib

        probe = pymunk.Body(1.0, 1.0)
        probe.position = (1.5, -2.5)
        lib.cpBodySetVelocity(probe._body, (0.25, 4.0))
        p, v = lib.cpBodyGetPosition(probe._body), lib.cpBodyGetVelocity(probe._body)
        if (p.x, p.y, v.x, v.y) == (1.5, -2.5, 0.25, 4.0) and probe.velocity == (0.25, 4.0):
            return lib.cpBodyGetPosition, lib.cpBodyGetVelocity, lib.cpBodySetVelocity
    except Exception:  # another pymunk's internals: its public properties
        pass
    return pymunk.Body.position.fget, pymunk.Body.velocity.fget, pymunk.Body.velocity.fset


_get_position, _get_velocity, _set_velocity = _body_calls()


_hypot, _atan2, _INF = math.hypot, math.atan2, math.inf
#: Whether the calls above take chipmunk's body pointer (else the pymunk Body itself).
_RAW = _get_position is not pymunk.Body.position.fget


#: What pymunk's Space.step does besides chipmunk's step: lock the space for collision callbacks
#: (a handler registered), check the bodies added since the last step, release the shapes
#: removed since, add and remove what callbacks asked for, call the post-step callbacks. With
#: all of them empty its wrapper does nothing more.
_PENDING = (
    "_handlers",
    "_bodies_to_check",
    "_removed_shapes",
    "_add_later",
    "_remove_later",
    "_post_step_callbacks",
)


def _space_step(space: pymunk.Space) -> tuple[Callable[[Any, float], None], Any] | None:
    """Chipmunk's own step (``cpSpaceStep``, which :meth:`pymunk.Space.step` calls) and
    ``space``'s chipmunk pointer, or ``None`` where pymunk does not keep them where pymunk 7
    does (or the space steps in threads). :meth:`World._advance` calls it straight when the
    space has nothing pending for pymunk's wrapper (:data:`_PENDING`)."""
    try:
        from pymunk._chipmunk_cffi import lib

        for name in _PENDING:
            len(getattr(space, name))
        if space.threaded:
            return None
        return lib.cpSpaceStep, space._space
    except Exception:  # another pymunk's internals: Space.step
        return None


def _handle(body: pymunk.Body) -> Any:
    """What :data:`_get_position`, :data:`_get_velocity` and :data:`_set_velocity` take."""
    return body._body if _RAW else body


_POSITION = pymunk.batch.BodyFields.POSITION
_VELOCITY = pymunk.batch.BodyFields.VELOCITY
_BODY_ID = pymunk.batch.BodyFields.BODY_ID


@dataclass(frozen=True, slots=True)
class SensorSpec:
    """A range sensor for agents and objects.

    - ``range`` (m, default 50): detection radius.
    - ``noise`` (m, default 0): standard deviation of Gaussian noise on each sensed coordinate.
    - ``dropout`` (probability per tick and target, default 0): the target is missed.
    - ``ghost`` (probability per tick and target, default 0): when the target is not detected, a
      false reading places it at a random point within range.
    - ``track`` (ticks, default 5): detections kept to estimate a target's velocity.
    """

    range: float = 50.0
    noise: float = 0.0
    dropout: float = 0.0
    ghost: float = 0.0
    track: int = 5


@dataclass(frozen=True, slots=True)
class AgentSpec:
    """An agent: ``name``, class ``kind``, ``radius`` (m), ``max_speed`` (m/s), ``start`` (m),
    ``heading`` (rad), ``mass`` (kg), ``traction`` (N, the drive's maximum force), an optional
    ``sensor``, and its base: ``drive`` ``holonomic`` (moves along any command at once) or
    ``differential`` (turns at up to ``turn_rate`` rad/s, speeds up and brakes at up to
    ``acceleration`` m/s^2; :mod:`ethogram.sim.drive`)."""

    name: str
    kind: str
    radius: float
    max_speed: float
    start: Point
    heading: float = 0.0
    mass: float = 1.0
    traction: float = 50.0
    sensor: SensorSpec | None = None
    drive: str = "holonomic"
    turn_rate: float = math.pi / 2
    acceleration: float = 2.0


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """A coverage field: discs with radii in ``radius`` (m) inside ``region`` (``x0, y0, x1, y1``)
    covering ``coverage`` of it, at least ``gap`` (m) apart. ``seed`` fixes the field whatever
    the run's seed; by default it comes from the run's seed and the field's ``name``."""

    name: str
    region: tuple[float, float, float, float]
    coverage: float
    radius: tuple[float, float] = (0.5, 1.5)
    gap: float = 0.0
    seed: int | None = None


@dataclass(frozen=True, slots=True)
class ObjectSpec:
    """An object agents can sense and carry (``kind`` is its class). Dropped within
    ``deliver_radius`` (m) of ``deliver_to``, it counts as delivered and leaves the world."""

    name: str
    kind: str
    position: Point
    radius: float = 0.3
    deliver_to: Point | None = None
    deliver_radius: float = 2.0


@dataclass(frozen=True, slots=True)
class WorldSpec:
    """Everything needed to build a world. Units: metres, seconds, radians.

    ``obstacle_reach`` (m) is the largest distance from an agent's centre at which anything asks
    for obstacles; the grid index guarantees every obstacle within it is a candidate.
    """

    size: tuple[float, float]
    dt: float = 0.1
    substeps: int = 1
    walls: bool = True
    obstacles: tuple[Obstacle, ...] = ()
    fields: tuple[FieldSpec, ...] = ()
    roads: tuple[Road, ...] = ()
    places: tuple[tuple[str, Point], ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    agents: tuple[AgentSpec, ...] = ()
    obstacle_reach: float = 5.0


@dataclass(slots=True)
class Event:
    """Something that happened: ``kind`` is ``detonate``, ``destroyed``, ``end_agent``,
    ``end_scenario``, ``pickup``, ``drop`` or ``delivered``."""

    tick: int
    agent: str
    kind: str
    details: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"tick": self.tick, "agent": self.agent, "kind": self.kind, **self.details}


class AgentState:
    """An agent's runtime state in the world (bodies, liveness, heading, sensing)."""

    __slots__ = (
        "active",
        "alive",
        "body",
        "body_handle",
        "cmd_x",
        "cmd_y",
        "ctrl",
        "ctrl_handle",
        "drive",
        "heading",
        "index",
        "joint",
        "percept",
        "sensor",
        "shape",
        "spec",
        "x",
        "y",
    )

    def __init__(self, spec: AgentSpec, index: int, percept: Percept) -> None:
        self.spec = spec
        self.index = index
        self.percept = percept
        self.alive = True
        self.active = True
        self.heading = spec.heading
        #: The velocity command in force (m/s).
        self.cmd_x = self.cmd_y = 0.0
        #: Position (m) at the start of the current tick, read once per tick by ``begin_tick``.
        self.x, self.y = spec.start
        self.body: pymunk.Body | None = None
        self.ctrl: pymunk.Body | None = None
        self.shape: pymunk.Circle | None = None
        self.joint: pymunk.PivotJoint | None = None
        #: The bodies as the tick's reads and writes take them (``_handle``; None without).
        self.body_handle: Any = None
        self.ctrl_handle: Any = None
        #: Its range sensor over the other agents (None: it senses nothing).
        self.sensor: AgentSensor | None = None
        #: A differential base's controller (None: holonomic).
        self.drive: DifferentialDrive | None = (
            DifferentialDrive(spec.max_speed, spec.turn_rate, spec.acceleration, spec.heading)
            if spec.drive == "differential"
            else None
        )

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def position(self) -> Point:
        """Ground-truth position (m): for outputs and recordings, never for schemas or triggers."""
        if self.body is not None:
            p = self.body.position
            return (p.x, p.y)
        return (self.x, self.y)


class ObjectState:
    """An object's runtime state: where it is and whether it is free, carried or delivered."""

    __slots__ = ("carrier", "spec", "status", "x", "y")

    def __init__(self, spec: ObjectSpec) -> None:
        self.spec = spec
        self.x, self.y = spec.position
        self.status = "free"  # free | carried | delivered
        self.carrier: int | None = None


class World:
    """A pymunk world built from a :class:`WorldSpec` and a seed: the reference implementation
    of the world port (:class:`ethogram.sim.port.WorldPort`, backend ``pymunk``).

    The tick (see :func:`ethogram.sim.loop.run_ticks`): :meth:`begin_tick`, then per agent
    :meth:`percept` and :meth:`command`, then :meth:`apply_effects`, then :meth:`step`.

    What is pymunk's is in a few methods a world of another body replaces (as
    :class:`ethogram.sim.irsim.IrsimWorld` does): :meth:`_build_space`, :meth:`_spawn` and
    :meth:`_despawn` (an agent's bodies), :meth:`_read_poses`, :meth:`_move` (set a command),
    :meth:`velocity`, :meth:`_advance` (step the physics) and :meth:`settle`. The sensors, the
    objects, the effects and the clock are the same for every body.
    """

    #: The class of the agents' records (a world of another body may keep more per agent).
    agent_state: type[AgentState] = AgentState

    def __init__(self, spec: WorldSpec, seed: int = 0) -> None:
        self.spec = spec
        self.seed = seed
        self.dt = spec.dt
        w, h = spec.size
        self.bounds = (0.0, 0.0, float(w), float(h))
        statics: list[Obstacle] = []
        if spec.walls:
            t = 0.5
            statics += [
                Segment((-t, -t), (w + t, -t), t),
                Segment((w + t, -t), (w + t, h + t), t),
                Segment((w + t, h + t), (-t, h + t), t),
                Segment((-t, h + t), (-t, -t), t),
            ]
        statics += list(spec.obstacles)
        self.field_discs = fill_fields(spec, seed)
        for discs in self.field_discs.values():
            statics += discs
        self.statics: tuple[Obstacle, ...] = tuple(statics)
        self.obstacle_index = ObstacleIndex.build(self.statics, self.bounds, spec.obstacle_reach)
        self.roads = {r.name: r for r in spec.roads}
        self.places = dict(spec.places)
        self.space = self._build_space()
        self._cp_step = _space_step(self.space)
        self.agents: list[AgentState] = []
        # The Percept asks the world for obstacles; the grid index's own function when this
        # world answers from it (one call less per agent and tick, its fields bound once).
        near = (
            self.obstacle_index.querier()
            if type(self).obstacles_near is World.obstacles_near
            else self.obstacles_near
        )
        for i, a in enumerate(spec.agents):
            p = Percept(
                agent=a.name,
                index=i,
                kind=a.kind,
                radius=a.radius,
                max_speed=a.max_speed,
                dt=spec.dt,
                noise_key=rng.key(seed, "agent", a.name),
                sensor_range=a.sensor.range if a.sensor else 0.0,
                obstacles_near=near,
                roads=self.roads,
                places=self.places,
                sense_objects=self._sense_objects if spec.objects else None,
                velocity_of=self.velocity,
            )
            self.agents.append(self.agent_state(a, i, p))
        #: Every agent's position at the start of this tick (m), by index; NaN once destroyed.
        self.xs = [a.start[0] for a in spec.agents]
        self.ys = [a.start[1] for a in spec.agents]
        for ag in self.agents:
            if ag.spec.sensor is not None:
                ag.sensor = AgentSensor(
                    ag.index, ag.spec.sensor, self.agents, ag.percept.sensed, seed
                )
        #: Each agent that has a sensor, with it, in file order.
        self._observers = [(ag, ag.sensor) for ag in self.agents if ag.sensor is not None]
        #: Whether :meth:`_read_poses` keeps :attr:`xs`, :attr:`ys` and the Percepts' ``x, y``
        #: itself (this world's does).
        self._gathered = type(self)._read_poses is World._read_poses
        ranges = [a.sensor.range for a in spec.agents if a.sensor is not None]
        #: Where the agents are this tick, for the sensors (cells as wide as the shortest range).
        self.agent_grid = AgentGrid(min(ranges) if ranges else 1.0, len(self.agents))
        self.objects = [ObjectState(o) for o in spec.objects]
        #: Where the free objects are, for the sensors: the same cells as the agents' grid,
        #: updated on the first look at the objects after one was picked up, dropped or reset
        #: (only those move a free object: a carried one is not in the grid).
        self.object_grid = AgentGrid(self.agent_grid.cell, len(self.objects))
        self._objects_moved = True
        self._object_xs = [math.nan] * len(self.objects)
        self._object_ys = [math.nan] * len(self.objects)
        self.tick = 0
        self.stamp = 0
        self.episode = 0
        self.events: list[Event] = []
        self.ended: Event | None = None
        #: The effects agents may request, by name (``percept.request(name, **params)``).
        self.effects: dict[str, Any] = {
            "detonate": self._effect_detonate,
            "end_agent": self._effect_end_agent,
            "end_scenario": self._effect_end_scenario,
            "pickup": self._effect_pickup,
            "drop": self._effect_drop,
        }
        #: With more than SCAN_ALL agents, positions are read and commands written for all
        #: bodies at once (pymunk.batch): one call instead of one per agent.
        self._batch = pymunk.batch.Buffer() if len(self.agents) > SCAN_ALL else None
        self._velocities = pymunk.batch.Buffer() if self._batch is not None else None
        #: Whether :meth:`command` leaves the command to :meth:`_advance`'s batch write (this
        #: world's :meth:`_move` would do nothing then; another body's world moves its own).
        self._deferred = self._velocities is not None and type(self)._move is World._move
        #: Whether :meth:`command` sets the control body's velocity itself (what this world's
        #: :meth:`_move` does at up to SCAN_ALL agents, without its frame).
        self._direct = self._velocities is None and type(self)._move is World._move
        #: Per live agent: its body's float offset in a position batch, its index, its state.
        self._slots: list[tuple[int, int, AgentState]] | None = None
        #: Per live agent: its control body's float offset in a velocity batch, its state.
        self._steer: list[tuple[int, AgentState]] = []
        self.reset()

    # -- building ---------------------------------------------------------------------------
    def _build_space(self) -> Any:
        space = pymunk.Space()
        space.collision_slop = 0.01
        space.iterations = 10
        space.solver_mode = pymunk.SolverMode.BASELINE
        sb = space.static_body
        shapes: list[pymunk.Shape] = []
        for ob in self.statics:
            if isinstance(ob, Disc):
                shapes.append(pymunk.Circle(sb, ob.r, (ob.x, ob.y)))
            elif isinstance(ob, Segment):
                shapes.append(pymunk.Segment(sb, ob.a, ob.b, ob.radius))
            else:
                shapes += [pymunk.Poly(sb, tri) for tri in _convex_parts(ob)]
        for s in shapes:
            s.friction = 0.0
            s.elasticity = 0.0
            s.filter = pymunk.ShapeFilter(categories=OBSTACLE)
        space.add(*shapes)
        return space

    def reset(self, episode: int = 0) -> None:
        """Put every agent back at its start with fresh bodies; clear events, tracks and objects.

        ``episode`` numbers the scenario: per-tick noise (sensors, the noise schema) is keyed on
        the seed and the episode, so successive scenarios of a learning session differ and the
        same episode always replays the same.
        """
        self.episode = episode
        seed = self.seed
        for ag in self.agents:
            spec = ag.spec
            self._spawn(ag)
            ag.alive = True
            ag.active = True
            ag.heading = spec.heading
            if ag.drive is not None:
                ag.drive.reset(spec.heading)
            ag.cmd_x = ag.cmd_y = 0.0
            ag.x, ag.y = spec.start
            self.xs[ag.index], self.ys[ag.index] = spec.start
            p = ag.percept
            p.noise_key = rng.key(seed, episode, "agent", ag.name)
            p.x, p.y = spec.start
            p.heading = spec.heading
            p.odometer = 0.0
            p.carrying = None
            p.tick = -1
            p.t = 0.0
            p.outbox.clear()
            p._obstacles_tick = -1
            p._sensed_objects = None
            if ag.sensor is not None:
                ag.sensor.reset(episode)
        for o in self.objects:
            o.x, o.y = o.spec.position
            o.status = "free"
            o.carrier = None
        self.object_grid.clear()
        self._objects_moved = True
        self.tick = 0
        self.events = []
        self.ended = None
        self._slots = None

    def _spawn(self, ag: AgentState) -> None:
        """Give ``ag`` fresh bodies at its start (removing any it has)."""
        space = self.space
        if ag.body is not None:
            space.remove(ag.ctrl, ag.body, ag.shape, ag.joint)
        spec = ag.spec
        ctrl = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        ctrl.position = spec.start
        body = pymunk.Body(spec.mass, math.inf)
        body.position = spec.start
        shape = pymunk.Circle(body, spec.radius)
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=AGENT)
        joint = pymunk.PivotJoint(ctrl, body, (0, 0), (0, 0))
        joint.max_bias = 0.0
        joint.max_force = spec.traction
        space.add(ctrl, body, shape, joint)
        ag.ctrl, ag.body, ag.shape, ag.joint = ctrl, body, shape, joint
        ag.body_handle, ag.ctrl_handle = _handle(body), _handle(ctrl)

    def _despawn(self, ag: AgentState) -> None:
        """Take ``ag``'s bodies out of the world (it was destroyed)."""
        self.space.remove(ag.ctrl, ag.body, ag.shape, ag.joint)
        ag.body = ag.ctrl = ag.shape = ag.joint = ag.body_handle = ag.ctrl_handle = None

    # -- the tick ---------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Sim time, s (``tick * dt``, never accumulated)."""
        return self.tick * self.dt

    def begin_tick(self) -> None:
        """Read every agent's position once, fold it into the odometers, and update every
        sensor's reports of the other agents for this tick (:mod:`ethogram.sim.sensing`)."""
        self._read_poses()
        self._sense()

    def _read_poses(self) -> None:
        """Every live agent's position into ``x, y``, its Percept's, :attr:`xs`, :attr:`ys` and
        its odometer: one pymunk read each, or one batch read for all past SCAN_ALL agents."""
        agents = self.agents
        hypot = math.hypot
        inf = math.inf
        buf = self._batch
        xs, ys = self.xs, self.ys
        if buf is None:
            position = _get_position
            for ag in agents:
                if ag.alive:
                    pos = position(ag.body_handle)
                    x, y = pos.x, pos.y
                    d = hypot(x - ag.x, y - ag.y)
                    if not d < inf:  # a NaN or an infinite position: stop before anything uses it
                        raise self._diverged(ag, x, y)
                    p = ag.percept
                    p.odometer += d
                    ag.x = p.x = xs[ag.index] = x
                    ag.y = p.y = ys[ag.index] = y
            return
        slots = self._slots
        if slots is None:
            slots = self._slots = self._body_slots()
        buf.clear()
        pymunk.batch.get_space_bodies(self.space, _POSITION, buf)
        xy = memoryview(buf.float_buf()).cast("d")
        for k, i, ag in slots:
            x, y = xy[k], xy[k + 1]
            d = hypot(x - ag.x, y - ag.y)
            if not d < inf:
                raise self._diverged(ag, x, y)
            p = ag.percept
            p.odometer += d
            ag.x = p.x = xs[i] = x
            ag.y = p.y = ys[i] = y

    def _body_slots(self) -> list[tuple[int, int, AgentState]]:
        """Where each live agent's body is in a batch read of the space's bodies (and, in
        :attr:`_steer`, where its control body is)."""
        buf = self._batch
        assert buf is not None
        buf.clear()
        pymunk.batch.get_space_bodies(self.space, _BODY_ID, buf)
        ids = memoryview(buf.int_buf()).cast("P").tolist()
        live = [ag for ag in self.agents if ag.alive]
        by_id = {ag.body.id: ag for ag in live}
        by_ctrl = {ag.ctrl.id: ag for ag in live}
        self._steer = [(2 * k, by_ctrl[b]) for k, b in enumerate(ids) if b in by_ctrl]
        return [(2 * k, by_id[b].index, by_id[b]) for k, b in enumerate(ids) if b in by_id]

    def _sense(self) -> None:
        """Every active sensor's reports of the other agents, from this tick's positions (what
        :meth:`_read_poses` put in each agent's ``x, y``, gathered into :attr:`xs`, :attr:`ys`;
        this world's own :meth:`_read_poses` fills those at once)."""
        tick = self.tick
        xs, ys = self.xs, self.ys
        if not self._gathered:  # another body's _read_poses fills only the agents' x, y
            for i, ag in enumerate(self.agents):  # a destroyed agent's stays NaN (_destroy)
                if ag.alive:
                    xs[i] = ag.x
                    ys[i] = ag.y
        grid = self.agent_grid
        if grid.cells is not None:  # past SCAN_ALL agents (AgentGrid.update's own test)
            grid.update(xs, ys)
        sense_agents(self._observers, tick, tick * self.dt, xs, ys, grid)

    def _diverged(self, ag: AgentState, x: float, y: float) -> SimulationDiverged:
        v = ag.body.velocity if ag.body is not None else (math.nan, math.nan)
        return SimulationDiverged(
            f"agent '{ag.name}' at tick {self.tick}: its position became ({x!r}, {y!r}) "
            f"(velocity ({v[0]!r}, {v[1]!r}), command ({ag.cmd_x!r}, {ag.cmd_y!r})): the "
            "physics diverged; lower its speed, traction or the gains, or raise world.substeps"
        )

    def _sense_objects(self, p: Percept) -> dict[str, Sensed]:
        """Objects the agent's sensor detects this tick (called lazily by the Percept)."""
        sensor = self.agents[p.index].sensor
        if sensor is None:
            return {}
        grid = self.object_grid
        if grid.cells is None:  # few objects: every sensor looks at each
            candidates = grid.everyone
        else:
            if self._objects_moved:
                self._place_objects()
            candidates = grid.around(p.x, p.y, sensor.range)
        return sensor.sense_objects(p.x, p.y, self.tick, self.objects, candidates)

    def _place_objects(self) -> None:
        """Put the free objects in :attr:`object_grid`, the others out of it."""
        xs, ys, nan = self._object_xs, self._object_ys, math.nan
        for i, o in enumerate(self.objects):
            if o.status == "free":
                xs[i] = o.x
                ys[i] = o.y
            else:
                xs[i] = ys[i] = nan
        self.object_grid.update(xs, ys)
        self._objects_moved = False

    def percept(self, i: int) -> Percept:
        """Agent ``i``'s Percept for this tick (call after :meth:`begin_tick`)."""
        ag = self.agents[i]
        p = ag.percept
        if not self._gathered:  # this world's _read_poses set them already
            p.x = ag.x
            p.y = ag.y
        p.tick = self.tick
        p.stamp = self.stamp
        p.t = self.tick * self.dt
        p.heading = ag.heading
        p._sensed_objects = None
        return p

    def velocity(self, i: int) -> tuple[float, float]:
        """Agent ``i``'s velocity, m/s, measured from its body (``(0, 0)`` once destroyed)."""
        body = self.agents[i].body_handle
        if body is None:
            return (0.0, 0.0)
        v = _get_velocity(body)
        return (v.x, v.y)

    def obstacles_near(self, x: float, y: float) -> list[tuple[float, float, float]]:
        """The prior map's obstacles near ``(x, y)``, from the grid index
        (:meth:`ethogram.sim.obstacles.ObstacleIndex.near`)."""
        return self.obstacle_index.near(x, y)

    def command(self, i: int, vx: float, vy: float) -> None:
        """Drive agent ``i`` at ``(vx, vy)`` m/s (clipped to its max speed; NaN becomes a stop);
        a differential base turns towards it first (:mod:`ethogram.sim.drive`).

        The control body takes the command at once, or, with more than :data:`SCAN_ALL` agents,
        at the next :meth:`step` (one batch write for all of them)."""
        ag = self.agents[i]
        limit = ag.spec.max_speed
        n = _hypot(vx, vy)
        if not n <= limit:  # too fast, or NaN
            if n < _INF:  # clip_norm's own arithmetic, without its second hypot
                k = limit / n
                vx, vy = vx * k, vy * k
            else:
                vx, vy = clip_norm(vx, vy, limit)
        drive = ag.drive
        if drive is not None:
            vx, vy = drive.steer(vx, vy, self.dt)
            ag.heading = drive.heading
            if vx != ag.cmd_x or vy != ag.cmd_y:
                if not self._deferred:
                    self._move(ag, vx, vy)
                ag.cmd_x, ag.cmd_y = vx, vy
        elif vx != ag.cmd_x or vy != ag.cmd_y:  # a kinematic body keeps its velocity: on change
            if self._direct:
                _set_velocity(ag.ctrl_handle, (vx, vy))
            elif not self._deferred:
                self._move(ag, vx, vy)
            ag.cmd_x, ag.cmd_y = vx, vy
            if vx * vx + vy * vy > 1e-12:
                ag.heading = _atan2(vy, vx)

    def _move(self, ag: AgentState, vx: float, vy: float) -> None:
        """Set ``ag``'s velocity command, m/s, world frame (the control body's velocity; past
        SCAN_ALL agents :meth:`_advance` writes every agent's ``cmd_x, cmd_y`` at once)."""
        if self._velocities is None:
            _set_velocity(ag.ctrl_handle, (vx, vy))

    def apply_effects(self) -> None:
        """Apply the effects every agent requested this tick, in agent order."""
        effects = self.effects
        for ag in self.agents:
            box = ag.percept.outbox
            if not box:
                continue
            for effect, params in box:
                if ag.alive:
                    effects[effect](ag, **params)
            box.clear()

    def step(self) -> None:
        """Advance the world by one tick and the clock; carried objects follow their carriers."""
        self._advance()
        for o in self.objects:
            if o.status == "carried":
                o.x, o.y = self.agents[o.carrier].position
        self.tick += 1
        self.stamp += 1

    def _advance(self) -> None:
        """Step the physics by ``dt`` (``substeps`` equal sub-steps)."""
        if self._velocities is not None:
            self._write_commands()
        n = self.spec.substeps
        if n == 1:
            space = self.space
            # pymunk's Space.step with nothing pending (_PENDING) is chipmunk's step and ~40
            # bytecodes around it (two frames, a set made and dropped): after the world's own
            # adds and removes (a reset, a destroyed agent) the next step goes through pymunk
            raw = self._cp_step
            if (
                raw is None
                or space._handlers
                or space._bodies_to_check
                or space._removed_shapes
                or space._add_later
                or space._remove_later
                or space._post_step_callbacks
            ):
                space.step(self.dt)
            else:
                raw[0](raw[1], self.dt)
        else:
            h = self.dt / n
            for _ in range(n):
                self.space.step(h)

    def _write_commands(self) -> None:
        """Every control body's velocity to its agent's command, in one batch write. The other
        bodies get back the velocity just read from them."""
        if self._slots is None:
            self._slots = self._body_slots()
        buf = self._velocities
        assert buf is not None
        buf.clear()
        pymunk.batch.get_space_bodies(self.space, _VELOCITY, buf)
        v = memoryview(buf.float_buf()).cast("d")
        for k, ag in self._steer:
            v[k] = ag.cmd_x
            v[k + 1] = ag.cmd_y
        pymunk.batch.set_space_bodies(self.space, _VELOCITY, buf)

    def settle(self) -> None:
        """Fold the last step's motion into positions and odometers (once, after the last tick)."""
        for ag in self.agents:
            if ag.alive:
                x, y = ag.position
                ag.percept.odometer += math.hypot(x - ag.x, y - ag.y)
                ag.x, ag.y = x, y

    # -- effects ----------------------------------------------------------------------------
    def _event(self, ag: AgentState, kind: str, **details: Any) -> Event:
        ev = Event(self.tick, ag.name, kind, details)
        self.events.append(ev)
        return ev

    def _destroy(self, ag: AgentState) -> None:
        if not ag.alive:
            return
        ag.x, ag.y = ag.position
        self._despawn(ag)
        self._slots = None
        self.xs[ag.index] = self.ys[ag.index] = math.nan
        ag.alive = False
        ag.active = False
        for o in self.objects:
            if o.carrier == ag.index:
                o.status, o.carrier = "free", None

    def _effect_detonate(self, ag: AgentState, radius: float) -> None:
        """Destroy every other agent whose surface is within ``radius`` m of ``ag``'s centre, then
        ``ag`` itself."""
        x, y = ag.position
        hit = []
        for other in self.agents:
            if other is ag or not other.alive:
                continue
            ox, oy = other.position
            if math.hypot(ox - x, oy - y) - other.spec.radius <= radius:
                hit.append(other)
        self._event(ag, "detonate", radius=radius, destroyed=[o.name for o in hit])
        for other in hit:
            self._destroy(other)
            self._event(other, "destroyed", by=ag.name)
        self._destroy(ag)

    def _effect_end_agent(self, ag: AgentState) -> None:
        """Stop ``ag`` for good: it no longer acts (its body stays where it is)."""
        ag.active = False
        self._move(ag, 0.0, 0.0)
        ag.cmd_x = ag.cmd_y = 0.0
        if ag.drive is not None:
            ag.drive.v = 0.0
        self._event(ag, "end_agent")

    def _effect_end_scenario(self, ag: AgentState, reason: str = "") -> None:
        """End the scenario after this tick."""
        ev = self._event(ag, "end_scenario", reason=reason)
        if self.ended is None:
            self.ended = ev

    def _effect_pickup(self, ag: AgentState, kind: str, reach: float) -> None:
        """Pick up the nearest free object of class ``kind`` within ``reach`` m of the agent."""
        if ag.percept.carrying is not None:
            return
        x, y = ag.position
        best, best_d = None, math.inf
        for o in self.objects:
            if o.status == "free" and o.spec.kind == kind:
                d = math.hypot(o.x - x, o.y - y)
                if d <= reach and d < best_d:
                    best, best_d = o, d
        if best is None:
            self._event(ag, "pickup", object=None)
            return
        best.status, best.carrier = "carried", ag.index
        self._objects_moved = True
        ag.percept.carrying = (best.spec.name, best.spec.kind)
        self._event(ag, "pickup", object=best.spec.name)

    def _effect_drop(self, ag: AgentState) -> None:
        """Put down what ``ag`` carries; inside its delivery radius it counts as delivered."""
        carried = ag.percept.carrying
        if carried is None:
            return
        o = next(o for o in self.objects if o.spec.name == carried[0])
        o.x, o.y = ag.position
        o.carrier = None
        self._objects_moved = True
        ag.percept.carrying = None
        target = o.spec.deliver_to
        if (
            target is not None
            and math.hypot(o.x - target[0], o.y - target[1]) <= o.spec.deliver_radius
        ):
            o.status = "delivered"
            self._event(ag, "delivered", object=o.spec.name)
        else:
            o.status = "free"
            self._event(ag, "drop", object=o.spec.name)

    # -- queries for outputs ----------------------------------------------------------------
    @property
    def delivered(self) -> int:
        """How many objects have been delivered."""
        return sum(1 for o in self.objects if o.status == "delivered")

    def agent(self, name: str) -> AgentState:
        for ag in self.agents:
            if ag.name == name:
                return ag
        raise KeyError(name)


def fill_fields(spec: WorldSpec, seed: int) -> dict[str, list[Disc]]:
    """Every coverage field's discs, by field name, as a world built from ``spec`` and ``seed``
    has them: each field from its own stream, clear of every agent's start and every object
    (by their radius plus 0.5 m). Raises :class:`~ethogram.sim.obstacles.CoverageError`."""
    keep_clear = [(a.start[0], a.start[1], a.radius + 0.5) for a in spec.agents]
    keep_clear += [(o.position[0], o.position[1], o.radius + 0.5) for o in spec.objects]
    out: dict[str, list[Disc]] = {}
    for f in spec.fields:
        stream = rng.stream(f.seed if f.seed is not None else seed, "field", f.name)
        out[f.name] = (
            fill_region(stream, f.region, f.coverage, f.radius, gap=f.gap, keep_clear=keep_clear)
            if f.coverage > 0
            else []
        )
    return out


def _convex_parts(poly: Polygon) -> Sequence[Sequence[Point]]:
    """The polygon itself when convex, else a constrained Delaunay triangulation of it
    (``pymunk.Poly`` silently takes the convex hull of whatever it is given)."""
    ring = poly.ring
    n = len(ring)
    sign = 0.0
    convex = True
    for i in range(n):
        ax, ay = ring[i]
        bx, by = ring[(i + 1) % n]
        cx, cy = ring[(i + 2) % n]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if abs(cross) < 1e-12:
            continue
        if sign == 0.0:
            sign = cross
        elif (cross > 0) != (sign > 0):
            convex = False
            break
    if convex:
        return [ring]
    import shapely

    from ethogram.sim.obstacles import polygon_problem

    problem = polygon_problem(ring)  # the mission check refuses these; the API may not
    if problem is not None:
        raise ValueError(f"polygon {list(ring)}: {problem}")
    tris = shapely.constrained_delaunay_triangles(shapely.Polygon(ring))
    return [list(t.exterior.coords)[:3] for t in tris.geoms if t.area > 1e-12]
