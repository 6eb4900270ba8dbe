"""A coordinator kind without a Q-table: ``Bandit``, which learns which one action (a role FSA,
an assemblage) an agent should run for a whole scenario.

A mission names it in an entry of ``learn.learners`` (``use: Bandit``) with the keys every
learner has (``agent`` or ``agents``, ``share``, ``triggers``, ``actions``) and a ``reward``
list. At the start of each scenario every agent picks one of the actions by UCB1 (the action
with the best mean return so far plus ``exploration * sqrt(ln N / n)``; each action is tried
once first, ties broken by the agent's own stream from the seed) and runs it to the scenario's
end; the scenario's return (the reward terms summed over its ticks) updates that action's mean.
The greedy choice is the action with the best mean, whatever the triggers say.

It keeps no value per state and action, so what it has learned is its means and counts
(``Learned.data``) and the mean of its current choice (a schedule); its exported policy is the
one action, in every state of the trigger bits. It shows what a session asks of a kind that is
not a Q-learner (docs/plugins.md).
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterator
from typing import Annotated, Any, Literal

from pydantic import Field

from ethogram.learner.build import reward_terms
from ethogram.learner.coordinator import Decision, ScenarioStats, state_labels
from ethogram.learner.reward import RewardSpec
from ethogram.missions.coordinators import Learned, Policy, coordinator_kind
from ethogram.missions.fsa import triggers_of
from ethogram.missions.model import LearnerBase, RewardItem
from ethogram.sim import rng
from ethogram.sim.params import Positive, param
from ethogram.sim.percept import Percept
from ethogram.triggers import TriggerVector


class BanditModel(LearnerBase):
    """A learner that picks one action per scenario by UCB1 over its mean returns."""

    use: Literal["Bandit"] = param("Bandit", "the kind of learner")
    reward: Annotated[list[RewardItem], Field(min_length=1)] = param(..., "the reward terms")
    exploration: Positive = param(1.0, "UCB1's exploration constant")


class Arms:
    """The mean return and the number of runs of each action (one agent's, or a team's)."""

    def __init__(self, n: int) -> None:
        self.runs = [0] * n
        self.means = [0.0] * n

    def best(self) -> int:
        return max(range(len(self.means)), key=lambda a: (self.runs[a] > 0, self.means[a]))

    def choose(self, c: float, rng_: random.Random) -> tuple[int, bool]:
        """UCB1: an untried action first (at random among them), else the best bound."""
        untried = [a for a, n in enumerate(self.runs) if n == 0]
        if untried:
            return rng_.choice(untried), True
        total = sum(self.runs)
        bound = [
            m + c * math.sqrt(math.log(total) / n)
            for m, n in zip(self.means, self.runs, strict=True)
        ]
        top = max(bound)
        a = rng_.choice([i for i, b in enumerate(bound) if b == top])
        return a, a != self.best()

    def add(self, a: int, ret: float) -> bool:
        """One run of ``a`` returned ``ret``: whether the best action changed."""
        before = self.best()
        self.runs[a] += 1
        self.means[a] += (ret - self.means[a]) / self.runs[a]
        return self.best() != before

    def state(self) -> dict[str, list[Any]]:
        return {"runs": list(self.runs), "means": list(self.means)}

    def restore(self, st: dict[str, list[Any]]) -> None:
        self.runs = [int(n) for n in st["runs"]]
        self.means = [float(m) for m in st["means"]]


class BanditCoordinator:
    """One agent's coordinator: runs the action chosen for the scenario, sums its reward."""

    name = "Bandit"

    def __init__(self, vector: TriggerVector, actions: list[Any], names: list[str], reward: Any):
        self.vector = vector
        self.actions = actions
        self.action_names = names
        self.reward = reward
        self.log: list[Any] = []
        self.stats = ScenarioStats()
        self.current = 0
        self.explored = False
        self.started = False

    def begin(self, action: int, explored: bool) -> None:
        self.current, self.explored = action, explored
        self.stats = ScenarioStats()
        self.started = False

    def enter(self, p: Percept) -> None:
        self.vector.reset(p)
        bits = self.vector.bits(p)
        self.stats.decisions += 1
        self.stats.log.append(Decision(p.tick, bits, self.current, self.explored))
        self.actions[self.current].enter(p)
        self.started = True

    def act(self, p: Percept) -> Any:
        if not self.started:
            self.enter(p)
        v = self.actions[self.current].act(p)
        r, positive, ender, _ = self.reward(p, self.current)
        self.stats.reward += r
        self.stats.rewarded = self.stats.rewarded or positive
        if ender is not None:
            p.request("end_scenario", reason=f"reward '{ender.label}' ended the scenario")
        return v

    def exit(self, p: Percept) -> None:
        self.started = False

    @property
    def finished(self) -> bool:
        return False

    def leaf(self) -> Any:
        return self.actions[self.current].leaf()

    @property
    def state_path(self) -> str:
        return self.action_names[self.current]

    # what the viewer shows: its actions as its states, their triggers as lanes
    @property
    def state_names(self) -> list[str]:
        return list(self.action_names)

    def behaviours(self) -> list[Any]:
        return list(self.actions)

    def triggers(self) -> Iterator[Any]:
        yield from self.vector.triggers
        for a in self.actions:
            yield from triggers_of(a)

    def active_triggers(self) -> Iterator[Any]:
        yield from triggers_of(self.actions[self.current])


