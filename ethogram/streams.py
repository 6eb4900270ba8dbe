"""Where recordings go: rerun streams, written by a writer process; the rerun viewer.

This is the only module that imports rerun's logging SDK. The recorders
(:mod:`ethogram.recording`) describe what to log as plain data, *commands* made of an entity path,
an archetype's name (``"Points2D"``, ``"Arrows2D.from_fields"``) and its fields (numbers, strings,
numpy arrays), and hand them to a :class:`Sink`:

- :meth:`Sink.log` logs one archetype (static, or at the sink's current times);
- :meth:`Sink.send_columns` sends many rows at once: an :data:`Index` (per timeline, the time of
  each row) and the archetype's fields as columns, optionally partitioned into rows of several
  instances (``partition``: the number of instances of each row);
- :meth:`Sink.derive` sends what a function builds into such columns from raw data: the
  building happens where the stream lives.

:func:`open_sink` starts a **writer process** that owns the ``RecordingStream`` (its file, a
spawned viewer, a served gRPC endpoint and web viewer) and receives the commands through a pipe,
a batch per :meth:`Sink.flush`. Building rerun's Arrow columns, encoding and writing then run on
another core, and the simulation's process never imports rerun (0.3 to 0.5 s saved on a short
run). ``process=False`` keeps the stream in this process and applies each command at once; both
write the same recording.

Failure and interruption: the writer ignores Ctrl-C (a terminal sends it to both processes); the
owner flushes what it has and :meth:`Sink.close` waits for the file to be complete. If the owner
dies, the end of the pipe tells the writer to finish the file with what it received. A writer that
fails (a file it cannot create, a port that is taken) reports why, and the owner raises
:class:`RecordingError` at its next call.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ethogram.errors import InternalError, RecordingError

__all__ = [
    "APP_ID",
    "BLUEPRINT",
    "Index",
    "Part",
    "RecordingError",
    "Sink",
    "Strips",
    "Target",
    "display_available",
    "find_recording",
    "open_sink",
    "screenshot",
    "serve_file",
    "view",
]

APP_ID = "ethogram"

#: Per timeline of a :meth:`Sink.send_columns` call: ``(name, kind, times)``, ``kind`` one of
#: ``sequence`` (integers), ``duration`` (seconds) or ``timestamp``; one time per row.
Index = Sequence[tuple[str, str, np.ndarray]]


@dataclass(frozen=True)
class Strips:
    """A column of line strips, one per row: row ``k`` is
    ``points[offsets[k]:offsets[k + 1]]`` (float32 x, y). Rerun converts a list of strips one by
    one, in Python; this goes in as one Arrow array."""

    points: np.ndarray  # (n, 2) float32
    offsets: np.ndarray  # (rows + 1,) int32


@dataclass(frozen=True)
class Part:
    """One piece of a recording's layout as plain data: the ``rerun.blueprint`` class or
    constructor it names (``"Spatial2DView"``, ``"TimeRangeBoundary.absolute"``) and its
    arguments (plain values, lists and other parts). Built where the stream lives, so the
    modules that lay recordings out never import rerun (write them with :data:`BLUEPRINT`)."""

    kind: str
    args: tuple[Any, ...] = ()
    kwargs: tuple[tuple[str, Any], ...] = ()


class _Parts:
    """:data:`BLUEPRINT`: ``BLUEPRINT.Spatial2DView(origin="/world")`` is the :class:`Part`
    ``Part("Spatial2DView", (), (("origin", "/world"),))``, so a layout reads as one written
    with ``rerun.blueprint``."""

    __slots__ = ("_kind",)

    def __init__(self, kind: str = "") -> None:
        self._kind = kind

    def __getattr__(self, name: str) -> _Parts:
        if name.startswith("__"):
            raise AttributeError(name)
        return _Parts(f"{self._kind}.{name}" if self._kind else name)

    def __call__(self, *args: Any, **kwargs: Any) -> Part:
        return Part(self._kind, args, tuple(kwargs.items()))


#: Layouts as plain data (see :class:`Part`): ``BLUEPRINT.Horizontal(a, b, column_shares=...)``.
BLUEPRINT = _Parts()


def _blueprint(part: Any) -> Any:
    """A :class:`Part` (and the parts in its arguments) as the ``rerun.blueprint`` object it
    names; anything else as it is."""
    if isinstance(part, Part):
        import rerun.blueprint as rrb

        make: Any = rrb
        for name in part.kind.split("."):
            make = getattr(make, name)
        return make(*map(_blueprint, part.args), **{k: _blueprint(v) for k, v in part.kwargs})
    if isinstance(part, list | tuple):
        return type(part)(map(_blueprint, part))
    return part


@dataclass(frozen=True)
class Target:
    r"""Where a recording goes: a file (``path``), a spawned native viewer (``view``), a served web
    viewer and gRPC endpoint (``serve``, listening on ``bind``: localhost unless asked); its
    ``recording_id``, a display ``name`` and the ``blueprint`` it opens with (a picklable
    callable that returns it as :class:`Part`\ s, called where the stream lives)."""

    recording_id: str
    path: Path | None = None
    view: bool = False
    serve: bool = False
    name: str | None = None
    blueprint: Callable[[], Any] | None = None
    grpc_port: int = 9876
    web_port: int = 9877
    bind: str = "127.0.0.1"


# -- the commands, applied to a rerun stream -------------------------------------------------------
def _archetype(rr: Any, name: str, fields: dict[str, Any]) -> Any:
    cls, _, ctor = name.partition(".")
    kind = getattr(rr, cls)
    return (getattr(kind, ctor) if ctor else kind)(**fields)


def _column(rr: Any, value: Any) -> Any:
    """A field's value as rerun's archetypes take it (line strips as one Arrow array)."""
    if not isinstance(value, Strips):
        return value
    import pyarrow as pa

    dtype = rr.components.LineStrip2DBatch._ARROW_DATATYPE
    flat = pa.array(np.ascontiguousarray(value.points, dtype=np.float32).ravel())
    inner = pa.FixedSizeListArray.from_arrays(flat, type=dtype.value_type)
    return pa.ListArray.from_arrays(pa.array(value.offsets, type=pa.int32()), inner, type=dtype)


#: The component batch of each archetype field the recorders send in columns. These columns
#: are built as Arrow arrays here and handed to rerun's native layer, as ``send_columns`` does
#: after converting and checking every field in Python (measured: 0.33 ms a call through
#: ``send_columns``, against 0.12 ms). Fields not listed go through the archetype.
_BATCHES = {
    ("Transform3D", "translation"): "Translation3DBatch",
    ("Arrows2D", "vectors"): "Vector2DBatch",
    ("Arrows2D", "labels"): "TextBatch",
    ("Points2D", "positions"): "Position2DBatch",
    ("Points2D", "labels"): "TextBatch",
    ("StateChange", "state"): "TextBatch",
    ("TextLog", "text"): "TextBatch",
    ("TextLog", "level"): "TextLogLevelBatch",
    ("Scalars", "scalars"): "ScalarBatch",
    ("LineStrips2D", "strips"): "LineStrip2DBatch",
    ("LineStrips2D", "colors"): "ColorBatch",
    ("Arrows2D", "colors"): "ColorBatch",
    ("Transform3D", "quaternion"): "RotationQuatBatch",
    ("Boxes2D", "centers"): "Position2DBatch",
    ("Boxes2D", "half_sizes"): "HalfSize2DBatch",
    ("TextDocument", "text"): "TextBatch",
}
#: Per archetype field: its component descriptor and Arrow type.
_kinds: dict[tuple[str, str], tuple[Any, Any]] = {}


def _flat(rr: Any, key: tuple[str, str], value: Any) -> tuple[Any, Any]:
    """One field's instances as a flat Arrow array of its component's type, and the field's
    component descriptor."""
    import pyarrow as pa

    kind = _kinds.get(key)
    if kind is None:
        archetype, f = key
        descriptor = getattr(getattr(rr, archetype), f"descriptor_{f}")()
        kind = _kinds[key] = (descriptor, getattr(rr.components, _BATCHES[key])._ARROW_DATATYPE)
    descriptor, dtype = kind
    if isinstance(value, Strips):
        return descriptor, _column(rr, value)
    if pa.types.is_fixed_size_list(dtype):  # x, y (, z) per instance
        flat = pa.array(np.ascontiguousarray(value, dtype=np.float32).ravel())
        return descriptor, pa.FixedSizeListArray.from_arrays(flat, type=dtype)
    return descriptor, pa.array(value, type=dtype)


def _send_chunk(
    rr: Any, rec: Any, path: str, timelines: dict, fields: dict, partition: Any
) -> None:
    """Send rows of components in columns at ``path``, each row ``partition`` instances (one
    without it)."""
    import pyarrow as pa
    import rerun_bindings

    offsets = None
    if partition is not None:
        offsets = np.zeros(len(partition) + 1, dtype=np.int32)
        np.cumsum(partition, out=offsets[1:])
    components = {}
    for key, value in fields.items():
        descriptor, flat = _flat(rr, key, value)
        row_ends = offsets if offsets is not None else np.arange(len(flat) + 1, dtype=np.int32)
        components[descriptor] = pa.ListArray.from_arrays(row_ends, flat)
    rerun_bindings.send_arrow_chunk(path, timelines, components, recording=rec.to_native())


def _timelines(index: Index) -> dict[str, Any]:
    """An index as rerun's native layer takes it (as ``rr.TimeColumn`` converts it)."""
    import pyarrow as pa

    out = {}
    for name, kind, t in index:
        if kind == "sequence":
            out[name] = pa.array(t, pa.int64())
        elif kind == "duration":
            out[name] = pa.array((t * 1e9).astype("timedelta64[ns]"), pa.duration("ns"))
        else:
            out[name] = pa.array((t * 1e9).astype("datetime64[ns]"), pa.timestamp("ns"))
    return out


