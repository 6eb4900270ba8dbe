"""The IR-SIM world: a mission run by a simulator ethogram did not write (``world.backend: irsim``).

`IR-SIM <https://github.com/hanruihua/ir-sim>`_ (``pip install 'ethogram[irsim]'``, pinned to
2.12) is a maintained Python 2D robot simulator with omnidirectional, differential and
Ackermann kinematics and shapely geometry. :class:`IrsimWorld` is the world port
(:class:`ethogram.sim.port.WorldPort`) over it, and the worked example of docs/robots.md: it
keeps what is the same for every body (sensing the other agents, objects, effects, the clock,
:class:`ethogram.sim.world.World` does those) and replaces how bodies move and what is near
them:

- **Scene**: one IR-SIM robot per agent (a circle of the agent's radius; ``omni`` kinematics
  for a holonomic agent, ``diff`` for a differential one), one static obstacle per obstacle of
  the prior map (discs as circles, polygons as polygons, the walls as thin boxes). IR-SIM reads
  a scene only from a YAML file: :func:`scene` builds the dict, and it is written to a
  temporary file that is removed once read.
- **Poses**: each tick, read from the robots' ``state`` (``[x, y, theta]``); a differential
  agent's heading is its robot's ``theta``.
- **Commands**: the world-frame ``(vx, vy)`` clipped to ``max_speed`` becomes the robot's body
  frame ``[forward, lateral]`` (omni, whose heading never changes) or ``(v, omega)`` from
  :class:`ethogram.sim.drive.DifferentialDrive` (diff); IR-SIM integrates the pose. Velocity
  boxes are set wide enough that IR-SIM never clips what ethogram already limited.
- **Obstacles near a point**: from IR-SIM's own obstacle geometry (shapely; a circle is a
  64-gon there), through a shapely ``STRtree``, nearest points by ``shapely.shortest_line``.
- **Contacts**: IR-SIM's ``collision_mode: contact`` (its rigid-body contacts): the
  obstacles, the walls among them, are immovable, so a body that drives into one stops at its
  surface or slides along it, as in pymunk; agents push each other by their ``mass``. Each
  robot's ground ``friction`` is ``traction / (mass * g)``, so its speed changes by at most
  ``traction / mass`` m/s^2, as pymunk's drive of ``traction`` newtons allows. (IR-SIM's
  default, ``stop``, freezes a robot for good at its first touch; ``unobstructed`` lets
  bodies pass through obstacles.) Each touch that begins is an event ``collision`` (``with``:
  what it touched), so a run says how often its agents hit something.
- **Not used**: ``world.substeps`` (IR-SIM integrates once per tick); ``walls: false`` leaves
  the world open (IR-SIM does not keep bodies inside its bounds).
- **Destroyed agents** are made static and unobstructed in place (deleting objects would
  renumber IR-SIM's lists); :meth:`reset` restores them and IR-SIM's initial states.

IR-SIM is deterministic without its noise options (none is used), so the same seed gives the
same run. Importing it switches matplotlib's backend and prints to stdout: the import is
quiet and happens only when an IR-SIM world is built; its log goes to stdout at ERROR only.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
import weakref
from typing import Any

from ethogram.sim.geometry import clip_norm
from ethogram.sim.obstacles import Disc, Polygon, Segment
from ethogram.sim.percept import Percept
from ethogram.sim.world import AgentSpec, AgentState, World, WorldSpec

__all__ = ["IrsimWorld", "scene"]

_NONE: frozenset[str] = frozenset()

#: IR-SIM's ``gravity`` (m/s^2, its default): with a robot's friction it caps the robot's
#: change of speed at ``friction * GRAVITY`` per second in ``collision_mode: contact``.
GRAVITY = 9.81


def _irsim() -> Any:
    """The ``irsim`` module, imported quietly (it prints backend failures to stdout)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import irsim
    return irsim


def _end(env: Any) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        env.end(0)


class _RobotAgent(AgentState):
    """An agent with its IR-SIM robot: ground truth comes from the robot's state."""

    __slots__ = ("robot", "touching")

    def __init__(self, spec: AgentSpec, index: int, percept: Percept) -> None:
        super().__init__(spec, index, percept)
        self.robot: Any = None
        #: The names of what the robot touched at the last step.
        self.touching: frozenset[str] = frozenset()

    @property
    def position(self) -> tuple[float, float]:
        """Ground-truth position (m), for outputs and effects."""
        r = self.robot
        if r is None or not self.alive:
            return (self.x, self.y)
        s = r.state
        return (float(s[0, 0]), float(s[1, 0]))


