"""ObjectGoal metrics: success and SPL, written once.

SPL ("Success weighted by Path Length") is defined by Anderson et al. 2018, "On Evaluation of
Embodied Navigation Agents" (arXiv:1807.06757):

    SPL = (1/N) * sum_i S_i * l_i / max(p_i, l_i)

with S_i the binary success of episode i, l_i the reference path length and p_i the length of the path
the agent actually took. The paper's reference (supplementary S3) is the "minimum geodesic distance to
any instance of the target category" from the start, `reference_length(d, "nearest_instance")`, and every
table uses it. `"success_boundary"` (that distance less the 1 m success radius: the shortest path that
ends in success) is a stricter option, named as such, for comparisons with work that uses it.

It lives in `vlv.sim`, beside the episodes it scores, so that every package that scores one imports it
from below: the RL training environments (`vlv.rl.envs`), the stop calibration and the evaluation
(`vlv.evaluate`).
"""

from __future__ import annotations

import numpy as np

from vlv.sim.classes import SUCCESS_DISTANCE

# Difficulty buckets of the start geodesic distance (supplementary S3; vlv.sim.episodes.difficulty_of).
DIFFICULTIES: tuple[str, ...] = ("easy", "medium", "hard")
# SPL reference rules; the first is the paper's and the default everywhere
SPL_REFERENCES: tuple[str, ...] = ("nearest_instance", "success_boundary")


def reference_length(start_distance: float, rule: str = "nearest_instance") -> float:
    """SPL reference l (metres) of an episode whose start is `start_distance` geodesic from the nearest
    instance: that distance itself (the paper's), or it less the success radius ("success_boundary")."""
    d = float(start_distance)
    if not np.isfinite(d) or d < 0:
        raise ValueError(f"start distance must be finite and >= 0 metres, got {start_distance!r}")
    if rule == "nearest_instance":
        return d
    if rule == "success_boundary":
        return max(d - SUCCESS_DISTANCE, 0.0)
    raise ValueError(f"eval.spl_reference must be one of {SPL_REFERENCES}, got {rule!r}")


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
