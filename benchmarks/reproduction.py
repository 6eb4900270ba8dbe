"""The paper's learning figures over seeds: which policy each session ends with, rewards, Q values.

For each coverage and terminal semantics, runs the default intercept session (200 scenarios of
300 ticks) for seeds 1 to 8 and prints a Markdown table: the learned policy (00 01 10 11, first
letters of the actions; a lower-case letter marks a state never visited, whose row keeps its
random initial values), the reference policy it matches on visited states, the rewarded
scenarios among the first and last 50, the scenario of convergence and Q(11, TERMINATE).

    python benchmarks/reproduction.py                        # 0 % and 5 %, paper and absorbing
    python benchmarks/reproduction.py --coverage 0.1 --terminal paper --seeds 1-16
"""

from __future__ import annotations

import argparse
import sys
import time

import ethogram
from ethogram.learner import Session


def seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coverage", type=float, action="append", default=None)
    ap.add_argument("--terminal", action="append", choices=["paper", "absorbing"], default=None)
    ap.add_argument("--seeds", type=seeds, default=seeds("1-8"))
    args = ap.parse_args(argv)
    for cov in args.coverage or [0.0, 0.05]:
        for terminal in args.terminal or ["paper", "absorbing"]:
            m = ethogram.load(
                "intercept", [f"world.obstacles.field.coverage={cov}", f"learn.terminal={terminal}"]
            )
            print(f"\ncoverage {cov:.0%}, terminal: {terminal}\n")
            print(
                "| seed | policy 00 01 10 11 | matches | rewarded first 50 / last 50 | "
                "converged at | Q(11, TERMINATE) | wall s |"
            )
            print("|---|---|---|---|---|---|---|")
            ok = 0
            for seed in args.seeds:
                t = time.perf_counter()
                r = Session(m, seed).run()
                wall = time.perf_counter() - t
                pol = r.policy_map()
                letters = " ".join(
                    pol[s][0] if n else pol[s][0].lower()
                    for s, n in zip(r.states, r.visits, strict=True)
                )
                ok += bool(r.matches)
                q11t = r.q_map()["11"]["TERMINATE"]
                print(
                    f"| {seed} | {letters} | {', '.join(r.matches) or '-'} | "
                    f"{r.rewarded_in(1, 50)} / {r.rewarded_in(151, 200)} | "
                    f"{r.converged_at} | {q11t:.2f} | {wall:.2f} |"
                )
            print(f"\n{ok} of {len(args.seeds)} sessions end with one of the paper's policies.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
