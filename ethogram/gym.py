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

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - depends on the installation
    raise ImportError(
        "ethogram.gym needs Gymnasium, which is not installed: pip install 'ethogram[gym]'"
    ) from e

from ethogram.api import load
from ethogram.errors import BadInput
from ethogram.external import ExternalSession, bits_array
from ethogram.learner.session import Session
from ethogram.missions.loader import Mission, bundled, bundled_path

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
        c = self._decider.coordinator
        k = len(c.vector.triggers)
        self.action_space = spaces.Discrete(len(c.actions))
        if observation == "discrete":
            self.observation_space = spaces.Discrete(c.n_states)
        else:
            self.observation_space = spaces.MultiBinary(k)
        self._k = k
        self._episode = 0

    def _build(self, seed: int) -> None:
        self.external = ExternalSession(self.mission, seed, ticks=self.ticks, seats=1)
        self._decider = self.external.deciders[0]

    @property
    def session(self) -> Session:
        """The learning session whose first learner (and agent) this environment drives."""
        return self.external.session

    @property
    def action_names(self) -> list[str]:
        return list(self._decider.coordinator.action_names)

    def _obs(self, state: int) -> Any:
        if self.observation == "discrete":
            return int(state)
        return bits_array(self._decider.bits(state), self._k)

    # -- the Gymnasium API ------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            if seed != self.external.seed:
                self._build(int(seed))
            self._episode = 0
        if options and options.get("episode") is not None:
            self._episode = int(options["episode"])
        k = self._episode
        self._episode += 1
        d = self._decider
        if self.external.begin(k) is None:  # over before the first decision
            raise RuntimeError(
                f"episode {k} of mission '{self.mission.name}' ended before its first decision"
            )
        return self._obs(d.state), d.info(d.state, self.external.tick, episode=k)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if not self.external.running:
            raise RuntimeError("the episode is over (or never began): call reset()")
        if not self.action_space.contains(action):
            raise ValueError(
                f"action {action!r} is not in {self.action_space} "
                f"(the actions are {', '.join(self.action_names)})"
            )
        d = self._decider
        c = d.coordinator
        nxt = self.external.decide(d, int(action))
        reward = d.earned()
        ticks, discounted = c.elapsed
        more = {"ticks": ticks, "discounted_reward": discounted}
        tick = self.external.tick
        if nxt is not None:
            return self._obs(d.state), reward, False, False, d.info(d.state, tick, **more)
        out = self.external.outcome
        assert out is not None
        terminated = self.external.terminated(d)
        last = d.last_state()
        info = d.info(last, tick, outcome=out.outcome, reason=out.reason, **more)
        return self._obs(last), reward, terminated, not terminated, info

    def close(self) -> None:
        self.external.close()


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
