"""The public Python API: everything the command line does, as calls that return results.

>>> import ethogram
>>> mission = ethogram.load("intercept", overrides=["world.obstacles.field.coverage=0"])
>>> result = ethogram.run(mission, seed=1)
>>> result.outcome, result.agents["tank"].alive
('ended', False)
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ethogram.missions.loader import Mission
from ethogram.missions.loader import load as _load
from ethogram.missions.runtime import RunResult, Runtime

__all__ = ["load", "run"]


def load(mission: str | Path, overrides: Iterable[str] = ()) -> Mission:
    """Load and validate a mission file, or a bundled mission by name (``"intercept"``).

    ``overrides`` are ``KEY=VALUE`` strings (``"world.dt=0.05"``), applied before validation.
    Raises :class:`ethogram.missions.MissionError` listing every problem.
    """
    return _load(mission, overrides)


def run(
    mission: Mission | str | Path,
    *,
    seed: int | None = None,
    ticks: int | None = None,
    overrides: Iterable[str] = (),
) -> RunResult:
    """Run every agent's FSA as drawn, once, and return the :class:`RunResult`.

    ``seed`` defaults to the mission's ``seed``; ``ticks`` to its ``ticks``.
    """
    overrides = tuple(overrides)
    if isinstance(mission, Mission):
        m = mission.replace(overrides) if overrides else mission
    else:
        m = _load(mission, overrides)
    return Runtime(m, seed).run(ticks=ticks)
