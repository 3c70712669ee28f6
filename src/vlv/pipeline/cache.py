"""On-disk cache of stage artifacts, keyed by a hash of the config each stage depends on.

A stage's artifact lives in `<cache_dir>/<stage>/<key>/` and is complete exactly when the marker
`<key>/.complete.json` exists. It is built in `<stage>/<key>.partial/` (a stable name, so a rerun after a
crash resumes there: generators skip finished videos, learners resume from `last.ckpt`) and renamed
into place when the build returns. A build that raises before writing anything leaves no `.partial`
folder; one that wrote something leaves it, to resume from. A file lock per key keeps parallel sweep
jobs from building the same artifact twice; the second waits and then reuses it.

Verified artifacts. The marker records, when the build completes, the size and sha256 of every file in
the artifact (recursively; not the marker, nor the memo below) under `files`, and `provenance()` (CPU
model, cores, library versions, thread settings, git commit). Each reuse checks every recorded file
against that record: a missing file, another size or another sha256 is damage. A file is hashed only
when its (size, mtime_ns, ctime_ns, inode) differs from the last time it was found intact, which the
artifact remembers in `<key>/.verified.json`, so an unchanged artifact costs one `stat` per file. Files
that are not in the record (a user's notes) are ignored. A damaged artifact is never deleted: it is
QUARANTINED, moved to `<stage>/<key>.quarantine-<time>/`, with one log line naming the stage, the key, the
first bad file and that folder, and the stage is built again. An artifact completed before verification
existed (its marker has no `files`) is reused as it is, and its files are hashed into its marker at that
first reuse, so later reuses verify it.

Rebuilding on request. `rebuild_before=T` (vlv.train's `rebuild=[stage, ...]`) quarantines a complete
artifact whose marker is older than T and builds it afresh; one completed at or after T (by this run, or
its prefetch process) is reused.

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
import socket
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

from filelock import FileLock
from filelock import Timeout as FileLockTimeout

from vlv.fileio import file_sha256, write_atomic
from vlv.provenance import provenance

MARKER = ".complete.json"


def stage_key(deps: Mapping[str, Any]) -> str:
    """A short, stable hash of a stage's dependencies (resolved config values and upstream keys)."""
    blob = json.dumps(deps, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def partial_dir(path: Path) -> Path:
    """Where the artifact at `path` is built, and where a stopped build waits to be resumed."""
    return path.with_name(path.name + ".partial")


def is_complete(path: Path) -> bool:
    return (path / MARKER).is_file()


def cached_stage(
    cache_dir: str | Path,
    stage: str,
    deps: Mapping[str, Any],
    build: Callable[[Path], None],
    log: Callable[[str], None] = print,
    rebuild_before: float | None = None,
    warn: Callable[[str], None] | None = None,
) -> Path:
    """Return the artifact directory of `stage` for `deps`, building it with `build(partial_dir)` if needed.

    `build` writes into the directory it is given; it may be called again on the same directory after a
    crash, so it must resume (or overwrite) rather than assume an empty directory. A complete artifact is
    verified before it is reused and quarantined when damaged; with `rebuild_before` one completed before
    that time (epoch seconds) is quarantined and built afresh (module doc). `warn` (default `log`) gets
    the line that reports a damaged artifact.
    """
    key = stage_key(deps)
    root = Path(cache_dir) / stage
    final = root / key
    if _reusable(final, rebuild_before):
        log(f"[cache] {stage}: reusing {final}")
        return final
    root.mkdir(parents=True, exist_ok=True)
    with stage_lock(root / f"{key}.lock", f"{stage}/{key}"):
        if is_complete(final):  # built (or quarantined and rebuilt) by another job while we waited?
            if _older(final, rebuild_before):
                moved = quarantine(final)
                log(f"[cache] {stage}/{key}: rebuilding it as `rebuild` asks; the old artifact is kept "
                    f"in {moved}")
            elif (bad := verify_artifact(final)) is not None:
                moved = quarantine(final)
                (warn or log)(f"[cache] {stage}/{key}: DAMAGED ({bad}); quarantined it in {moved} and "
                              "rebuilding")
            else:
                log(f"[cache] {stage}: reusing {final} (built by another job)")
                return final
        partial = partial_dir(root / key)
        fresh = not partial.exists()
        partial.mkdir(parents=True, exist_ok=True)
        log(f"[cache] {stage}: building {final}")
        t0 = time.time()
        seed_build(key)
        try:
            build(partial)
        except BaseException:
            if fresh and partial.is_dir() and not any(partial.iterdir()):
                partial.rmdir()  # nothing to resume from: leave no empty folder behind
            raise
        files = _record_files(partial)
        info = {"stage": stage, "key": key, "deps": deps, "seconds": round(time.time() - t0, 2),
                "completed": time.time(),
                "files": {rel: {"size": size, "sha256": sha} for rel, (size, sha) in files.items()},
                "provenance": provenance()}
        write_atomic(partial / MARKER, json.dumps(info, indent=2, sort_keys=True, default=str))
        _write_memo(partial, {rel: [*_stat_id(partial / rel), sha] for rel, (_, sha) in files.items()})
        if final.exists():  # an incomplete leftover under the final name: never reuse it, never delete it
            log(f"[cache] {stage}/{key}: an incomplete folder had the artifact's name; moved it to "
                f"{quarantine(final)}")
        os.replace(partial, final)
    return final


MEMO = ".verified.json"
_NOT_RECORDED = (MARKER, MEMO)  # at the artifact's top level: what the record of its files leaves out


def _completed(path: Path) -> float:
    """When the artifact at `path` was completed: its marker's `completed`, else the marker's mtime."""
    return float(stage_info(path).get("completed") or (path / MARKER).stat().st_mtime)


def _older(path: Path, before: float | None) -> bool:
    """Whether the artifact at `path` was completed before `before` (epoch seconds; None: never)."""
    return before is not None and _completed(path) < before


def _reusable(path: Path, rebuild_before: float | None) -> bool:
    """The check before the lock: complete, not to be rebuilt, intact (or a legacy artifact, which gets
    the record of its files). False sends the caller to the lock, where it is checked again."""
    try:
        return is_complete(path) and not _older(path, rebuild_before) and _verified(path)
    except FileNotFoundError:  # moved away (quarantined by another job) while we looked
        return False


def _files(path: Path) -> list[str]:
    """The relative (posix) paths of the files the record of the artifact at `path` covers, sorted."""
    return sorted(p.relative_to(path).as_posix() for p in path.rglob("*")
                  if p.is_file() and p.relative_to(path).as_posix() not in _NOT_RECORDED)


def _record_files(path: Path) -> dict[str, tuple[int, str]]:
    """{relative path: (size, sha256)} of every recorded file of the artifact at `path`."""
    return {rel: ((path / rel).stat().st_size, file_sha256(path / rel)) for rel in _files(path)}


def _stat_id(path: Path) -> list[int]:
    """What must be unchanged for a file's earlier verification to stand: size, mtime, ctime, inode
    (ctime because no user call can set it: a rewrite whose mtime was put back still changes it)."""
    st = path.stat()
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]


