"""How the tick's cost grows with the number of agents, against a bare pymunk loop, in one run.

Each size is a square world at constant density (one agent per ``--area`` m², 100 by default)
with walls and an obstacle field (``--coverage``, 5 % by default), every agent a robot with a 5 m
sensor running the same wander/avoid FSA:

    WANDER (Wander, avoid_agent_gain 0.5) --CROWDED--> AVOID (MoveAway from class robot)
    AVOID --not CROWDED--> WANDER              CROWDED: Near, class robot, 3 m

The framework side runs the mission as drawn, nothing recorded. The bare side is the least a
hand-written pymunk program does with the same bodies: per tick and agent one position read, one
nearest-neighbour query (``point_query_nearest`` within the sensor's range, other agents and
obstacles) and one velocity set on the agent's control body, then a step. It replays the
framework's own velocity commands, so its bodies take the same paths and the solver meets the
same contacts: what is left is the physics and the least Python around it, the floor.

Every round runs the same scenario (episode 0) from a reset: ``--warmup`` ticks untimed, then
about ``--agent-ticks`` agent-ticks (at least ``--min-ticks`` ticks) timed in CPU time
(``time.process_time``); the bare loop replays the same ticks in a fresh space. The two sides
alternate which goes first, round by round, in this process; the figures are medians over
``--rounds`` rounds, the ratio the median of each round's framework time over its bare time (the
two ran back to back). Every size is built first; then each round times every size in turn
(in order, then in reverse), so a slow spell of the machine falls on all sizes alike. The
growth from 10 agents to the most is the median over the rounds of the two sizes' ratio in the
round, printed with its spread and the bare loop's own growth. Building the runtime and
resetting it are timed too (CPU).

    python benchmarks/scaling.py                          # 1, 10, 30, 100, 300, 1000 agents
    python benchmarks/scaling.py --agents 100 1000 --rounds 7 --json
    python benchmarks/scaling.py --objects 1     # a can per agent, sensed by every agent

With ``--objects K`` the field also holds K cans per agent, and the FSA's guards become
``CROWDED or CAN_NEAR`` (a can within 1.5 m), so every sensor looks at the cans every tick.

With ``--instructions`` it counts instead of timing: each side runs in a process of its own
under valgrind's cachegrind (``apt-get install valgrind``), for ``--warmup`` plus two numbers of
ticks, and the difference gives the instructions per agent-tick, which the machine's load does
not move (the bare side replays the framework's commands, recorded first in this process). An
instruction of the interpreter costs more time than one of chipmunk's step, so this ratio runs
below the timed one; it is the figure to compare two versions of the code with.

    python benchmarks/scaling.py --instructions --agents 10 100 1000
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import random
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pymunk
from throughput import bare_space  # benchmarks/throughput.py (the script's folder is on sys.path)

from ethogram.missions.loader import loads
from ethogram.missions.runtime import Runtime
from ethogram.sim.loop import run_ticks
from ethogram.sim.world import AGENT, OBSTACLE, World

SENSOR_RANGE = 5.0


def scaling_mission(
    n: int, area: float = 100.0, coverage: float = 0.05, seed: int = 1, objects: float = 0.0
) -> str:
    """The YAML text of the benchmark's mission with ``n`` agents (see the module docstring):
    a square world of ``n * area`` m², agents on a jittered lattice with
    random headings drawn from ``seed``; with ``objects``, that many cans per agent scattered
    over the field and CROWDED widened to a can within 1.5 m (every sensor looks at the cans
    each tick)."""
    side = math.sqrt(n * area)
    per_row = math.ceil(math.sqrt(n))
    cell = side / per_row
    r = random.Random(seed)
    robot = "class: robot, radius: 0.4, max_speed: 1.0, "
    robot += f"sensor: {{range: {SENSOR_RANGE}}}, fsa: roam"
    agents = []
    for i in range(n):
        cx = (i % per_row + 0.5) * cell + r.uniform(-0.2, 0.2) * cell
        cy = (i // per_row + 0.5) * cell + r.uniform(-0.2, 0.2) * cell
        pose = f"start: [{cx:.3f}, {cy:.3f}], heading: {r.uniform(0, 360):.1f}"
        first = f"&robot {{{robot}, " if i == 0 else "{<<: *robot, "
        agents.append(f"  r{i}: {first}{pose}}}")
    m = 1.0
    cans = round(n * objects)
    region = f"[[{m}, {m}], [{side - m:.3f}, {side - m:.3f}]]"
    crowded, calm = (
        ("CROWDED or CAN_NEAR", "not (CROWDED or CAN_NEAR)") if cans else ("CROWDED", "not CROWDED")
    )
    return "\n".join(
        [
            f"mission: scaling{n}",
            "ticks: 100000",
            f"seed: {seed}",
            "world:",
            f"  size: [{side:.3f}, {side:.3f}]",
            "  dt: 0.1",
            "  obstacles:",
            f"    field: {{region: {region}, coverage: {coverage}, radius: [0.5, 1.5]}}",
            *(
                [f"  objects: {{cans: {{class: can, count: {cans}, region: {region}}}}}"]
                * bool(cans)
            ),
            "agents:",
            *agents,
            "triggers:",
            "  CROWDED: {use: Near, class: robot, distance: 3.0}",
            *(["  CAN_NEAR: {use: Near, class: can, distance: 1.5}"] * bool(cans)),
            "assemblages:",
            "  WANDER: {use: Wander, avoid_agent_gain: 0.5}",
            "  AVOID: {use: MoveAway, class: robot, move_away_sphere: 3.0}",
            "fsa:",
            "  roam:",
            "    start: WANDER",
            "    states:",
            f"      WANDER: {{run: WANDER, go: [{{if: {crowded}, to: AVOID}}]}}",
            f"      AVOID: {{run: AVOID, go: [{{if: {calm}, to: WANDER}}]}}",
            "",
        ]
    )


class Commands:
    """A tick observer that keeps every agent's velocity command, tick by tick."""

    def __init__(self) -> None:
        self.ticks: list[list[tuple[float, float]]] = []

    def on_tick(self, world: World) -> None:
        self.ticks.append([(ag.cmd_x, ag.cmd_y) for ag in world.agents])


