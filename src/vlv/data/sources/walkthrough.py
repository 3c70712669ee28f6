"""Walkthrough videos: the YouTube stand-in, E_video houses filmed like a person with a phone.

`generate_walkthrough(out_dir, world_seed, n_houses, n_videos, seconds)` writes `<name>.mp4`
(OpenCV `mp4v`, `fps` = 30, `width` x `height`) per video; video k films house k mod n_houses.
The videographer walks continuously at 0.5-1.2 m/s along geodesic paths, turning smoothly
(any angle), visits rooms in showing order (depth-first over the door graph from the entrance,
public rooms before private ones), and in each room pauses and pans slowly to show it. The
camera is held at 1.4-1.7 m with a slight downward pitch, pitch/roll jitter and walking bob, and
a horizontal FOV of 70-100 degrees (drawn per video; the robot has 90). A new image is rendered
every `render_every` frames and repeated in between. Rendering is the cost, and ingestion reads one
frame every 1.5 s (45 frames at 30 fps), so the default renders exactly those: 45 frames apart, every
sampled frame is a fresh render and nothing is rendered that the pipeline never reads (the sampled
frames decode as close to their renders as with a render every 9 frames, 35.3 dB PSNR both; the yt
stage refuses a sampling interval that is not a multiple of it, `build.check_fresh_samples`). Lower
it for videos to watch (scale=paper renders every 3 frames).

The true camera trajectory goes to a sidecar `<name>.traj.json` (per-frame x, y, yaw, height,
pitch, roll; the image of frame i is rendered at frame i - i % render_every) for analysis only:
nothing in the yt path reads it. The sidecar is written after the video and holds the config hash
and the mp4's sha256, so resuming skips a video only when both still match.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vlv.data.parallel import house_params, run_jobs, source_houses
from vlv.data.sources.videofile import Mp4Writer
from vlv.data.sources.videographer import Videographer, camera_track
from vlv.fileio import atomic_write, config_hash, file_sha256
from vlv.sim.agent import Pose
from vlv.sim.house import House
from vlv.sim.world import World

# What the videos look like; part of the walkthrough stage key, so a change in rendering rebuilds the corpus.
VERSION = 2
RENDER_EVERY = 45   # frames between renders: the 1.5 s at 30 fps between the frames ingestion samples


@dataclass(frozen=True)
class _Task:
    out_dir: str
    house: House
    videos: tuple[tuple[int, str], ...]  # (video index, config hash)
    seconds: float
    fps: float
    render_every: int
    width: int
    height: int
    seed: int
    world_seed: int
    renderer: str
    grid_resolution: float
    videographer: Videographer


def video_name(k: int, house_seed: int) -> str:
    return f"wt{k:04d}_h{house_seed}"


def _job(task: _Task, emit) -> None:
    w, h = task.width, task.height
    every = task.render_every
    with World(task.house, w, task.renderer, task.grid_resolution) as world:
        for k, chash in task.videos:
            rng = np.random.default_rng([task.seed, task.house.seed, k, 3])
            track, hfov = camera_track(world.grid, task.house, task.seconds, task.fps, rng, task.videographer)
            name = video_name(k, task.house.seed)
            path = Path(task.out_dir) / f"{name}.mp4"
            with Mp4Writer(path, task.fps, (w, h)) as vw:
                img = None
                for i, (x, y, yaw, ch, pitch, roll) in enumerate(track):
                    if i % every == 0 or img is None:
                        # the middle h rows of the square w x w view, rendered alone: rendering is the
                        # cost, and a 4:3 frame skips a quarter of it (pixels as the crop's but a rare few)
                        f = world.observe(Pose(x, y, yaw), height=ch, pitch=pitch, roll=roll, hfov=hfov,
                                          rows=h)
                        img = f.rgb
                    vw.write(img)
            side = {
                "version": VERSION,
                "config_hash": chash,
                "mp4_sha256": file_sha256(path),
                "house": task.house.seed,
                "world_seed": task.world_seed,
                "video": k,
                "fps": task.fps,
                "render_every": every,
                "width": w,
                "height": h,
                "hfov_deg": hfov,
                "columns": ["x", "y", "yaw", "height", "pitch", "roll"],
                "frames": np.round(track, 4).tolist(),
            }
            atomic_write(
                Path(task.out_dir) / f"{name}.traj.json", lambda f, s=side: f.write(json.dumps(s).encode())
            )
            emit({"name": name, "frames": len(track)})


def is_finished(out_dir: str | os.PathLike[str], name: str, chash: str) -> bool:
    """Whether `<name>.mp4` exists and its sidecar records `chash` and the mp4's current sha256."""
    out = Path(out_dir)
    mp4, side = out / f"{name}.mp4", out / f"{name}.traj.json"
    if not (mp4.is_file() and side.is_file()):
        return False
    try:
        meta = json.loads(side.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, OSError):
        return False
    return meta.get("config_hash") == chash and meta.get("mp4_sha256") == file_sha256(mp4)


