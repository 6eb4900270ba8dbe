"""The cost of recording a run to rerun: time per tick with and without, in one run.

Each round runs whole intercept scenarios (10 % obstacles) until at least ``--ticks`` ticks,
unrecorded and with a full per-tick recording to an .rrd file (agents, labels, commands, each
schema's vector, aim points, trails, state and trigger timelines, the log), written by the
writer process (the default) and, with ``--in-process``, by this process; interleaved, medians
quoted. The recorded time runs from the first tick until the file is complete (the columns sent,
the writer done); starting the writer and the static geometry (once per recording) are reported
apart. CPU counts this process and the writer's CPU while writing.

    python benchmarks/recording.py [--in-process]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import ethogram
from ethogram.missions.runtime import Runtime
from ethogram.recording import RunRecorder, blueprint, open_stream

#: (this process's core, the writer's cores) when pinned (see --pin)
PINNED: tuple[set[int], set[int]] | None = None


def unrecorded(rt: Runtime, min_ticks: int) -> tuple[float, float, int]:
    """Whole scenarios until ``min_ticks``: (wall seconds, CPU seconds of the process, ticks)."""
    ticks, k = 0, 0
    t, c = time.perf_counter(), time.process_time()
    while ticks < min_ticks:
        ticks += rt.run(episode=k).ticks
        k += 1
    return time.perf_counter() - t, time.process_time() - c, ticks


def recorded(
    rt: Runtime, min_ticks: int, path: Path, process: bool
) -> tuple[float, float, int, float, int]:
    """As :func:`unrecorded`, recorded to ``path`` (CPU time counts rerun's threads and the
    writer process too); then the set-up time and the file's size."""
    t0 = time.perf_counter()
    sink = open_stream(
        "bench",
        path,
        blueprint_=partial(blueprint, rt.spec.size, list(rt.mission.model.fsa)),
        process=process,
    )
    rec = RunRecorder(sink, rt)
    rec.static()
    sink.flush()
    sink.wait_ready()
    writer = getattr(getattr(sink, "_proc", None), "pid", None)
    if PINNED and writer is not None:  # the writer on the other cores (it inherited our pin)
        os.sched_setaffinity(writer, PINNED[1])
    setup = time.perf_counter() - t0
    ticks, k, offset = 0, 0, 0
    t, c = time.perf_counter(), time.process_time()
    while ticks < min_ticks:
        rec.begin(offset)
        r = rt.run(episode=k, observer=rec)
        rec.end(r)
        ticks += r.ticks
        offset += r.ticks + 1
        k += 1
    rec.flush()
    sink.close()  # waits for the file to be written
    cpu = time.process_time() - c + (getattr(sink, "writer_cpu", None) or 0.0)
    return time.perf_counter() - t, cpu, ticks, setup, path.stat().st_size


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coverage", type=float, default=0.10)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--in-process", action="store_true", help="also record in this process")
    ap.add_argument(
        "--pin",
        type=int,
        default=-1,
        metavar="CPU",
        help="run on this core and the writer on the others (default: the last core; -2: "
        "no pinning); cores of a virtual machine can differ in speed by 1.5 times",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    global PINNED
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if args.pin != -2 and len(cores) >= 2:
        mine = {cores[args.pin]}
        PINNED = (mine, set(cores) - mine)
        os.sched_setaffinity(0, mine)
    m = ethogram.load("intercept", [f"world.obstacles.field.coverage={args.coverage}"])
    rt = Runtime(m, 1)
    modes = {"writer process": True} | ({"in process": False} if args.in_process else {})
    # per round, microseconds per tick: wall and CPU, unrecorded and per recording mode
    wall_p: list[float] = []
    cpu_p: list[float] = []
    wall_r: dict[str, list[float]] = {k: [] for k in modes}
    cpu_r: dict[str, list[float]] = {k: [] for k in modes}
    setups: dict[str, list[float]] = {k: [] for k in modes}
    sizes: list[float] = []
    with tempfile.TemporaryDirectory() as d:
        unrecorded(rt, 500)
        for process in modes.values():
            recorded(rt, 500, Path(d) / "warm.rrd", process)
        for i in range(args.rounds):
            w, c, n = unrecorded(rt, args.ticks)
            wall_p.append(1e6 * w / n)
            cpu_p.append(1e6 * c / n)
            for mode, process in modes.items():
                w, c, n, setup, size = recorded(rt, args.ticks, Path(d) / f"r{i}.rrd", process)
                wall_r[mode].append(1e6 * w / n)
                cpu_r[mode].append(1e6 * c / n)
                setups[mode].append(setup)
                sizes.append(size / n)

    def ratio(rec: list[float], plain: list[float]) -> float:
        return round(statistics.median(r / p for r, p in zip(rec, plain, strict=True)), 2)

    med = statistics.median
    out: dict = {
        "unrecorded_us_per_tick": round(med(wall_p), 2),
        "unrecorded_cpu_us_per_tick": round(med(cpu_p), 2),
        "bytes_per_tick": round(med(sizes)),
        "rounds": args.rounds,
    }
    for mode in modes:
        key = mode.replace(" ", "_")
        out[key] = {
            "recorded_us_per_tick": round(med(wall_r[mode]), 2),
            "ratio": ratio(wall_r[mode], wall_p),  # the median of the rounds' ratios
            "recorded_cpu_us_per_tick": round(med(cpu_r[mode]), 2),
            "cpu_ratio": ratio(cpu_r[mode], cpu_p),
            "setup_s": round(med(setups[mode]), 3),
        }
    if args.json:
        print(json.dumps(out))
        return 0
    pin = f", on core {sorted(PINNED[0])[0]} (writer: the others)" if PINNED else ""
    print(f"intercept at {args.coverage:.0%}: {args.rounds} rounds of {args.ticks} ticks{pin}")
    print("(medians; us per tick; ratio: recorded / unrecorded, the median of the rounds')")
    print(f"  {'':<16} {'wall':>8} {'ratio':>7} {'CPU':>8} {'ratio':>7}  set-up")
    print(
        f"  {'unrecorded':<16} {out['unrecorded_us_per_tick']:>8.1f} {'':>7} "
        f"{out['unrecorded_cpu_us_per_tick']:>8.1f}"
    )
    for mode in modes:
        o = out[mode.replace(" ", "_")]
        print(
            f"  {mode:<16} {o['recorded_us_per_tick']:>8.1f} {o['ratio']:>6.2f}x "
            f"{o['recorded_cpu_us_per_tick']:>8.1f} {o['cpu_ratio']:>6.2f}x  {o['setup_s']} s"
        )
    print(f"  file: {out['bytes_per_tick']} bytes per tick")
    return 0


if __name__ == "__main__":
    sys.exit(main())
