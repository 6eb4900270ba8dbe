"""Building the columns of a batch of runs (:func:`run_columns`), where the stream lives:
positions, commands and schema vectors as arrows, headings, aim points, trails, sensor
ranges cut to the map, states and triggers on their timelines, where each agent is in each FSA
graph, the log."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ethogram.recording.rows import (
    ONLY_COMMAND,
    ONLY_POSITION,
    ROW,
    AgentBuffer,
    RunBatch,
    Styles,
)
from ethogram.recording.style import ARROW_SECONDS, TEXT, circle_points
from ethogram.streams import Index, Strips


def run_columns(batch: RunBatch) -> list[tuple[str, Index, str, dict[str, Any], Any]]:
    """The columns of a batch of runs: ``(path, index, archetype, fields, partition)`` per
    :meth:`~ethogram.streams.Sink.send_columns` call."""
    out: list[tuple[str, Index, str, dict[str, Any], Any]] = []
    _align(batch)
    indexes: dict[bytes, Index] = {}
    scenarios = [s[1] for s in batch.spans]
    starts = np.asarray([s[0] for s in batch.spans], dtype=np.int64)

    def index(ticks: Sequence[int] | np.ndarray) -> Index:
        """The time columns of rows: ``tick``, ``sim_time`` (the tick in simulated seconds)
        and, when learning, ``scenario`` (the run each tick belongs to).

        All three grow with the tick, also across a learning session's replays, which follow
        one another on every timeline. (A ``sim_time`` restarting with each replay would lay
        the replays over each other on that timeline, and rerun ingests a column whose times go
        back four times slower: 1 ms more per column of 2000 rows, measured.)"""
        t = np.asarray(ticks, dtype=np.int64)
        key = t.tobytes()  # agents alive together share their dense rows' ticks
        if key not in indexes:
            idx = [("tick", "sequence", t), ("sim_time", "duration", t * batch.dt)]
            if scenarios and all(s is not None for s in scenarios):
                run = np.searchsorted(starts, t, side="right") - 1
                idx.append(("scenario", "sequence", np.asarray(scenarios, dtype=np.int64)[run]))
            indexes[key] = idx
        return indexes[key]

    def send(path: str, idx: Index, archetype: str, partition: Any = None, **fields: Any) -> None:
        out.append((path, idx, archetype, fields, partition))

    st = batch.styles
    for i, (name, max_speed, b) in enumerate(batch.agents):
        base = f"world/map/agents/{name}"
        if len(b.rows) or b.finals or b.clears:
            pos_ticks, pos, act_ticks, heading = _dense_columns(
                send, index, starts, base, max_speed, b
            )
            _heading_column(send, index, starts, base, batch.headings[i], act_ticks, heading)
            if st.sensors[i] and b.trail:
                at = np.array(b.trail, dtype=np.int64).reshape(-1, 3)[:, 0]
                _sensor_column(send, index, base, st, st.sensors[i], at, pos_ticks, pos)
        if b.label_ticks:
            send(f"{base}/label", index(b.label_ticks), "Points2D", labels=b.labels)
        if b.names_ticks:
            names = [n for names in b.names for n in names]
            send(
                f"{base}/schemas",
                index(b.names_ticks),
                "Arrows2D",
                np.asarray([len(n) for n in b.names], dtype=np.int64),
                labels=names,
                colors=np.asarray([st.schema_colors.get(n, TEXT) for n in names], np.uint32),
            )
        if b.trail:
            rows = np.array(b.trail, dtype=np.int64).reshape(-1, 3)
            strips, per_row, colors = _trail_strips(b.paths, rows[:, 1], rows[:, 2], st.colors[i])
            send(
                f"world/map/trails/{name}",
                index(rows[:, 0]),
                "LineStrips2D",
                per_row,
                strips=strips,
                colors=colors,
            )
    names = [name for name, _, _ in batch.agents]
    for name, (ticks, states) in batch.states.items():
        i = names.index(name)
        top = [s.split("/")[0] for s in states] if st.roots[i] is not None else states
        send(f"fsa/{name}", index(ticks), "StateChange", state=top)
        _graph_rows(send, index, st, name, i, batch.states_before[i], ticks, states)
    for key, ticks, values in batch.triggers:
        send(
            f"triggers/{key}",
            index(ticks),
            "StateChange",
            state=["" if v is None else "true" if v else "false" for v in values],
        )
    if batch.replays:
        ticks = [t for t, _ in batch.replays]
        send(
            "replay", index(ticks), "StateChange", state=[f"scenario {k}" for _, k in batch.replays]
        )
    ticks, texts, levels = batch.log
    if ticks:
        send("log", index(ticks), "TextLog", text=texts, level=levels)
    ticks, counts, xy = batch.objects
    if ticks:
        send(
            "world/map/objects",
            index(ticks),
            "Points2D",
            np.asarray(counts, dtype=np.int64),
            positions=np.asarray(xy, dtype=np.float64).reshape(-1, 2),
        )
    return out


def _align(batch: RunBatch) -> None:
    """Cut the parallel columns of each kind of row to the shortest, in place: a Ctrl-C between
    two appends of one row leaves one longer than the other (vectors and aim points no row
    refers to are left out where they are used), or a stretch of ticks with no row yet."""

    def cut(*columns: list) -> None:
        n = min(len(c) for c in columns)
        for c in columns:
            del c[n:]

    for _, _, b in batch.agents:
        cut(b.label_ticks, b.labels)
        cut(b.names_ticks, b.names, b.gains)
        # a stretch begun by a tick that was cut before this agent's row (its first row past
        # the last one): a new run's first tick, interrupted
        st, rows = b.stretches, len(b.rows) // ROW
        while st and st[-1] >= rows:
            del st[-2:]
    for ticks, states in batch.states.values():
        cut(ticks, states)
    for _, ticks, values in batch.triggers:
        cut(ticks, values)
    cut(*batch.log)
    ticks, counts, xy = batch.objects
    cut(ticks, counts)
    del xy[2 * sum(counts) :]


def _dense_columns(
    send: Callable[..., None],
    index: Callable[[Any], Index],
    starts: np.ndarray,
    base: str,
    max_speed: float,
    b: AgentBuffer,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An agent's dense rows: its positions, commands, schema vectors and aim points (``starts``:
    the first tick of each run). Returns the ticks and positions, the ticks and headings of the
    commands (with the rows :meth:`RunRecorder.end` added: no heading, NaN)."""
    rows = np.asarray(b.rows, dtype=np.float64).reshape(-1, ROW)
    n = len(rows)
    # each row's tick, from the stretches of consecutive ticks
    first = np.asarray(b.stretches, dtype=np.int64).reshape(-1, 2)
    lengths = np.diff(first[:, 1], append=n)
    ticks = np.arange(n, dtype=np.int64) + np.repeat(first[:, 0] - first[:, 1], lengths)
    _aim_column(send, index, starts, base, b, rows, ticks, first)
    ends = rows[:, 5].astype(np.int64)  # where each row's schema vectors end
    per_row = np.diff(ends, prepend=0)
    # (a tick cut short by Ctrl-C may have left vectors no row refers to)
    comp = b.comp[: ends[-1] if n else 0].reshape(-1, 2) * _gains(b, ticks, per_row >> 1)[:, None]
    finals = np.asarray(b.finals, dtype=np.float64).reshape(-1, 4)
    if len(finals):  # the rows end() added go in tick order among the others
        kind = finals[:, 1]
        at_end = finals[kind == ONLY_POSITION]
        gone = finals[kind == ONLY_COMMAND]
        pos_ticks = np.concatenate([ticks, at_end[:, 0].astype(np.int64)])
        pos = np.concatenate([rows[:, :2], at_end[:, 2:]])
        order = np.argsort(pos_ticks, kind="stable")
        pos_ticks, pos = pos_ticks[order], pos[order]
        act_ticks = np.concatenate([ticks, gone[:, 0].astype(np.int64)])
        cmd = np.concatenate([rows[:, 2:4], np.zeros((len(gone), 2))])
        heading = np.concatenate([rows[:, 4], np.full(len(gone), np.nan)])
        per_row = np.concatenate([per_row, np.zeros(len(gone), dtype=np.int64)])
        order = np.argsort(act_ticks, kind="stable")
        act_ticks, cmd, per_row = act_ticks[order], cmd[order], per_row[order]
        heading = heading[order]
        # the schema vectors stay in order: the added rows have none
    else:
        pos_ticks, pos, act_ticks, cmd = ticks, rows[:, :2], ticks, rows[:, 2:4]
        heading = rows[:, 4]
    if len(pos):
        xyz = np.zeros((len(pos), 3), dtype=np.float32)  # rerun's own precision
        xyz[:, :2] = pos
        send(base, index(pos_ticks), "Transform3D", translation=xyz)
    if not len(act_ticks):
        return pos_ticks, pos, act_ticks, heading
    idx = index(act_ticks)
    # Vectors are drawn as the distance they would cover in ARROW_SECONDS.
    send(f"{base}/command", idx, "Arrows2D", vectors=(cmd * ARROW_SECONDS).astype(np.float32))
    comp = comp * (max_speed * ARROW_SECONDS)
    # a repulsion inside a safety margin is "infinite" (1e9): draw it at twice the top speed,
    # so one arrow does not swallow the map
    norm = np.hypot(comp[:, 0], comp[:, 1])
    cap = 2 * max_speed * ARROW_SECONDS
    big = norm > cap
    comp[big] *= (cap / norm[big])[:, None]
    send(f"{base}/schemas", idx, "Arrows2D", per_row >> 1, vectors=comp.astype(np.float32))
    return pos_ticks, pos, act_ticks, heading


