"""The world port: what a world must provide to the controllers, and the registry of worlds.

Controllers (triggers, motor schemas, coordinators) see only a Percept
and answer only with a velocity command and effects. Everything else is the world's business, so
the pymunk world (:class:`ethogram.sim.world.World`) is one implementation of
:class:`WorldPort` among others: a third-party simulator (:mod:`ethogram.sim.irsim`, IR-SIM), or
a robot over ROS 2 (docs/robots.md says how to write one). A mission names its world with
``world.backend`` (default ``pymunk``); :data:`WORLDS` holds the backends by name and a plugin
adds one with :func:`world_backend`, as schemas and triggers are added.

Units everywhere: metres, seconds, radians (counter-clockwise from +x), metres per second; the
world frame is the mission's (x to the right, y up, the origin at the world's lower-left corner).

The tick (:func:`ethogram.sim.loop.tick_steps` drives it):

1. :meth:`WorldPort.begin_tick`: read every live agent's pose once (odometry, a simulator's
   state, a motion-capture system), fold the motion into the agent's odometer, and turn this
   tick's detections into sensed records (:class:`~ethogram.sim.percept.Sensed`, one per
   observer and target, stamped with the tick and the sim time, their tracks giving the
   targets' velocities) in each observer's ``percept.sensed``.
2. per active agent, :meth:`WorldPort.percept` then :meth:`WorldPort.command`;
3. :meth:`WorldPort.apply_effects`: the effects the agents requested (``percept.outbox``);
4. the observer, if any, sees the tick;
5. :meth:`WorldPort.step`: time advances by ``dt`` (a simulator steps; a robot waits for the
   next period of the wall clock).

A Percept asks its world for two things lazily, by the callables the world gives it when it
builds it: its own velocity (:meth:`WorldPort.velocity`) and the obstacles near it
(:meth:`WorldPort.obstacles_near`), so a world answers from whatever it knows: the prior map,
a simulator's geometry, a laser scan.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from ethogram.sim.errors import UserError
from ethogram.sim.registry import Registry

if TYPE_CHECKING:
    from ethogram.sim.obstacles import Disc, Obstacle
    from ethogram.sim.percept import Percept
    from ethogram.sim.world import AgentState, Event, ObjectState, WorldSpec

__all__ = [
    "WORLDS",
    "BackendUnavailable",
    "WorldKind",
    "WorldPort",
    "make_world",
    "world_backend",
]


class WorldPort(Protocol):
    """What a world provides the tick loop, the runtime and the recorders (see the module
    docstring for the order of the calls). :class:`ethogram.sim.world.World` is the reference
    implementation; a new world most often subclasses it and replaces only how bodies move
    (as :class:`ethogram.sim.irsim.IrsimWorld` does), keeping its sensors, objects and effects.
    """

    #: What the world was built from (size, dt, obstacles, agents...; :class:`WorldSpec`).
    spec: WorldSpec
    #: The run's seed: every random draw of the world derives from it.
    seed: int
    #: Seconds per tick.
    dt: float
    #: Ticks since the scenario began (0 after :meth:`reset`).
    tick: int
    #: A tick counter that never restarts: per-tick caches key on it.
    stamp: int
    #: The scenario number :meth:`reset` was given (noise is keyed on seed and episode).
    episode: int
    #: One record per agent, in file order: ``name``, ``index``, ``spec``, ``alive``,
    #: ``active``, ``x``/``y`` (m, the pose read at the start of the tick), ``heading`` (rad),
    #: ``cmd_x``/``cmd_y`` (the command in force, m/s), ``percept``, ``sensor`` and
    #: ``position`` (ground truth now, for outputs only).
    agents: list[AgentState]
    #: Objects agents sense and carry (free, carried or delivered), in file order.
    objects: list[ObjectState]
    #: The prior map's static obstacles (walls, explicit obstacles, field discs), as drawn.
    statics: tuple[Obstacle, ...]
    #: Each coverage field's discs, by field name.
    field_discs: dict[str, list[Disc]]
    #: Everything that happened this scenario (:class:`Event`: detonate, destroyed, pickup...).
    events: list[Event]
    #: The event that ends the scenario after this tick, or ``None``.
    ended: Event | None

    @property
    def t(self) -> float:
        """Sim time, s (``tick * dt``)."""
        ...

    @property
    def delivered(self) -> int:
        """How many objects have been delivered."""
        ...

    def reset(self, episode: int = 0) -> None:
        """Put every agent back at its start, clear events, tracks and objects; ``episode``
        keys the scenario's noise. The same episode must replay the same, bit for bit."""
        ...

    def begin_tick(self) -> None:
        """Read every live agent's pose once (``x``, ``y``, ``heading``), add the distance
        moved to its ``percept.odometer``, and update every active sensor's reports: each
        detected target's :class:`Sensed` record (position, distance, ``detected``, ``tick``,
        its track of ``(t, x, y)``) in the observer's ``percept.sensed``, in file order. A
        non-finite pose raises :class:`ethogram.sim.world.SimulationDiverged`."""
        ...

    def percept(self, i: int) -> Percept:
        """Agent ``i``'s reused Percept, refreshed for this tick (pose, tick, stamp, time)."""
        ...

    def velocity(self, i: int) -> tuple[float, float]:
        """Agent ``i``'s own velocity in the world frame, m/s (``(0, 0)`` once destroyed)."""
        ...

    def obstacles_near(self, x: float, y: float) -> list[tuple[float, float, float]]:
        """The obstacles near ``(x, y)`` (m): one ``(qx, qy, d)`` per obstacle, its boundary
        point nearest to ``(x, y)`` and the distance ``d`` (m) to it, 0 inside. It must hold
        every obstacle within ``spec.obstacle_reach`` m (it may hold farther ones: callers
        filter by ``d``). Called at most once per agent and tick."""
        ...

    def command(self, i: int, vx: float, vy: float) -> None:
        """Drive agent ``i`` at the world-frame velocity ``(vx, vy)`` m/s: clipped to its top
        speed (NaN becomes a stop), and turned into what its base can do (a differential
        drive turns first, :mod:`ethogram.sim.drive`). In force until the next command."""
        ...

    def apply_effects(self) -> None:
        """Apply every effect the agents requested this tick (``percept.outbox``: detonate,
        end_agent, end_scenario, pickup, drop), in agent order; record :class:`Event` s."""
        ...

    def step(self) -> None:
        """Advance the world by ``dt`` and the clock (``tick`` and ``stamp``) by one."""
        ...

    def settle(self) -> None:
        """Fold the last step's motion into the poses and odometers (after the last tick)."""
        ...

    def agent(self, name: str) -> AgentState:
        """The agent called ``name`` (``KeyError`` if none)."""
        ...


