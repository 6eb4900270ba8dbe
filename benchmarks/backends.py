"""The same mission in two worlds: how often the mine intercepts the tank, in pymunk and in IR-SIM.

For each mission file given (a bundled mission, or a ``policy.yaml`` exported by ``ethogram
learn``) and each seed, one run per backend (``world.backend=pymunk`` and ``=irsim``) and per
drive (``--drive differential`` puts every agent on a differential base as well), exactly as
``ethogram run MISSION --seed S --set world.backend=B`` runs it. A run intercepts when the
agent ``--target`` (default ``tank``) is destroyed. Printed: the intercept rate, the median
ticks of the runs that intercept, how many runs had a body touch an obstacle (IR-SIM reports
each touch as an event; its contacts stop the body there, as pymunk's do), and the time per
tick of each backend as a ratio to pymunk's (runs alternate backends; medians).

    python benchmarks/backends.py intercept --seeds 50
    ethogram learn intercept --out L && python benchmarks/backends.py L/policy.yaml --seeds 50
    python benchmarks/backends.py intercept --seeds 50 --drive differential

Needs ``pip install 'ethogram[irsim]'``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Any

import ethogram
from ethogram.missions.runtime import Runtime


def run_once(mission: str, seed: int, backend: str, extra: list[str]) -> tuple[Any, float]:
    """One run (the result and its seconds per tick)."""
    m = ethogram.load(mission, [f"world.backend={backend}", *extra])
    rt = Runtime(m, seed=seed)
    t0 = time.perf_counter()
    r = rt.run()
    return r, (time.perf_counter() - t0) / max(1, r.ticks)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("missions", nargs="+", help="mission names or files (e.g. L/policy.yaml)")
    ap.add_argument("--seeds", type=int, default=50, help="seeds 1..N (default 50)")
    ap.add_argument("--target", default="tank", help="the agent an intercept destroys")
    ap.add_argument(
        "--drive",
        choices=["holonomic", "differential"],
        default="holonomic",
        help="the drive of every agent (default: as the file says)",
    )
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    rows = []
    for mission in args.missions:
        extra: list[str] = []
        if args.drive == "differential":
            agents = ethogram.load(mission).model.agents
            extra = [f"agents.{a}.drive=differential" for a in agents]
        stats: dict[str, dict[str, list[Any]]] = {
            b: {"hit": [], "ticks": [], "touch": [], "tick_s": []} for b in ("pymunk", "irsim")
        }
        for seed in range(1, args.seeds + 1):
            order = ("pymunk", "irsim") if seed % 2 else ("irsim", "pymunk")
            for backend in order:
                r, per_tick = run_once(mission, seed, backend, extra)
                s = stats[backend]
                hit = not r.agents[args.target].alive
                s["hit"].append(hit)
                if hit:
                    s["ticks"].append(r.ticks)
                s["touch"].append(any(e["kind"] == "collision" for e in r.events))
                s["tick_s"].append(per_tick)
        base = statistics.median(stats["pymunk"]["tick_s"])
        for backend, s in stats.items():
            rows.append(
                {
                    "mission": mission,
                    "drive": args.drive,
                    "backend": backend,
                    "runs": len(s["hit"]),
                    "intercepts": sum(s["hit"]),
                    "rate": sum(s["hit"]) / len(s["hit"]),
                    "median_ticks": statistics.median(s["ticks"]) if s["ticks"] else None,
                    "runs_touching_obstacles": sum(s["touch"]),
                    "tick_time_vs_pymunk": statistics.median(s["tick_s"]) / base,
                }
            )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(
        f"{'mission':24} {'drive':12} {'backend':8} {'intercepts':>12} {'median ticks':>13} "
        f"{'touching':>9} {'tick time':>10}"
    )
    for r in rows:
        mt = "-" if r["median_ticks"] is None else f"{r['median_ticks']:g}"
        print(
            f"{r['mission']:24} {r['drive']:12} {r['backend']:8} "
            f"{r['intercepts']:>4}/{r['runs']:<3} {r['rate']:>4.0%} {mt:>13} "
            f"{r['runs_touching_obstacles']:>9} {r['tick_time_vs_pymunk']:>9.1f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
