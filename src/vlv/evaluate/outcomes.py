"""What one episode scores: pure functions of the trajectory the evaluation loop recorded.

`vlv.evaluate.loop.run_episode` only records (a `Trajectory`: distance travelled, first arrival, the STOP
it honoured, the stop checks); the functions here turn that record into the Oracle Stop and Policy Stop
outcomes and, for calibration, the SPL under each candidate stop threshold. None of them touch a world
or an agent, so each is tested on a hand-written trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vlv.sim.metrics import spl

STUCK_WINDOW = 50  # steps; an unsuccessful episode whose last STUCK_WINDOW positions all lie
STUCK_RADIUS = 0.5  # within STUCK_RADIUS metres of its final position ended "stuck"

# (step, proxy distance, path length so far, within the success distance): one stop-criterion check
Probe = tuple[int, float, float, bool]


@dataclass
class Trajectory:
    """The record of one episode's run (what `run_episode` counts as it steps)."""

    shortest: float  # SPL reference length, metres
    moves: int = 0  # steps of the Oracle Stop run (a STOP that ends nothing is a no-op step)
    actions: int = 0  # actions of the Policy Stop run, up to and including its STOP
    path: float = 0.0  # metres travelled over all `moves`
    positions: list[tuple[float, float]] = field(default_factory=list)  # (x, y) at the start and each move
    reached_at: tuple[int, float] | None = None  # (moves, path) at the first arrival within SUCCESS_DISTANCE
    stop_at: tuple[int, float, bool] | None = None  # (actions, path, within SUCCESS_DISTANCE) at its STOP
    probes: list[Probe] = field(default_factory=list)


def is_stuck(positions: list[tuple[float, float]]) -> bool:
    """Whether the last STUCK_WINDOW positions all lie within STUCK_RADIUS of the final one."""
    if len(positions) < STUCK_WINDOW:
        return False
    tail = np.asarray(positions[-STUCK_WINDOW:])
    return bool(np.hypot(*(tail - tail[-1]).T).max() < STUCK_RADIUS)


def outcome(success: bool, shortest: float, path: float, steps: int, mode: str) -> dict[str, Any]:
    """One stop setting's entry of `per_episode` in metrics.json."""
    return {
        "success": float(success),
        "spl": spl(success, shortest, path),
        "path_length": float(path),
        "steps": int(steps),
        "failure_mode": mode,
    }


def _failure_mode(t: Trajectory) -> str:
    return "stuck" if is_stuck(t.positions) else "out_of_steps"


def oracle_outcome(t: Trajectory) -> dict[str, Any]:
    """Oracle Stop: success iff the agent ever came within the success distance; path and steps up to
    that first arrival."""
    if t.reached_at is not None:
        return outcome(True, t.shortest, t.reached_at[1], t.reached_at[0], "success")
    return outcome(False, t.shortest, t.path, t.moves, _failure_mode(t))


def policy_outcome(t: Trajectory) -> dict[str, Any]:
    """Policy Stop: the agent's first honoured STOP decides (success iff within the success distance
    then); without one the episode ran out of actions."""
    if t.stop_at is not None:
        actions, path, within = t.stop_at
        return outcome(within, t.shortest, path, actions, "success" if within else "stopped_wrong")
    return outcome(False, t.shortest, t.path, t.actions, _failure_mode(t))


def spl_by_threshold(probes: list[Probe], shortest: float, d_grid: np.ndarray) -> np.ndarray:
    """Calibration: the SPL the episode would get under each threshold of `d_grid`, from its recorded
    stop checks (a run with STOP never honoured).

    The stop fires at the first check whose proxy <= d; the episode then succeeds iff it was within
    the success distance at that moment, with the path length travelled so far. Never firing is a
    failure (SPL 0).
    """
    out = np.zeros(len(d_grid))
    for k, d in enumerate(d_grid):
        for _, proxy, path, reached in probes:
            if proxy <= d:
                out[k] = spl(reached, shortest, path)
                break
    return out
