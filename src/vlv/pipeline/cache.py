"""On-disk cache of stage artifacts, keyed by a hash of the config each stage depends on.

A stage's artifact lives in `<cache_dir>/<stage>/<key>/` and is complete exactly when the marker
`<key>/.complete.json` exists. It is built in `<stage>/<key>.partial/` (a stable name, so a rerun after a
crash resumes there: generators skip finished videos, learners resume from `last.ckpt`) and renamed
into place when the build returns. A file lock per key keeps parallel sweep jobs from building the same
artifact twice; the second waits and then reuses it.

The lock holder writes its pid, host and start time beside the lock (`<key>.lock.holder.json`). A waiter
gives up after `lock_timeout_s` (default `$VLV_LOCK_TIMEOUT_S`, else 12 h: paper-scale learners build for
hours) with an error naming the holder. The OS frees a flock when its process dies, so a lock that is
still held while its recorded holder is a dead process on this host is held by a leftover child of it
(an inherited descriptor): that lock is stale and is broken (the lock file is replaced).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from filelock import FileLock
from filelock import Timeout as FileLockTimeout

from vlv.fileio import write_atomic

MARKER = ".complete.json"


def stage_key(deps: Mapping[str, Any]) -> str:
    """A short, stable hash of a stage's dependencies (resolved config values and upstream keys)."""
    blob = json.dumps(deps, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def is_complete(path: Path) -> bool:
    return (path / MARKER).is_file()


def cached_stage(
    cache_dir: str | Path,
    stage: str,
    deps: Mapping[str, Any],
    build: Callable[[Path], None],
    log: Callable[[str], None] = print,
) -> Path:
    """Return the artifact directory of `stage` for `deps`, building it with `build(partial_dir)` if needed.

    `build` writes into the directory it is given; it may be called again on the same directory after a
    crash, so it must resume (or overwrite) rather than assume an empty directory.
    """
    key = stage_key(deps)
    root = Path(cache_dir) / stage
    final = root / key
    if is_complete(final):
        log(f"[cache] {stage}: reusing {final}")
        return final
    root.mkdir(parents=True, exist_ok=True)
    with stage_lock(root / f"{key}.lock", f"{stage}/{key}"):
        if is_complete(final):  # built by another job while we waited
            log(f"[cache] {stage}: reusing {final} (built by another job)")
            return final
        partial = root / f"{key}.partial"
        partial.mkdir(parents=True, exist_ok=True)
        log(f"[cache] {stage}: building {final}")
        t0 = time.time()
        seed_build(key)
        build(partial)
        info = {"stage": stage, "key": key, "deps": deps, "seconds": round(time.time() - t0, 2)}
        write_atomic(partial / MARKER, json.dumps(info, indent=2, sort_keys=True, default=str))
        if final.exists():  # an incomplete leftover under the final name: never reuse it
            shutil.rmtree(final)
        os.replace(partial, final)
    return final


DEFAULT_LOCK_TIMEOUT_S = 12 * 3600.0
_POLL_S = 1.0


class CacheLockTimeout(TimeoutError):
    """Waited longer than the lock timeout for another job to finish building an artifact."""


def lock_timeout_s() -> float:
    return float(os.environ.get("VLV_LOCK_TIMEOUT_S", DEFAULT_LOCK_TIMEOUT_S))


def _holder_file(lock: Path) -> Path:
    return lock.with_name(lock.name + ".holder.json")


def read_holder(lock: Path) -> dict[str, Any] | None:
    """The holder record of `lock` ({pid, host, since, what}), None if there is none or it is unreadable
    (a holder that died while writing it)."""
    try:
        return json.loads(_holder_file(lock).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _dead_here(holder: dict[str, Any] | None) -> bool:
    """Whether `holder` is a process of this host that no longer exists."""
    if not holder or holder.get("host") != socket.gethostname():
        return False
    try:
        os.kill(int(holder["pid"]), 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return False


def _describe(holder: dict[str, Any] | None) -> str:
    if not holder:
        return "a holder that recorded nothing"
    since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(float(holder.get("since", 0))))
    return (f"pid {holder.get('pid')} on host {holder.get('host')} "
            f"(building {holder.get('what')} since {since})")


@contextmanager
def stage_lock(lock: Path, what: str, timeout_s: float | None = None) -> Iterator[None]:
    """Hold the build lock `lock` (see module doc: holder record, timeout naming it, stale rule)."""
    timeout_s = lock_timeout_s() if timeout_s is None else float(timeout_s)
    deadline = time.monotonic() + timeout_s
    suspect: dict[str, Any] | None = None
    while True:
        flock = FileLock(str(lock))
        try:
            flock.acquire(timeout=min(_POLL_S, max(deadline - time.monotonic(), 0.0)))
            break
        except FileLockTimeout:
            holder = read_holder(lock)
            # A dead holder's record seen on two polls in a row: no live job has taken the lock since
            # (one that had would have replaced the record at once), so its descriptor lives on in a
            # leftover child and the lock is stale.
            if _dead_here(holder) and holder == suspect:
                _break_stale(lock, holder)
                suspect = None
                continue
            suspect = holder if _dead_here(holder) else None
            if time.monotonic() >= deadline:
                raise CacheLockTimeout(
                    f"waited {timeout_s:.0f} s for the cache lock {lock}, held by {_describe(holder)}; "
                    "if that job is hung, stop it (or delete the lock file once it is gone); "
                    "VLV_LOCK_TIMEOUT_S sets the wait") from None
    try:
        _write_holder(lock, what)
        yield
    finally:
        _holder_file(lock).unlink(missing_ok=True)
        flock.release()


def _write_holder(lock: Path, what: str) -> None:
    record = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time(), "what": what}
    write_atomic(_holder_file(lock), json.dumps(record))


def _break_stale(lock: Path, holder: dict[str, Any] | None) -> None:
    """Replace a stale lock file: new lockers lock the new file, the leftover keeps the old inode.
    Done only while the holder record is still the dead one, so a live job's fresh lock is kept."""
    if read_holder(lock) != holder:
        return
    _holder_file(lock).unlink(missing_ok=True)
    lock.unlink(missing_ok=True)


def seed_build(key: str) -> int:
    """Seed python, numpy and torch from a stage's key before its build, and return the seed.

    Without it a build would start from whatever state the process's generators were left in by the
    stages built before it in the same run, so a learner's initial weights would depend on which of its
    upstream stages happened to be cached. Seeded from its key, an artifact depends only on what its key
    says, whatever was built before it."""
    from lightning.fabric.utilities.seed import seed_everything

    seed = int(key[:8], 16) % 2**31
    seed_everything(seed, workers=True, verbose=False)
    return seed


def stage_info(path: Path) -> dict[str, Any]:
    """The marker of a completed artifact (its stage, key, dependencies and build time)."""
    return json.loads((Path(path) / MARKER).read_text())


def without_defaults(cfg: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """`cfg` as a cache key sees it: the options listed in `defaults` are left out while they hold the
    value that behaves as before they existed, so the keys of earlier caches stay valid."""
    return {k: v for k, v in cfg.items() if not (k in defaults and v == defaults[k])}


# learner options whose default is the behaviour from before they existed
LEARNER_OPTION_DEFAULTS = {"snapshots": [], "return_bound": False, "n_step": 1, "fusion": "early",
                           "compile": False, "trunk": "finetune"}


def learner_key_model(model: dict[str, Any]) -> dict[str, Any]:
    """The model config as the learner's cache key sees it (`without_defaults`)."""
    return without_defaults(model, LEARNER_OPTION_DEFAULTS)