def _apply(rr: Any, rec: Any, cmd: tuple, times: dict[int, tuple] | None = None) -> None:
    """Carry out one command on the ``RecordingStream`` ``rec``. ``times`` keeps the time
    columns built for an index, which the commands of one batch share (one agent's rows), by
    the index's id; it holds the index too, so that id cannot pass to another object."""
    op = cmd[0]
    if op == "columns":
        _, path, index, archetype, fields, partition = cmd
        if all((archetype, f) in _BATCHES for f in fields):
            hit = times.get(id(index)) if times is not None else None
            if hit is not None:
                timelines = hit[1]
            else:
                timelines = _timelines(index)
                if times is not None:
                    times[id(index)] = (index, timelines)
            keyed = {(archetype, f): v for f, v in fields.items()}
            _send_chunk(rr, rec, path, timelines, keyed, partition)
            return
        built = getattr(rr, archetype).columns(**{k: _column(rr, v) for k, v in fields.items()})
        columns = list(built.partition(partition) if partition is not None else built)
        indexes = [rr.TimeColumn(name, **{kind: t}) for name, kind, t in index]
        rec.send_columns(path, indexes=indexes, columns=columns)
    elif op == "derive":
        _, build, data = cmd
        for path, index, archetype, fields, partition in build(data):
            _apply(rr, rec, ("columns", path, index, archetype, fields, partition), times)
    elif op == "log":
        _, path, archetype, fields, static = cmd
        rec.log(path, _archetype(rr, archetype, fields), static=static)
    elif op == "time":
        _, timeline, kind, value = cmd
        rec.set_time(timeline, **{kind: value})
    else:
        raise ValueError(f"unknown recording command {op!r}")