def _obstacle(ob: Any) -> dict[str, Any]:
    """One obstacle of the prior map as an IR-SIM static obstacle."""
    if isinstance(ob, Disc):
        return {"shape": {"name": "circle", "radius": ob.r}, "state": [ob.x, ob.y, 0.0]}
    if isinstance(ob, Polygon):
        ring = [[float(x), float(y)] for x, y in ob.ring]
        return {"shape": {"name": "polygon", "vertices": ring}, "state": [0.0, 0.0, 0.0]}
    if isinstance(ob, Segment):
        import shapely

        box = shapely.LineString([ob.a, ob.b]).buffer(ob.radius, cap_style="square")
        ring = [[float(x), float(y)] for x, y in list(box.exterior.coords)[:-1]]
        return {"shape": {"name": "polygon", "vertices": ring}, "state": [0.0, 0.0, 0.0]}
    raise TypeError(f"an obstacle IR-SIM cannot draw: {ob!r}")


def scene(spec: WorldSpec, statics: tuple[Any, ...]) -> dict[str, Any]:
    """The IR-SIM scene (the dict its YAML file holds) of ``spec`` with the obstacles
    ``statics``: robots first, in file order (so robot ``i`` is agent ``i``)."""
    w, h = spec.size
    robots = []
    for a in spec.agents:
        if a.drive == "differential":
            kin = "diff"
            vmax = [a.max_speed * 1.001, a.turn_rate * 1.001]
        else:
            kin = "omni"
            vmax = [a.max_speed * 1.001, a.max_speed * 1.001]
        robots.append(
            {
                "kinematics": {"name": kin},
                "shape": {"name": "circle", "radius": a.radius},
                "state": [a.start[0], a.start[1], a.heading],
                "goal": [a.start[0], a.start[1], a.heading],
                "vel_max": vmax,
                "vel_min": [-v for v in vmax],
                "mass": a.mass,
                "friction": a.traction / (a.mass * GRAVITY),
            }
        )
    return {
        "world": {
            "width": float(w),
            "height": float(h),
            "step_time": spec.dt,
            "collision_mode": "contact",
            "gravity": GRAVITY,
        },
        "robot": robots,
        "obstacle": [_obstacle(ob) for ob in statics],
    }


