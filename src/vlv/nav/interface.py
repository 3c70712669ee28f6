"""What the evaluation loop asks of an agent, and what it hands one at each step.

Every navigation method (the hierarchical agent of VLV and its baselines, BC and RL behind the stop
criterion) is an `Agent`: `reset(episode, world)` at the start of an episode, then `act(obs)` once per
step until the episode ends. An agent that checks a stop criterion appends each proxy distance to a
`probes` list (calibration reads them), and one with a `timers` attribute (`vlv.nav.timing.Timers`) has
its timings added to the episode's.
"""

from __future__ import annotations

from typing import Protocol, TypedDict, runtime_checkable

import numpy as np

from vlv.sim.episodes import Episode
from vlv.sim.world import World


class Observation(TypedDict):
    """One step's observation (`vlv.evaluate.loop.make_obs`)."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres
    seg: np.ndarray | None  # (H, W) simulator ids; only ground-truth detectors read it
    pose: tuple[float, float, float]  # x, y (metres), yaw (radians)
    goal: int  # target class index
    stop_armed: bool  # whether a STOP would end the episode (disarmed to measure Oracle Stop too)


@runtime_checkable
class Agent(Protocol):
    """A navigation policy the evaluation loop can run."""

    def reset(self, episode: Episode, world: World | None = None) -> None:
        """Start `episode` in `world` (ground-truth components bind to it)."""

    def act(self, obs: Observation) -> int:
        """The next action (`vlv.sim.classes`: FORWARD, LEFT, RIGHT or STOP)."""
