"""The Q coordinator: a Q-table over the trigger vector picks the agent's running action.

It replaces the hand-drawn transitions of one agent's FSA. Per tick:

1. The state triggers are evaluated into the trigger bits (every tick: they form the state).
2. At a decision point the table is queried: the pending decision is updated with the reward
   earned since, and the next action is chosen (epsilon-greedy). Decision points
   (``decide``): ``on_change`` (the paper) when the bits differ from the last tick's or a reward
   arrived on the last tick (a term that decides paid: by default one with an action or a
   guard; an unconditional per-tick cost is no arrival unless its ``decide`` says so);
   ``on_change_or_timeout`` also after ``action_timeout`` ticks without a decision;
   ``every_tick``. The first tick of a scenario is always one.
3. The chosen action (an assemblage or a sub-FSA) runs; a new action is entered (its effects
   fire, a sub-FSA restarts), the same one keeps running.
4. The reward terms are evaluated for this tick's action and percept and accumulated.

The state is the bits alone (``state: bits``, ``2^k`` states) or the bits with the running
action (``bits_and_action``, ``2^k x |A|`` states, as MissionLab's QLEARN: the action at the start
of a scenario counts as the first action).

A coordinator may drive an agent whole or choose inside one FSA state (``run: {learn: NAME}``).
Inside a state, entering it starts an episode of the learner (a decision on that tick), and the
state's own transitions, checked first, end it: :meth:`QCoordinator.exit` then updates the
pending decision as the ``exit`` option says (``absorbing``: the reward since the decision and
no bootstrap, the end of a subtask in MAXQ and of an option in Sutton, Precup and Singh;
``bootstrap``: from the bits at the exit; ``drop``: no update). A chosen action that is itself a
sub-FSA holding a learned state is told when it stops running, so nested learners settle too.

Team reward (terms with ``scope: team``) goes through a :class:`TeamPurse` shared by the
coordinators of one learner's agents: what any of them earned on a tick is credited to each of
them on the next tick, before its decision check (so it is summed into the decision that ran
when it was earned, and counts as "a reward arrived" for the decision rule); the last tick's is
credited when the scenario ends to every agent whose decision is pending.
"""

from __future__ import annotations

import random
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from ethogram.assemblages import Vector
from ethogram.learner.qlearning import QLearner
from ethogram.learner.reward import RewardSpec
from ethogram.missions.fsa import Behaviour, Transition, triggers_of
from ethogram.sim.percept import Percept
from ethogram.triggers import Trigger, TriggerVector

__all__ = ["Decision", "QCoordinator", "ScenarioStats", "TeamPurse", "state_labels"]


@dataclass(frozen=True, slots=True)
class Decision:
    """One query of the table: tick, state, action chosen, whether it explored."""

    tick: int
    state: int
    action: int
    explored: bool


@dataclass
class ScenarioStats:
    """What one scenario did to the table."""

    reward: float = 0.0
    rewarded: bool = False
    decisions: int = 0
    updates: int = 0
    policy_changes: int = 0
    log: list[Decision] = field(default_factory=list)


class TeamPurse:
    """Team reward earned on a tick by the agents of one learner, kept for the next tick (the
    current tick's and the previous one's: every agent reads the previous tick's)."""

    __slots__ = ("slots",)

    def __init__(self) -> None:
        self.slots: list[list[Any]] = [[-1, 0.0, False, False], [-1, 0.0, False, False]]

    def clear(self) -> None:
        for s in self.slots:
            s[:] = [-1, 0.0, False, False]

    def pay(self, tick: int, value: float, positive: bool, event: bool) -> None:
        a, b = self.slots
        s = a if a[0] == tick else b if b[0] == tick else None
        if s is None:
            s = a if a[0] < b[0] else b
            s[:] = [tick, 0.0, False, False]
        s[1] += value
        s[2] = s[2] or positive
        s[3] = s[3] or event

    def paid(self, tick: int) -> tuple[float, bool, bool] | None:
        """What the team earned on ``tick``: total, whether a positive term paid, and whether a
        term that decides paid (None: nothing)."""
        for s in self.slots:
            if s[0] == tick:
                return s[1], s[2], s[3]
        return None


