"""Recorded runs and sessions: open a stream, record, close it."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from ethogram.recording.capture import RunRecorder
from ethogram.recording.layout import blueprint, plan_for
from ethogram.recording.learning import LearningRecorder, ScenarioSelection
from ethogram.streams import Sink, Target, open_sink


def open_stream(
    recording_id: str,
    path: Path | None,
    *,
    blueprint_: Callable[[], Any] | None = None,
    view: bool = False,
    serve: bool = False,
    name: str | None = None,
    grpc_port: int = 9876,
    web_port: int = 9877,
    bind: str = "127.0.0.1",
    process: bool = True,
) -> Sink:
    """A sink for a recording with its own ``recording_id``, writing to ``path`` (if given),
    streaming to a spawned native viewer (``view``) and/or serving the web viewer and a gRPC
    endpoint (``serve``, on ``bind``: localhost by default); ``blueprint_`` builds its layout
    (see :func:`blueprint`). A writer process does the writing unless ``process`` is false (see
    :mod:`ethogram.streams`)."""
    target = Target(
        recording_id,
        path,
        view=view,
        serve=serve,
        name=name,
        blueprint=blueprint_,
        grpc_port=grpc_port,
        web_port=web_port,
        bind=bind,
    )
    return open_sink(target, process=process)


def new_recording_id(kind: str, name: str, seed: int) -> str:
    import uuid

    return f"{kind}-{name}-seed{seed}-{uuid.uuid4().hex[:8]}"


def record_run(
    runtime: Any,
    path: Path | None,
    *,
    ticks: int | None = None,
    episode: int = 0,
    view: bool = False,
    serve: bool = False,
    port: int = 9876,
    bind: str = "127.0.0.1",
    on_ready: Callable[[Sink], None] | None = None,
    process: bool = True,
) -> tuple[Any, Sink]:
    """Run ``runtime`` once, recorded. ``on_ready`` gets the sink once it is open (when serving:
    once the viewer's URLs answer), before the run starts. The sink stays open when serving
    (close it)."""
    sink = open_stream(
        new_recording_id("run", runtime.mission.name, runtime.seed),
        path,
        blueprint_=partial(blueprint, plan_for(runtime)),
        view=view,
        serve=serve,
        grpc_port=port,
        web_port=port + 1,
        bind=bind,
        name=f"{runtime.mission.name} (seed {runtime.seed})",
        process=process,
    )
    if on_ready is not None:
        on_ready(sink)
    rec = RunRecorder(sink, runtime)
    rec.static()
    rec.begin()
    result = None
    try:
        result = runtime.run(episode=episode, ticks=ticks, observer=rec)
    finally:  # a Ctrl-C still leaves a readable recording of what happened
        rec.end(result)
        rec.flush()
        if not serve:
            sink.close()
    return result, sink


def record_session(
    session: Any,
    path: Path | None,
    selection: ScenarioSelection,
    *,
    progress: Any = None,
    view: bool = False,
    serve: bool = False,
    port: int = 9876,
    bind: str = "127.0.0.1",
    on_ready: Callable[[Sink], None] | None = None,
    process: bool = True,
) -> tuple[Any, Sink]:
    """Run a learning session, recorded (curves per scenario, chosen replays); ``on_ready`` and
    the open sink when serving as for :func:`record_run`."""
    sink = open_stream(
        new_recording_id("learn", session.mission.name, session.seed),
        path,
        blueprint_=partial(blueprint, plan_for(session.runtime, session)),
        view=view,
        serve=serve,
        grpc_port=port,
        web_port=port + 1,
        bind=bind,
        name=f"learning {session.mission.name} (seed {session.seed})",
        process=process,
    )
    if on_ready is not None:
        on_ready(sink)
    rec = LearningRecorder(sink, session, selection)
    rec.static()
    try:
        result = session.run(progress, recorder=rec)
    finally:
        rec.close()
        if not serve:
            sink.close()
    return result, sink
