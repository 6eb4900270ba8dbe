"""Where an experiment's sessions run: in this process, on a local process pool, or on Ray.

Every executor has the same shape: :meth:`Executor.map` takes a function and plain-data tasks
and yields ``(task, result, running)`` as each finishes (in completion order; ``running`` is how
many are still in flight), and :meth:`Executor.close` releases what it started. The function
returns its errors instead of raising (see :func:`ethogram.experiments.run_task`), so a failed
session is reported the same way everywhere. Results never depend on the executor: each task
carries its own seed.

- ``serial``: one after the other, here. For debugging and tiny grids.
- ``process`` (the default): :class:`concurrent.futures.ProcessPoolExecutor` with ``workers``
  processes (default: the CPU count). Workers are forked where the platform can and this process
  runs no other thread (cheap, and a script needs no ``if __name__ == "__main__":`` guard);
  otherwise spawned (forking a process with threads, rerun's for one, can deadlock), and then a
  script that calls :func:`ethogram.experiment` needs that guard, as on macOS and Windows.
- ``ray``: Ray tasks (``pip install 'ethogram[ray]'``). With ``address`` it joins that cluster
  (``auto``, ``ray://host:10001``, ``host:6379``); without, it starts a local instance with
  ``workers`` CPUs, no dashboard and no usage statistics, and shuts it down at the end.
"""

from __future__ import annotations

# signal, tempfile and threading are imported where they are used: the command's parser imports
# this module for EXECUTORS at every start-up, and only an experiment needs them.
import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from ethogram.errors import BadInput

__all__ = ["EXECUTORS", "Executor", "ProcessExecutor", "RayExecutor", "SerialExecutor"]

T = TypeVar("T")
EXECUTORS = ("serial", "process", "ray")


class Executor:
    """Base: runs ``fn`` over tasks and yields ``(task, result, running)`` as they finish."""

    name = "base"

    def map(self, fn: Callable[[T], Any], tasks: Sequence[T]) -> Iterator[tuple[T, Any, int]]:
        raise NotImplementedError

    def close(self) -> None:
        """Release workers (also after an interruption: pending tasks are cancelled)."""


class SerialExecutor(Executor):
    name = "serial"

    def map(self, fn: Callable[[T], Any], tasks: Sequence[T]) -> Iterator[tuple[T, Any, int]]:
        for t in tasks:
            yield t, fn(t), 0


class ProcessExecutor(Executor):
    name = "process"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.pool: Any = None

    def map(self, fn: Callable[[T], Any], tasks: Sequence[T]) -> Iterator[tuple[T, Any, int]]:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if not tasks:
            return
        n = min(self.workers, len(tasks))
        self.pool = ProcessPoolExecutor(
            n,
            mp_context=multiprocessing.get_context(_start_method()),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )
        pending = {self.pool.submit(fn, t): t for t in tasks}
        self._pending = pending
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                t = pending.pop(f)
                yield t, f.result(), min(n, len(pending))

    def close(self) -> None:
        """Release the workers. Sessions still running when the caller gives up (an error, a
        Ctrl-C) are abandoned: their workers are stopped rather than waited for."""
        if self.pool is None:
            return
        if any(not f.done() for f in getattr(self, "_pending", {})):
            for p in list(getattr(self.pool, "_processes", {}).values()):
                with contextlib.suppress(OSError, AttributeError):
                    p.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool = None
        self._pending = {}


#: How often a worker checks that the process that started it is still alive (seconds).
WATCH_EVERY = 1.0


def die_with_parent(parent: int) -> None:
    """A pool worker's initializer: end the worker when ``parent`` (the process that runs the
    experiment) ends, however it ends (a ``kill -9`` included), instead of running on with no
    one to take its results. On Linux the kernel sends SIGKILL when the parent dies
    (``prctl(PR_SET_PDEATHSIG)``); everywhere, a watchdog thread checks the parent every
    :data:`WATCH_EVERY` seconds (orphans are adopted by another process)."""
    import signal
    import threading

    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before the line above
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCH_EVERY)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="ethogram-parent-watch", daemon=True).start()


def _start_method() -> str:
    import multiprocessing
    import threading

    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return "fork"
    return "spawn"


class RayExecutor(Executor):
    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise BadInput(
                "--executor ray needs Ray, which is not installed: pip install 'ethogram[ray]'"
            ) from None
        import tempfile

        self.ray = ray
        self.started = False
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if not ray.is_initialized():
            # Workers run in an empty folder: by default Ray gives them the driver's folder as
            # their working directory and first import path, where a folder named like a
            # package (a checkout of ethogram, for one) would shadow the installed one.
            env = {"working_dir": tempfile.mkdtemp(prefix="ethogram-ray-job-")}
            try:
                if address:
                    ray.init(address=address, log_to_driver=False, runtime_env=env)
                else:
                    ray.init(
                        num_cpus=workers or os.cpu_count() or 1,
                        include_dashboard=False,
                        log_to_driver=False,
                        runtime_env=env,
                        _temp_dir=tempfile.mkdtemp(prefix="ethogram-ray-"),
                    )
            except (ConnectionError, ValueError, RuntimeError) as e:
                where = f"the Ray cluster at {address}" if address else "a local Ray instance"
                raise BadInput(f"cannot start or join {where}: {e}") from None
            self.started = True
        self.workers = workers or int(ray.cluster_resources().get("CPU", 1))

    def map(self, fn: Callable[[T], Any], tasks: Sequence[T]) -> Iterator[tuple[T, Any, int]]:
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = {remote.remote(t): t for t in tasks}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                t = pending.pop(ref)
                yield t, ray.get(ref), min(self.workers, len(pending))

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()
            self.started = False


def make_executor(name: str, *, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor called ``name`` (one of :data:`EXECUTORS`)."""
    if workers is not None and workers < 1:
        raise BadInput(f"--workers must be at least 1, found {workers}")
    if address is not None and name != "ray":
        raise BadInput(f"--address is for --executor ray, not {name}")
    if name == "serial":
        return SerialExecutor()
    if name == "process":
        return ProcessExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise BadInput(f"--executor must be one of {', '.join(EXECUTORS)}, found '{name}'")
