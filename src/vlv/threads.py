"""Torch's intra-op thread count while a learner trains.

With environment processes beside it (PPO), more than one intra-op thread per process thrashes on a few
cores: two PPO jobs with torch's default of one thread per core ran about 7x slower than with one each.
Learners are capped at one thread by default, so a learner gives the same weights whether it runs alone or
beside a second job, and `make run` on the CPU model and library versions a learner was made with (its
marker's `provenance`) rebuilds it bit for bit. Alone on 2 cores a Double
DQN trains faster on 2 threads (1.44x through the loader in `vlv.bench learn --threads 1|2`; the cold
`vlv_yt` learner stage 364 -> 332 s); `VLV_TORCH_THREADS=2` asks for that, at the price of other weights.
`capped_threads(default=None)` keeps torch's own count unless the variable is set.

The run config's `torch_threads: N` (applied by `vlv.train` through `pinned_threads`) sets torch's count and
this cap both to N for the whole run, so one key governs every stage, learners included.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

import torch


def thread_cap(default: int = 1) -> int:
    """The cap from `VLV_TORCH_THREADS` (else `default`); an error naming it for a non-positive integer."""
    raw = os.environ.get("VLV_TORCH_THREADS", str(default))
    try:
        cap = int(raw)
    except ValueError:
        raise ValueError(f"VLV_TORCH_THREADS must be a positive integer, got {raw!r}") from None
    if cap < 1:
        raise ValueError(f"VLV_TORCH_THREADS must be a positive integer, got {raw!r}")
    return cap


@contextmanager
def capped_threads(default: int | None = 1) -> Iterator[int]:
    """Run the block with at most `thread_cap(default)` intra-op threads (`default=None`: torch's own count
    unless `VLV_TORCH_THREADS` is set); restores the previous count after."""
    before = torch.get_num_threads()
    torch.set_num_threads(max(1, min(before, thread_cap(before if default is None else default))))
    try:
        yield torch.get_num_threads()
    finally:
        torch.set_num_threads(before)


@contextmanager
def pinned_threads(n: int | None) -> Iterator[None]:
    """Run the block with `n` torch threads for every stage, the learners' cap included (`VLV_TORCH_THREADS`
    is set to `n`, so environment worker processes inherit it); both are restored after. `None` changes
    nothing."""
    if n is None:
        yield
        return
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"torch_threads must be null or a positive integer, got {n!r}")
    before, env_before = torch.get_num_threads(), os.environ.get("VLV_TORCH_THREADS")
    torch.set_num_threads(n)
    os.environ["VLV_TORCH_THREADS"] = str(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
        if env_before is None:
            os.environ.pop("VLV_TORCH_THREADS", None)
        else:
            os.environ["VLV_TORCH_THREADS"] = env_before
