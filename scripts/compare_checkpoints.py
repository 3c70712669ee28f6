"""Whether two checkpoints hold the same weights: `python scripts/compare_checkpoints.py A.ckpt B.ckpt`.

Prints one JSON line: the tensors of each `state_dict` (or of the file, if it is a plain state dict), how
many differ, the largest absolute difference, and whether the files' bytes are equal (Lightning
checkpoints also hold hyper-parameters and callback state, so equal weights need not mean equal bytes).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

from vlv.checkpoints import load_checkpoint


def weights(path: Path) -> dict[str, torch.Tensor]:
    state = load_checkpoint(path)
    state = state.get("state_dict", state) if isinstance(state, dict) else state
    return {k: v for k, v in state.items() if isinstance(v, torch.Tensor)}


def main(a: str, b: str) -> dict[str, object]:
    wa, wb = weights(Path(a)), weights(Path(b))
    shared = sorted(set(wa) & set(wb))
    differ = [k for k in shared if not torch.equal(wa[k], wb[k])]
    largest = max((float((wa[k].double() - wb[k].double()).abs().max()) for k in differ), default=0.0)
    return {"tensors": len(shared), "only_in_a": len(set(wa) - set(wb)), "only_in_b": len(set(wb) - set(wa)),
            "differ": len(differ), "max_abs_difference": largest,
            "bytes_equal": Path(a).read_bytes() == Path(b).read_bytes()}


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__.splitlines()[0])
    print(json.dumps(main(sys.argv[1], sys.argv[2])))
