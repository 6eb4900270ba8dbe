"""What recording costs the simulation's process, in instructions per tick (valgrind).

Wall time on a shared virtual machine moves by 10 % between invocations; instruction counts do
not. This runs intercept (10 % obstacles) under ``valgrind --tool=cachegrind`` unrecorded and
with a recorder whose sink pickles each batch, as the writer's pipe does, and drops it (what a
recording asks of the simulation's process; the writer process does the rest), each for two
lengths, and prints the difference per tick: instructions, first-level instruction- and
data-cache misses.

    python benchmarks/instructions.py [--ticks 1000 5000]

Needs valgrind (``apt-get install valgrind``); each run takes 20 to 60 s.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.reduction import ForkingPickler

COUNTS = {"instructions": "I   refs", "I1 misses": "I1  misses", "D1 misses": "D1  misses"}


def drive(mode: str, ticks: int) -> None:
    """Run whole scenarios until ``ticks``: unrecorded (``plain``) or captured (``capture``)."""
    import ethogram
    from ethogram.missions.runtime import Runtime
    from ethogram.recording import RunRecorder
    from ethogram.streams import Sink, Target

    class Discard(Sink):
        def flush(self) -> None:  # what ProcessSink does, but the pipe
            ForkingPickler.dumps(self._pending)
            self._pending = []

    rt = Runtime(ethogram.load("intercept", ["world.obstacles.field.coverage=0.1"]), 1)
    rec = None
    if mode == "capture":
        rec = RunRecorder(Discard(Target("instructions")), rt)
        rec.static()
    done = offset = k = 0
    while done < ticks:
        if rec is not None:
            rec.begin(offset)
        result = rt.run(episode=k, observer=rec)
        if rec is not None:
            rec.end(result)
        done += result.ticks
        offset += result.ticks + 1
        k += 1
    if rec is not None:
        rec.flush()
    print(done)


def measure(mode: str, ticks: int) -> tuple[int, dict[str, int]]:
    """(ticks run, counts) of one run under cachegrind."""
    cmd = [
        "valgrind",
        "--tool=cachegrind",
        "--cache-sim=yes",
        "--cachegrind-out-file=/dev/null",
        sys.executable,
        __file__,
        "--drive",
        mode,
        str(ticks),
    ]
    if shutil.which("setarch"):  # the same addresses every run
        cmd = ["setarch", os.uname().machine, "-R", *cmd]
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    counts = {}
    for name, label in COUNTS.items():
        m = re.search(re.escape(label) + r":\s+([\d,]+)", out.stderr)
        if m is None:
            raise SystemExit(f"no '{label}' in valgrind's output:\n{out.stderr[-2000:]}")
        counts[name] = int(m.group(1).replace(",", ""))
    return int(out.stdout.split()[-1]), counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, nargs=2, default=[1000, 5000], metavar=("SHORT", "LONG"))
    ap.add_argument("--drive", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.drive:
        drive(args.drive[0], int(args.drive[1]))
        return 0
    if shutil.which("valgrind") is None:
        raise SystemExit("needs valgrind: apt-get install valgrind")
    jobs = [(mode, n) for mode in ("plain", "capture") for n in args.ticks]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        results = dict(zip(jobs, pool.map(lambda j: measure(*j), jobs), strict=True))
    per_tick = {}
    for mode in ("plain", "capture"):
        (t0, c0), (t1, c1) = results[(mode, args.ticks[0])], results[(mode, args.ticks[1])]
        per_tick[mode] = {k: (c1[k] - c0[k]) / (t1 - t0) for k in COUNTS}
    print(
        f"intercept at 10%, per tick (the difference between {args.ticks[0]} and "
        f"{args.ticks[1]} ticks, so start-up cancels)\n"
    )
    print(f"  {'':14}{'unrecorded':>12}{'captured':>12}{'added':>10}")
    for k in COUNTS:
        a, b = per_tick["plain"][k], per_tick["capture"][k]
        print(f"  {k:14}{a:12,.0f}{b:12,.0f}{(b - a) / a:10.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
