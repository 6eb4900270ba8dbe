"""The paper's obstacle-density study on each executor: wall time, and the speed-up over serial.

Runs ``ethogram experiment paper``'s grid (8 densities x 8 trials of 200 scenarios, 64
sessions) serially and on the process pool (and on Ray with ``--ray``), in one run, each writing
its results to a temporary folder, and checks that every executor gives the same table.
``--trials N`` runs a smaller study (the same grid, fewer trials per density).

    python benchmarks/experiment.py            # about 2 minutes on 2 cores
    python benchmarks/experiment.py --trials 2 --ray
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import ethogram
from ethogram.experiments import PAPER, Experiment, parse_grid


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=int(PAPER["trials"]))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--ray", action="store_true", help="also time the Ray executor")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    mission = ethogram.load(str(PAPER["mission"]))
    axes = parse_grid(list(PAPER["grid"]))
    executors = ["serial", "process"] + (["ray"] if args.ray else [])
    out: dict[str, object] = {"sessions": 0, "workers": args.workers, "cpus": os.cpu_count()}
    tables = {}
    with tempfile.TemporaryDirectory() as d:
        for name in executors:
            exp = Experiment(
                mission,
                axes,
                trials=args.trials,
                seed=int(mission.model.seed),
                scenarios=int(PAPER["scenarios"]),
                ticks=int(PAPER["ticks"]),
                out=Path(d) / name,
            )
            t = time.perf_counter()
            res = exp.run(name, workers=None if name == "serial" else args.workers)
            out[f"{name}_s"] = round(time.perf_counter() - t, 2)
            out["sessions"] = len(res.rows)
            out["ticks"] = sum(r.ticks for r in res.rows)
            tables[name] = rows(Path(d) / name / "results.csv")
    out["same_results"] = all(t == tables["serial"] for t in tables.values())
    for name in executors[1:]:
        out[f"{name}_speedup"] = round(float(out["serial_s"]) / float(out[f"{name}_s"]), 2)
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"paper study: {out['sessions']} sessions, {out['ticks']} ticks, "
        f"{out['cpus']} CPUs, {args.workers} workers"
    )
    for name in executors:
        extra = f"  {out[f'{name}_speedup']:.2f} x serial" if name != "serial" else ""
        print(f"  {name:<8} {out[f'{name}_s']:>7.1f} s{extra}")
    print(f"  identical results on every executor: {'yes' if out['same_results'] else 'NO'}")
    return 0 if out["same_results"] else 1


if __name__ == "__main__":
    sys.exit(main())
