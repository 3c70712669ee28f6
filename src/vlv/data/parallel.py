"""Per-house generation in worker processes, with one progress bar and index updates in the parent.

A generator defines `job(task, emit)`, which renders the videos of one house and calls
`emit(video_info)` after writing each video's files (`store.write_video_files`). `run_jobs` runs
the jobs inline (`workers <= 1`) or in a spawn-context process pool (a crashed worker raises
BrokenProcessPool), and enters every emitted video in the store's index as it arrives
(committing at most every `commit_every_s` seconds and at the end), so a crash loses at most the
uncommitted entries and never lists a half-written video.
`loader_context` and `spawn_context` are the multiprocessing contexts every loader and pool of the
project starts its workers with (they also work inside a joblib sweep job).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_mod
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import util as mp_util
from typing import Any

from tqdm.auto import tqdm

from vlv.data.store import FrameStore, VideoInfo
from vlv.sim.splits import make_split

Emit = Callable[[Any], None]
Job = Callable[[Any, Emit], None]

_QUEUE: Any = None


def loader_context(num_workers: int) -> Any:
    """The multiprocessing context for a DataLoader's workers: fork on Linux (what torch uses there by
    default), spawn elsewhere, None without workers. Naming it keeps loaders working inside a process whose
    default context is not a standard one, such as a job of `hydra/launcher=joblib` (loky)."""
    if num_workers <= 0:
        return None
    check_socket_tempdir()
    return mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")


# A loader worker hands each batch's tensors to the parent through a Unix socket that multiprocessing
# opens at <TMPDIR>/pymp-XXXXXXXX/listener-XXXXXXXX; a socket path holds at most 107 bytes, and past that
# the worker's sending thread fails and the parent waits for the batch forever.
SOCKET_PATH_MAX = 107
MP_TEMP_DIR, LISTENER = "/pymp-XXXXXXXX", "/listener-XXXXXXXX"  # what multiprocessing adds to TMPDIR


def check_socket_tempdir() -> None:
    """Raise, naming TMPDIR, when the temp dir is too long for the socket loader workers send through."""
    d = mp_util.get_temp_dir()  # <TMPDIR>/pymp-XXXXXXXX, made once per process
    if len(os.fsencode(d)) + len(LISTENER) > SOCKET_PATH_MAX:
        raise ValueError(
            f"the temp dir {os.path.dirname(d)!r} (TMPDIR) is too long for DataLoader workers: they pass "
            f"batches through a Unix socket under it, whose path holds at most {SOCKET_PATH_MAX} bytes. "
            f"Set TMPDIR to a folder of at most {SOCKET_PATH_MAX - len(MP_TEMP_DIR + LISTENER)} characters "
            "(such as /tmp), or use 0 workers."
        )


def spawn_context() -> Any:
    """The spawn context for worker pools. A spawned child first sets the parent's default start method;
    inside a job of `hydra/launcher=joblib` that default is loky's, which a child cannot set, so every
    child would die before it started. Such a process gets spawn as its default first."""
    if mp.get_start_method(allow_none=True) not in (None, "fork", "spawn", "forkserver"):
        mp.set_start_method("spawn", force=True)
    return mp.get_context("spawn")


def _init_worker(q: Any) -> None:
    global _QUEUE
    _QUEUE = q


def _run_in_worker(job: Job, task: Any) -> int:
    n = 0

    def emit(v: VideoInfo) -> None:
        nonlocal n
        _QUEUE.put(v)
        n += 1

    job(task, emit)
    return n


def run_jobs(
    store: FrameStore | None,
    job: Job,
    tasks: Sequence[Any],
    *,
    total: int,
    workers: int = 1,
    desc: str = "videos",
    unit: str = "video",
    count: Callable[[Any], int] | None = None,
    commit_every_s: float = 2.0,
) -> None:
    """Run `job(task, emit)` for every task; each emitted video is added to `store` (see module doc;
    with `store=None` the emitted items are only counted).

    `total` sizes the progress bar, which advances by `count(video)` (default 1) per video.
    """
    count = count or (lambda v: 1)
    bar = tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True)
    last = time.monotonic()

    def receive(v: VideoInfo) -> None:
        nonlocal last
        bar.update(count(v))
        if store is None:
            return
        store.add(v, commit=False)
        if time.monotonic() - last > commit_every_s:
            store.commit()
            last = time.monotonic()

    try:
        if workers <= 1 or len(tasks) <= 1:
            for t in tasks:
                job(t, receive)
            return
        ctx = spawn_context()
        q = ctx.Queue()
        received = 0
        with ProcessPoolExecutor(
            min(workers, len(tasks)), mp_context=ctx, initializer=_init_worker, initargs=(q,)
        ) as pool:
            futures = [pool.submit(_run_in_worker, job, t) for t in tasks]
            while not all(f.done() for f in futures):
                try:
                    receive(q.get(timeout=0.2))
                    received += 1
                except queue_mod.Empty:
                    pass
            expected = sum(f.result() for f in futures)  # re-raises a worker's exception here
            while received < expected:  # what was still in the pipe when the last job finished
                receive(q.get(timeout=60))
                received += 1
    finally:
        if store is not None:
            store.commit()
        bar.close()


def load_houses(world_seed: int, split: str, n: int, n_rooms: tuple[int, int] = (5, 12),
                one_finish: float = 0.0, style: str = "v1") -> list[Any]:
    """The first `n` houses of `split` for `world_seed` (vlv.sim.splits; `n_rooms`, `one_finish` and
    `style` as in `vlv.sim.generate.generate_house`)."""
    if n <= 0:
        raise ValueError(f"number of houses must be positive, got {n} for split {split!r}")
    return list(make_split(world_seed, split, n, tuple(n_rooms), one_finish=one_finish, style=style))


def source_houses(source: str, houses: Any, world_seed: int, split: str, n: int,
                  n_rooms: tuple[int, int] = (5, 12), one_finish: float = 0.0,
                  style: str = "v1") -> list[Any]:
    """The first `n` houses a data source renders: of `houses` as given (tests pass their own), else of
    `load_houses`; fewer than `n` is an error that names the source."""
    houses = list(load_houses(world_seed, split, n, n_rooms, one_finish, style) if houses is None else houses)
    if len(houses) < n:
        raise ValueError(f"{source} needs {n} houses, got {len(houses)}")
    return houses[:n]


def house_params(n_rooms: tuple[int, int] = (5, 12), one_finish: float = 0.0,
                 style: str = "v1") -> dict[str, Any]:
    """The generator options that differ from the defaults, for a data set's recorded parameters
    (empty for the defaults, so that data sets made before these options keep their hashes)."""
    out: dict[str, Any] = {}
    if tuple(n_rooms) != (5, 12):
        out["n_rooms"] = list(n_rooms)
    if float(one_finish) != 0.0:
        out["one_finish"] = float(one_finish)
    if style != "v1":
        out["style"] = style
    return out
