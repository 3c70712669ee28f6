"""Wall-clock accumulators (perf_counter) for the navigation benchmark's time breakdown."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager


class Timers:
    """`with timers("planning"): ...` adds the block's duration to `timers.total["planning"]`."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.total[name] += time.perf_counter() - t0
            self.count[name] += 1

    def merge(self, other: dict[str, float]) -> None:
        """Add another accumulator's totals (e.g. returned by a worker process)."""
        for k, v in other.items():
            self.total[k] += v

    def as_dict(self) -> dict[str, float]:
        return dict(self.total)
