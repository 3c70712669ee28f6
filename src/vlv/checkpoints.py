"""Loading checkpoints without running code from them.

Every torch file the project reads (its own Lightning checkpoints, a user's weights) goes through
`load_checkpoint`: `torch.load(weights_only=True)`, which unpickles only tensors and plain types and
refuses anything else before it is built, so a crafted file cannot run code on load. Our checkpoints
hold only such values (state dicts, hyper-parameters of ints, floats, strings, lists and dicts), so
nothing of ours needs `add_safe_globals`.
"""

from __future__ import annotations

import pickle
import re
import zipfile
from pathlib import Path
from typing import Any

import torch


class UnsafeCheckpointError(ValueError):
    """A file that holds objects `weights_only` loading refuses (code could run on unpickling)."""


def load_checkpoint(path: str | Path, what: str = "checkpoint", map_location: Any = "cpu") -> Any:
    """`torch.load(path, weights_only=True)` with errors that name the file and say why it was refused."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} not found: {path}")
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as e:  # torch's weights_only unpickler refused what it read
        raise UnsafeCheckpointError(
            f"refusing to load {what} {path}: it is not made only of tensors and plain types, and "
            f"unpickling it could run code ({_reason(e)})") from e
    except (RuntimeError, EOFError, zipfile.BadZipFile) as e:  # truncated, or not a torch file at all
        raise ValueError(f"{path} is not a readable {what}: {e}") from e


def _reason(e: Exception) -> str:
    """The line of torch's long message that says what was refused (e.g. the global it names)."""
    m = re.search(r"WeightsUnpickler error:\s*(.+?)(?: Please use|\n\n|$)", str(e), re.S)
    return " ".join(m.group(1).split()) if m else str(e).splitlines()[0]


def load_matching_state(model: torch.nn.Module, path: str | Path, what: str, arch: str,
                        wrapper: str | None = None, prefix: str = "", shape_hint: str = "") -> None:
    """Load a state dict from `path` into `model`, refusing one that does not fit it exactly.

    `wrapper` names a key a trainer may have nested the state dict under (`model`, `state_dict`),
    `prefix` one it may have put before every key (`module.` from DataParallel). A missing or unexpected
    key, or a shape that differs, raises a ValueError naming the file, `arch` and the first such key.
    """
    state = load_checkpoint(path, what)
    if wrapper is not None and isinstance(state, dict) and isinstance(state.get(wrapper), dict):
        state = state[wrapper]
    if not isinstance(state, dict):
        raise ValueError(f"{path} does not hold a state dict (got {type(state).__name__})")
    if prefix:
        state = {k.removeprefix(prefix): v for k, v in state.items()}
    own = model.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    if missing or unexpected:
        raise ValueError(f"{path} is not a {arch} state dict: missing keys {missing[:3]}, "
                         f"unexpected keys {unexpected[:3]}")
    for k, v in own.items():
        if tuple(state[k].shape) != tuple(v.shape):
            raise ValueError(f"{path}: key {k!r} has shape {tuple(state[k].shape)}, "
                             f"expected {tuple(v.shape)}{shape_hint}")
    model.load_state_dict(state)
