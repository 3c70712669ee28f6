"""A/B of the navigation step between two source trees on the same episodes, in one run.

    python scripts/nav_ab.py OLD_SRC NEW_SRC [--episodes N] [--rounds R]

OLD_SRC and NEW_SRC are `src` folders (e.g. `git archive <ref> src | tar -x -C /tmp/old`). Each round
runs the `vlv.bench nav` agent (1 worker, stop=both) on the same episodes under each tree in a fresh
process, alternating A and B so machine load hits both alike. It prints each tree's shares of step time
(best round) and whether every episode's result (steps, both stop modes' outcomes, every stop-criterion
probe with the path length so far) is identical under the two trees: the planner must not change paths.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import dataclasses, json, sys
from functools import partial
from vlv.bench.nav import QNetValues, _shares
from vlv.evaluate.loop import run_episodes
from vlv.evaluate.runner import HouseWorlds
from vlv.nav.agents import HierarchicalAgent
from vlv.nav.oracle_values import TrueDetector
from vlv.sim.episodes import sample_episodes
from vlv.sim.splits import make_split

n, max_steps, nav = int(sys.argv[1]), int(sys.argv[2]), json.loads(sys.argv[3])
house = make_split(0, "test", 1)[0]
episodes = sample_episodes([house], n, seed=0, split="test")
worlds = HouseWorlds(64, houses={house.seed: house})
factory = partial(HierarchicalAgent, QNetValues(64), TrueDetector(), nav, {"thresholds": 1.0})
res = run_episodes(factory, episodes, worlds, workers=1, stop="both", max_steps=max_steps, desc="ab")
tot = {}
for r in res:
    for k, v in r.timers.items():
        tot[k] = tot.get(k, 0.0) + v
out = {"shares": _shares(res), "seconds": tot,
       "results": [{k: v for k, v in dataclasses.asdict(r).items() if k != "timers"} for r in res]}
print("AB_JSON " + json.dumps(out))
"""


def run(src: str, episodes: int, max_steps: int, nav: dict) -> dict:
    env = {**os.environ, "PYTHONPATH": src, "TQDM_DISABLE": "1"}
    p = subprocess.run([sys.executable, "-c", CHILD, str(episodes), str(max_steps), json.dumps(nav)], env=env,
                       capture_output=True, text=True, check=True)
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("AB_JSON "))
    return json.loads(line[len("AB_JSON "):])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    # conf/nav/vlv.yaml in full, composed by this tree (`_target_` included): trees since typed configs
    # build NavParams from it, older ones read the keys they know and ignore the rest
    from vlv.bench.nav import nav_config

    nav = nav_config("vlv")
    best: dict[str, dict] = {}
    for _ in range(args.rounds):
        for name, src in (("old", args.old), ("new", args.new)):
            r = run(src, args.episodes, args.max_steps, nav)
            step = r["seconds"].get("rendering", 0.0) + r["seconds"].get("agent", 0.0)
            r["map_plan_s"] = r["seconds"].get("mapping", 0.0) + r["seconds"].get("planning", 0.0)
            r["step_s"] = step
            if name not in best or r["map_plan_s"] < best[name]["map_plan_s"]:
                best[name] = r
    for name in ("old", "new"):
        r = best[name]
        s = r["shares"]
        print(f"{name}: map+plan {r['map_plan_s']:.2f} s of {r['step_s']:.2f} s in-episode, share mapping "
              f"{s['share_mapping']:.3f} planning {s['share_planning']:.3f} sum "
              f"{s['share_mapping'] + s['share_planning']:.3f}")
    same = best["old"]["results"] == best["new"]["results"]
    ratio = best["new"]["map_plan_s"] / max(best["old"]["map_plan_s"], 1e-9)
    print(json.dumps({"identical_results": same, "map_plan_new_over_old": round(ratio, 3),
                      "share_old": round(best["old"]["shares"]["share_mapping"]
                                         + best["old"]["shares"]["share_planning"], 3),
                      "share_new": round(best["new"]["shares"]["share_mapping"]
                                         + best["new"]["shares"]["share_planning"], 3)}))
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
