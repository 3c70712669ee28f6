"""ObjectGoal metrics: success and SPL, written once.

SPL ("Success weighted by Path Length") is defined by Anderson et al. 2018, "On Evaluation of
Embodied Navigation Agents" (arXiv:1807.06757):

    SPL = (1/N) * sum_i S_i * l_i / max(p_i, l_i)

with S_i the binary success of episode i, l_i the shortest-path (geodesic) distance from the start
to success (here `Episode.shortest_path`: the geodesic distance to the nearest instance of the
target class less the 1 m success radius) and p_i the length of the path the agent actually took.
"""

from __future__ import annotations

import numpy as np

# Difficulty buckets of the start geodesic distance (supplementary S3; vlv.sim.episodes.difficulty_of).
DIFFICULTIES: tuple[str, ...] = ("easy", "medium", "hard")


def success(reached: bool) -> float:
    """Binary success of one episode as a float (1.0 or 0.0)."""
    return 1.0 if bool(reached) else 0.0


def spl(succeeded: bool, shortest: float, path_length: float) -> float:
    """SPL of one episode (Anderson et al. 2018): S * l / max(p, l).

    `shortest` is the reference geodesic distance l (> 0), `path_length` the distance p the agent
    travelled. A failed episode scores 0; a successful one scores 1 only on a shortest path.
    """
    if not np.isfinite(shortest) or shortest < 0:
        raise ValueError(f"spl: shortest path length must be finite and >= 0, got {shortest!r}")
    if path_length < 0 or not np.isfinite(path_length):
        raise ValueError(f"spl: path_length must be finite and >= 0, got {path_length!r}")
    if not succeeded:
        return 0.0
    denom = max(path_length, shortest)
    return 1.0 if denom == 0 else float(shortest / denom)
