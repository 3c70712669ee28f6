"""vlv.data: every video source of the paper as frames on disk, and torch Datasets over them.

- `store`: the frame store format (`FrameStore`, `VideoInfo`), shared by all sources; raw or
  `codec="jpeg"` (`store.jpegshard`: one WebDataset-layout tar of JPEGs per video, random access);
  `store.layout` its file names, `store.writer` the writers.
- `sources`: the simulated sources and the download of real ones:
  `sources.interaction`: random-action data in E_train (`generate_interaction`);
  `sources.tours`: V_syn shortest-path tours with 20% random actions, 4 views (`generate_syn`);
  `sources.walkthrough`: .mp4 house tours filmed like a person, the YouTube stand-in (`generate_walkthrough`);
  `sources.fetch`: video links -> files with yt-dlp, then ingestion (`python -m vlv.data.sources.fetch`).
- `ingest`: any folder of videos -> frame store, sampled every 1.5 s, filtered (`filters`) and stored as
  contiguous segments, so no transition spans a dropped frame (`ingest_videos`; `python -m vlv.data.ingest`);
  `ingest.jobs`: the same as a sweep of submitit jobs.
- `filters`: ingestion's frame filters (`FilterConfig`); people with the COCO Mask R-CNN
  (`filters.maskrcnn`) and outdoor scenes with a Places365 classifier (`filters.places365`), local weights.
- `datasets`: `PairDataset`, `TrajectoryDataset`, `QuadrupleDataset`; `parallel`: the worker processes
  of the sources and the data loaders; `tensors`: uint8 frames as the torch batches networks take.
- `build`: `build_dataset(cfg_dataset, cfg_scale, cfg_sim, out_dir)`, what the pipeline calls.
- `pair_sheet`: a contact sheet of a store's consecutive pairs (`python -m vlv.data.pair_sheet`).

Names are imported lazily so that worker processes do not pay for torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "FrameStore": "vlv.data.store",
    "VideoInfo": "vlv.data.store",
    "config_hash": "vlv.data.store",
    "generate_interaction": "vlv.data.sources.interaction",
    "generate_syn": "vlv.data.sources.tours",
    "generate_walkthrough": "vlv.data.sources.walkthrough",
    "ingest_videos": "vlv.data.ingest",
    "PairDataset": "vlv.data.datasets",
    "TrajectoryDataset": "vlv.data.datasets",
    "QuadrupleDataset": "vlv.data.datasets",
    "build_dataset": "vlv.data.build",
    "FilterConfig": "vlv.data.filters",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'vlv.data' has no attribute {name!r}")
