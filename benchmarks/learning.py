"""CPU time of the default learning session next to a bare pymunk loop over the same world.

The session is `ethogram learn intercept` as the CLI runs it (200 scenarios of at most 300 ticks,
the mission's 10 % field, then its 20 evaluation scenarios), timed in-process from building the
session to its result, nothing recorded or written. The bare figure is the throughput benchmark's
bare loop (one velocity set and one nearest-obstacle query per agent per tick, then a step) over
the same world, for as many ticks as the session ran (learning and evaluation): the physics
floor of those ticks. Both are CPU time (``time.process_time``: what other processes do on a
shared machine counts less than in wall time). As in the command's own process, what start-up
made (the library, the mission's model) is frozen out of the garbage collector's generations
before the sessions run (``gc.freeze``; ``--no-freeze`` leaves it in).

How a run goes, against a shared machine's noise (the CPU time of the same work moves by half
between minutes on a virtual machine whose other hyperthread is busy): one untimed session
first (it tells how many ticks the bare loop runs), then the bare loop and the sessions in
turn, ``bare, session, bare, session, ..., bare``: each session sits between two timings of
its floor, and its ratio is its time over the mean of those two. The ratio quoted is the
median of the rounds' ratios, with their spread (lowest and highest) and the spread of the
floor itself (its highest timing over its lowest: 1.0 on a quiet machine); and, as a check, the
fastest session over the fastest floor (noise only ever slows a timing down, so the fastest of
each is the least disturbed).

    python benchmarks/learning.py
    python benchmarks/learning.py --set world.obstacles.field.coverage=0 --rounds 7
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import statistics
import sys
import time

from throughput import time_bare  # benchmarks/throughput.py (the script's folder is on sys.path)

import ethogram
from ethogram.learner import LearnResult, Session


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="intercept")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--no-freeze",
        action="store_true",
        help="leave start-up's objects in the garbage collector's generations (the command "
        "freezes them before its work: gc.freeze)",
    )
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    mission = ethogram.load(args.mission, args.overrides)
    load_s = time.perf_counter() - t0
    if not args.no_freeze:
        # as the command's own process does once its start-up is over (ethogram/cli.py,
        # _StartUp): what start-up made is kept out of the session's garbage collections
        gc.freeze()
    clock = time.process_time

    def session() -> tuple[float, Session, LearnResult]:
        t = clock()
        s = Session(mission, args.seed)
        res = s.run()
        return clock() - t, s, res

    _, s, result = session()  # untimed: how many ticks the floor runs, over which world
    ev = result.evaluation
    ticks = sum(r.ticks for r in result.rows) + (sum(ev.ticks) if ev is not None else 0)
    world = s.runtime.world
    cpus: list[float] = []
    bares = [time_bare(world, ticks, clock)]
    for _ in range(args.rounds):
        cpu, s, result = session()
        cpus.append(cpu)
        bares.append(time_bare(world, ticks, clock))
    cpu = statistics.median(cpus)
    bare = statistics.median(bares)
    # each session over the mean of the floor timed just before and just after it
    ratios = [c / ((bares[i] + bares[i + 1]) / 2) for i, c in enumerate(cpus)]
    ratio = statistics.median(ratios)
    out = {
        "mission": args.mission,
        "overrides": args.overrides,
        "scenarios": result.scenarios,
        "ticks": ticks,
        "load_s": round(load_s, 3),
        "session_s": round(cpu, 3),
        "session_us_per_tick": round(cpu / ticks * 1e6, 2),
        "bare_s_same_ticks": round(bare, 3),
        "bare_us_per_tick": round(bare / ticks * 1e6, 2),
        "ratio": round(ratio, 2),
        "ratio_low": round(min(ratios), 2),
        "ratio_high": round(max(ratios), 2),
        "ratios": [round(r, 3) for r in ratios],
        "bare_spread": round(max(bares) / min(bares), 2),
        "ratio_of_fastest": round(min(cpus) / min(bares), 2),
        "rewarded": result.rewarded,
        "max_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "rounds": args.rounds,
        "frozen": not args.no_freeze,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"{args.mission} {' '.join(args.overrides)}: {result.scenarios} scenarios, "
            f"{ticks} ticks (learning and evaluation), CPU time, medians of {args.rounds} rounds"
        )
        print(f"  mission load       {out['load_s']:>7.3f} s (once)")
        print(
            f"  learning session   {out['session_s']:>7.3f} s   "
            f"{out['session_us_per_tick']:>6} us/tick"
        )
        print(
            f"  bare pymunk loop   {out['bare_s_same_ticks']:>7.3f} s   "
            f"{out['bare_us_per_tick']:>6} us/tick  (same world, same ticks)"
        )
        print(
            f"  ratio              {out['ratio']:>7.2f} x    "
            f"(rounds {out['ratio_low']:.2f} to {out['ratio_high']:.2f})"
        )
        print(
            f"  floor's spread     {out['bare_spread']:>7.2f} x    "
            "(its slowest timing over its fastest)"
        )
        print(
            f"  fastest / fastest  {out['ratio_of_fastest']:>7.2f} x    "
            "(the least disturbed session over the least disturbed floor)"
        )
        print(f"  peak RSS           {out['max_rss_mb']:>7} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