def _open(target: Target) -> tuple[Any, str | None, str | None, Any]:
    """The ``RecordingStream`` for ``target``, with its sinks; the gRPC and web URLs if served,
    and the web viewer's server process (stop it with :func:`_finish`)."""
    import rerun as rr

    rec = rr.RecordingStream(APP_ID, recording_id=target.recording_id)
    rec.set_log_time_enabled(False)  # no wall-clock timeline: files do not depend on the machine
    sinks: list[Any] = []
    if target.path is not None:
        sinks.append(rr.FileSink(str(target.path)))
    url = web = server = None
    if target.serve:
        try:
            grpc = rr.GrpcServerSink(target.bind, target.grpc_port)
        except Exception as e:  # the port is taken, most often
            raise RecordingError(f"cannot serve on port {target.grpc_port}: {e}") from None
        sinks.append(grpc)
        url = f"rerun+http://{_host(target.bind)}:{target.grpc_port}/proxy"
    if target.view:
        # rerun's spawn looks for the viewer on PATH only; ours may sit next to this Python in
        # a virtual environment that was never activated
        folder = str(Path(_viewer()).parent)
        if folder not in os.environ.get("PATH", "").split(os.pathsep):
            os.environ["PATH"] = os.pathsep.join([folder, os.environ.get("PATH", "")])
        rec.spawn(port=target.grpc_port + 1, connect=False)
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{target.grpc_port + 1}/proxy"))
    bp = _blueprint(target.blueprint()) if target.blueprint is not None else None
    rec.set_sinks(*sinks, default_blueprint=bp)
    if target.serve:
        assert url is not None
        # rerun's own web server (rr.serve_web_viewer) listens on every interface; the viewer
        # binary's listens where it is told, as the gRPC endpoint does
        server = _start_web_viewer(target.bind, target.web_port, [url])
        web = _web_url(target.bind, target.web_port, url)
    if target.name:
        rec.send_recording_name(target.name)
    return rec, url, web, server


def _host(bind: str) -> str:
    """The host name a browser reaches a server listening on ``bind`` by: this machine's name
    for every interface, else the address itself."""
    if bind in ("0.0.0.0", "::", ""):
        import socket

        return socket.gethostname()
    return f"[{bind}]" if ":" in bind else bind


def _web_url(bind: str, web_port: int, grpc_url: str) -> str:
    import urllib.parse

    return f"http://{_host(bind)}:{web_port}/?url={urllib.parse.quote(grpc_url, safe='')}"


def _start_web_viewer(bind: str, web_port: int, args: Sequence[str]) -> Any:
    """Start the viewer binary serving the web viewer on ``bind:web_port`` (for the gRPC URL or
    the file in ``args``) and wait until it listens; returns its process (in a session of its
    own: :func:`_stop` ends it and its children)."""
    import subprocess

    cmd = [_viewer(), "--serve-web", "--bind", bind, "--web-viewer-port", str(web_port), *args]
    proc = _spawn(cmd, subprocess.DEVNULL)
    try:
        _wait_listening("127.0.0.1" if bind in ("0.0.0.0", "::", "") else bind, web_port, proc)
    except RecordingError:
        _stop(proc)
        raise
    return proc


def _spawn(argv: Sequence[str], stdout: Any) -> Any:
    """Start a viewer (or Xvfb with one) in a session of its own, so that :func:`_stop` ends it
    and its children: the ``rerun`` on PATH may be a Python wrapper that runs the binary as a
    child, and ``xvfb-run`` starts Xvfb and the command."""
    import subprocess

    return subprocess.Popen(
        argv,
        stdin=subprocess.DEVNULL,
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_listening(host: str, port: int, proc: Any, timeout: float = 60.0) -> None:
    """Wait until something listens on ``host:port``, or raise why ``proc`` ended first."""
    import socket

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            err = (proc.stderr.read() if proc.stderr else "").strip().splitlines()
            why = err[-1] if err else f"exit code {proc.returncode}"
            raise RecordingError(f"cannot serve the web viewer on port {port}: {_plain(why)}")
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
            s.settimeout(0.5)
            if s.connect_ex((host.strip("[]"), port)) == 0:
                return
        time.sleep(0.1)
    raise RecordingError(f"the web viewer did not listen on port {port} within {timeout:.0f} s")


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _plain(line: str) -> str:
    """A line of the viewer's (or rerun's) log without its terminal colours."""
    return _ANSI.sub("", line).strip()


def _stop(proc: Any) -> None:
    """End a viewer process this module started, and its children (the ``rerun`` on PATH may be
    a Python wrapper that runs the binary as a child)."""
    if proc is None or proc.poll() is not None:
        return
    with suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=10)
    except Exception:
        with suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


