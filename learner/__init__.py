"""Q-learning over the trigger vector: the Q-table, the reward spec, the Q coordinator, learning
sessions with checkpoints, convergence metrics, policy extraction and export to an FSA mission.

The names below are imported on first use, so importing one module of the layer
(``ethogram.learner.files``, which every command needs for its errors) does not import the
whole layer: ``ethogram run`` never loads the session, the evaluation or the export.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ethogram.learner.coordinator import Decision, QCoordinator, ScenarioStats
    from ethogram.learner.qlearning import QLearner
    from ethogram.learner.qtable import QTable
    from ethogram.learner.reward import RewardSpec, RewardTerm
    from ethogram.learner.session import LearnResult, ScenarioRow, Session, atomic_write

#: Each public name and the module that defines it.
_WHERE = {
    "Decision": "coordinator",
    "QCoordinator": "coordinator",
    "ScenarioStats": "coordinator",
    "QLearner": "qlearning",
    "QTable": "qtable",
    "RewardSpec": "reward",
    "RewardTerm": "reward",
    "LearnResult": "session",
    "ScenarioRow": "session",
    "Session": "session",
    "atomic_write": "session",
}

__all__ = [
    "Decision",
    "LearnResult",
    "QCoordinator",
    "QLearner",
    "QTable",
    "RewardSpec",
    "RewardTerm",
    "ScenarioRow",
    "ScenarioStats",
    "Session",
    "atomic_write",
]


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'ethogram.learner' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"ethogram.learner.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_WHERE})
