"""Evaluating a learned policy: the greedy policy, with no exploration and no updates, on fresh
scenarios.

Learning is judged by what the greedy policy does on scenarios it was not trained on, never by
convergence alone: a table can stop changing because nothing is ever updated. Evaluation scenario
``i`` of a session of seed ``s`` is a world of its own seed, ``evaluation_seeds(s, n)[i]``, run as
``ethogram run`` runs a mission (episode 0): its obstacle field, its scattered objects and its
noise are drawn from that seed, so it is none of the session's training scenarios (seed ``s``,
episodes 0 to n-1). ``ethogram run policy.yaml --seed SEED`` replays evaluation scenario SEED
with the exported policy and gives the same outcome.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from ethogram.learner.build import learner_for
from ethogram.learner.learners import QLearning
from ethogram.learner.qtable import QTable
from ethogram.missions.learners import LearnerSpec
from ethogram.missions.loader import Mission
from ethogram.missions.runtime import Runtime
from ethogram.sim import rng

__all__ = ["Evaluation", "evaluate", "evaluate_learners", "evaluation_seeds"]


def evaluation_seeds(seed: int, n: int) -> list[int]:
    """``n`` distinct seeds derived from the session's ``seed`` (31-bit, never ``seed`` itself),
    the same in every process."""
    out: list[int] = []
    i = 0
    while len(out) < n:
        s = rng.key(seed, "evaluate", i) & 0x7FFFFFFF
        if s != seed and s not in out:
            out.append(s)
        i += 1
    return out


@dataclass
class Evaluation:
    """What the greedy policy did on each evaluation scenario."""

    seeds: list[int]
    outcomes: list[str]
    returns: list[float]
    rewarded_flags: list[bool]
    ticks: list[int]
    reasons: list[str] = field(default_factory=list)

    @property
    def scenarios(self) -> int:
        return len(self.seeds)

    @property
    def rewarded(self) -> int:
        """Scenarios in which a term with a positive value paid."""
        return sum(self.rewarded_flags)

    @property
    def mean_return(self) -> float:
        """The mean over scenarios of the reward summed over each (undiscounted)."""
        return sum(self.returns) / len(self.returns) if self.returns else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "scenarios": self.scenarios,
            "rewarded": self.rewarded,
            "mean_return": self.mean_return,
            "seeds": self.seeds,
            "outcomes": self.outcomes,
            "returns": self.returns,
            "rewarded_each": self.rewarded_flags,
            "ticks": self.ticks,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Evaluation:
        return cls(
            list(d["seeds"]),
            list(d["outcomes"]),
            list(d["returns"]),
            list(d["rewarded_each"]),
            list(d["ticks"]),
        )


def evaluate_learners(
    mission: Mission, learners: Mapping[str, Any], seeds: Sequence[int], ticks: int
) -> dict[str, dict[str, Evaluation]]:
    """Run every learner's greedy policy (a :meth:`frozen` copy of each, so neither the tables
    nor the schedules change) once per seed, in a world built from that seed, for at most
    ``ticks`` ticks: per learner and agent, what it earned."""
    out = {
        name: {a: Evaluation([], [], [], [], [], []) for a in L.agents}
        for name, L in learners.items()
    }
    plan = None  # what every seed's runtime works out from the mission alone, once
    for s in seeds:
        frozen = {name: L.frozen() for name, L in learners.items()}
        rt = Runtime(mission, s, choose=partial(_choose, frozen), plan=plan)
        plan = rt.plan
        for L in frozen.values():
            L.begin(None, learning=False)
        result = rt.run(episode=0, ticks=ticks)
        for name, L in frozen.items():
            L.finish(dict.fromkeys(L.agents, True))  # no update: the last tick's team pay
            for a, c in L.coordinators.items():
                st = c.stats
                ev = out[name][a]
                ev.seeds.append(int(s))
                ev.outcomes.append(result.outcome)
                ev.returns.append(st.reward)
                ev.rewarded_flags.append(st.rewarded)
                ev.ticks.append(result.ticks)
                ev.reasons.append(result.reason)
    return out


def _choose(learners: Mapping[str, Any], builder: Any, name: str) -> Any:
    return learners[name].coordinator(builder)


def evaluate(
    mission: Mission,
    q: QTable,
    seeds: Sequence[int],
    ticks: int,
    learn: Any = None,
) -> Evaluation:
    """Run the greedy policy of ``q`` for the mission's one learner (a whole-agent learner of
    ``learn``, default the mission's learn block) once per seed (see
    :func:`evaluate_learners`)."""
    learn = learn if learn is not None else mission.model.learn
    spec = LearnerSpec(learn.agent, "QLearning", (learn.agent,), False, learn, ("learn",), True)
    learner = learner_for(learn, q.n_states, q.n_actions, 0)
    learner.q = q.copy()
    L = QLearning(spec, 0, {learn.agent: learner})
    return evaluate_learners(mission, {spec.name: L}, seeds, ticks)[spec.name][learn.agent]