class BanditLearning:
    """The session's learner of one ``use: Bandit`` entry (the protocol of
    :mod:`ethogram.learner.learners`, without a Q-table)."""

    kind = "Bandit"

    def __init__(self, spec: Any, seed: int) -> None:
        self.spec = spec
        self.name = spec.name
        self.block = spec.block
        self.agents = list(spec.agents)
        self.seed = int(seed)
        self.triggers = list(self.block.triggers)
        self.actions = list(self.block.actions)
        shared = Arms(len(self.actions))
        self.arms = {a: shared if spec.share else Arms(len(self.actions)) for a in self.agents}
        self.coordinators: dict[str, BanditCoordinator] = {}
        self.learning = True
        self._learning_now = True

    def coordinator(self, builder: Any) -> BanditCoordinator:
        b = builder
        c = BanditCoordinator(
            TriggerVector(self.triggers, [b.trigger(t) for t in self.triggers]),
            [b.behaviour(a, f"{a}/") for a in self.actions],
            self.actions,
            RewardSpec(reward_terms(self.block, b)),  # a team term counts as its own
        )
        self.coordinators[b.agent] = c
        return c

    def begin(self, k: int | None, learning: bool = True) -> None:
        self._learning_now = learning and self.learning
        for a, c in self.coordinators.items():
            arms = self.arms[a]
            if k is None or not self.learning:
                c.begin(arms.best(), False)
            else:
                c.begin(
                    *arms.choose(
                        self.block.exploration, rng.stream(self.seed, "explore", k, self.name, a)
                    )
                )

    def finish(self, terminal: dict[str, bool]) -> None:
        if not self._learning_now:
            return
        for a, c in self.coordinators.items():
            if self.arms[a].add(c.current, c.stats.reward):
                c.stats.policy_changes += 1
            c.stats.updates += 1

    def learned(self, agent: str) -> Learned:
        arms = self.arms[agent]
        best = arms.best()
        return Learned(
            states=tuple(state_labels(len(self.triggers), self.actions, False)),
            schedules={"best_mean": arms.means[best]},
            values=None,
            updates=sum(arms.runs),
            data={
                "choice": self.actions[best],
                "mean_return": dict(zip(self.actions, arms.means, strict=True)),
                "runs": dict(zip(self.actions, arms.runs, strict=True)),
            },
        )

    def policy(self, agent: str) -> Policy:
        best = self.arms[agent].best()
        return Policy(
            tuple(self.triggers), tuple(self.actions), (best,) * (1 << len(self.triggers))
        )

    def _distinct(self) -> list[Arms]:
        seen: dict[int, Arms] = {}
        for a in self.agents:
            seen.setdefault(id(self.arms[a]), self.arms[a])
        return list(seen.values())

    def state(self) -> list[dict[str, list[Any]]]:
        return [arms.state() for arms in self._distinct()]

    def restore(self, state: list[dict[str, list[Any]]]) -> None:
        for arms, st in zip(self._distinct(), state, strict=True):
            arms.restore(st)

    def frozen(self) -> BanditLearning:
        out = BanditLearning(self.spec, self.seed)
        out.restore(self.state())
        out.learning = False
        return out


coordinator_kind("Bandit", BanditModel, BanditLearning)
