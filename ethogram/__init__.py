"""ethogram: behaviour-based robot missions in YAML, in the style of Georgia Tech's MissionLab.

Missions are YAML files: each agent runs a finite-state automaton whose states are behavioural
assemblages (weighted sums of motor schemas) and whose transitions are perceptual triggers; the
world is a pymunk 2D physics simulation. The calls here are the whole public API; the
``ethogram`` command is a thin layer over them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = [
    "BadInput",
    "EthogramError",
    "InternalError",
    "MissionError",
    "UserError",
    "__version__",
    "experiment",
    "learn",
    "load",
    "resume",
    "run",
]

if TYPE_CHECKING:
    from ethogram.api import experiment, learn, load, resume, run
    from ethogram.errors import BadInput, EthogramError, InternalError, UserError
    from ethogram.missions.errors import MissionError


def __getattr__(name: str) -> Any:
    # Lazy, so `import ethogram` stays cheap and the CLI starts fast.
    if name in ("experiment", "learn", "load", "resume", "run"):
        from ethogram import api

        return getattr(api, name)
    if name == "MissionError":
        from ethogram.missions.errors import MissionError

        return MissionError
    if name in ("BadInput", "EthogramError", "InternalError", "UserError"):
        from ethogram import errors

        return getattr(errors, name)
    raise AttributeError(f"module 'ethogram' has no attribute {name!r}")
