"""A chain MDP with image observations and known values: the learners' unit test bed.

States 0..N-1 in a row, the goal at N-1 (reward 1 on entering it). FORWARD moves right, LEFT moves
left, RIGHT stays. Observation of state s: a 3 x 8 x 8 uint8 image with row s lit (one-hot-ish).
Q*(s, a) = gamma ** (steps from s' = step(s, a) to the goal) (the clipped backup: 1 when s' is the goal).
"""

from __future__ import annotations

import numpy as np

from vlv.learn.datamodule import VideoQuadruples
from vlv.sim.classes import FORWARD, LEFT, RIGHT

N = 5
GOAL_CLASS = 1
BEHAVIOUR = {FORWARD: 0.6, LEFT: 0.2, RIGHT: 0.2}


def image(s: int) -> np.ndarray:
    x = np.zeros((3, 8, 8), np.uint8)
    x[s % 3, s, :] = 255
    x[(s + 1) % 3, :, s] = 160
    return x


def step(s: int, a: int) -> int:
    return min(s + 1, N - 1) if a == FORWARD else max(s - 1, 0) if a == LEFT else s


def reward(s: int) -> np.ndarray:
    r = np.zeros(5, np.float32)
    r[GOAL_CLASS] = float(s == N - 1)
    return r


def q_star(gamma: float) -> np.ndarray:
    """(N, 3) optimal Q for the goal class."""
    return np.array([[gamma ** (N - 1 - step(s, a)) for a in (FORWARD, LEFT, RIGHT)] for s in range(N)])


def v_behaviour(gamma: float) -> np.ndarray:
    """(N-1,) value of the behaviour policy (videos end at the goal), by iterating its Bellman equation."""
    v = np.zeros(N)
    for _ in range(2000):
        new = np.zeros(N)
        for s in range(N - 1):
            nxt = {a: step(s, a) for a in BEHAVIOUR}
            new[s] = sum(p * (1.0 if nxt[a] == N - 1 else gamma * v[nxt[a]]) for a, p in BEHAVIOUR.items())
        v = new
    return v[: N - 1]


def videos(n: int = 60, seed: int = 0, gamma: float | None = None) -> VideoQuadruples:
    """`n` videos of the behaviour policy from random non-goal starts until the goal."""
    rng = np.random.default_rng(seed)
    acts, probs = list(BEHAVIOUR), list(BEHAVIOUR.values())
    frames, actions, rewards = [], [], []
    for _ in range(n):
        s = int(rng.integers(N - 1))
        states, aa = [s], []
        while s != N - 1:
            a = int(rng.choice(acts, p=probs))
            s = step(s, a)
            aa.append(a)
            states.append(s)
        if len(states) < 2:
            continue
        frames.append(np.stack([image(x) for x in states]))
        actions.append(np.array(aa))
        rewards.append(np.stack([reward(x) for x in states]))
    return VideoQuadruples(frames, actions, rewards, gamma=gamma)


def all_images() -> np.ndarray:
    return np.stack([image(s) for s in range(N)])
