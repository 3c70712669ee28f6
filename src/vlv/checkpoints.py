"""Loading checkpoints without running code from them.

Every torch file the project reads (its own Lightning checkpoints, a user's weights) goes through
`load_checkpoint`: `torch.load(weights_only=True)`, which unpickles only tensors and plain types and
refuses anything else before it is built, so a crafted file cannot run code on load. Our checkpoints
hold only such values (state dicts, hyper-parameters of ints, floats, strings, lists and dicts), so
nothing of ours needs `add_safe_globals`.

A loaded checkpoint is also checked for NaN and infinite values: the first floating-point tensor that
holds one, at any depth of dicts, lists and tuples, is named in a ValueError with the file. Exempt is
what Lightning keeps under a checkpoint's top-level `callbacks`: that is bookkeeping, not weights, and
holds infinities by design (ModelCheckpoint's `kth_value` starts at +-inf, EarlyStopping's `best_score`
too).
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
        obj = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as e:  # torch's weights_only unpickler refused what it read
        raise UnsafeCheckpointError(
            f"refusing to load {what} {path}: it is not made only of tensors and plain types, and "
            f"unpickling it could run code ({_reason(e)})") from e
    except (RuntimeError, EOFError, zipfile.BadZipFile) as e:  # truncated, or not a torch file at all
        raise ValueError(f"{path} is not a readable {what}: {e}") from e
    bad = first_non_finite(obj)
    if bad is not None:
        raise ValueError(f"{what} {path} holds non-finite values (NaN or inf) in tensor {bad!r}: the run "
                         "that wrote it diverged or the file is damaged; rebuild it")
    return obj


NON_FINITE_EXEMPT = ("callbacks",)  # top-level keys of a Lightning checkpoint that may hold +-inf


def first_non_finite(obj: Any, where: str = "") -> str | None:
    """The key path (`state_dict.head.weight`, `optimizer_states.0.state.3.exp_avg`) of the first
    floating-point tensor in `obj` holding a NaN or an infinity, or None; dicts, lists and tuples are
    searched in order, the top-level keys in NON_FINITE_EXEMPT are skipped."""
    if isinstance(obj, torch.Tensor):
        if (obj.is_floating_point() or obj.is_complex()) and not bool(torch.isfinite(obj).all()):
            return where or "<the file's tensor>"
        return None
    if isinstance(obj, dict):
        items: Any = ((k, v) for k, v in obj.items() if where or k not in NON_FINITE_EXEMPT)
    elif isinstance(obj, list | tuple):
        items = enumerate(obj)
    else:
        return None
    for k, v in items:
        found = first_non_finite(v, f"{where}.{k}" if where else str(k))
        if found is not None:
            return found
    return None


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
