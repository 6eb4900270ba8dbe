"""The geometric checks of a mission: what no type can say about where things are.

Run on a mission whose types, names and graph are sound (:func:`check_world`):

- errors: an agent's start or an object outside the world, a field's or a scatter region
  reaching outside it, a polygon that is not a simple ring with an area, a coverage field that
  cannot be filled or objects that cannot be scattered (both with the mission's seed, exactly
  as a run builds them);
- warnings: an agent that moves more than half its radius per physics step (it may cross thin
  obstacles), a place or a road outside the world.
"""

from __future__ import annotations

from typing import Any

from ethogram.missions.check.report import Path_, Report
from ethogram.sim.obstacles import CoverageError, PlacementError, polygon_problem

__all__ = ["check_world"]


def _outside(x: float, y: float, w: float, h: float) -> bool:
    return not (0 <= x <= w and 0 <= y <= h)


def check_world(report: Report, model: Any) -> None:
    """Report the geometric problems of ``model`` (validated from ``report.src``)."""
    src = report.src
    w, h = model.world.size
    box = f"[0, {w:g}] x [0, {h:g}]"
    per_step = model.world.dt / model.world.substeps
    for name, a in model.agents.items():
        step = a.max_speed * per_step
        if step > a.radius / 2:
            sp = ("agents", name, "max_speed")
            report.at(
                sp,
                f"moves {step:g} m per physics step, more than half its radius: thin "
                "obstacles may be crossed; raise world.substeps",
                severity="warning",
                code="geometry",
                origin=src.origin(sp) if src.get(sp) is not None else src.key_origin(sp[:2]),
            )
        x, y = a.start
        if _outside(x, y, w, h):
            report.at(
                ("agents", name, "start"),
                f"the start ({x:g}, {y:g}) is outside the world {box}",
                code="geometry",
            )
    for name, p in model.world.places.items():
        if _outside(p[0], p[1], w, h):
            report.at(
                ("world", "places", name),
                f"the place ({p[0]:g}, {p[1]:g}) is outside the world {box}",
                severity="warning",
                code="geometry",
            )
    for name, road in model.world.roads.items():
        for i, (x, y) in enumerate(road.points):
            if _outside(x, y, w, h):
                rp: Path_ = ("world", "roads", name, "points", i)
                if src.get(rp) is None:  # written as a bare list of points
                    rp = ("world", "roads", name, i)
                report.at(
                    rp,
                    f"the road leaves the world: its point ({x:g}, {y:g}) is outside {box}",
                    severity="warning",
                    code="geometry",
                )
                break
    for i, ring in enumerate(model.world.obstacles.polygons):
        problem = polygon_problem([(float(x), float(y)) for x, y in ring])
        if problem is not None:
            report.at(("world", "obstacles", "polygons", i), problem, code="geometry")
    for gname, g in model.world.objects.items():
        gp = ("world", "objects", gname)
        if g.at is not None:
            for i, (x, y) in enumerate(g.at):
                if _outside(x, y, w, h):
                    report.at(
                        (*gp, "at", i),
                        f"the object ({x:g}, {y:g}) is outside the world {box}",
                        code="geometry",
                    )
        elif g.region is not None:
            (x0, y0), (x1, y1) = g.region
            if _outside(x0, y0, w, h) or _outside(x1, y1, w, h):
                report.at(
                    (*gp, "region"), f"the region reaches outside the world {box}", code="geometry"
                )
    f = model.world.obstacles.field
    if f is not None and f.coverage > 0:
        (x0, y0), (x1, y1) = f.region
        if _outside(x0, y0, w, h) or _outside(x1, y1, w, h):
            report.at(
                ("world", "obstacles", "field", "region"),
                f"the field's region reaches outside the world {box}",
                code="geometry",
            )
    if report.has_errors():
        return
    _build(report, model)


def _build(report: Report, model: Any) -> None:
    """Place the objects and fill the fields as a run with the mission's seed does."""
    from ethogram.missions.runtime import placement_diagnostic, world_spec
    from ethogram.sim.world import fill_fields

    seed = int(model.seed)
    try:
        fill_fields(world_spec(model, seed), seed)
    except (CoverageError, PlacementError) as e:
        d = placement_diagnostic(report.src, e, seed)
        # The mission's own seed: the message need not name it.
        report.at(d.path, str(e), code=d.code, origin=d.origin)