#: The longest a recording's end waits for rerun to write what it holds (seconds). Only a stuck
#: file writer takes that long: rerun waits for ever on a file writer that stopped (a full disk).
FINISH_TIMEOUT = 120.0


#: How often the writer process reads its log for a failure of rerun's file writer (seconds).
WATCH_LOG_EVERY = 0.25
#: Seconds a recording's end waits for its writer before saying so (a writer that shares a busy
#: core, at its lower priority, may have a backlog to write).
SLOW_CLOSE = 2.0


class SinkFailed(InternalError):
    """rerun's file writer stopped (a full disk, a file size limit): ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _finish(rec: Any, server: Any = None, failed: Callable[[], str | None] = lambda: None) -> None:
    """Write what is buffered and let go of the sinks (a file is complete, a server stops).
    ``failed()`` tells whether the file writer stopped (then :class:`SinkFailed`, and the sinks
    are not waited for: they never answer). Waits at most :data:`FINISH_TIMEOUT`."""
    deadline = time.monotonic() + FINISH_TIMEOUT
    while True:
        t0 = time.monotonic()
        try:
            rec.flush(timeout_sec=1.0)
            break
        except Exception as e:
            reason = failed()
            if reason is not None:
                raise SinkFailed(reason) from None
            if time.monotonic() - t0 < 0.9:  # not a time-out: rerun says what went wrong
                raise SinkFailed(f"rerun could not write it ({e})") from None
            if time.monotonic() > deadline:
                raise SinkFailed(
                    f"rerun did not finish writing it within {FINISH_TIMEOUT:.0f} s"
                ) from None
    reason = failed()
    if reason is not None:
        raise SinkFailed(reason)
    rec.disconnect()
    _stop(server)


_OS_ERROR = re.compile(r"\(os error (\d+)\)")


class _Log:
    """The writer process's standard error, kept in a temporary file: rerun's native messages
    and Python's go there, never to the command's terminal or pipe. :meth:`failure` reads what
    was added since it last looked and tells whether rerun's file writer failed, and why."""

    def __init__(self) -> None:
        self.file = tempfile.TemporaryFile(prefix="ethogram-recorder-")  # noqa: SIM115 (for life)
        self.seen = 0
        self.reason: str | None = None
        self._lock = threading.Lock()

    def failure(self) -> str | None:
        with self._lock:
            if self.reason is None:
                with suppress(OSError):
                    self._read()
            return self.reason

    def _read(self) -> None:
        fd = self.file.fileno()
        size = os.fstat(fd).st_size
        if size <= self.seen:
            return
        text = os.pread(fd, size - self.seen, self.seen)
        whole = text.rfind(b"\n") + 1  # complete lines only: the rest may be being written
        self.seen += whole
        for line in map(_plain, text[:whole].decode("utf-8", "replace").splitlines()):
            if ("file_sink" in line and "ERROR" in line) or "encoder couldn't be finished" in line:
                code = _OS_ERROR.search(line)
                self.reason = os.strerror(int(code[1])) if code else line.strip()
                return


def _detach_output() -> _Log:
    """Give the writer process its own standard streams: stdin and stdout from and to
    ``/dev/null``, stderr to a :class:`_Log`. Forked, it would otherwise hold the command's
    terminal or pipes open for as long as it runs (after an interrupted command ended, a pipe
    the command wrote to would stay open until the writer had written everything), print into
    the command's output, and flush a copy of what the owner had buffered when it forked."""
    log = _Log()
    null = os.open(os.devnull, os.O_RDWR)
    try:
        os.dup2(null, 0)
        os.dup2(null, 1)
    finally:
        os.close(null)
    os.dup2(log.file.fileno(), 2)
    return log


def _unfinished(target: Target, reason: str) -> str:
    """Remove a recording file that could not be finished (it has no footer, so rerun rejects
    it, and it holds space a full disk needs) and say so."""
    if target.path is None:
        return f"the recording failed: {reason}"
    removed = False
    with suppress(OSError):
        target.path.unlink()
        removed = True
    what = "removed" if removed else "left incomplete"
    return f"{target.path}: {reason}; the unfinished recording was {what}"


