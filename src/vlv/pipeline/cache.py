"""On-disk cache of stage artifacts, keyed by a hash of the config each stage depends on.

A stage's artifact lives in `<cache_dir>/<stage>/<key>/` and is complete exactly when the marker
`<key>/.complete.json` exists. It is built in `<stage>/<key>.partial/` (a stable name, so a rerun after a
crash resumes there: generators skip finished videos, learners resume from `last.ckpt`) and renamed
into place when the build returns. A file lock per key keeps parallel sweep jobs from building the same
artifact twice; the second waits and then reuses it.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from filelock import FileLock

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
    with FileLock(str(root / f"{key}.lock")):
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
        (partial / MARKER).write_text(json.dumps(info, indent=2, sort_keys=True, default=str))
        if final.exists():  # an incomplete leftover under the final name: never reuse it
            shutil.rmtree(final)
        os.replace(partial, final)
    return final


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
