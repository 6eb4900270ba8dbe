"""Checking a mission: the model's type errors and the mission's names, graph, learn block and
geometry, in one pass.

:func:`check` turns a :class:`~ethogram.missions.source.Source` into a validated model and the
list of every diagnostic. One module per kind of check, each reporting through a
:class:`~ethogram.missions.check.report.Report` (what is wrong, at which key path):

- :mod:`~ethogram.missions.check.model_errors`: pydantic's errors rewritten as "expected X,
  found Y" at the right ``file:line:col``, with did-you-mean suggestions;
- :mod:`~ethogram.missions.check.names`: every name refers to something that exists (agents,
  classes, objects, places, roads, triggers, assemblages, FSAs), and what is defined is used;
- :mod:`~ethogram.missions.check.guards`: every guard parses and names known triggers;
- :mod:`~ethogram.missions.check.graph`: each FSA is a sound graph (its start and targets
  exist, every state is reachable, every non-final state has a way out, no FSA contains
  itself);
- :mod:`~ethogram.missions.check.learn`: the learn block's learners, their teams, tables and
  the states that hand their choice to them;
- :mod:`~ethogram.missions.check.geometry`: where things are in the world (only once the rest
  is sound).

:mod:`~ethogram.missions.check.paths` answers what the model says about a key path. The name,
graph and learn checks read the raw document, so they run even where the types are wrong and
one pass reports everything.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from pydantic import BaseModel, ValidationError

from ethogram.missions.check.geometry import check_world
from ethogram.missions.check.graph import check_fsas
from ethogram.missions.check.learn import MAX_Q_VALUES, check_learn
from ethogram.missions.check.names import Names, Used, check_names, check_unused
from ethogram.missions.check.paths import model_at, refs_of
from ethogram.missions.check.report import Report
from ethogram.missions.errors import Diagnostic, describe
from ethogram.missions.model import mission_model
from ethogram.missions.source import Source

__all__ = ["MAX_Q_VALUES", "check", "describe", "model_at", "refs_of"]


def check(src: Source) -> tuple[BaseModel | None, list[Diagnostic]]:
    """Validate a parsed mission: the model instance (``None`` if invalid) and all diagnostics."""
    report = Report(src)
    data = src.data
    if not isinstance(data, dict):
        report.at(
            (),
            f"expected a mission (a mapping with mission, world, agents, fsa), "
            f"found {describe(data)}",
            code="type",
        )
        return None, report.diagnostics
    model_cls = mission_model(data)
    model: BaseModel | None
    try:
        model = model_cls.model_validate(data)
    except ValidationError as e:
        # Only a broken mission needs pydantic's errors rewritten: a valid one never imports it.
        from ethogram.missions.check.model_errors import from_pydantic

        model = None
        report.diagnostics += from_pydantic(src, e)
    nm = Names(data)
    used = Used()
    check_names(report, nm)
    check_fsas(report, nm, used)
    check_learn(report, nm, used)
    check_unused(report, nm, used)
    if model is not None and not report.has_errors():
        check_world(report, model)
    out = report.diagnostics
    errors = [d for d in out if d.severity == "error"]
    if errors:  # "never used" is most often a consequence of an error: keep the report short
        out = [d for d in out if d.code != "unused"]
    return (model if not errors else None), _dedupe(out)


def _dedupe(ds: Iterable[Diagnostic]) -> list[Diagnostic]:
    """``ds`` without repeats (the same message at the same place and path), in order."""
    seen: set[tuple[Any, ...]] = set()
    out = []
    for d in ds:
        k = (d.origin, d.path, d.message)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out