def generate_walkthrough(
    out_dir: str | os.PathLike[str],
    world_seed: int,
    n_houses: int,
    n_videos: int,
    seconds: float,
    seed: int = 0,
    *,
    fps: float = 30.0,
    render_every: int = RENDER_EVERY,
    width: int = 160,
    height: int = 120,
    workers: int = 2,
    renderer: str = "tiny",
    grid_resolution: float = 0.05,
    split: str = "video",
    videographer: Videographer | None = None,
    houses: Sequence[House] | None = None,
    n_rooms: tuple[int, int] = (5, 12),
    one_finish: float = 0.0,
    style: str = "v1",
) -> Path:
    """Write the walkthrough corpus (see module doc) to `out_dir`; returns `out_dir`."""
    if n_videos < 1 or seconds <= 0:
        raise ValueError(f"need n_videos >= 1 and seconds > 0, got {n_videos}, {seconds}")
    if render_every < 1:
        raise ValueError(f"render_every must be a positive number of frames, got {render_every}")
    if height > width or height <= 0:
        raise ValueError(f"need 0 < height <= width, got {width}x{height}")
    vg = videographer or Videographer()
    houses = source_houses("walkthrough", houses, world_seed, split, n_houses, n_rooms, one_finish, style)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params: dict[str, Any] = {
        "version": VERSION,
        "world_seed": world_seed,
        "seed": seed,
        "seconds": seconds,
        "fps": fps,
        "render_every": render_every,
        "width": width,
        "height": height,
        "renderer": renderer,
        "grid_resolution": grid_resolution,
        "split": split,
        "videographer": asdict(vg),
    }
    params.update(house_params(n_rooms, one_finish, style))   # only options that differ from the defaults
    per_house: dict[int, list[tuple[int, str]]] = {}
    for k in range(n_videos):
        house = houses[k % len(houses)]
        chash = config_hash({**params, "house": house.seed, "video": k})
        if not is_finished(out, video_name(k, house.seed), chash):
            per_house.setdefault(k % len(houses), []).append((k, chash))
    tasks = [
        _Task(
            str(out),
            houses[i],
            tuple(v),
            seconds,
            fps,
            render_every,
            width,
            height,
            seed,
            world_seed,
            renderer,
            grid_resolution,
            vg,
        )
        for i, v in sorted(per_house.items())
    ]
    run_jobs(
        None,
        _job,
        tasks,
        total=sum(len(t.videos) for t in tasks),
        workers=workers,
        desc="walkthrough videos",
        unit="video",
    )
    corpus = {
        "params": params,
        "videos": [video_name(k, houses[k % len(houses)].seed) + ".mp4" for k in range(n_videos)],
    }
    atomic_write(out / "corpus.json", lambda f: f.write(json.dumps(corpus, indent=1).encode()))
    return out
