"""Ingestion as a sweep: the folder's sorted file list split into `parts` jobs, submitted with
submitit (SLURM, or local processes), each running `ingest_videos(..., part=i, parts=n)` into the
same store. A part enters its videos under the store's index lock and writes its manifest part
(`OUT_DIR/manifests/part-*-of-*.json`); the last part merges them into `manifest.json`. A job that
dies is resubmitted as it was: resume skips what any part already stored.

From the CLI: `python -m vlv.data.ingest VIDEO_DIR OUT_DIR parts=64 launcher=slurm
slurm.slurm_partition=cpu slurm.timeout_min=240 slurm.cpus_per_task=4 workers=4`
(`launcher=local` runs the parts as local processes, for a test or a workstation).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from vlv.data.ingest import check_out_dir, ingest_videos


def run_part(video_dir: str, out_dir: str, part: int, parts: int, kwargs: dict[str, Any]) -> dict[str, Any]:
    """One job: ingest part `part` of `parts`; returns this part's counts."""
    try:
        ingest_videos(video_dir, out_dir, part=part, parts=parts, progress=False, **kwargs)
    except ValueError as e:  # "no frames kept" so far is not a failure of this part
        if "no frames kept" not in str(e):
            raise
    m = json.loads((Path(out_dir) / "manifests" / f"part-{part:05d}-of-{parts:05d}.json").read_text())
    return m["counts"]


def submit_ingest(video_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], parts: int, *,
                  cluster: str = "slurm", executor_params: dict[str, Any] | None = None,
                  **ingest_kwargs: Any) -> dict[str, Any]:
    """Submit `parts` ingestion jobs, wait for them, and return the merged manifest (`out_dir` is
    checked first, as `ingest_videos` checks it)."""
    import submitit

    if parts < 1:
        raise ValueError(f"parts must be at least 1, got {parts}")
    out = Path(out_dir)
    check_out_dir(out, image_size=int(ingest_kwargs["image_size"]),
                  codec=str(ingest_kwargs.get("codec", "npy")))
    out.mkdir(parents=True, exist_ok=True)
    ex = submitit.AutoExecutor(folder=out / ".submitit" / "%j", cluster=cluster)
    ex.update_parameters(**{"timeout_min": 240, "name": "vlv-ingest", **(executor_params or {})})
    n = list(range(parts))
    jobs = ex.map_array(run_part, [os.fspath(video_dir)] * parts, [os.fspath(out)] * parts, n,
                        [parts] * parts, [ingest_kwargs] * parts)
    for j in jobs:
        j.result()  # raises with the job's own traceback if a part failed
    return json.loads((out / "manifest.json").read_text())