class IrsimWorld(World):
    """A mission's world run by IR-SIM (see the module docstring)."""

    agent_state = _RobotAgent

    def _build_space(self) -> Any:
        irsim = _irsim()
        import numpy as np
        import shapely
        import yaml

        self._np = np
        fd, path = tempfile.mkstemp(suffix=".yaml", prefix="ethogram-irsim-")
        try:
            with os.fdopen(fd, "w") as f:
                yaml.safe_dump(scene(self.spec, self.statics), f)
            with contextlib.redirect_stdout(io.StringIO()):
                env = irsim.make(path, headless=True, log_level="ERROR", seed=self.seed)
        finally:
            os.unlink(path)
        self.env = env
        self._end = weakref.finalize(self, _end, env)  # its log sinks go with it
        self.robots = list(env.robot_list)
        obstacles = list(env.obstacle_list)
        self._geoms = np.array([o.geometry for o in obstacles], dtype=object)
        self._names = [o.name for o in obstacles]
        self._tree = shapely.STRtree(self._geoms)
        self._reach = self.spec.obstacle_reach
        self._shapely = shapely
        #: This tick's action per robot (omni: body [forward, lateral]; diff: [v, omega]).
        self._actions = [np.zeros((2, 1)) for _ in self.robots]
        return None

    def reset(self, episode: int = 0) -> None:
        for r in self.robots:
            r.static = False
            r.unobstructed = False
        for a in self._actions:
            a[0, 0] = a[1, 0] = 0.0
        with contextlib.redirect_stdout(io.StringIO()):
            self.env.reset()
        super().reset(episode)

    def _spawn(self, ag: AgentState) -> None:
        ag.robot = self.robots[ag.index]  # type: ignore[attr-defined]
        ag.touching = frozenset()  # type: ignore[attr-defined]

    def _despawn(self, ag: AgentState) -> None:
        r = ag.robot  # type: ignore[attr-defined]
        r.static = True
        r.unobstructed = True
        a = self._actions[ag.index]
        a[0, 0] = a[1, 0] = 0.0

    def _read_poses(self) -> None:
        hypot = math.hypot
        inf = math.inf
        for ag in self.agents:
            if ag.alive:
                s = ag.robot.state  # type: ignore[attr-defined]
                x, y = float(s[0, 0]), float(s[1, 0])
                d = hypot(x - ag.x, y - ag.y)
                if not d < inf:
                    raise self._diverged(ag, x, y)
                ag.percept.odometer += d
                ag.x, ag.y = x, y
                if ag.drive is not None:
                    ag.heading = ag.drive.heading = float(s[2, 0])

    def velocity(self, i: int) -> tuple[float, float]:
        """Agent ``i``'s world-frame velocity, m/s, as IR-SIM applied it last step."""
        ag = self.agents[i]
        if not ag.alive:
            return (0.0, 0.0)
        v = ag.robot.velocity_xy  # type: ignore[attr-defined]
        return (float(v[0, 0]), float(v[1, 0]))

    def obstacles_near(self, x: float, y: float) -> list[tuple[float, float, float]]:
        """IR-SIM's obstacles within ``obstacle_reach`` of ``(x, y)``: nearest boundary points
        and distances, from its shapely geometry (0 inside an obstacle)."""
        shapely = self._shapely
        p = shapely.Point(x, y)
        idx = self._tree.query(p, predicate="dwithin", distance=self._reach)
        if len(idx) == 0:
            return []
        idx.sort()
        geoms = self._geoms[idx]
        d = shapely.distance(geoms, p)
        near = shapely.get_coordinates(shapely.shortest_line(geoms, p))[0::2]
        out = []
        for (qx, qy), di in zip(near.tolist(), d.tolist(), strict=True):
            out.append((x, y, 0.0) if di <= 0.0 else (qx, qy, di))
        return out

    def command(self, i: int, vx: float, vy: float) -> None:
        """Agent ``i``'s command for this step: clipped to its top speed; a holonomic agent's
        in its robot's body frame, a differential agent's as ``(v, omega)``."""
        ag = self.agents[i]
        vx, vy = clip_norm(vx, vy, ag.spec.max_speed)
        a = self._actions[i]
        drive = ag.drive
        if drive is not None:
            v, omega = drive.control(vx, vy, ag.heading, self.dt)
            a[0, 0], a[1, 0] = v, omega
            ag.cmd_x, ag.cmd_y = v * math.cos(ag.heading), v * math.sin(ag.heading)
            return
        self._move(ag, vx, vy)
        ag.cmd_x, ag.cmd_y = vx, vy
        if vx * vx + vy * vy > 1e-12:
            ag.heading = math.atan2(vy, vx)

    def _move(self, ag: AgentState, vx: float, vy: float) -> None:
        a = self._actions[ag.index]
        if ag.drive is not None:
            a[0, 0] = a[1, 0] = 0.0
            return
        th = ag.spec.heading  # an omni robot's heading never changes
        c, s = math.cos(th), math.sin(th)
        a[0, 0] = vx * c + vy * s
        a[1, 0] = -vx * s + vy * c

    def _advance(self) -> None:
        self.env.step(self._actions, action_id=0)
        for ag in self.agents:
            if not ag.alive:
                continue
            r = ag.robot  # type: ignore[attr-defined]
            c = r.contact
            now = frozenset(self._what(o) for o in c.partners) if c.in_contact else _NONE
            if r.collision:  # an overlap the contact solver left (a pass through a corner)
                now = now | {self._what(o) for o in r.collision_obj}
            new = now - ag.touching  # type: ignore[attr-defined]
            if new:
                self._event(ag, "collision", **{"with": sorted(new)})
            ag.touching = now  # type: ignore[attr-defined]

    def _what(self, obj: Any) -> str:
        """What an IR-SIM object is to the mission: an agent's name, or ``obstacle``."""
        if obj.role == "robot" and 0 <= obj.id < len(self.agents):
            return self.agents[obj.id].name
        return "obstacle"

    def close(self) -> None:
        """End the IR-SIM environment (its log sinks go with it)."""
        self._end()
