r"""A learning session's coordinators decided from outside, one decision at a time: what the
Gymnasium environment (:mod:`ethogram.gym`, one agent) and the PettingZoo environment
(:mod:`ethogram.pettingzoo`, every agent of every learner) are built on.

Every Q coordinator of the session decides from outside
(:meth:`~ethogram.learner.coordinator.QCoordinator.decide_from_outside`): at a decision point
its ``act`` returns ``None`` with the state in ``waiting_state``, and the tick loop (the
runtime's :meth:`~ethogram.missions.runtime.Runtime.steps`, a generator) stops there until the
coordinator ``take``\ s the action. So a decision made from outside happens exactly where
``ethogram learn`` would make it (``decide:``), and an episode ``k`` of seed ``s`` is the world
of scenario ``k`` of ``ethogram learn --seed s``: the session begins and finishes it
(:meth:`~ethogram.learner.session.Session.begin_scenario`, ``finish_scenario``, whose
``terminal`` rule says whether it ended the task for an agent). Nothing is learned here (the
tables do not change): the caller learns.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ethogram.learner.coordinator import QCoordinator
from ethogram.learner.session import Seat, Session
from ethogram.missions.errors import Diagnostic, MissionError
from ethogram.missions.loader import Mission
from ethogram.sim.loop import Outcome

__all__ = ["Decider", "ExternalSession", "bits_array"]


@dataclass
class Decider:
    """One (learner, agent) decided from outside: its coordinator and what it was paid."""

    seat: Seat
    coordinator: QCoordinator
    #: Its reward reported so far in this episode.
    paid: float = 0.0
    #: The state it last decided in or waits in (-1: none yet).
    state: int = -1

    @property
    def key(self) -> str:
        return self.seat.key

    @property
    def agent(self) -> str:
        return self.seat.agent

    def bits(self, state: int) -> int:
        """The trigger bits of a state (without the running action)."""
        return self.coordinator.bits_of(state)

    def info(self, state: int, tick: int, **more: Any) -> dict[str, Any]:
        c = self.coordinator
        out = {
            "bits": c.vector.label(self.bits(state)),
            "tick": tick,
            "action_mask": np.ones(len(c.actions), dtype=np.int8),
        }
        out.update(more)
        return out

    def earned(self) -> float:
        """The reward earned since the last call (the last decision's ticks)."""
        r = self.coordinator.stats.reward - self.paid
        self.paid = self.coordinator.stats.reward
        return r

    def last_state(self) -> int:
        """The state it ends the episode in: the bits it last saw, with its running action."""
        return self.coordinator.last_state()


def bits_array(bits: int, k: int) -> np.ndarray:
    """The ``k`` trigger bits of ``bits`` as an int8 array, first trigger (highest bit) first."""
    return np.array([(bits >> (k - 1 - i)) & 1 for i in range(k)], dtype=np.int8)


class ExternalSession:
    """A :class:`Session` of ``mission`` whose seats are decided from outside (every seat, or
    the first ``seats`` of them; the others choose greedily by their initial tables)."""

    def __init__(
        self, mission: Mission, seed: int, ticks: int | None = None, seats: int | None = None
    ) -> None:
        self.mission = mission
        self.session = Session(mission, seed, ticks=ticks, evaluate=0)
        chosen = self.session.seats[:seats] if seats is not None else self.session.seats
        refused = [
            Diagnostic(
                mission.source.origin(seat.learner.spec.path),
                seat.learner.spec.path,
                f"learner '{seat.learner.name}' (a {seat.learner.kind}) cannot take its "
                "decisions from outside: the environments drive Q coordinators (QLearning and "
                "the kinds built on it)",
                code="learn",
            )
            for seat in chosen
            if not isinstance(seat.learner.coordinators[seat.agent], QCoordinator)
        ]
        if refused:
            raise MissionError(list({d.message: d for d in refused}.values()))
        self.deciders = [Decider(seat, seat.learner.coordinators[seat.agent]) for seat in chosen]
        for d in self.deciders:
            d.coordinator.decide_from_outside()
        self._steps: Iterator[int] | None = None
        #: The outcome of the episode, once it is over.
        self.outcome: Outcome | None = None

    @property
    def seed(self) -> int:
        return self.session.seed

    @property
    def tick(self) -> int:
        return self.session.runtime.world.tick

    @property
    def running(self) -> bool:
        return self._steps is not None

    def begin(self, episode: int) -> Decider | None:
        """Start episode ``episode`` and run it to the first decision: the decider that waits
        (None: the episode ended before any decision)."""
        self.close()
        s = self.session
        s.begin_scenario(episode, learning=False, explore=False)
        for d in self.deciders:
            d.paid, d.state = 0.0, -1
        s.runtime.start(episode)
        self.outcome = None
        self._steps = s.runtime.steps(s.ticks)
        return self._advance()

    def decide(self, decider: Decider, action: int) -> Decider | None:
        """``decider`` (which waits) takes ``action``; the episode runs to the next decision of
        any decider: that one (None: the episode is over, see :attr:`outcome`)."""
        decider.coordinator.take(int(action))
        return self._advance()

    def _advance(self) -> Decider | None:
        assert self._steps is not None
        try:
            index = next(self._steps)
        except StopIteration as done:
            self._steps = None
            self.outcome = done.value
            self._finish()
            return None
        agent = self.session.runtime.world.agents[index].name
        for d in self.deciders:
            waiting = d.coordinator.waiting_state
            if d.agent == agent and waiting is not None:
                d.state = waiting
                return d
        raise AssertionError(f"agent {agent} waits, but none of its learners does")

    def _finish(self) -> None:
        """The episode is over: each learner settles (no update: it credits a team's pay of
        the last tick)."""
        assert self.outcome is not None
        self.session.finish_scenario(self.outcome.outcome)

    def terminated(self, decider: Decider) -> bool:
        """Whether the episode ended the task for ``decider``'s agent (an effect ended the
        scenario, the mission's end condition, the agent is gone or stopped), rather than the
        tick limit cutting it short."""
        assert self.outcome is not None
        return self.session.terminal(self.outcome.outcome, decider.agent)

    def close(self) -> None:
        if self._steps is not None:
            self._steps.close()
            self._steps = None