def _gains(b: AgentBuffer, ticks: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """The gain of each schema vector of the rows (``vectors``: how many each row has), from
    the assemblage running at the row's tick."""
    table = [b.gains_before, *b.gains]
    width = max((len(g) for g in table), default=0)
    gains = np.ones((len(table), max(width, 1)))
    for k, g in enumerate(table):
        gains[k, : len(g)] = g
    leaf = np.searchsorted(np.asarray(b.names_ticks, dtype=np.int64), ticks, side="right")
    row = np.repeat(np.arange(len(ticks)), vectors)
    first = np.cumsum(vectors) - vectors  # each row's first vector
    member = np.arange(len(row)) - first[row]
    return gains[leaf[row], np.minimum(member, gains.shape[1] - 1)]


def _aim_column(
    send: Callable[..., None],
    index: Callable[[Any], Index],
    starts: np.ndarray,
    base: str,
    b: AgentBuffer,
    rows: np.ndarray,
    ticks: np.ndarray,
    first: np.ndarray,
) -> None:
    """An agent's aim points, relative to it: a row each tick it aims, a clearing row when it
    stops, at a run's start and at its death."""
    points = np.diff(rows[:, 6].astype(np.int64), prepend=0) >> 1  # each row's aim points
    aiming = points > 0
    before = np.empty(len(rows), dtype=bool)
    before[1:] = aiming[:-1]
    # a run's first row follows no aiming; a batch's first row in mid-run may
    before[first[:, 1]] = False
    if len(first) and first[0, 1] == 0 and first[0, 0] not in starts:
        before[0] = b.aimed_before
    emit = aiming | before
    used = int(rows[-1, 6]) if len(rows) else 0  # (and aim points)
    mark = np.asarray(b.mark[:used], dtype=np.float64).reshape(-1, 2)
    mark = mark - np.repeat(rows[:, :2], points, axis=0)
    clears = np.asarray(b.clears, dtype=np.int64)
    if not emit.any() and not len(clears):
        return
    at = np.concatenate([clears, ticks[emit]])
    count = np.concatenate([np.zeros(len(clears), dtype=np.int64), points[emit]])
    order = np.argsort(at, kind="stable")  # a clearing row first at the same tick
    positions = mark.astype(np.float32)
    send(f"{base}/aim", index(at[order]), "Points2D", count[order], positions=positions)


def _trail_strips(
    paths: Sequence[list[float]], which: np.ndarray, count: np.ndarray, color: int
) -> tuple[Strips, np.ndarray, np.ndarray]:
    """Trail rows as line strips: row ``k`` is the first ``count[k]`` points of
    ``paths[which[k]]`` (a row of fewer than 2 points has none), cut into at most
    ``_TRAIL_PIECES`` pieces that fade from faint (the start of the path) to ``color`` (where the
    agent is). Returns the strips, each row's number of strips and each strip's colour. (All
    rows at once, in numpy: a batch has a row every 25 ticks of each agent.)"""
    arrays = [np.asarray(p, dtype=np.float32).reshape(-1, 2) for p in paths]
    base = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(a) for a in arrays], out=base[1:])
    flat = np.concatenate(arrays) if arrays else np.zeros((0, 2), np.float32)
    c = np.asarray(count, dtype=np.int64)
    drawn = c >= 2
    step = np.maximum(8, -(-(c - 1) // _TRAIL_PIECES))
    per_row = np.where(drawn, -(-(c - 1) // step), 0)
    row = np.repeat(np.arange(len(c)), per_row)  # each piece's row, and its number in the row
    j = np.arange(len(row)) - np.repeat(np.cumsum(per_row) - per_row, per_row)
    first = j * step[row]  # each piece starts where the one before ends
    size = np.minimum(step[row], c[row] - 1 - first) + 1
    ends = np.cumsum(size)
    at = np.repeat(first - ends + size, size) + np.arange(ends[-1] if len(ends) else 0)
    pts = flat[np.repeat(base[np.asarray(which, dtype=np.int64)[row]], size) + at]
    offsets = np.zeros(len(size) + 1, dtype=np.int32)
    offsets[1:] = ends
    fade = (j / np.maximum(per_row[row] - 1, 1)) ** 1.5  # older pieces much fainter
    alpha = (0x18 + (0xFF - 0x18) * fade).astype(np.uint32)
    colors = (np.uint32(color) & np.uint32(0xFFFFFF00)) | alpha
    return Strips(pts, offsets), per_row, colors


#: A trail is drawn in at most this many pieces, each fainter than the next.
_TRAIL_PIECES = 16
#: A heading row is written when the heading turns by this much (rad) since the last one.
_HEADING_STEP = math.radians(3.0)


def _heading_column(
    send: Callable[..., None],
    index: Callable[[Any], Index],
    starts: np.ndarray,
    base: str,
    before: float,
    ticks: np.ndarray,
    heading: np.ndarray,
) -> None:
    """The body's heading as the world keeps it (the direction a holonomic agent last moved in,
    where a differential base points), a row at each run's start and where it turns by
    ``_HEADING_STEP``: a rotation of ``{base}/body``. ``heading`` is NaN where the agent
    stopped commanding (the heading holds); ``before``: the heading before the first row."""
    if not len(ticks):
        return
    angle = np.array(heading, dtype=np.float64)
    first = np.isin(ticks, starts)
    if np.isnan(angle[0]):
        angle[0] = before
    filled = np.flatnonzero(~np.isnan(angle))
    angle = angle[filled[np.searchsorted(filled, np.arange(len(angle)), side="right") - 1]]
    q = np.round(angle / _HEADING_STEP).astype(np.int64)
    prev = np.empty_like(q)
    prev[1:] = q[:-1]
    prev[0] = round(before / _HEADING_STEP)
    emit = (q != prev) | first
    if not emit.any():
        return
    half = q[emit] * _HEADING_STEP / 2
    quat = np.zeros((len(half), 4), dtype=np.float32)
    quat[:, 2], quat[:, 3] = np.sin(half), np.cos(half)
    send(f"{base}/body", index(ticks[emit]), "Transform3D", quaternion=quat)


def _sensor_column(
    send: Callable[..., None],
    index: Callable[[Any], Index],
    base: str,
    st: Styles,
    rng: float,
    at: np.ndarray,
    pos_ticks: np.ndarray,
    pos: np.ndarray,
) -> None:
    """A sensor range larger than the map can show, cut to the map, relative to the agent: a row
    at each of the trail's rows (every few seconds, and where a run starts and ends)."""
    at = np.unique(at)
    k = np.searchsorted(pos_ticks, at, side="right") - 1
    ok = k >= 0
    at, centres = at[ok], pos[k[ok]]
    if not len(at):
        return
    strips, per_row = _clipped_rings(circle_points(rng, 96)[:-1], centres, *st.world_size)
    send(f"{base}/sensor", index(at), "LineStrips2D", per_row, strips=strips)


def _clipped_rings(
    ring: np.ndarray, centres: np.ndarray, w: float, h: float
) -> tuple[Strips, np.ndarray]:
    """A closed ring of points about each of ``centres``, cut to the world's bounds: per centre
    the arcs inside (each ending on the boundary), relative to the centre; and how many each
    has. (All centres at once, in numpy.)"""
    n = len(ring)
    xs = centres[:, :1] + ring[None, :, 0]  # (rows, n)
    ys = centres[:, 1:] + ring[None, :, 1]
    inside = (xs >= 0) & (xs <= w) & (ys >= 0) & (ys <= h)
    whole = inside.all(axis=1)
    # the rows cut by the bounds, each walked from a point outside
    rows = np.flatnonzero(inside.any(axis=1) & ~whole)
    order = (np.arange(n)[None, :] + np.argmin(inside[rows], axis=1)[:, None]) % n
    flat = rows[:, None] * n + order  # into the rows' points, flattened
    ins = inside.ravel()[flat]
    walk = np.stack([xs.ravel()[flat], ys.ravel()[flat]], axis=-1)  # (cut rows, n, 2)
    edge = np.diff(ins.astype(np.int8), axis=1, append=ins[:, :1].astype(np.int8))
    r_in, enter = np.nonzero(edge == 1)  # a run's first point inside is at enter + 1
    _, leave = np.nonzero(edge == -1)  # and its last at leave
    enter = enter + 1
    size = leave - enter + 3  # the run and its two ends on the boundary
    ends = np.cumsum(size)
    heads = ends - size
    arcs = np.empty((int(ends[-1]) if len(ends) else 0, 2), dtype=np.float64)
    arcs[heads] = _crossings(walk[r_in, enter - 1], walk[r_in, enter], w, h)
    arcs[ends - 1] = _crossings(walk[r_in, (leave + 1) % n], walk[r_in, leave], w, h)
    middle = np.ones(len(arcs), dtype=bool)
    middle[heads] = middle[ends - 1] = False
    within = np.repeat(enter - heads - 1, size)[middle] + np.flatnonzero(middle)
    arcs[middle] = walk[np.repeat(r_in, size)[middle], within]
    arcs -= np.repeat(centres[rows[r_in]], size, axis=0)
    # every strip (a whole ring, or an arc of a cut one) in row order
    closed = np.vstack([ring, ring[:1]])
    full = np.flatnonzero(whole)
    points = np.concatenate([np.tile(closed, (len(full), 1)), arcs])
    lengths = np.concatenate([np.full(len(full), len(closed)), size]).astype(np.int64)
    row_of = np.concatenate([full, rows[r_in]])
    starts = np.cumsum(lengths) - lengths
    by_row = np.argsort(row_of, kind="stable")
    lengths, starts = lengths[by_row], starts[by_row]
    total = np.cumsum(lengths)
    at = np.repeat(starts - total + lengths, lengths) + np.arange(total[-1] if len(total) else 0)
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    offsets[1:] = total
    per_row = np.bincount(row_of, minlength=len(centres)).astype(np.int64)
    return Strips(points[at].astype(np.float32), offsets), per_row


def _crossings(out: np.ndarray, inner: np.ndarray, w: float, h: float) -> np.ndarray:
    """Where each segment from a point inside the bounds (``inner``) to one outside leaves
    them."""
    d = out - inner
    t = np.ones(len(d))
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, hi in ((0, w), (1, h)):
            up = np.where(d[:, k] > 0, (hi - inner[:, k]) / d[:, k], np.inf)
            down = np.where(d[:, k] < 0, -inner[:, k] / d[:, k], np.inf)
            t = np.minimum(t, np.minimum(up, down))
    return inner + np.maximum(t, 0.0)[:, None] * d


def _graph_rows(
    send: Callable[..., None],
    index: Callable[[Any], Index],
    st: Styles,
    agent: str,
    i: int,
    before: str | None,
    ticks: Sequence[int],
    states: Sequence[str],
) -> None:
    """Where an agent is in each FSA graph it can be in (its FSA, and the sub-FSAs its states
    run): a box around its state at ``graph/<fsa>/at/<agent>``, none while it is elsewhere; a row
    where that changes (``before``: its state before the first row)."""
    root = st.roots[i]
    placed: dict[str | None, dict[str, str]] = {}  # by state: its (FSA, state) pairs

    def place(state: str | None) -> dict[str, str]:
        if state not in placed:
            placed[state] = dict(_placed(st, root, state))
        return placed[state]

    prev = place(before)
    rows: dict[str, tuple[list[int], list[tuple[float, float, float, float] | None]]] = {}
    for t, state in zip(ticks, states, strict=True):
        now = place(state)
        if now == prev:
            continue
        for f in sorted(now.keys() | prev.keys()):
            if now.get(f) != prev.get(f) and f in st.boxes:
                r = rows.setdefault(f, ([], []))
                r[0].append(t)
                r[1].append(st.boxes[f].get(now[f]) if f in now else None)
        prev = now
    pad = 4.0
    for f, (at, boxes) in rows.items():
        centers = [(b[0], b[1]) for b in boxes if b is not None]
        halves = [(b[2] / 2 + pad, b[3] / 2 + pad) for b in boxes if b is not None]
        send(
            f"graph/{f}/at/{agent}",
            index(at),
            "Boxes2D",
            np.asarray([b is not None for b in boxes], dtype=np.int64),
            centers=np.asarray(centers, dtype=np.float32).reshape(-1, 2),
            half_sizes=np.asarray(halves, dtype=np.float32).reshape(-1, 2),
        )


def _placed(st: Styles, root: str | None, state: str | None) -> list[tuple[str, str]]:
    """The (FSA, state) pairs a state path (``PARENT/CHILD``) puts an agent in: its FSA's state,
    and the state of each sub-FSA on the path. A learner's path starts with its action, which
    may be a sub-FSA."""
    if state is None:
        return []
    parts = state.split("/")
    out = []
    fsa = root
    if fsa is None:  # a learner: its action may be a sub-FSA
        if parts[0] not in st.subs:
            return []
        fsa, parts = parts[0], parts[1:]
    for part in parts:
        if fsa is None:
            break
        out.append((fsa, part))
        fsa = st.subs.get(fsa, {}).get(part)
    return out
