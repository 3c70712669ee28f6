"""What a tour store itself says about true rewards (the Table S6 `true_rewards` source).

From each frame 1.5-8 m (geodesic) from class c, does the same tour later come within the success
distance of c, and with what clipped discounted return? That return is exactly the target the Monte
Carlo learner (`model=mc`, `vlv.labels.rewards.mc_returns`) regresses, so it bounds what these
tours can teach a learner with true rewards. It is split by whether c is in the frame's front view:

    python -m vlv.studies.reach .cache/vlv/data_syn/KEY [--run RUN_DIR]

prints one JSON object: `p_visible_given_near` (how often a true-reward frame shows its class), and,
for `visible` and `hidden` frames in the band, their count, `p_reach` (the tour reaches c) and
`mc_return` (the mean return). Reads only the store's `visible` and `dist` metadata.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from vlv.config import compose_default, load_run_config
from vlv.data.store import FrameStore
from vlv.labels.rewards import mc_returns
from vlv.sim.classes import NUM_CLASSES, SUCCESS_DISTANCE


def reach_stats(
    store: Any, gamma: float = 0.99, band: tuple[float, float] = (1.5, 8.0),
    success_distance: float = SUCCESS_DISTANCE,
) -> dict[str, Any]:
    """The statistics above for a `FrameStore` whose videos carry `visible` (T, 5) and `dist` (T, 5)."""
    lo, hi = band
    returns: dict[str, list[np.ndarray]] = {"visible": [], "hidden": []}
    near_visible: list[np.ndarray] = []
    for v in store.videos:
        meta = store.meta(v.name, ["visible", "dist"])
        if "visible" not in meta or "dist" not in meta:
            raise ValueError(f"video {v.name!r} has no 'visible'/'dist' metadata (not a simulator tour)")
        visible, dist = np.asarray(meta["visible"], bool), np.asarray(meta["dist"], np.float64)
        near = dist <= success_distance                                  # (T, 5): true-reward frames
        near_visible.append(visible[near])
        if len(dist) < 2:
            continue
        g = mc_returns(near.astype(np.float32), gamma)                  # (T-1, 5): return of frame t
        in_band = (dist[:-1] > lo) & (dist[:-1] < hi)                    # (T-1, 5)
        returns["visible"].append(g[in_band & visible[:-1]])
        returns["hidden"].append(g[in_band & ~visible[:-1]])
    nv = np.concatenate(near_visible) if near_visible else np.zeros(0, bool)
    out: dict[str, Any] = {"videos": len(store.videos), "classes": NUM_CLASSES, "gamma": gamma,
                           "p_visible_given_near": float(nv.mean()) if nv.size else None}
    for name, parts in returns.items():
        r = np.concatenate(parts) if parts else np.zeros(0)
        out[name] = {"frames": int(r.size), "p_reach": float((r > 0).mean()) if r.size else None,
                     "mc_return": float(r.mean()) if r.size else None}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vlv.studies.reach", description=__doc__.split("\n\n")[0])
    ap.add_argument("store", help="a frame store with simulator metadata (.cache/vlv/data_syn/KEY)")
    ap.add_argument("--run", help="a run folder: the discount is its model.gamma (default: the default "
                    "run's, conf/model/dqn.yaml)")
    args = ap.parse_args(argv)
    cfg = load_run_config(args.run) if args.run else compose_default()
    gamma = float(cfg.model.gamma)
    print(json.dumps({"store": args.store, **reach_stats(FrameStore(args.store), gamma)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