def _read_memo(path: Path) -> dict[str, list[Any]]:
    try:
        memo = json.loads((path / MEMO).read_text())
    except (OSError, ValueError):
        return {}
    return memo if isinstance(memo, dict) else {}


def _write_memo(path: Path, memo: Mapping[str, list[Any]]) -> None:
    """Remember the files found intact (best effort: a read-only cache is verified by hashing each time)."""
    with suppress(OSError):
        write_atomic(path / MEMO, json.dumps(memo, sort_keys=True))


def verify_artifact(path: str | Path) -> str | None:
    """Check the files of the complete artifact at `path` against the record in its marker; return what
    is wrong with the first bad file (missing, another size, another sha256), or None when every
    recorded file is intact or the marker records none (a legacy artifact). Files whose stat matches
    the memo of their last good check are not hashed again."""
    path = Path(path)
    recorded = stage_info(path).get("files")
    if recorded is None:
        return None
    memo = _read_memo(path)
    changed = False
    for rel, want in sorted(recorded.items()):
        f = path / rel
        try:
            sid = _stat_id(f)
        except FileNotFoundError:
            return f"{rel} is missing"
        if sid[0] != want["size"]:
            return f"{rel} has {sid[0]} bytes, {want['size']} were recorded"
        if memo.get(rel) == [*sid, want["sha256"]]:
            continue
        if file_sha256(f) != want["sha256"]:
            return f"{rel} differs from the sha256 recorded when it was built"
        memo[rel] = [*sid, want["sha256"]]
        changed = True
    if changed:
        _write_memo(path, {rel: memo[rel] for rel in recorded if rel in memo})
    return None


def _verified(path: Path) -> bool:
    """Whether the complete artifact at `path` may be reused as it is (a damaged one is quarantined
    under the build lock); a legacy marker gets the record of its files."""
    info = stage_info(path)
    if "files" not in info:
        _record_legacy(path, info)
        return True
    return verify_artifact(path) is None


def _record_legacy(path: Path, info: dict[str, Any]) -> None:
    """Add the record of its files to the marker of an artifact completed before markers held one."""
    try:
        files = _record_files(path)
        info = {**info, "completed": _completed(path), "files_recorded_at_reuse": time.time(),
                "files": {rel: {"size": size, "sha256": sha} for rel, (size, sha) in files.items()}}
        write_atomic(path / MARKER, json.dumps(info, indent=2, sort_keys=True, default=str))
        _write_memo(path, {rel: [*_stat_id(path / rel), sha] for rel, (_, sha) in files.items()})
    except OSError:  # a read-only cache: reused unverified, as before
        pass


def quarantine(path: Path) -> Path:
    """Move the artifact folder `path` aside to `<path>.quarantine-<time>` (never deleted) and return
    where it went."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    target = path.with_name(f"{path.name}.quarantine-{stamp}")
    n = 1
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.quarantine-{stamp}-{n}")
    os.replace(path, target)
    return target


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
