"""Train stable-baselines3's DQN on the paper's intercept mission through ethogram.gym.

    pip install 'ethogram[gym]' stable-baselines3   # and a CPU build of torch
    python docs/examples/dqn_intercept.py

One environment step is one decision of the mine (WAIT, INTERCEPT, TERMINATE) in the state of
its two triggers (NEAR, CAN_INTERCEPT); the reward is +10 for TERMINATE while NEAR. DQN never
sees the simulator's ticks, only decisions, exactly like the tabular learner of ethogram learn.
"""

from __future__ import annotations

import time

import gymnasium
from stable_baselines3 import DQN

import ethogram.gym  # noqa: F401  (registers ethogram/intercept-v0)

env = gymnasium.make("ethogram/intercept-v0")
model = DQN(
    "MlpPolicy",
    env,
    learning_rate=1e-3,
    buffer_size=10_000,
    learning_starts=200,
    batch_size=64,
    gamma=0.9,  # the paper's discount per decision
    train_freq=1,
    target_update_interval=200,
    exploration_fraction=0.3,
    exploration_final_eps=0.05,
    policy_kwargs={"net_arch": [32, 32]},
    seed=1,
    verbose=0,
)
t = time.perf_counter()
model.learn(total_timesteps=3_000)
print(f"trained on 3000 decisions in {time.perf_counter() - t:.1f} s")

names = env.unwrapped.action_names
policy = {format(s, "02b"): names[int(model.predict(s, deterministic=True)[0])] for s in range(4)}
print("greedy policy (NEAR, CAN_INTERCEPT):", policy)

# the learned policy on 50 fresh scenarios (episodes 1000 on, never seen in training)
wins = 0
for k in range(1000, 1050):
    obs, info = env.reset(options={"episode": k})
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(
            int(model.predict(obs, deterministic=True)[0])
        )
        wins += reward > 0
        done = terminated or truncated
print(f"successful intercepts: {wins} of 50")
