"""Direction probe with f = max_a Q (the paper) against f = Q(I, forward, c): does the max over turns blur
the 360-degree learner's direction? Same poses as the README's split probe (15 E_train houses, 24 each).

Run from the repository root:
    python results/small/diagnostics/probe_forward.py n20_base=LEARNER_DIR n20_pano=LEARNER_DIR
with the learner folders of runs n20_base_s0 and n20_pano_s0 (their artifacts.json names them).
Output: probe_forward_seed0.jsonl, one line per (learner, scoring).
"""

import json
import sys

import torch

from vlv.learn.value_fn import load_value_function
from vlv.nav.probe import direction_probe, probe_poses, render_probes
from vlv.sim.classes import FORWARD
from vlv.sim.splits import make_split
from vlv.sim.world import World


class Forward:
    """f(I, c) = Q(I, forward, c) in place of max_a Q(I, a, c)."""

    def __init__(self, vf):
        self.vf, self.views, self.image_size = vf, vf.views, vf.image_size

    def values(self, images, classes):
        q = self.vf.q_values(images)                                  # (B, A, 5)
        c = torch.as_tensor(classes, dtype=torch.long).view(-1, 1)
        return q[:, FORWARD, :].gather(1, c).squeeze(1)               # (B,)


specs = [a.split("=", 1) for a in sys.argv[1:]]
worlds = [World(h, 64) for h in make_split(0, "train", 15)]
poses = probe_poses(worlds, 24, 1)
views, visible = render_probes(worlds, poses)
for name, path in specs:
    vf = load_value_function(path)
    for tag, f in (("max", vf), ("forward", Forward(vf))):
        s = direction_probe(f, worlds, poses, views, visible=visible, progress=False)
        print(json.dumps({"name": f"{name}/{tag}", **s}), flush=True)
