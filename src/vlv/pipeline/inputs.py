"""What a stage key records about a user's input files: their content, not their path.

A user's weights file is named by its sha256, a user's video folder by its listing (relative path, size
and sha256 of every video). Content hashes rather than mtimes, so that a copied or re-downloaded folder
(new mtimes, same bytes) still hits the cache and a file rewritten in place with the same size and a
restored mtime still misses. Hashing is paid once per file version: each digest is remembered under
`<cache_dir>/.hashes/`, named by the file's (real path, size, mtime_ns, ctime_ns, inode), so a cache hit
costs one `stat` per file. A moved file is hashed again (cheap next to the build it saves) and gives the
same key.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vlv.fileio import file_sha256, write_atomic

HASH_DIR = ".hashes"
_MEMO: dict[tuple[str, int, int, int, int], str] = {}


def _stat_id(path: Path) -> tuple[str, int, int, int, int]:
    """What must match for a remembered digest to be reused. ctime is in it because no user call can
    set it: a rewrite whose size and mtime were put back (`os.utime`) still changes it."""
    st = path.stat()
    return (os.fsdecode(os.path.realpath(path)), st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino)


def sha256_file(path: str | os.PathLike[str]) -> str:
    """The sha256 of a file's bytes (hex)."""
    return file_sha256(path)


def cached_sha256(path: str | os.PathLike[str], cache_dir: str | os.PathLike[str] | None = None) -> str:
    """`sha256_file(path)`, remembered by the file's `_stat_id` in this process
    and, with `cache_dir`, on disk, so an unchanged file is read once."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"input file not found: {path}")
    sid = _stat_id(path)
    if sid in _MEMO:
        return _MEMO[sid]
    memo = None
    if cache_dir is not None:
        name = hashlib.sha256(repr(sid).encode("utf-8", "surrogateescape")).hexdigest()[:32]
        memo = Path(cache_dir) / HASH_DIR / name
        if memo.is_file():
            digest = memo.read_text().strip()
            if len(digest) == 64:
                _MEMO[sid] = digest
                return digest
    digest = sha256_file(path)
    if _stat_id(path) != sid:  # written while we read it: do not remember a digest of mixed bytes
        raise RuntimeError(f"{path} changed while it was being hashed; rerun once it is complete")
    _MEMO[sid] = digest
    if memo is not None:
        write_atomic(memo, digest)
    return digest


def weights_key(path: str | os.PathLike[str] | None, cache_dir: str | os.PathLike[str] | None) -> str | None:
    """What a stage key records for a user's weights file: `sha256:<hex>` (None stays None)."""
    if not path:
        return None
    return f"sha256:{cached_sha256(path, cache_dir)}"


WEIGHT_FIELDS = ("pretrained_path", "weights_path", "person_weights", "outdoor_weights")


def content_keyed(obj: Any, cache_dir: str | os.PathLike[str] | None) -> Any:
    """A copy of a config subtree in which every weights file (`pretrained_path`, `weights_path`, at
    any depth) is named by its content (`weights_key`) instead of its path. `_target_` is left out:
    the class or function a config builds follows from its `name`, so a module moved or renamed
    leaves the artifacts valid."""
    if isinstance(obj, dict):
        return {k: _weights_field(k, v, cache_dir) if k in WEIGHT_FIELDS and isinstance(v, (str, os.PathLike))
                else content_keyed(v, cache_dir) for k, v in obj.items() if k != "_target_"}
    if isinstance(obj, list):
        return [content_keyed(v, cache_dir) for v in obj]
    return obj


def _weights_field(name: str, path: str | os.PathLike[str], cache_dir: str | os.PathLike[str] | None) -> Any:
    if not path:
        return path  # "" means none, as null does; kept as written so such keys do not change
    if not Path(path).is_file():
        raise FileNotFoundError(f"{name}={path}: no such weights file")
    return weights_key(path, cache_dir)


def folder_listing(
    root: str | os.PathLike[str], extensions: Iterable[str], cache_dir: str | os.PathLike[str] | None
) -> list[list[Any]]:
    """[relative path, size, sha256] of every non-hidden file under `root` with one of `extensions`,
    sorted; symlinked folders are followed (once each), so the listing is what ingestion reads.

    Relative paths are kept as text with undecodable bytes escaped (`surrogateescape`), so a name that
    is not UTF-8 still gives a stable entry."""
    root = Path(root)
    if not root.is_dir():
        raise NotADirectoryError(f"dataset.video_dir {root} is not a folder")
    exts = {e.lower() if e.startswith(".") else "." + e.lower() for e in extensions}
    seen: set[str] = set()
    out: list[list[Any]] = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=True):
        real = os.path.realpath(dirpath)
        if real in seen:  # a symlink loop or a folder linked twice
            dirnames.clear()
            continue
        seen.add(real)
        dirnames.sort()
        for f in sorted(filenames):
            p = Path(dirpath) / f
            if f.startswith(".") or p.suffix.lower() not in exts or not p.is_file():
                continue
            rel = p.relative_to(root).as_posix()
            rel = rel.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
            out.append([rel, p.stat().st_size, cached_sha256(p, cache_dir)])
    return sorted(out)


def _resolved_accelerator(value: Any) -> str:
    if str(value) != "auto":
        return str(value)
    import torch

    if torch.cuda.is_available():
        return "gpu"
    if getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available():
        return "mps"
    return "cpu"


def _resolved_precision(value: Any) -> str:
    """Lightning's aliases named as one setting (32 and "32" are "32-true", 16 is "16-mixed")."""
    v = str(value)
    return {"32": "32-true", "16": "16-mixed", "bf16": "bf16-mixed", "64": "64-true"}.get(v, v)


def trainer_key(trainer: dict[str, Any]) -> dict[str, Any]:
    """The trainer settings that change a trained artifact (accelerator, devices, strategy, precision),
    with `auto` resolved for this machine (conf/trainer/default.yaml gives every one)."""
    t = dict(trainer)
    acc = _resolved_accelerator(t["accelerator"])
    devices = t["devices"]
    if acc == "cpu" and str(devices) in ("auto", "1", "-1"):
        devices = 1  # one CPU process whichever way it is asked for
    elif str(devices) in ("auto", "-1"):
        import torch

        devices = torch.cuda.device_count() if acc == "gpu" else 1
    elif isinstance(devices, str) and devices.isdigit():
        devices = int(devices)
    return {"accelerator": acc, "devices": devices if isinstance(devices, (int, list)) else str(devices),
            "strategy": str(t["strategy"]), "precision": _resolved_precision(t["precision"])}
