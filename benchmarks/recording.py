"""The cost of recording a run to rerun: ticks per second with and without, in one run.

Each round runs whole intercept scenarios (10 % obstacles) until at least ``--ticks`` ticks, once
unrecorded and once with a full per-tick recording to an .rrd file (agents, labels, commands,
each schema's vector, aim points, trails, state and trigger timelines, the log), interleaved;
medians are quoted. The recorded time includes sending the columns and flushing the file;
opening the stream and the static geometry (once per recording) are reported apart.

    python benchmarks/recording.py
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import ethogram
from ethogram.missions.runtime import Runtime
from ethogram.recording import RunRecorder, blueprint, open_stream


def unrecorded(rt: Runtime, min_ticks: int) -> tuple[float, float, int]:
    """Whole scenarios until ``min_ticks``: (wall seconds, CPU seconds of the process, ticks)."""
    ticks, k = 0, 0
    t, c = time.perf_counter(), time.process_time()
    while ticks < min_ticks:
        ticks += rt.run(episode=k).ticks
        k += 1
    return time.perf_counter() - t, time.process_time() - c, ticks


def recorded(rt: Runtime, min_ticks: int, path: Path) -> tuple[float, float, int, float, int]:
    """As :func:`unrecorded`, recorded to ``path`` (CPU time counts rerun's threads too); then
    the stream set-up time and the file's size."""
    t0 = time.perf_counter()
    stream = open_stream(
        "bench", path, blueprint_=blueprint(rt.spec.size, list(rt.mission.model.fsa))
    )
    rec = RunRecorder(stream.rec, rt)
    rec.static()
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
    stream.close()  # waits for the file to be written
    return time.perf_counter() - t, time.process_time() - c, ticks, setup, path.stat().st_size


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coverage", type=float, default=0.10)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    m = ethogram.load("intercept", [f"world.obstacles.field.coverage={args.coverage}"])
    rt = Runtime(m, 1)
    # per round: microseconds per tick, wall and CPU, unrecorded and recorded
    wall_p, wall_r, cpu_p, cpu_r, setups, sizes = [], [], [], [], [], []
    with tempfile.TemporaryDirectory() as d:
        unrecorded(rt, 500)
        recorded(rt, 500, Path(d) / "warm.rrd")
        for i in range(args.rounds):
            w, c, n = unrecorded(rt, args.ticks)
            wall_p.append(1e6 * w / n)
            cpu_p.append(1e6 * c / n)
            w, c, n, setup, size = recorded(rt, args.ticks, Path(d) / f"r{i}.rrd")
            wall_r.append(1e6 * w / n)
            cpu_r.append(1e6 * c / n)
            setups.append(setup)
            sizes.append(size / n)

    def ratio(rec: list[float], plain: list[float]) -> float:
        return round(statistics.median(r / p for r, p in zip(rec, plain, strict=True)), 2)

    med = statistics.median
    out = {
        "unrecorded_us_per_tick": round(med(wall_p), 2),
        "recorded_us_per_tick": round(med(wall_r), 2),
        "ratio": ratio(wall_r, wall_p),  # the median of the rounds' ratios
        "unrecorded_cpu_us_per_tick": round(med(cpu_p), 2),
        "recorded_cpu_us_per_tick": round(med(cpu_r), 2),
        "cpu_ratio": ratio(cpu_r, cpu_p),
        "stream_setup_s": round(med(setups), 3),
        "bytes_per_tick": round(med(sizes)),
        "rounds": args.rounds,
    }
    if args.json:
        print(json.dumps(out))
    else:
        o = out
        print(f"intercept at {args.coverage:.0%}: {args.rounds} rounds of {args.ticks} ticks")
        print("              unrecorded  recorded  ratio (medians, us per tick)")
        for k, name in (("", "wall"), ("cpu_", "CPU")):
            a, b, r = o[f"unrecorded_{k}us_per_tick"], o[f"recorded_{k}us_per_tick"], o[f"{k}ratio"]
            print(f"  {name:<10}  {a:>10.1f}  {b:>8.1f}  {r:>5.2f} x")
        print(f"  file        {o['bytes_per_tick']} bytes/tick")
        print(f"  stream and static geometry: {o['stream_setup_s']} s once per recording")
    return 0


if __name__ == "__main__":
    sys.exit(main())