class BackendUnavailable(UserError, ImportError):
    """A world backend whose optional dependency is not installed."""


@dataclass(frozen=True)
class WorldKind:
    """A registered world backend: ``factory(spec, seed)`` builds it (a callable, or
    ``"module:attr"`` imported on first use). ``requires`` names the module it needs, missing
    when its extra is not installed; ``install`` says how to get it; ``distribution`` and
    ``version`` the package that provides the module and the release it is written for (a
    prefix: ``"2.12"`` accepts 2.12.0 and 2.12.3, not 2.13)."""

    name: str
    summary: str
    factory: Callable[..., Any] | str
    requires: str | None = None
    install: str | None = None
    distribution: str | None = None
    version: str | None = None

    def missing(self) -> str | None:
        """Why this backend cannot run here, or ``None``: its module is not installed, or it
        is but its import fails (a broken install: a dependency missing, a version that does
        not fit). The module is imported to find out (once per process, its prints to stdout
        swallowed), so a broken install is found where the mission names it, not as a
        traceback when the world is built."""
        if self.requires is None:
            return None
        how = f": {self.install}" if self.install else ""
        try:
            found = importlib.util.find_spec(self.requires) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            return (
                f"the world backend '{self.name}' needs the module '{self.requires}', which "
                f"is not installed{how}"
            )
        found_version = self._other_version()
        if found_version is not None:
            return (
                f"the world backend '{self.name}' is written for {self.distribution} "
                f"{self.version}, found {self.distribution} {found_version}{how}"
            )
        fault = _import_fault(self.requires)
        if fault is None:
            return None
        return (
            f"the world backend '{self.name}' needs the module '{self.requires}', which is "
            f"installed but cannot be imported ({fault}){how}"
        )

    def _other_version(self) -> str | None:
        """The installed release of ``distribution`` when it is not ``version``, else ``None``
        (also when either is not given, or the package's metadata cannot be read: a module
        found on the path without an install says nothing about its release)."""
        if self.distribution is None or self.version is None:
            return None
        from importlib import metadata

        try:
            v = metadata.version(self.distribution)
        except (metadata.PackageNotFoundError, ValueError):
            return None
        return None if v == self.version or v.startswith(self.version + ".") else v

    def load(self) -> Callable[..., Any]:
        """The factory, imported on first use when given as ``"module:attr"``."""
        f = self.factory
        if callable(f):
            return f
        why = self.missing()
        if why is not None:
            raise BackendUnavailable(why)
        module, _, attr = f.partition(":")
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj  # type: ignore[no-any-return]


_IMPORTED: dict[str, str | None] = {}


def _import_fault(module: str) -> str | None:
    """Why importing ``module`` fails (``Type: message``, one line), or ``None`` (it imports);
    tried once per process."""
    if module not in _IMPORTED:
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                importlib.import_module(module)
            _IMPORTED[module] = None
        except Exception as e:  # any fault of a broken install is the answer, not a crash
            _IMPORTED[module] = " ".join(f"{type(e).__name__}: {e}".split())[:300]
    return _IMPORTED[module]


#: The world backends by name: ``world.backend`` in a mission file names one.
WORLDS: Registry[WorldKind] = Registry("world backend")


def world_backend(
    name: str,
    factory: Callable[..., Any] | str,
    summary: str,
    *,
    requires: str | None = None,
    install: str | None = None,
    distribution: str | None = None,
    version: str | None = None,
) -> WorldKind:
    """Register a world backend: a mission with ``world.backend: name`` runs in
    ``factory(spec, seed)``, which returns a :class:`WorldPort`. A plugin calls this when it is
    loaded (:mod:`ethogram.plugins`). ``requires``, ``install``, ``distribution`` and
    ``version``: see :class:`WorldKind`."""
    kind = WorldKind(name, summary, factory, requires, install, distribution, version)
    return WORLDS.register(name, kind)


def make_world(backend: str, spec: WorldSpec, seed: int) -> WorldPort:
    """Build the world ``backend`` names (``UnknownEntry``, :class:`BackendUnavailable`)."""
    return WORLDS.get(backend).load()(spec, seed)  # type: ignore[no-any-return]


world_backend(
    "pymunk",
    "ethogram.sim.world:World",
    "ethogram's own 2D world: pymunk rigid bodies, contacts with obstacles and other agents",
)
world_backend(
    "irsim",
    "ethogram.sim.irsim:IrsimWorld",
    "IR-SIM 2.12 (a third-party 2D robot simulator): omni or differential robots, "
    "its own kinematics and geometry",
    requires="irsim",
    install="pip install 'ethogram[irsim]'",
    distribution="ir-sim",
    version="2.12",
)