class QCoordinator:
    """A :class:`~ethogram.missions.fsa.Behaviour` choosing among ``actions`` by a Q-table
    (a coordinator: :mod:`ethogram.missions.coordinators`)."""

    name = "Q"

    def __init__(
        self,
        vector: TriggerVector,
        actions: Sequence[Behaviour],
        action_names: Sequence[str],
        reward: RewardSpec,
        learner: QLearner,
        *,
        with_action: bool = False,
        decide: str = "on_change",
        timeout: int | None = None,
        log: list[Transition] | None = None,
        exit: str = "absorbing",
        team: RewardSpec | None = None,
        purse: TeamPurse | None = None,
    ) -> None:
        self.vector = vector
        self.actions = list(actions)
        self.action_names = list(action_names)
        self.reward = reward
        self.learner = learner
        self.with_action = with_action
        self.every_tick = decide == "every_tick"
        self.timeout = timeout if decide == "on_change_or_timeout" else None
        self.log = log if log is not None else []
        #: What leaving a learned state does to the pending decision (see the module docstring).
        self.on_exit = exit
        #: Team-scoped reward terms and the purse they pay into (None: none).
        self.team = team if team is not None and team.terms else None
        self.purse = purse if self.team is not None else None
        self._got = -1
        self._tick = -1
        self.exits = [hasattr(b, "exit") for b in self.actions]
        #: Per action, whether a reward term (the agent's or the team's) can pay while it runs:
        #: on the ticks of the others nothing is evaluated, as nothing could pay.
        self._pays = [
            reward.can_pay(a) or (self.team is not None and self.team.can_pay(a))
            for a in range(len(self.actions))
        ]
        self._labels: list[str] | None = None
        #: Set per scenario by :meth:`begin`: the exploration stream (None: greedy, no learning).
        self.rng: random.Random | None = None
        self.learning = True
        # Decisions from outside (see decide_from_outside): the state waiting for an action,
        # and the action given.
        self._external = False
        self._pending: int | None = None
        self._waiting: int | None = None
        self.stats = ScenarioStats()
        self._reset_scenario()

    @property
    def n_states(self) -> int:
        return self.vector.size * (len(self.actions) if self.with_action else 1)

    def state_of(self, bits: int, action: int) -> int:
        return bits * len(self.actions) + action if self.with_action else bits

    def label(self, state: int) -> str:
        """A state as the paper writes it: the bits (``"10"``), with the action if part of it."""
        if self._labels is None:
            self._labels = state_labels(
                len(self.vector.triggers), self.action_names, self.with_action
            )
        return self._labels[state]

    # -- a scenario ---------------------------------------------------------------------------
    def begin(self, rng: random.Random | None, learning: bool = True) -> None:
        """Prepare a scenario: ``rng`` explores (None: greedy); ``learning`` updates the table."""
        self.rng = rng
        self.learning = learning
        self.stats = ScenarioStats()
        self._reset_scenario()
        self._got = self._tick = -1
        self._pending = self._waiting = None
        if self.purse is not None:
            self.purse.clear()

    def _reset_scenario(self) -> None:
        self.current = 0
        self.s_dec = -1
        self.acc = 0.0
        self.tau = 0
        self.bits_last = -1
        self.reward_flag = False
        self.started = False

    def enter(self, p: Percept) -> None:
        """The scenario's first tick (the agent controller calls this before ``act``)."""
        self.vector.reset(p)
        self._reset_scenario()

    def _collect(self, tick: int) -> None:
        """Credit the team reward earned on ``tick`` (once)."""
        if tick <= self._got:
            return
        self._got = tick
        got = self.purse.paid(tick)  # type: ignore[union-attr]
        if got is None:
            return
        r, positive, event = got
        if r != 0.0:
            self.stats.reward += r
            self.acc += (
                self.learner.gamma ** max(self.tau - 1, 0) * r if self.learner.per_tick else r
            )
        if positive:
            self.stats.rewarded = True
        if event:
            self.reward_flag = True

    def act(self, p: Percept) -> Vector | None:
        if self.purse is not None:
            self._collect(p.tick - 1)
            self._tick = p.tick
        bits = self.vector.bits(p)
        if (
            bits != self.bits_last
            or self.reward_flag
            or not self.started
            or self.every_tick
            or (self.timeout is not None and self.tau >= self.timeout)
        ):
            s = self.state_of(bits, self.current)
            if self._external and self._pending is None:
                self._waiting = s
                return None
            self._decide(p, s)
        self.bits_last = bits
        current = self.current
        v = self.actions[current].act(p)
        if self._pays[current]:
            self._pay(p, current)
        else:  # no term can pay for this action: nothing earned, no reward event
            self.reward_flag = False
        self.tau += 1
        return v

    def _pay(self, p: Percept, current: int) -> None:
        """This tick's reward for running action ``current``: summed into the decision, paid
        into the team's purse, the scenario ended by a term that says so."""
        r, positive, ender, event = self.reward(p, current)
        if r != 0.0:
            self.stats.reward += r
            self.acc += self.learner.gamma**self.tau * r if self.learner.per_tick else r
        if positive:
            self.stats.rewarded = True
        self.reward_flag = event
        if self.team is not None:
            tr, tpos, tender, tevent = self.team(p, current)
            if tr != 0.0 or tpos or tevent:
                self.purse.pay(p.tick, tr, tpos, tevent)  # type: ignore[union-attr]
            ender = ender or tender
        if ender is not None:
            p.request("end_scenario", reason=f"reward '{ender.label}' ended the scenario")

    def _decide(self, p: Percept, s: int) -> None:
        L = self.learner
        st = self.stats
        if self.started and self.learning:
            self._update(s)
        if self._external:
            assert self._pending is not None
            a, explored = self._pending, False
            self._pending = self._waiting = None
        else:
            a, explored = L.choose(s, self.rng)
        st.decisions += 1
        st.log.append(Decision(p.tick, s, a, explored))
        if not self.started or a != self.current:
            if self.started:
                self.log.append(
                    (p.tick, self.action_names[self.current], self.action_names[a], self.label(s))
                )
                if self.exits[self.current]:
                    self.actions[self.current].exit(p)  # type: ignore[attr-defined]
            self.current = a
            self.actions[a].enter(p)
        self.started = True
        self.s_dec = s
        self.acc = 0.0
        self.tau = 0

    def _update(self, s_next: int | None) -> None:
        if self.s_dec < 0:
            return
        changed = self.learner.update(self.s_dec, self.current, self.acc, max(self.tau, 1), s_next)
        self.stats.updates += 1
        if changed:
            self.stats.policy_changes += 1

    def exit(self, p: Percept) -> None:
        """The learned state this coordinator chooses in was left (one of its transitions
        fired): the pending decision ends as the ``exit`` option says."""
        if not self.started:
            return
        if self.exits[self.current]:
            self.actions[self.current].exit(p)  # type: ignore[attr-defined]
        if self.learning:
            if self.purse is not None:
                self._collect(p.tick - 1)
            if self.on_exit == "absorbing":
                self._update(None)
            elif self.on_exit == "bootstrap":
                self._update(self.state_of(self.vector.bits(p), self.current))
        self.started = False

    def finish(self, terminal: bool) -> None:
        """The scenario is over: update the last decision. ``terminal`` when the task ended (the
        final action ran, the agent is gone); otherwise the tick limit cut it short. (The
        schedules' once-per-scenario decay is the learner's, :meth:`QLearner.end_scenario`:
        a table shared by a team decays once.)"""
        if self.purse is not None and self._tick >= 0:
            self._collect(self._tick)  # the last tick's team pay counts, learning or not
        if not self.started or not self.learning:
            return
        last = self.last_state()
        L = self.learner
        if terminal:
            self._update(None if L.absorbing else last)
        elif L.truncation_bootstrap:
            self._update(last)
        self.started = False

    def last_state(self) -> int:
        """The state the scenario ends in: the bits last seen with the running action (the
        decision's state if no tick ran since; -1 before the first decision)."""
        if self.bits_last >= 0:
            return self.state_of(self.bits_last, self.current)
        return self.s_dec

    def bits_of(self, state: int) -> int:
        """A state's trigger bits (without the running action)."""
        return state // len(self.actions) if self.with_action else state

    # -- decisions from outside (ethogram.external: the Gymnasium and PettingZoo environments) -
    def decide_from_outside(self, on: bool = True) -> None:
        """From now on (``on``) the actions come from outside: at a decision point :meth:`act`
        returns ``None`` (the tick loop yields) with the state in :attr:`waiting_state`, until
        :meth:`take` gives the action; the decision is then made exactly where the table would
        have made it (``decide:``), updating it as usual when learning."""
        self._external = on

    @property
    def waiting_state(self) -> int | None:
        """The state whose action it waits for (None: it does not wait)."""
        return self._waiting

    def take(self, action: int) -> None:
        """The action (an index into :attr:`actions`) for the decision it waits for."""
        if not 0 <= action < len(self.actions):
            raise ValueError(f"action {action} is not one of 0..{len(self.actions) - 1}")
        self._pending = int(action)

    @property
    def elapsed(self) -> tuple[int, float]:
        """Since the last decision: the ticks its action ran, and the reward summed over them
        (discounted per tick under ``discount: per_tick``)."""
        return self.tau, self.acc

    #: A coordinator never finishes: the action it chose goes on running (a plain attribute,
    #: which the tick loop's "is every agent finished?" reads every tick).
    finished = False

    def leaf(self) -> Any:
        """The assemblage the chosen action runs now."""
        return self.actions[self.current].leaf()

    # -- what the viewer shows (read-only; see ethogram.missions.coordinators) --------------
    @property
    def state_names(self) -> list[str]:
        """Its actions: the lanes of its agent's state timeline."""
        return list(self.action_names)

    def behaviours(self) -> list[Behaviour]:
        """Its actions (assemblages, sub-FSAs), in action order."""
        return list(self.actions)

    def triggers(self) -> Iterator[Trigger]:
        """Every trigger it can evaluate: its state triggers, its (and its team's) reward
        guards, and those of its actions (sub-FSAs)."""
        yield from self.vector.triggers
        for spec in (self.reward, self.team):
            for term in spec.terms if spec is not None else ():
                if term.guard is not None:
                    yield term.guard
        for a in self.actions:
            yield from triggers_of(a)

    def active_triggers(self) -> Iterator[Trigger]:
        """The triggers it can evaluate now: all of them (its state's triggers every tick, any
        action's at its next decision)."""
        return self.triggers()

    @property
    def state_path(self) -> str:
        b = self.actions[self.current]
        inner = getattr(b, "state_path", None)
        name = self.action_names[self.current]
        return f"{name}/{inner.split('/')[-1]}" if inner and inner != name else name


def state_labels(n_triggers: int, actions: Sequence[str], with_action: bool) -> list[str]:
    """Every state's label, in state order, as :meth:`QCoordinator.label` writes it, from the
    learn block alone (no coordinator needed)."""
    bits = [format(b, f"0{n_triggers}b") for b in range(1 << n_triggers)]
    return [f"{b}/{a}" for b in bits for a in actions] if with_action else bits