@contextmanager
def _uninterrupted() -> Iterator[None]:
    """Hold a Ctrl-C back until the block is done (a batch half sent would be lost), then
    deliver it; a second Ctrl-C meanwhile interrupts the block (it cannot end: the writer
    does not read). Only the main thread receives signals; elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []

    def hold(*a: Any) -> None:
        if caught:
            caught.clear()  # delivered now, not again at the end
            raise KeyboardInterrupt
        caught.append(a)

    old = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            if callable(old):
                old(*caught[0])
            else:
                raise KeyboardInterrupt


def _write(conn: Any, owners_end: Any) -> None:
    """The writer process: import rerun, receive the :class:`Target`, open the stream, report,
    apply batches of commands until told to stop (``None``) or the pipe ends, then finish the
    file. (It starts before it knows its target: see :func:`prestart`.)"""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the owner decides when the recording ends
    owners_end.close()  # a forked writer holds it too: the pipe would never end if it kept it
    log = _detach_output()
    with suppress(OSError):  # a background job: where it shares a core, the simulation goes first
        os.nice(10)
    try:
        import rerun as rr

        target = conn.recv()
    except (EOFError, OSError):  # a spare writer its owner never used
        return
    if target is None:
        return

    told = threading.Lock()
    failed: list[bool] = []

    def tell(*message: Any) -> None:
        """Report to the owner, who may be gone (then what arrived is still written); nothing
        more after a failure."""
        with told:
            if failed:
                return
            if message[0] == "error":
                failed.append(True)
            with suppress(OSError):
                conn.send(message)

    def give_up(reason: str) -> None:
        tell("error", _unfinished(target, reason))
        _end_now(conn)

    def watch() -> None:
        """rerun waits for ever on a file writer that stopped (in opening the stream, a flush,
        the end): whatever the main thread waits for, report the failure and end."""
        while True:
            time.sleep(WATCH_LOG_EVERY)
            reason = log.failure()
            if reason is not None:
                give_up(reason)

    threading.Thread(target=watch, name="ethogram-recorder-watch", daemon=True).start()
    try:
        rec, url, web, server = _open(target)
    except BaseException as e:  # reported to the owner, who raises
        tell("error", _describe(e))
        return
    tell("ready", url, web)
    start = time.process_time()
    try:
        while True:
            try:
                batch = conn.recv()
            except (EOFError, OSError):  # the owner is gone: keep what arrived
                break
            if batch is None:
                break
            times: dict[int, tuple] = {}
            for cmd in batch:
                _apply(rr, rec, cmd, times)
            # Have rerun encode and write the batch now, while the simulation goes on, rather
            # than in up to 200 ms (its batcher's tick): closing then has only the last batch
            # left to write (2 ms less, medians), and a viewer gets each batch at once.
            rec.flush(timeout_sec=0.0)
            reason = log.failure()
            if reason is not None:
                raise SinkFailed(reason)
        _finish(rec, server, log.failure)
    except SinkFailed as e:  # the file cannot be written: nothing more to wait for
        _stop(server)
        give_up(e.reason)
    except BaseException as e:  # a command rerun refused: keep what was written, report it
        try:
            _finish(rec, server, log.failure)
        except SinkFailed as f:
            give_up(f.reason)
        tell("error", _describe(e))
        return
    tell("done", time.process_time() - start)


def _end_now(conn: Any) -> None:
    """End the writer without letting rerun tidy up: after its file writer stopped, it would
    wait for it for ever."""
    with suppress(OSError):
        conn.close()
    os._exit(1)


def _describe(e: BaseException) -> str:
    if isinstance(e, RecordingError):
        return str(e)
    last = traceback.extract_tb(e.__traceback__)[-1:] if e.__traceback__ else []
    where = f" (at {last[0].filename}:{last[0].lineno})" if last else ""
    return f"{type(e).__name__}: {e}{where}"


# -- sinks -----------------------------------------------------------------------------------------
class Sink:
    """Takes a recording's commands (see the module's docstring) to its stream."""

    def __init__(self, target: Target) -> None:
        self.target = target
        #: The served gRPC endpoint and web viewer, when serving.
        self.url: str | None = None
        self.web_url: str | None = None
        self._pending: list[tuple] = []

    @property
    def path(self) -> Path | None:
        return self.target.path

    def log(self, path: str, archetype: str, *, static: bool = False, **fields: Any) -> None:
        """Log one ``archetype`` (a name in ``rerun``, with an optional constructor:
        ``"Points2D.from_fields"``) built from ``fields`` at ``path``."""
        self._command(("log", path, archetype, fields, static))

    def send_columns(
        self,
        path: str,
        index: Index,
        archetype: str,
        *,
        partition: np.ndarray | Sequence[int] | None = None,
        **fields: Any,
    ) -> None:
        """Send rows of ``archetype`` at ``path``: ``index`` gives each row's times, ``fields``
        the columns (one value per instance), ``partition`` the instances per row (one each
        without it). A :class:`Strips` field goes in as line strips."""
        # the same index object for the commands that share it: its time columns are built once
        index = index if isinstance(index, list) else list(index)
        self._command(("columns", path, index, archetype, fields, partition))

    def derive(self, build: Callable[[Any], Iterable[tuple]], data: Any) -> None:
        """Send the columns ``build(data)`` makes, built where the stream lives (in a writer
        process, off the simulation's core). ``build`` is a module-level function (it goes to
        the writer by name) returning ``(path, index, archetype, fields, partition)`` per
        :meth:`send_columns` call; ``data`` is picklable."""
        self._command(("derive", build, data))

    def set_time(self, timeline: str, **time: Any) -> None:
        """The time of the following :meth:`log` calls on ``timeline`` (``sequence=``...)."""
        ((kind, value),) = time.items()
        self._command(("time", timeline, kind, value))

    def _command(self, cmd: tuple) -> None:
        self._pending.append(cmd)

    def wait_ready(self) -> None:
        """Wait for the stream to be open (a writer process starts in the background)."""

    def flush(self) -> None:
        """Hand over the commands so far (in a writer process, they are written from now on)."""

    def close(self) -> None:
        """Write everything; the recording is complete (and stops being served)."""


class LocalSink(Sink):
    """A stream in this process: each command is applied at once."""

    def __init__(self, target: Target) -> None:
        super().__init__(target)
        import rerun as rr

        self._rr = rr
        self._times: dict[int, tuple] = {}  # time columns of this batch's indexes
        try:
            self._rec, self.url, self.web_url, self._server = _open(target)
        except RecordingError:
            raise
        except Exception as e:
            raise RecordingError(f"cannot record: {_describe(e)}") from None
        self._open = True

    def _command(self, cmd: tuple) -> None:
        _apply(self._rr, self._rec, cmd, self._times)

    def flush(self) -> None:
        """Nothing to hand over: each command was applied, and rerun writes in the background
        (waiting for it here would stall the run every batch; :meth:`close` waits)."""
        self._times = {}

    def close(self) -> None:
        if self._open:
            self._open = False
            try:
                _finish(self._rec, self._server)
            except SinkFailed as e:
                _stop(self._server)
                raise RecordingError(_unfinished(self.target, e.reason)) from None


class ProcessSink(Sink):
    """A stream in a writer process, fed batches of commands through a pipe."""

    def __init__(self, target: Target, *, wait: bool) -> None:
        global _spare
        super().__init__(target)
        (self._proc, self._conn), _spare = _take_spare() or _start_writer(), None
        self._ready = False
        self._closed = False
        self._error: RecordingError | None = None
        self._told = False  # that the end of the recording is slow
        self._given_up = False  # abandoned on a second Ctrl-C
        #: CPU seconds the writer spent writing (after opening the stream), known once closed.
        self.writer_cpu: float | None = None
        # Before multiprocessing's own exit handler stops daemon processes: finish the file.
        atexit.register(self.close)
        self._send(target)
        if wait:
            self.wait_ready()

    def _reply(self) -> tuple:
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            code = self._proc.exitcode
            return ("error", f"the recording process ended unexpectedly (exit code {code})")

    def wait_ready(self, closing: bool = False) -> None:
        """Wait for the writer to have opened the stream (or raise why it could not)."""
        if self._ready:
            return
        reply = self._closing_reply() if closing else self._reply()
        if reply[0] == "error":
            raise self._failed("cannot record", reply)
        _, self.url, self.web_url = reply
        self._ready = True

    def _failed(self, what: str, reply: tuple) -> RecordingError:
        """The writer said it failed (or ended): let it go, and say why (again at any later
        flush: the recording cannot go on)."""
        self._abandon()
        self._error = RecordingError(f"{what}: {reply[1]}")
        return self._error

    def _closing_reply(self) -> tuple:
        """The writer's next reply at the end of a recording; after :data:`SLOW_CLOSE` seconds
        without one, say what the command waits for, once."""
        if not self._told and not self._conn.poll(SLOW_CLOSE):
            self._told = True
            where = self.target.path if self.target.path is not None else "the stream"
            print(
                f"ethogram: finishing the recording {where} (Ctrl-C again abandons it)",
                file=sys.stderr,
                flush=True,
            )
        return self._reply()

    def _send(self, message: Any) -> None:
        """Hand ``message`` to the writer whole: a Ctrl-C waits for the end of the send, but a
        second one (the writer cannot take the message: it is stuck or far behind) stops the
        writer and abandons the recording (:meth:`_give_up`)."""
        sent = False
        try:
            with _uninterrupted():
                self._conn.send(message)
                sent = True
        except KeyboardInterrupt:
            if not sent:
                self._give_up()
            raise
        except OSError:  # the writer is gone: it may have said why (after "ready", if unread)
            reply: tuple = ("ready",)
            while reply[0] == "ready":
                reply = self._reply() if self._conn.poll(5.0) else ("error", "no answer")
            raise self._failed("the recording failed", reply) from None

    def flush(self) -> None:
        if self._error is not None:
            raise self._error
        if self._given_up:  # abandoned on a second Ctrl-C: what comes now goes nowhere
            self._pending = []
            return
        if self._closed:
            raise RecordingError("the recording is closed")
        if not self._pending:
            return
        batch, self._pending = self._pending, []
        if not self._ready and self._conn.poll():
            self.wait_ready()  # an early failure is reported now, not at the end
        self._send(batch)

    def close(self) -> None:
        """Hand over the rest and wait for the writer to finish the file. A Ctrl-C meanwhile
        (most often the second: the first ended the run) stops the writer at once and removes
        the file it could not finish (:meth:`_give_up`)."""
        if self._closed:
            return
        try:
            self.flush()
            self.wait_ready(closing=True)
            self._send(None)
            reply = self._closing_reply()
        except KeyboardInterrupt:
            self._give_up()
            raise
        if reply[0] == "error":
            raise self._failed("the recording failed", reply)
        # The file is complete: the writer exits on its own, and multiprocessing reaps it (at
        # the next process it starts, or at exit); waiting for its teardown costs ~7 ms.
        self._abandon(wait=False)
        self.writer_cpu = reply[1]

    def _give_up(self) -> None:
        """Stop the writer now, and remove the file it could not finish (rerun rejects a file
        without its footer)."""
        if self._closed:
            return
        self._closed = self._given_up = True
        atexit.unregister(self.close)
        with suppress(OSError):
            self._conn.close()
        self._proc.kill()
        self._proc.join()
        path = self.target.path
        if path is not None and path.exists():
            with suppress(OSError):
                path.unlink()
                print(
                    f"ethogram: the recording {path} was abandoned unfinished and removed",
                    file=sys.stderr,
                    flush=True,
                )

    def _abandon(self, wait: bool = True) -> None:
        self._closed = True
        atexit.unregister(self.close)
        self._conn.close()
        if not wait:
            return
        self._proc.join(timeout=30)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()


#: A writer started ahead of its recording (see prestart), the owner's end of its pipe, and the
#: process that started it (a forked child inherits the variable, not the writer).
_spare: tuple[Any, Any, int] | None = None


def _take_spare() -> tuple[Any, Any] | None:
    if _spare is None or _spare[2] != os.getpid():
        return None
    return _spare[0], _spare[1]


def _start_writer() -> tuple[Any, Any]:
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    conn, child = ctx.Pipe()
    _widen(conn, child)
    proc = ctx.Process(target=_write, args=(child, conn), name="ethogram-recorder", daemon=True)
    proc.start()
    child.close()
    return proc, conn


def _widen(*ends: Any) -> None:
    """Let a batch (about 0.4 MB for 2000 ticks of a two-agent run) fit in the pipe's buffers:
    the owner hands it over and goes on instead of waiting for the writer to read it piece by
    piece (1 ms a batch, measured). The kernel caps the size (``net.core.wmem_max``)."""
    import socket

    for end in ends:
        with suppress(OSError), socket.socket(fileno=os.dup(end.fileno())) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)


def prestart() -> None:
    """Start a writer process now, for the next recording this process opens: it imports rerun
    (0.3 to 0.5 s) while the caller loads its mission. Does nothing where :func:`can_fork` says
    no, or if one is waiting already; an unused one ends with this process."""
    global _spare
    if _take_spare() is None and can_fork():
        _spare = (*_start_writer(), os.getpid())


def display_available() -> bool:
    """Whether a native viewer window could open here (an X11 or Wayland display)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_sink(target: Target, *, process: bool = True) -> Sink:
    """Start recording to ``target``: in a writer process (``process``, the default, where
    :func:`can_fork`) or in this one. Checks what can be checked here first (a display for
    ``view``, a writable folder); with ``view`` or ``serve`` it waits for the stream to be up (a
    taken port fails here)."""
    if target.path is None and not target.view and not target.serve:
        raise RecordingError("a recording needs a file, --view or --serve")
    if target.view:
        if not display_available():
            raise RecordingError(
                "no display for a viewer window (DISPLAY and WAYLAND_DISPLAY are unset): use "
                "--serve for the web viewer, or open the recording later where there is a "
                "display with: ethogram view PATH"
            )
        _viewer()
    if target.path is not None:
        from ethogram.learner.files import FileError, make_folder

        folder = target.path.parent
        try:
            make_folder(folder)
        except FileError as e:  # what is in the way, as for an --out folder
            raise RecordingError(f"{target.path}: {e}") from None
        if target.path.is_dir():
            raise RecordingError(f"{target.path}: is a folder, not a recording file")
        if not os.access(folder, os.W_OK):
            raise RecordingError(f"{target.path}: the folder is not writable")
    if process and (_take_spare() is not None or can_fork()):  # a spare forked when it was safe
        return ProcessSink(target, wait=target.view or target.serve)
    return LocalSink(target)