def bare_run(world: World, commands: list[list[tuple[float, float]]], warm: int) -> float:
    """CPU seconds of the bare loop over ``world``'s shapes and bodies, replaying ``commands``
    (the framework's, so the bodies move as the framework's did and meet the same contacts):
    ``warm`` ticks untimed, then the rest timed."""
    space, agents = bare_space(world)
    filters = []
    for i, (_, body) in enumerate(agents):
        group = i + 1
        for shape in body.shapes:  # an agent's query must not find itself
            shape.filter = pymunk.ShapeFilter(group=group, categories=AGENT)
        filters.append(pymunk.ShapeFilter(group=group, mask=AGENT | OBSTACLE))
    pairs = list(zip(agents, filters, strict=True))
    query = space.point_query_nearest
    dt = world.dt
    t0 = 0.0
    for k, tick in enumerate(commands):
        if k == warm:
            t0 = time.process_time()
        for ((ctrl, body), sense), v in zip(pairs, tick, strict=True):
            query(body.position, SENSOR_RANGE, sense)
            ctrl.velocity = v
        space.step(dt)
    return time.process_time() - t0


def reset(rt: Runtime) -> None:
    """What :meth:`Runtime.run` does before the first tick (always episode 0: every round runs
    the same scenario)."""
    rt.world.reset(0)
    for c in rt.controllers:
        c.reset()


