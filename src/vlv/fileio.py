"""Content hashes and atomic file writes (temporary file beside the target, fsync, rename).

A leaf of the import layers (it imports nothing of vlv), so every package writes and hashes files the same
way: the simulator's texture cache, the frame stores, stage artifacts and run outputs.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np


def config_hash(obj: Any) -> str:
    """sha256 hex of a JSON-serialisable object in canonical form (sorted keys)."""
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str).encode()
    return hashlib.sha256(blob).hexdigest()


def file_sha256(path: str | bytes | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """sha256 hex of a file's bytes, read in chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def array_sha256(a: np.ndarray) -> str:
    """sha256 hex of an array's bytes (C order)."""
    return hashlib.sha256(np.ascontiguousarray(a).data).hexdigest()


def fsync_dir(path: Path) -> None:
    """fsync a directory so that renames in it are durable (best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back, under a lock)."""
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def atomic_write(path: Path, write) -> None:
    """Write via `write(fileobj)` to a temporary file beside `path`, fsync, then rename over `path`.

    The file gets the mode a plain `open` would give it (0666 less the umask), not mkstemp's 0600, so a
    results folder can be shared as the user's umask allows."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write `text` to a unique temporary file beside `path`, then rename it into place: a reader never
    sees a partial file, and parallel writers never share a temporary name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(text.encode()))