def can_fork() -> bool:
    """Whether a writer process can be forked from this one: the platform forks, this process
    runs no other Python thread, and it has not imported rerun (the import starts four native
    threads, and the writer would use rerun's state as they left it). A fork copies only the
    calling thread, so a lock another thread held stays locked in the child; numpy's OpenBLAS
    pool is the one native pool we meet, and it prepares for forks itself. A spawned writer would
    have to import the main module again, which a script without an ``if __name__ ==
    "__main__"`` guard cannot survive; so where forking is unsafe the stream stays here."""
    return hasattr(os, "fork") and threading.active_count() == 1 and "rerun" not in sys.modules


# -- the viewer ------------------------------------------------------------------------------------
def _viewer() -> str:
    """The rerun viewer executable: next to this Python (a virtual environment), or on PATH."""
    local = Path(sys.executable).with_name("rerun")
    if local.is_file():
        return str(local)
    exe = shutil.which("rerun")
    if exe is None:
        raise RecordingError("the rerun viewer is not installed (it comes with rerun-sdk)")
    return exe


#: The recordings ethogram writes into a folder, in the order ``ethogram view FOLDER`` looks.
RECORDING_NAMES = ("run.rrd", "learning.rrd", "experiment.rrd")


def find_recording(path: Path) -> Path:
    """The recording ``path`` names: a ``.rrd`` file, or a run's, a learning session's or an
    experiment's output folder holding one (``run.rrd``, ``learning.rrd``, ``experiment.rrd``;
    else its only ``.rrd`` file)."""
    if path.is_file():
        return path
    if not path.is_dir():
        raise RecordingError(f"{path}: no such recording")
    for name in RECORDING_NAMES:
        if (path / name).is_file():
            return path / name
    found = sorted(path.glob("*.rrd"))
    if len(found) == 1:
        return found[0]
    if not found:
        raise RecordingError(
            f"{path}: no recording in this folder (looked for {', '.join(RECORDING_NAMES)})"
        )
    names = ", ".join(f.name for f in found)
    raise RecordingError(f"{path}: several recordings in this folder ({names}): name one")


