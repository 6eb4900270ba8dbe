"""Range sensors over the other agents: who each sensor detects this tick, and where.

Every tick the world reads each live agent's position once and puts it in an :class:`AgentGrid`,
square cells as wide as the shortest sensor range. A sensor then looks only at the agents in the
cells its range overlaps (or at all of them, when its range covers more cells than there are
agents), never at every pair: the cost of sensing grows with the agents in range, not with the
number of agents.

What a sensor reports (:class:`AgentSensor`, one per agent that has a sensor):

- a target is detected when its centre is within ``range`` of the observer's centre, unless a
  dropout hides it (probability ``dropout`` per tick and target);
- a detected target's position gets Gaussian ``noise`` (m, per coordinate);
- a target not detected may give a ghost reading, with probability ``ghost`` per tick and target,
  at a random point within range. This is a per-target probability, so a sensor with ghosts
  draws for every other agent each tick: its cost grows with the number of agents;
- each (observer, target) pair has one :class:`~ethogram.sim.percept.Sensed` record, created the
  first time the target is reported in a scenario and kept for the rest of it: its track of
  readings gives the target's estimated velocity.

The percept's ``sensed`` holds this tick's reports by name, in file order (the order of the
agents in the mission), so sums over them and ties between equally near targets come out the
same however the grid is laid out.

Randomness is counter-based (:mod:`ethogram.sim.rng`): each pair's draws hash its key,
``rng.key(seed, episode, "sensor", observer, target)``, with the tick, so they do not depend on
the order in which pairs are looked at. A key is derived the first time its pair needs a draw in
an episode (a noiseless sensor without dropouts or ghosts never needs one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ethogram.sim import rng
from ethogram.sim.percept import Sensed

if TYPE_CHECKING:
    from ethogram.sim.world import AgentState, ObjectState, SensorSpec

__all__ = ["AgentGrid", "AgentSensor", "sense_agents"]

_TWO_PI = 2.0 * math.pi


#: Up to this many agents, a sensor looks at every agent: cheaper than keeping a grid.
SCAN_ALL = 12

#: Key offsets of a cell's 3 x 3 block of cells (a cell's key is ``i * 2**32 + j``).
_BLOCK = tuple((di << 32) + dj for di in (-1, 0, 1) for dj in (-1, 0, 1))


class AgentGrid:
    """The live agents' positions in a uniform grid of square cells ``cell`` metres wide, kept
    up to date every tick by :meth:`update` (an agent moves between cells only when it crosses
    a cell's edge).

    Only occupied cells are stored (a dict from the cell's key ``i * 2**32 + j`` to the indices
    of the agents in it, in no particular order), so the grid costs nothing where there are no
    agents and the world may be any size. With at most :data:`SCAN_ALL` agents there is no
    grid: :meth:`near` answers with every agent.

    The world keeps a second grid over the free objects (their indices, a NaN position for an
    object carried or delivered), asked with :meth:`around` from the observer's position.

    The agents of a cell's 3 x 3 block, what a sensor no wider than a cell looks at, are kept
    per cell once asked for (:attr:`blocks`) until an agent enters or leaves one of its nine
    cells: agents cross a cell's edge seldom, so most ticks a sensor's candidates are one
    lookup, not nine.
    """

    __slots__ = ("blocks", "cell", "cells", "everyone", "live", "where")

    def __init__(self, cell: float, agents: int) -> None:
        self.cell = cell
        #: Every agent's index, in file order.
        self.everyone = list(range(agents))
        self.cells: dict[int, list[int]] | None = {} if agents > SCAN_ALL else None
        #: The agents of each asked-for cell's 3 x 3 block, by the middle cell's key.
        self.blocks: dict[int, list[int]] = {}
        #: Each agent's cell key (None: not in the grid, i.e. dead or not placed yet).
        self.where: list[int | None] = [None] * agents
        #: How many agents are in the grid.
        self.live = 0

    def clear(self) -> None:
        """Empty the grid (a new scenario: :meth:`update` places every agent again)."""
        if self.cells is not None:
            self.cells.clear()
            self.blocks.clear()
            self.where = [None] * len(self.where)
            self.live = 0

    def update(self, xs: Sequence[float], ys: Sequence[float]) -> None:
        """Put every live agent in its cell: ``xs``, ``ys`` are the agents' positions this tick
        (m), NaN for the dead."""
        cells = self.cells
        if cells is None:
            return
        where = self.where
        blocks = self.blocks
        c = self.cell
        for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
            old = where[i]
            if x == x:  # alive
                key = (int(x // c) << 32) + int(y // c)
                if key == old:
                    continue
                cell = cells.get(key)
                if cell is None:
                    cells[key] = [i]
                else:
                    cell.append(i)
                where[i] = key
                if blocks:
                    for off in _BLOCK:  # the blocks that hold the cell it entered
                        blocks.pop(key - off, None)
                if old is None:
                    self.live += 1
                    continue
            elif old is None:
                continue
            else:  # it died
                where[i] = None
                self.live -= 1
            if blocks:
                for off in _BLOCK:  # the blocks that hold the cell it left
                    blocks.pop(old - off, None)
            cell = cells[old]
            cell.remove(i)
            if not cell:
                del cells[old]

    def near(self, i: int, x: float, y: float, r: float) -> list[int]:
        """Agents in the cells that the square of half-side ``r`` m around agent ``i``, at
        ``(x, y)``, overlaps: every live agent within ``r`` of it is among them (some may be
        farther or dead: callers check). Without a grid, or when that square covers more cells
        than there are live agents, :attr:`everyone`; with ``r`` no wider than a cell, the
        agents of the 3 x 3 block around agent ``i``'s cell: both in file order. Wider, the
        cells the square overlaps, in no particular order. A list of the grid's own: read it,
        never change it."""
        if self.cells is None:
            return self.everyone
        if r <= self.cell:  # within the 3 x 3 block around the agent's cell
            base = self.where[i]
            block = self.blocks.get(base)  # type: ignore[arg-type]
            return self._block(base) if block is None else block  # type: ignore[arg-type]
        return self._overlapped(x, y, r)

    def around(self, x: float, y: float, r: float) -> list[int]:
        """What :meth:`near` answers, for any point ``(x, y)`` rather than an entry's own
        position, and always in file order: every live entry within ``r`` m of it is among
        them (some may be farther or dead: callers check). A list of the grid's own when it
        is :attr:`everyone` or a block: read it, never change it."""
        if self.cells is None:
            return self.everyone
        c = self.cell
        if r <= c:
            key = (int(x // c) << 32) + int(y // c)
            block = self.blocks.get(key)
            return self._block(key) if block is None else block
        out = self._overlapped(x, y, r)
        if out is not self.everyone:
            out.sort()
        return out

    def _block(self, base: int) -> list[int]:
        """The entries of the 3 x 3 block around the cell ``base``, in file order, kept in
        :attr:`blocks` until an entry enters or leaves one of its cells."""
        cells = self.cells
        assert cells is not None and base is not None
        block: list[int] = []
        for off in _BLOCK:
            cell = cells.get(base + off)
            if cell is not None:
                block += cell
        block.sort()
        self.blocks[base] = block
        return block

    def _overlapped(self, x: float, y: float, r: float) -> list[int]:
        """The entries of the cells the square of half-side ``r`` around ``(x, y)`` overlaps,
        in no particular order, or :attr:`everyone` when there are more such cells than live
        entries."""
        cells = self.cells
        assert cells is not None
        c = self.cell
        out: list[int] = []
        i0, i1 = int((x - r) // c), int((x + r) // c)
        j0, j1 = int((y - r) // c), int((y + r) // c)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > self.live:
            return self.everyone
        for ci in range(i0, i1 + 1):
            base = ci << 32
            for cj in range(j0, j1 + 1):
                cell = cells.get(base + cj)
                if cell is not None:
                    out += cell
        return out


class AgentSensor:
    """One agent's range sensor over the other agents (see the module docstring).

    ``agents`` is the world's list of agents (by index); ``sensed`` the observer's percept's dict
    of this tick's reports, which :meth:`sense` refreshes; ``records`` the scenario's
    :class:`Sensed` record of every target reported so far, by agent index.
    """

    __slots__ = (
        "agents",
        "dropout",
        "episode",
        "ghost",
        "index",
        "keys",
        "name",
        "noise",
        "object_keys",
        "object_records",
        "plain",
        "range",
        "records",
        "seed",
        "sensed",
        "track",
    )

    def __init__(
        self,
        index: int,
        spec: SensorSpec,
        agents: Sequence[AgentState],
        sensed: dict[str, Sensed],
        seed: int,
    ) -> None:
        self.index = index
        self.agents = agents
        self.name = agents[index].name
        self.range = spec.range
        self.noise = spec.noise
        self.dropout = spec.dropout
        self.ghost = spec.ghost
        self.track = spec.track
        #: Whether it reports every agent in range as it is (no noise, dropouts or ghosts).
        self.plain = spec.noise <= 0.0 and spec.dropout <= 0.0 and spec.ghost <= 0.0
        self.sensed = sensed
        self.seed = seed
        self.episode = 0
        self.records: dict[int, Sensed] = {}
        #: Each pair's noise key for this episode, by target index (derived on first need).
        self.keys: dict[int, int] = {}
        self.object_records: dict[int, Sensed] = {}
        self.object_keys: dict[int, int] = {}

    def reset(self, episode: int) -> None:
        """Forget every reading and record: the sensor is as in a fresh world, for ``episode``."""
        self.episode = episode
        self.records.clear()
        self.keys.clear()
        self.sensed.clear()
        self.object_records.clear()
        self.object_keys.clear()

    def key(self, ti: int) -> int:
        """The key of the pair (this sensor, agent ``ti``) for this episode."""
        k = self.keys.get(ti)
        if k is None:
            k = rng.key(self.seed, self.episode, "sensor", self.name, self.agents[ti].name)
            self.keys[ti] = k
        return k

    def sense(
        self,
        ox: float,
        oy: float,
        tick: int,
        t: float,
        xs: Sequence[float],
        ys: Sequence[float],
        grid: AgentGrid,
    ) -> None:
        """This tick's reports from ``(ox, oy)`` at ``tick`` (sim time ``t``, s): ``xs``, ``ys``
        are the agents' positions this tick (NaN for the dead), ``grid`` holds them. (The
        world's tick reads most sensors in :func:`sense_agents`, which gives the same reports.)"""
        sensed = self.sensed
        if sensed:
            for s in sensed.values():
                s.detected = False
            sensed.clear()
        if self.ghost > 0.0:
            self._sense_all(ox, oy, tick, t, xs, ys)
            return
        srange, dropout, me = self.range, self.dropout, self.index
        hypot = math.hypot
        candidates = grid.near(me, ox, oy, srange)
        hits: list[int] | None = None
        for ti in candidates:
            # A dead agent's NaN position is never within range.
            if (
                ti != me
                and hypot(xs[ti] - ox, ys[ti] - oy) <= srange
                and (dropout <= 0.0 or rng.uniform(self.key(ti), tick, 0) >= dropout)
            ):
                if hits is None:
                    hits = [ti]
                else:
                    hits.append(ti)
        if hits is None:
            return
        if candidates is not grid.everyone and len(hits) > 1:
            hits.sort()  # report in file order
        noise, records = self.noise, self.records
        for ti in hits:
            tx, ty = xs[ti], ys[ti]
            if noise > 0.0:
                k = self.key(ti)
                tx += noise * rng.gauss(k, tick, 1)
                ty += noise * rng.gauss(k, tick, 2)
            s = records.get(ti)
            if s is None:
                s = self._record(ti)
            s.x, s.y = tx, ty
            s.distance = hypot(tx - ox, ty - oy)
            s.track.append((t, tx, ty))
            s.tick = tick
            s.detected = True
            sensed[s.name] = s

    def _sense_all(
        self, ox: float, oy: float, tick: int, t: float, xs: Sequence[float], ys: Sequence[float]
    ) -> None:
        """A sensor with ghost readings: every other agent, in file order."""
        srange, dropout, noise, ghost = self.range, self.dropout, self.noise, self.ghost
        hypot = math.hypot
        for ti, tx in enumerate(xs):
            if ti == self.index:
                continue
            k = self.key(ti)
            ty = ys[ti]
            detected = tx == tx and (  # alive
                hypot(tx - ox, ty - oy) <= srange
                and (dropout <= 0.0 or rng.uniform(k, tick, 0) >= dropout)
            )
            real = detected
            if detected:
                if noise > 0.0:
                    tx += noise * rng.gauss(k, tick, 1)
                    ty += noise * rng.gauss(k, tick, 2)
            elif rng.uniform(k, tick, 6) < ghost:
                a = _TWO_PI * rng.uniform(k, tick, 7)
                rr = srange * math.sqrt(rng.uniform(k, tick, 8))
                tx, ty = ox + rr * math.cos(a), oy + rr * math.sin(a)
                detected = True
            if detected:
                s = self.records.get(ti) or self._record(ti)
                s.ghost = not real
                s.x, s.y = tx, ty
                s.distance = hypot(tx - ox, ty - oy)
                s.track.append((t, tx, ty))
                s.tick = tick
                s.detected = True
                self.sensed[s.name] = s

    def _record(self, ti: int) -> Sensed:
        """A new record for agent ``ti``, reported for the first time this scenario."""
        spec = self.agents[ti].spec
        s = Sensed(spec.name, spec.kind, spec.radius, True, self.track)
        s.carrier = self.agents[ti].percept
        self.records[ti] = s
        return s

    def sense_objects(
        self,
        ox: float,
        oy: float,
        tick: int,
        objects: Sequence[ObjectState],
        candidates: Sequence[int],
    ) -> dict[str, Sensed]:
        """The free objects detected from ``(ox, oy)`` this tick, by name in file order: within
        range, unless a dropout hides one, with noise on the position (objects do not ghost).

        ``candidates`` are the indices in ``objects`` to look at, in file order, among them
        every free object within range (the world's object grid, :meth:`AgentGrid.around`).
        A sensor looks only when a schema or a trigger asks (the Percept's ``objects()``, once
        per tick).
        """
        out: dict[str, Sensed] = {}
        srange, dropout, noise = self.range, self.dropout, self.noise
        hypot = math.hypot
        for oi in candidates:
            o = objects[oi]
            if o.status != "free" or hypot(o.x - ox, o.y - oy) > srange:
                continue
            k = 0
            if dropout > 0.0 or noise > 0.0:
                k = self.object_keys.get(oi, -1)
                if k < 0:
                    k = rng.key(self.seed, self.episode, "sensor", self.name, o.spec.name)
                    self.object_keys[oi] = k
            if dropout > 0.0 and rng.uniform(k, tick, 0) < dropout:
                continue
            s = self.object_records.get(oi)
            if s is None:
                spec = o.spec
                s = Sensed(spec.name, spec.kind, spec.radius, False, 1)
                self.object_records[oi] = s
            x, y = o.x, o.y
            if noise > 0.0:
                x += noise * rng.gauss(k, tick, 1)
                y += noise * rng.gauss(k, tick, 2)
            s.x, s.y = x, y
            s.distance = hypot(x - ox, y - oy)
            s.detected = True
            s.tick = tick
            out[s.name] = s
        return out


def sense_agents(
    observers: Sequence[tuple[AgentState, AgentSensor]],
    tick: int,
    t: float,
    xs: Sequence[float],
    ys: Sequence[float],
    grid: AgentGrid,
) -> None:
    """Every active observer's reports of the other agents this tick, as each sensor's
    :meth:`AgentSensor.sense` gives them: ``observers`` pairs each agent that has a sensor with
    it, in file order; ``xs``, ``ys`` are the agents' positions this tick (NaN for the dead),
    ``grid`` holds them.

    A plain sensor (no noise, dropouts or ghosts) no wider than the grid's cells, the common
    one, is read here in one pass over its candidates, which come in file order: each agent in
    range is reported as it is. The others go through :meth:`AgentSensor.sense`.
    """
    hypot = math.hypot
    everyone = grid.everyone
    cells, blocks, where, width = grid.cells, grid.blocks, grid.where, grid.cell
    for obs, sensor in observers:
        if not obs.active:
            continue
        ox, oy = obs.x, obs.y
        me, srange = sensor.index, sensor.range
        if not sensor.plain or (cells is not None and srange > width):
            sensor.sense(ox, oy, tick, t, xs, ys, grid)
            continue
        if cells is None:
            candidates = everyone
        else:
            candidates = blocks.get(where[me])  # type: ignore[arg-type]
            if candidates is None:
                candidates = grid.near(me, ox, oy, srange)
        sensed = sensor.sensed
        if sensed:
            for s in sensed.values():
                s.detected = False
            sensed.clear()
        records = sensor.records
        for ti in candidates:
            if ti != me:
                tx, ty = xs[ti], ys[ti]
                d = hypot(tx - ox, ty - oy)
                if d <= srange:  # a dead agent's NaN never is
                    s = records.get(ti)
                    if s is None:
                        s = sensor._record(ti)
                    s.x, s.y = tx, ty
                    s.distance = d
                    s.track.append((t, tx, ty))
                    s.tick = tick
                    s.detected = True
                    sensed[s.name] = s
