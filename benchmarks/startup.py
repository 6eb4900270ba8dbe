"""What a whole ethogram command costs as a process, next to what it does inside.

Each round runs, in a fresh process each and in alternating order:

- ``python -c pass``: the interpreter alone;
- ``python -c "import pydantic.main, pymunk, yaml"``: the libraries every command needs;
- ``ethogram run MISSION --no-record``: the whole command (load, check, build, run, report);
- ``ethogram learn MISSION --no-record --out TMP``: the whole command;
- ``ethogram learn MISSION --no-record --out TMP --json``: the same, printing its result as
  JSON, which holds the session's own CPU time (``cpu_time``: its scenarios and evaluation);
- the learning session alone, timed inside a process (``Session(mission).run()``, as
  benchmarks/learning.py times it).

and prints the medians of each process's CPU time (user + system, from ``getrusage`` of the
children: what other processes on a shared machine do counts far less than in wall time) and
wall time, and the learn command's CPU beyond its session: measured inside one process (the
``--json`` process's CPU less its session's ``cpu_time``, the median over rounds; it does not
draw the summary table), and across processes (the plain command less the session timed in a
process of its own: noisier, each side moving with the machine on its own). ethogram's modules
are compiled first (``__pycache__``, as an installed package has them), so that no process
compiles them, not even where ``PYTHONDONTWRITEBYTECODE`` is set.

    python benchmarks/startup.py
    python benchmarks/startup.py --mission patrol --rounds 9 --json
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

SESSION = """
import sys, time
import ethogram
from ethogram.learner import Session
m = ethogram.load(sys.argv[1])
t = time.process_time()
Session(m, None).run()
print(time.process_time() - t)
"""


def timed(cmd: list[str], cwd: str) -> tuple[float, float, str]:
    """CPU seconds (user + system) and wall seconds of ``cmd`` as a child process started in
    ``cwd``, and its standard output. (Not in the repository's root: there ``python -c`` would
    import the source folder ``ethogram/`` instead of the installed package, which has the
    subpackages pyproject.toml maps from the other folders.)"""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=cwd).stdout
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime, wall, out


def compile_ethogram() -> None:
    """Byte-compile every module of ethogram's packages where they are (an editable install's
    source tree gets ``__pycache__`` folders, which git ignores)."""
    import compileall
    import importlib.util
    from pathlib import Path

    for pkg in ("ethogram", *(f"ethogram.{p}" for p in PACKAGES)):
        spec = importlib.util.find_spec(pkg)
        if spec is not None and spec.origin is not None:
            compileall.compile_dir(Path(spec.origin).parent, maxlevels=0, quiet=1)


#: ethogram's subpackages (pyproject.toml maps each to a top-level folder).
PACKAGES = ("sim", "assemblages", "triggers", "missions", "learner")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="intercept")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    compile_ethogram()
    ethogram = shutil.which("ethogram") or "ethogram"
    py = sys.executable
    tmp = tempfile.mkdtemp(prefix="ethogram-startup-")
    sides: dict[str, list[str] | None] = {
        "python -c pass": [py, "-c", "pass"],
        "import pydantic, pymunk, yaml": [py, "-c", "import pydantic.main, pymunk, yaml"],
        f"ethogram run {args.mission} --no-record": [ethogram, "run", args.mission, "--no-record"],
        f"ethogram learn {args.mission} --no-record": None,  # a fresh --out each time
        f"ethogram learn {args.mission} --no-record --json": None,
        "learning session (in-process)": [py, "-c", SESSION, args.mission],
    }
    cpu: dict[str, list[float]] = {k: [] for k in sides}
    wall: dict[str, list[float]] = {k: [] for k in sides}
    session: list[float] = []
    beyond: list[float] = []  # the --json process's CPU less its own session's
    names = list(sides)
    try:
        for r in range(args.rounds):
            for name in names if r % 2 == 0 else names[::-1]:
                cmd = sides[name]
                if cmd is None:
                    out = tempfile.mkdtemp(dir=tmp)
                    cmd = [ethogram, "learn", args.mission, "--no-record", "--out", out + "/o"]
                    cmd += ["--json"] if name.endswith("--json") else []
                c, w, text = timed(cmd, tmp)
                cpu[name].append(c)
                wall[name].append(w)
                if name.endswith("--json"):
                    beyond.append(c - json.loads(text)["cpu_time"])
                if name.startswith("learning session"):
                    session.append(float(text.split()[-1]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows: dict[str, Any] = {
        name: {
            "cpu_s": round(statistics.median(cpu[name]), 3),
            "wall_s": round(statistics.median(wall[name]), 3),
        }
        for name in names
    }
    learn = rows[f"ethogram learn {args.mission} --no-record"]["cpu_s"]
    inside = round(statistics.median(session), 3)
    out = {
        "mission": args.mission,
        "rounds": args.rounds,
        "processes": rows,
        "session_cpu_s": inside,
        "learn_beyond_session_cpu_s": round(statistics.median(beyond), 3),
        "learn_beyond_session_across_processes_cpu_s": round(learn - inside, 3),
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"whole processes, medians of {args.rounds} alternating rounds\n")
    print(f"{'':46} {'CPU s':>7} {'wall s':>7}")
    for name in names:
        print(f"{name:46} {rows[name]['cpu_s']:>7.3f} {rows[name]['wall_s']:>7.3f}")
    print(f"\n{'the session itself (CPU, inside its process)':46} {inside:>7.3f}")
    print(
        f"{'ethogram learn beyond its session (CPU)':46} "
        f"{out['learn_beyond_session_cpu_s']:>7.3f}  (inside one process, --json)"
    )
    print(f"{'  the same across processes':46} {learn - inside:>7.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
