"""What a run recorder captures, as it hands it over: per agent its buffered rows
(:class:`AgentBuffer`), and a batch of them with what is fixed for the recording
(:class:`RunBatch`, :class:`Styles`). Plain data: it pickles to the writer process."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

#: Numbers a recorder captures: a list while it appends, an array once taken for a batch.
Floats = list[float] | np.ndarray


@dataclass
class AgentBuffer:
    """One agent's buffered columns: dense per tick, or sparse (on change) where noted."""

    # Dense rows are flat lists of numbers: no object per row for the garbage collector to scan.
    # (Lists, not array.array: extending an array by a tuple is twice as slow, measured.) They
    # become arrays when taken for a batch (see take()).
    #: per tick: x, y, command x, y (what the behaviour asked, clipped: a differential
    #: base's before it turns), the body's heading (rad), and where the tick's schema vectors
    #: end in ``comp`` and its aim points in ``mark``
    rows: Floats = field(default_factory=list)
    #: the running assemblage's member vectors, x, y each, before their gains, appended by the
    #: assemblage itself (see :attr:`~ethogram.assemblages.Assemblage.record`); the same list
    #: throughout
    comp: Floats = field(default_factory=list)
    #: stretches of consecutive ticks: their first tick, and their first row
    stretches: list[int] = field(default_factory=list)
    #: what :meth:`RunRecorder.end` adds: tick, ONLY_POSITION or ONLY_COMMAND, x, y
    finals: list[float] = field(default_factory=list)
    mark: Floats = field(default_factory=list)  # x, y of each aim point (world)
    #: ticks where the aim point is cleared whatever the rows say (a run's start, a death)
    clears: list[int] = field(default_factory=list)
    label_ticks: list[int] = field(default_factory=list)  # sparse: on a state change
    labels: list[str] = field(default_factory=list)
    names_ticks: list[int] = field(default_factory=list)  # sparse: on an assemblage change
    names: list[tuple[str, ...]] = field(default_factory=list)  # its members' labels
    gains: list[tuple[float, ...]] = field(default_factory=list)  # and their gains
    #: the gains of the assemblage running before the first row (it started in a previous batch)
    gains_before: tuple[float, ...] = ()
    #: the path of each run in the buffer (x, y every trail_every ticks, sampled from the rows
    #: by :meth:`RunRecorder._sample`); the last is growing
    paths: list[list[float]] = field(default_factory=lambda: [[]])
    #: trail rows (every trail_rows ticks): tick, which path, how many of its points
    trail: list[int] = field(default_factory=list)
    #: how many rows are in the trail already
    sampled: int = 0
    #: whether the row before the first one aimed (it was in the previous batch)
    aimed_before: bool = False

    def trail_row(self, tick: int) -> None:
        self.trail += (tick, len(self.paths) - 1, len(self.paths[-1]) >> 1)

    def take(self) -> AgentBuffer:
        """The rows so far, for a batch, the dense ones as arrays (they pickle as one block, and
        ``np.fromiter`` converts a list 2.7 times faster than ``np.array``, measured); this
        buffer starts afresh (see :meth:`clear`)."""
        taken = replace(
            self,
            rows=_floats(self.rows),
            comp=_floats(self.comp),
            mark=_floats(self.mark),
            paths=[*self.paths[:-1], self.paths[-1][:]],
        )
        rows = self.rows
        if rows:  # the next batch must know whether to clear the aim point at its first row
            self.aimed_before = rows[-1] > (rows[-1 - ROW] if len(rows) > ROW else 0)
        if self.gains:  # and the gains of its first rows' assemblage
            self.gains_before = self.gains[-1]
        self.clear()
        return taken

    def clear(self) -> None:
        """Start new columns (the sent ones may still be on their way: they are not reused,
        except ``comp``, which the assemblages hold and which goes out as a copy); the path under
        way stays (its run goes on)."""
        for k, v in self.__dict__.items():
            if isinstance(v, list) and k not in ("paths", "comp"):
                setattr(self, k, [])
        del self.comp[:]
        self.paths = self.paths[-1:]
        self.sampled = 0


#: Numbers in a dense row (see :attr:`AgentBuffer.rows`).
ROW = 7
#: A final row with a position and no command (the end of a run: the command stays).
ONLY_POSITION = 0
#: A final row with a command and no position (a destroyed agent stops commanding).
ONLY_COMMAND = 1


@dataclass(frozen=True)
class RunBatch:
    """What a :class:`RunRecorder` captured since its last flush, as it captured it."""

    dt: float  # s per tick
    spans: list[tuple[int, int | None]]  # the runs: (first tick, scenario)
    agents: list[tuple[str, float, AgentBuffer]]  # (name, max speed, rows)
    states: dict[str, tuple[list[int], list[str]]]  # per agent: (ticks, top-level states)
    triggers: list[tuple[str, list[int], list[bool | None]]]  # ("agent/TRIGGER", ticks, values)
    log: tuple[list[int], list[str], list[str]]  # ticks, texts, levels
    objects: tuple[list[int], list[int], list[float]]  # ticks, how many, x, y of each
    styles: Styles  # how the columns are drawn
    headings: list[float]  # per agent, its heading (rad) before the first row
    states_before: list[str | None]  # per agent, its state before the first state row
    replays: list[tuple[int, int]]  # the replays begun in the batch: (first tick, scenario)


@dataclass(frozen=True)
class Styles:
    """How a recorder's columns are drawn, fixed for the recording (it goes with each batch):
    the world's size (m), each agent's colour (0xRRGGBBAA), sensor range if it is drawn cut to
    the map (else 0) and start heading (rad), a colour per schema, which FSA runs each agent
    (None: a learner), each FSA's states that run sub-FSAs, each FSA graph's boxes (x, y, w, h in
    points) and the ticks between trail points."""

    world_size: tuple[float, float]
    colors: list[int]
    sensors: list[float]
    headings: list[float]
    schema_colors: dict[str, int]
    roots: list[str | None]
    subs: dict[str, dict[str, str]]
    boxes: dict[str, dict[str, tuple[float, float, float, float]]]
    trail_every: int


def _floats(values: list[float]) -> np.ndarray:
    """A list of floats as an array (``np.fromiter`` converts a list 2.7 times faster than
    ``np.array``, measured)."""
    return np.fromiter(values, dtype=np.float64, count=len(values))