class Size:
    """One size of the benchmark: its runtime, its commands for the bare loop, its timings."""

    def __init__(self, n: int, args: argparse.Namespace) -> None:
        self.n = n
        text = scaling_mission(n, args.area, args.coverage, args.seed, args.objects)
        t = time.process_time()
        mission = loads(text, f"scaling{n}")
        self.load_s = time.process_time() - t
        t = time.process_time()
        self.rt = Runtime(mission, args.seed)
        self.build_s = time.process_time() - t
        self.ticks = max(args.min_ticks, args.agent_ticks // n)
        self.warm = args.warmup
        self.commands = Commands()
        reset(self.rt)
        total = self.warm + self.ticks
        rt = self.rt
        if (
            run_ticks(
                rt.world, rt.controllers, total, end_when=rt.end_when, observer=self.commands
            ).ticks
            != total
        ):
            raise SystemExit(f"{n} agents: the run ended early")
        self.fw_s: list[float] = []
        self.bare_s: list[float] = []
        self.reset_s: list[float] = []

    def round(self, k: int) -> None:
        """Time both sides once, back to back (which goes first alternates with ``k``)."""
        rt, warm = self.rt, self.warm
        world, ctls, end = rt.world, rt.controllers, rt.end_when
        for side in ("fw", "bare") if k % 2 == 0 else ("bare", "fw"):
            if side == "bare":
                self.bare_s.append(bare_run(world, self.commands.ticks, warm))
                continue
            t = time.process_time()
            reset(rt)
            self.reset_s.append(time.process_time() - t)
            run_ticks(world, ctls, warm, end_when=end)
            t = time.process_time()
            run_ticks(world, ctls, warm + self.ticks, end_when=end)
            self.fw_s.append(time.process_time() - t)

    def us_per_agent_tick(self, k: int) -> float:
        """Round ``k``'s framework time per agent-tick (us)."""
        return self.fw_s[k] / self.ticks / self.n * 1e6

    def row(self, rounds: int) -> dict[str, Any]:
        fw, br = statistics.median(self.fw_s), statistics.median(self.bare_s)
        ticks, n = self.ticks, self.n
        # Each round's two sides ran back to back: their ratio cancels the machine's drifting
        # load better than the ratio of the medians does.
        ratio = statistics.median(f / b for f, b in zip(self.fw_s, self.bare_s, strict=True))
        return {
            "agents": n,
            "obstacles": len(self.rt.world.statics),
            "ticks": ticks,
            "framework_ticks_per_s": round(ticks / fw, 1),
            "framework_us_per_agent_tick": round(fw / ticks / n * 1e6, 2),
            "bare_ticks_per_s": round(ticks / br, 1),
            "bare_us_per_agent_tick": round(br / ticks / n * 1e6, 2),
            "ratio": round(ratio, 2),
            "load_s": round(self.load_s, 3),
            "build_s": round(self.build_s, 3),
            "reset_s": round(statistics.median(self.reset_s), 3),
            "rounds": rounds,
        }


def measure(ns: list[int], args: argparse.Namespace) -> list[Size]:
    """The benchmark at each of ``ns`` agents: every size is built first, then each round
    times every size in turn (in order, then in reverse, round by round), so that a slow
    spell of the machine falls on all sizes alike rather than on one."""
    sizes = [Size(n, args) for n in ns]
    for k in range(args.rounds):
        for size in sizes if k % 2 == 0 else sizes[::-1]:
            size.round(k)
    return sizes


def drive(side: str, n: int, ticks: int, args: argparse.Namespace, commands: str) -> None:
    """What one cachegrind process runs: the framework (``fw``) or the bare loop (``bare``,
    replaying the commands pickled in ``commands``) at ``n`` agents for ``ticks`` ticks after
    a reset, as a round of :func:`measure` does."""
    rt = Runtime(
        loads(scaling_mission(n, args.area, args.coverage, args.seed, args.objects), "s"), args.seed
    )
    if side == "bare":
        with open(commands, "rb") as f:
            bare_run(rt.world, pickle.load(f)[:ticks], 0)
        return
    reset(rt)
    if run_ticks(rt.world, rt.controllers, ticks, end_when=rt.end_when).ticks != ticks:
        raise SystemExit(f"{n} agents: the run ended early")


def _cachegrind(argv: list[str]) -> int:
    """Instructions of this script run with ``argv`` under cachegrind (same addresses, same
    hash seed every run)."""
    cmd = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null"]
    cmd += [sys.executable, __file__, *argv]
    if shutil.which("setarch"):
        cmd = ["setarch", os.uname().machine, "-R", *cmd]
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    m = re.search(r"I\s+refs:\s+([\d,]+)", out.stderr)
    if m is None:
        raise SystemExit(f"no instruction count in valgrind's output:\n{out.stderr[-2000:]}")
    return int(m.group(1).replace(",", ""))


def instructions(n: int, args: argparse.Namespace) -> dict[str, Any]:
    """Instructions per agent-tick of both sides at ``n`` agents (see the module docstring)."""
    short = args.warmup
    long = short + max(args.min_ticks, args.agent_ticks // 3 // n)
    rt = Runtime(
        loads(scaling_mission(n, args.area, args.coverage, args.seed, args.objects), "s"), args.seed
    )
    commands = Commands()
    reset(rt)
    run_ticks(rt.world, rt.controllers, long, end_when=rt.end_when, observer=commands)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "commands.pickle")
        with open(path, "wb") as f:
            pickle.dump(commands.ticks, f)
        common = ["--area", str(args.area), "--coverage", str(args.coverage)]
        common += ["--objects", str(args.objects)]
        common += ["--seed", str(args.seed)]
        jobs = [
            ["--drive", side, str(n), str(t), path, *common]
            for side in ("fw", "bare")
            for t in (short, long)
        ]
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            fw0, fw1, bare0, bare1 = pool.map(_cachegrind, jobs)
    fw = (fw1 - fw0) / (long - short) / n
    bare = (bare1 - bare0) / (long - short) / n
    return {
        "agents": n,
        "ticks": long - short,
        "framework_instructions_per_agent_tick": round(fw),
        "bare_instructions_per_agent_tick": round(bare),
        "ratio": round(fw / bare, 2),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[1, 10, 30, 100, 300, 1000])
    ap.add_argument("--area", type=float, default=100.0, help="m² per agent (default 100)")
    ap.add_argument("--coverage", type=float, default=0.05, help="obstacle field (default 0.05)")
    ap.add_argument(
        "--objects",
        type=float,
        default=0.0,
        help="cans per agent, and CROWDED also when a can is within 1.5 m (default 0: none)",
    )
    ap.add_argument("--agent-ticks", type=int, default=30_000, help="per round and side")
    ap.add_argument("--min-ticks", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=20, help="ticks before each timed round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--instructions", action="store_true", help="count instructions under cachegrind"
    )
    ap.add_argument("--drive", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.drive:
        side, n, ticks, path = args.drive
        drive(side, int(n), int(ticks), args, path)
        return 0
    if args.instructions:
        if shutil.which("valgrind") is None:
            raise SystemExit("--instructions needs valgrind: apt-get install valgrind")
        if not args.json:
            print(
                "wander/avoid, instructions per agent-tick under cachegrind (the difference "
                f"between {args.warmup} ticks and more)\n"
            )
            print(f"{'agents':>7} {'ticks':>6} {'framework':>10} {'bare':>8} {'ratio':>6}")
        for n in args.agents:
            row = instructions(n, args)
            if args.json:
                print(json.dumps(row), flush=True)
            else:
                print(
                    f"{n:>7} {row['ticks']:>6} {row['framework_instructions_per_agent_tick']:>10,}"
                    f" {row['bare_instructions_per_agent_tick']:>8,} {row['ratio']:>5.2f}x",
                    flush=True,
                )
        return 0
    if not args.json:
        print(
            f"wander/avoid at {args.area:g} m² per agent, {args.coverage:.0%} obstacles"
            + (f", {args.objects:g} cans per agent" if args.objects else "")
            + f"; CPU time, medians of {args.rounds} alternating rounds\n"
        )
        print(
            f"{'agents':>7} {'ticks':>6} {'ticks/s':>9} {'us/agent-tick':>14} "
            f"{'bare ticks/s':>13} {'bare us/a-t':>12} {'ratio':>6} "
            f"{'build s':>8} {'reset s':>8}"
        )
    sizes = measure(args.agents, args)
    rows = [size.row(args.rounds) for size in sizes]
    for row in rows:
        n = row["agents"]
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(
                f"{n:>7} {row['ticks']:>6} {row['framework_ticks_per_s']:>9.0f} "
                f"{row['framework_us_per_agent_tick']:>14.1f} {row['bare_ticks_per_s']:>13.0f} "
                f"{row['bare_us_per_agent_tick']:>12.1f} {row['ratio']:>5.2f}x "
                f"{row['build_s']:>8.3f} {row['reset_s']:>8.3f}",
                flush=True,
            )
    by_n = {s.n: s for s in sizes}
    if not args.json and 10 in by_n and max(by_n) > 10:
        top, ten = by_n[max(by_n)], by_n[10]
        # the two sizes' timings of one round ran minutes apart at most: their ratio, round by
        # round, is less moved by the machine than the ratio of the medians
        growth = [top.us_per_agent_tick(k) / ten.us_per_agent_tick(k) for k in range(args.rounds)]
        bare = [
            (top.bare_s[k] / top.ticks / top.n) / (ten.bare_s[k] / ten.ticks / ten.n)
            for k in range(args.rounds)
        ]
        print(
            f"\nus per agent-tick, {top.n} agents / 10 agents: {statistics.median(growth):.2f}x "
            f"(median of the rounds, {min(growth):.2f}x to {max(growth):.2f}x; the bare loop's "
            f"{statistics.median(bare):.2f}x)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
