"""Gymnasium environments over missions with a ``learn:`` block (``pip install 'ethogram[gym]'``).

One step is one decision of the mission's learning agent, exactly as ``ethogram learn`` makes
them: the **observation** is the learner's state (the trigger bits, with the running action under
``state: bits_and_action``), ``Discrete(n_states)``, or with ``observation="multibinary"`` the
trigger bits as ``MultiBinary(k)`` (first trigger first); the **action** picks one of the learn
block's actions (``Discrete(n_actions)``); that action runs until the next decision point
(``decide:`` in the learn block: a change of the bits, a reward, a timeout, every tick), and the
**reward** is the reward spec summed over those ticks. ``terminated`` when the task ended (an
effect ended the scenario, the learning agent is gone or stopped, the mission's end condition),
``truncated`` when the tick limit cut it short. ``info`` holds ``ticks`` (ticks since the
decision, for semi-MDP discounting), ``discounted_reward`` (the same reward discounted per tick
when the learn block says ``discount: per_tick``), ``action_mask`` (every action is always
allowed), ``bits``, ``tick`` and, at the end, ``outcome``.

Episodes are the session's scenarios: episode ``k`` of seed ``s`` is the world of scenario ``k``
of ``ethogram learn --seed s`` (same obstacles, same noise). ``reset(seed=s)`` starts over at
episode 0 of seed ``s``; each further ``reset()`` moves to the next episode;
``reset(options={"episode": k})`` picks one.

>>> import gymnasium
>>> import ethogram.gym
>>> env = gymnasium.make("ethogram/intercept-v0")
>>> obs, info = env.reset(seed=1)
>>> obs, info["bits"]
(0, '00')
>>> env.action_space, env.observation_space
(Discrete(3), Discrete(4))

Any mission file: ``gymnasium.make("ethogram/Mission-v0", mission="my.yaml")`` or
:func:`make_env`. Importing this module registers the bundled missions that have a learn block.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - depends on the installation
    raise ImportError(
        "ethogram.gym needs Gymnasium, which is not installed: pip install 'ethogram[gym]'"
    ) from e

from ethogram.api import load
from ethogram.errors import BadInput
from ethogram.learner.session import Session
from ethogram.missions.loader import Mission, bundled, bundled_path
from ethogram.sim.loop import tick_steps

__all__ = ["MissionEnv", "make_env", "register_envs"]

OBSERVATIONS = ("discrete", "multibinary")


class MissionEnv(gym.Env):  # type: ignore[type-arg]
    """A mission's learning agent as a Gymnasium environment (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        mission: str | Path | Mission = "intercept",
        *,
        seed: int | None = None,
        overrides: Iterable[str] = (),
        observation: str = "discrete",
        ticks: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise BadInput(f"render_mode {render_mode!r}: ethogram environments do not render")
        m = mission if isinstance(mission, Mission) else load(mission, overrides)
        if isinstance(mission, Mission) and tuple(overrides):
            m = mission.replace(overrides)
        if m.model.learn is None:
            raise BadInput(
                f"mission '{m.name}' has no learn: block, so it has no agent to drive "
                "(see docs/learning.md)"
            )
        if observation not in OBSERVATIONS:
            raise BadInput(
                f"observation must be one of {', '.join(OBSERVATIONS)}, found {observation!r}"
            )
        self.mission = m
        self.observation = observation
        self.ticks = ticks
        self._build(int(m.model.seed if seed is None else seed))
        c = self.session.coordinator
        k = len(m.model.learn.triggers)
        self.action_space = spaces.Discrete(len(c.actions))
        if observation == "discrete":
            self.observation_space = spaces.Discrete(c.n_states)
        else:
            self.observation_space = spaces.MultiBinary(k)
        self._k = k
        self._steps: Any = None
        self._episode = 0

    def _build(self, seed: int) -> None:
        self.session = Session(self.mission, seed, ticks=self.ticks)
        self.session.coordinator.external = True

    @property
    def action_names(self) -> list[str]:
        return list(self.session.coordinator.action_names)

    # -- observations -----------------------------------------------------------------------
    def _bits(self, state: int) -> int:
        c = self.session.coordinator
        return state // len(c.actions) if c.with_action else state

    def _obs(self, state: int) -> Any:
        if self.observation == "discrete":
            return int(state)
        bits = self._bits(state)
        return np.array([(bits >> (self._k - 1 - i)) & 1 for i in range(self._k)], dtype=np.int8)

    def _info(self, state: int, **more: Any) -> dict[str, Any]:
        c = self.session.coordinator
        info = {
            "bits": c.vector.label(self._bits(state)),
            "tick": self.session.runtime.world.tick,
            "action_mask": np.ones(len(c.actions), dtype=np.int8),
        }
        info.update(more)
        return info

    # -- the Gymnasium API ------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            if seed != self.session.seed:
                self._build(int(seed))
            self._episode = 0
        if options and options.get("episode") is not None:
            self._episode = int(options["episode"])
        if self._steps is not None:
            self._steps.close()
        k = self._episode
        self._episode += 1
        s = self.session
        rt = s.runtime
        c = s.coordinator
        c.begin(None, learning=False)
        c.pending = c.waiting = None
        rt.world.reset(k)
        for ctl in rt.controllers:
            ctl.reset()
        self._steps = tick_steps(rt.world, rt.controllers, s.ticks, end_when=rt.end_when)
        self._paid = 0.0
        try:
            next(self._steps)
        except StopIteration:  # over before the first decision (nothing to decide)
            self._steps = None
            raise RuntimeError(
                f"episode {k} of mission '{self.mission.name}' ended before its first decision"
            ) from None
        assert c.waiting is not None
        return self._obs(c.waiting), self._info(c.waiting, episode=k)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._steps is None:
            raise RuntimeError("the episode is over (or never began): call reset()")
        if not self.action_space.contains(action):
            raise ValueError(
                f"action {action!r} is not in {self.action_space} "
                f"(the actions are {', '.join(self.action_names)})"
            )
        s = self.session
        c = s.coordinator
        c.pending = int(action)
        try:
            next(self._steps)
            outcome = None
        except StopIteration as done:
            outcome = done.value
            self._steps = None
        reward = c.stats.reward - self._paid
        self._paid = c.stats.reward
        more = {"ticks": c.tau, "discounted_reward": c.acc}
        if outcome is None:
            assert c.waiting is not None
            return self._obs(c.waiting), reward, False, False, self._info(c.waiting, **more)
        agent = s.runtime.world.agents[s.agent_index]
        terminated = outcome.outcome != "timeout" or not agent.active
        last = c.state_of(c.bits_last, c.current) if c.bits_last >= 0 else c.s_dec
        info = self._info(last, outcome=outcome.outcome, reason=outcome.reason, **more)
        return self._obs(last), reward, terminated, not terminated, info

    def close(self) -> None:
        if self._steps is not None:
            self._steps.close()
            self._steps = None


def make_env(mission: str | Path | Mission = "intercept", **kwargs: Any) -> MissionEnv:
    """A :class:`MissionEnv` for a mission file, a bundled name or a loaded :class:`Mission`."""
    return MissionEnv(mission, **kwargs)


def register_envs() -> list[str]:
    """Register ``ethogram/<name>-v0`` for each bundled mission with a learn block, and
    ``ethogram/Mission-v0`` (give ``mission=``); returns the ids (registering twice is a
    no-op)."""
    ids = []
    for name in bundled():
        path = bundled_path(name)
        if path is None or "\nlearn:" not in "\n" + path.read_text():
            continue
        ids.append(f"ethogram/{name}-v0")
        if ids[-1] not in gym.registry:
            gym.register(
                id=ids[-1], entry_point="ethogram.gym:MissionEnv", kwargs={"mission": name}
            )
    generic = "ethogram/Mission-v0"
    if generic not in gym.registry:
        gym.register(id=generic, entry_point="ethogram.gym:MissionEnv")
    return [*ids, generic]


register_envs()
