"""Q-learning over the trigger vector: the Q-table, the reward spec, the Q coordinator, learning
sessions with checkpoints, convergence metrics, policy extraction and export to an FSA mission."""

from ethogram.learner.coordinator import Decision, QCoordinator, ScenarioStats
from ethogram.learner.qlearning import QLearner
from ethogram.learner.qtable import QTable
from ethogram.learner.reward import RewardSpec, RewardTerm
from ethogram.learner.session import LearnResult, ScenarioRow, Session, atomic_write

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