def view(path: Path) -> None:
    """Open a recording (see :func:`find_recording`) in a native viewer window."""
    import subprocess

    path = find_recording(path)
    exe = _viewer()
    if not display_available():
        raise RecordingError(
            f"no display for a viewer window (DISPLAY and WAYLAND_DISPLAY are unset): serve it "
            f"to a browser with: ethogram view {path} --serve"
        )
    # a viewer of its own (a free port), not the data sent to a viewer already running
    subprocess.Popen([exe, "--port", "auto", str(path)], start_new_session=True)


def serve_file(
    path: Path,
    *,
    bind: str = "127.0.0.1",
    port: int = 9876,
    announce: Callable[[str, str], None] | None = None,
) -> None:
    """Serve a recording to browsers: the web viewer on ``bind:port+1`` and the gRPC endpoint
    holding the file on ``bind:port`` (localhost by default), until Ctrl-C. ``announce`` gets the
    web viewer's and the gRPC endpoint's URLs as soon as they listen."""
    path = find_recording(path)
    url = f"rerun+http://{_host(bind)}:{port}/proxy"
    proc = _start_web_viewer(bind, port + 1, ["--port", str(port), str(path)])
    try:
        if announce is not None:
            announce(_web_url(bind, port + 1, url), url)
        while proc.poll() is None:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        _stop(proc)


