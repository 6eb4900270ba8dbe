"""The Gymnasium environment: the checker, spaces, episodes, and training the project's own
Q-learner through it to the very table `ethogram learn` ends with."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ethogram
from ethogram.errors import BadInput
from ethogram.learner.session import learner_for
from ethogram.sim import rng

gymnasium = pytest.importorskip("gymnasium")
egym = pytest.importorskip("ethogram.gym")
from gymnasium.utils.env_checker import check_env  # noqa: E402


def test_the_bundled_learning_missions_are_registered() -> None:
    env = gymnasium.make("ethogram/intercept-v0")
    assert env.action_space == gymnasium.spaces.Discrete(3)
    assert env.observation_space == gymnasium.spaces.Discrete(4)
    assert env.unwrapped.action_names == ["WAIT", "INTERCEPT", "TERMINATE"]
    env = gymnasium.make("ethogram/Mission-v0", mission="intercept", observation="multibinary")
    assert env.observation_space == gymnasium.spaces.MultiBinary(2)


@pytest.mark.parametrize("observation", ["discrete", "multibinary"])
def test_it_passes_the_gymnasium_checker(observation: str) -> None:
    env = gymnasium.make("ethogram/intercept-v0", observation=observation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning either
        check_env(env.unwrapped, skip_render_check=True)


def test_an_episode_step_by_step() -> None:
    env = egym.make_env("intercept", seed=1)
    obs, info = env.reset(seed=1)
    assert obs == 0 and info["bits"] == "00" and info["tick"] == 0 and info["episode"] == 0
    assert info["action_mask"].tolist() == [1, 1, 1]
    total, steps, ticks = 0.0, 0, 0
    while True:
        # INTERCEPT until near, then TERMINATE: the hand-drawn policy
        action = 2 if info["bits"][0] == "1" else 1
        obs, r, term, trunc, info = env.step(action)
        total += r
        steps += 1
        ticks += info["ticks"]
        if term or trunc:
            break
    assert term and not trunc
    assert total == 10.0  # one reward: TERMINATE while NEAR
    assert info["outcome"] == "ended"
    assert ticks == info["tick"]  # every tick belongs to one step
    assert steps < 10  # a step runs its action until the next decision, not a tick
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)


def test_a_lazy_agent_is_truncated_at_the_tick_limit() -> None:
    env = egym.make_env("intercept", seed=1, ticks=120)
    _obs, info = env.reset(seed=1)
    while True:
        _obs, _r, term, trunc, info = env.step(0)  # WAIT forever
        if term or trunc:
            break
    assert trunc and not term and info["outcome"] == "timeout" and info["tick"] == 120


def test_episodes_follow_the_session_scenarios_and_reset_seed_repeats() -> None:
    env = egym.make_env("intercept")

    def run(**kw) -> list:
        obs, info = env.reset(**kw)
        out = [(obs, info["tick"])]
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(1)
            out.append((obs, r, info["tick"]))
            done = term or trunc
        return out

    first = run(seed=4)
    second = run()
    assert run(seed=4) == first  # reset(seed) starts over at episode 0
    assert run(options={"episode": 1}) == second
    assert env.reset(options={"episode": 7})[1]["episode"] == 7


def test_bad_arguments() -> None:
    env = egym.make_env("intercept")
    env.reset(seed=1)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(5)
    with pytest.raises(BadInput, match="has no learn: block"):
        egym.make_env("patrol")
    with pytest.raises(BadInput, match="observation must be one of"):
        egym.make_env("intercept", observation="pixels")


@pytest.mark.parametrize("coverage", [0.0, 0.1])
def test_the_projects_q_learner_through_the_env_learns_what_ethogram_learn_learns(
    coverage: float,
) -> None:
    """The same seed, the same exploration stream, the same update rule: the same table, to the
    last bit, as `ethogram learn` (which runs the learner inside the coordinator)."""
    scenarios, seed = 40, 3
    m = ethogram.load("intercept", [f"world.obstacles.field.coverage={coverage}"])
    ref = ethogram.learn(m, seed=seed, scenarios=scenarios)
    env = gymnasium.make("ethogram/Mission-v0", mission=m, seed=seed).unwrapped
    L = learner_for(m.model.learn, env.observation_space.n, env.action_space.n, seed)
    for k in range(scenarios):
        s, info = env.reset(seed=seed if k == 0 else None)
        explore = rng.stream(seed, "explore", k)
        a, _ = L.choose(s, explore)
        while True:
            s2, r, term, trunc, info = env.step(a)
            tau = max(info["ticks"], 1)
            if term:
                L.update(s, a, r, tau, None if L.absorbing else s2)
            elif trunc:
                if L.truncation_bootstrap:
                    L.update(s, a, r, tau, s2)
            else:
                L.update(s, a, r, tau, s2)
                s = s2
                a, _ = L.choose(s, explore)
                continue
            L.end_scenario()
            break
    assert L.q.policy() == ref.policy
    assert L.q.rows == [list(row) for row in ref.q]


def test_multibinary_observations_are_the_trigger_bits() -> None:
    env = egym.make_env("intercept", observation="multibinary", seed=1)
    obs, info = env.reset(seed=1)
    seen = set()
    done = False
    while not done:
        assert obs.dtype == np.int8
        assert "".join(map(str, obs.tolist())) == info["bits"]
        seen.add(info["bits"])
        obs, _r, term, trunc, info = env.step(1 if info["bits"][0] == "0" else 2)
        done = term or trunc
    assert {"00", "01"} <= seen