def screenshot(
    path: Path, png: Path, *, size: tuple[int, int] = (1600, 900), timeout: float = 900.0
) -> Path:
    """Open a recording (see :func:`find_recording`) in the real viewer and save a screenshot of
    it (then quit).

    The viewer always starts afresh on a free port (``--port auto``): on the default port it
    would hand the file to a viewer already running there and save nothing. Without a display it
    runs under ``xvfb-run`` (Debian packages xvfb, xauth and Mesa's drivers) on a screen larger
    than the window (the viewer draws at twice its logical size), with the pointer parked in the
    screen's far corner, outside the window (with ``xdotool`` if present), so no hover tooltip
    lands in the picture. The picture is saved at ``size`` (points). Mesa's software renderer
    takes 30 to 80 s a picture on two idle cores, so ``timeout`` (seconds) only catches a viewer
    that hangs.
    """
    import shlex
    import subprocess

    path = find_recording(path)
    exe = _viewer()
    w, h = size
    png.parent.mkdir(parents=True, exist_ok=True)
    with suppress(FileNotFoundError):
        png.unlink()  # a picture left from before must not pass for this one
    cmd = [exe, "--port", "auto", str(path), "--window-size", f"{w}x{h}"]
    cmd += ["--screenshot-to", str(png)]
    if display_available():
        argv = cmd
    else:
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            raise RecordingError(
                "no display, and xvfb-run is not installed (Debian: apt-get "
                "install xvfb xauth mesa-vulkan-drivers libgl1-mesa-dri)"
            )
        sw, sh = 2 * w + 200, 2 * h + 200
        move = f"xdotool mousemove {sw - 1} {sh - 1} 2>/dev/null; "
        if shutil.which("xdotool") is None:
            move = ""
        inner = move + " ".join(shlex.quote(c) for c in cmd)
        argv = [xvfb, "-a", "-s", f"-screen 0 {sw}x{sh}x24", "sh", "-c", inner]
    proc = _spawn(argv, subprocess.PIPE)  # in its own session: a timeout ends Xvfb and the viewer
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _stop(proc)
        raise RecordingError(
            f"the viewer did not take the screenshot within {timeout:.0f} s"
        ) from None
    except BaseException:
        _stop(proc)
        raise
    if proc.returncode != 0 or not png.is_file():
        tail = [_plain(x) for x in (err or out).strip().splitlines()[-3:]]
        raise RecordingError("the viewer failed to take the screenshot: " + " | ".join(tail))
    _scale_to(png, size)
    return png


def _scale_to(png: Path, size: tuple[int, int]) -> None:
    """Save the picture at the window's size: the viewer draws at twice its size in points on
    a virtual screen (a picture four times the pixels, as sharp once scaled down)."""
    from PIL import Image  # matplotlib's dependency

    with Image.open(png) as img:
        if img.width <= size[0]:
            return
        small = img.convert("RGB").resize(size, Image.Resampling.LANCZOS)
    small.save(png, optimize=True)
