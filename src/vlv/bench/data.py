"""`python -m vlv.bench data`: data-generation and loading throughput, and a scale=small projection.

- V_syn: tour frames (4 views per step) rendered per second at 64 px, with 1 and 2 worker processes
  (whole `generate_syn` calls on generated E_video houses, process start-up included).
- Ingestion: sampled frames per second (one every 1.5 s, sequential grab/retrieve) and decoded
  frames per second on a 10-minute 854x480 30 fps mp4 of a panning texture, written once and
  cached under `--cache` (the write time is reported when it is written).
- Loader: PairDataset samples per second through DataLoader(batch 32, 2 workers) over a frame store
  on disk, against the same dataset held in memory with no workers (`loader_over_memory`).
- Projection: seconds to generate every source at scale=small (interaction, V_syn, walkthrough,
  yt ingestion) from the rates measured here, with 2 workers.
- Compressed store at 224 px (`--parts store`): JPEG bytes per frame of V_syn tours rendered at
  224 px and of frames ingested from a textured 854x480 video (`store_bytes_per_frame_224` is the
  larger), and `loader_samples_s_224`: QuadrupleDataset (front view) samples per second through
  DataLoader(batch 32, 2 workers, shuffled) from the jpeg store, beside the raw store's rate and
  the jpeg rate in one process with no workers (what each loader core adds).
- Parallel ingestion (`--parts ingest_workers`): video-seconds ingested per second with 1 and 2
  worker processes over a folder of 4 one-minute 320x240 videos; and the projected size of the
  paper-scale stores (V_syn 85 x 300 tours x ~40 steps x 4 views; 550K V_yt frames) raw and jpeg.
`--parts` picks which (comma-separated; default all). `--quick` runs every part at its smallest sizes
(1 house, 1 tour, a 3-second video, a few batches, fractions of a second of loading): a check that it
runs, whose figures mean little. The last printed line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from torch.utils.data import DataLoader

from vlv.data.datasets import PairDataset, QuadrupleDataset
from vlv.data.filters import FrameFilter
from vlv.data.ingest import ingest_videos, sample_video
from vlv.data.parallel import loader_context
from vlv.data.sources.interaction import generate_interaction
from vlv.data.sources.tours import generate_syn
from vlv.data.sources.videofile import write_pattern_video
from vlv.data.sources.walkthrough import RENDER_EVERY, generate_walkthrough
from vlv.data.store import FrameStore
from vlv.sim.splits import make_split

SMALL = {
    "image_size": 64,
    "train": 15,
    "video": 85,
    "interaction_frames": 6000,
    "tours": 12,
    "wt_videos": 85,
    "wt_seconds": 60,
    "render_every": RENDER_EVERY,
    "wt_width": 160,
    "wt_height": 120,
    "fps": 30,
}


def bench_syn(houses: list[Any], tours: int, workers: int) -> tuple[float, float]:
    """(frames rendered per second, mean steps per tour) of one generate_syn call."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        st = generate_syn(
            d, 0, len(houses), tours, SMALL["image_size"], seed=7, workers=workers, houses=houses
        )
        dt = time.perf_counter() - t0
        frames = st.total_frames * 4
        steps = float(np.mean([v.length - 1 for v in st.videos]))
    return frames / dt, steps


def bench_interaction(houses: list[Any], frames: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        generate_interaction(d, 0, len(houses), frames, SMALL["image_size"], seed=7, workers=1, houses=houses)
        return frames / (time.perf_counter() - t0)


def bench_walkthrough(house: Any, seconds: float) -> float:
    """Seconds of walkthrough video produced per wall second (one process)."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        generate_walkthrough(
            d,
            0,
            1,
            1,
            seconds,
            seed=7,
            fps=SMALL["fps"],
            render_every=SMALL["render_every"],
            width=SMALL["wt_width"],
            height=SMALL["wt_height"],
            workers=1,
            houses=[house],
        )
        return seconds / (time.perf_counter() - t0)


def bench_ingest(cache: Path, minutes: float) -> dict[str, float]:
    path = cache / f"pattern_v2_{minutes:g}min_854x480.mp4"
    out: dict[str, float] = {}
    if not path.is_file():
        t0 = time.perf_counter()
        write_pattern_video(path, minutes * 60, 30.0, (854, 480))
        out["ingest_video_write_s"] = round(time.perf_counter() - t0, 1)
    t0 = time.perf_counter()
    frames, _, _, stats = sample_video(path, SMALL["image_size"], 1.5, FrameFilter())
    dt = time.perf_counter() - t0
    out.update(
        {
            "ingest_sampled_fps": round(stats["sampled"] / dt, 1),
            "ingest_decoded_fps": round(stats["frames_decoded"] / dt, 1),
            "ingest_s_per_video_minute": round(dt / minutes, 2),
            "ingest_kept": len(frames),
        }
    )
    return out


LOADER_TIMEOUT_S = 120  # seconds a loader worker may take over one batch


def bench_loader(n_videos: int = 20, length: int = 100, batches: int = 60) -> dict[str, float]:
    s = SMALL["image_size"]
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as d:
        st = FrameStore.create(d, source="bench", image_size=s, views=1)
        for k in range(n_videos):
            f = rng.integers(0, 256, (length, 1, s, s, 3), dtype=np.uint8)
            st.write_video(
                f"v{k:03d}", f, {"action": rng.integers(0, 3, length - 1).astype(np.int8)}, commit=False
            )
        st.commit()

        def rate(ds: PairDataset, workers: int) -> float:
            dl = DataLoader(
                ds,
                batch_size=32,
                shuffle=True,
                num_workers=workers,
                persistent_workers=workers > 0,
                generator=__import__("torch").Generator().manual_seed(0),
                multiprocessing_context=loader_context(workers),
                timeout=LOADER_TIMEOUT_S if workers else 0,  # a stuck worker is an error, not a hang
            )
            it = iter(dl)
            next(it)  # start-up
            t0 = time.perf_counter()
            n = 0
            for _ in range(batches):
                try:
                    b = next(it)
                except StopIteration:
                    it = iter(dl)
                    b = next(it)
                n += len(b["action"])
            return n / (time.perf_counter() - t0)

        disk = rate(PairDataset(st), 2)
        mem = rate(PairDataset(st, in_memory=True), 0)
    return {
        "loader_disk_2w_samples_s": round(disk, 1),
        "loader_memory_samples_s": round(mem, 1),
        "loader_over_memory": round(disk / mem, 3),
    }


def _syn_frames_224(houses: list[Any], tours: int) -> tuple[np.ndarray, float]:
    """V_syn tour frames (N, 4, 224, 224, 3) rendered here, and their mean steps per tour."""
    with tempfile.TemporaryDirectory() as d:
        st = generate_syn(d, 0, len(houses), tours, 224, seed=7, workers=2, houses=houses)
        frames = np.concatenate([np.asarray(st.frames(v.name)) for v in st.videos])
        steps = float(np.mean([v.length - 1 for v in st.videos]))
    return frames, steps


def _store_bytes(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def _quadruple_rate(store: Path, labels: Path, seconds: float = 6.0, workers: int = 2) -> float:
    import torch

    ds = QuadrupleDataset(store, labels)
    sampler = torch.utils.data.RandomSampler(ds, replacement=True, num_samples=10**7,
                                             generator=torch.Generator().manual_seed(0))
    extra: dict[str, Any] = {"persistent_workers": True, "prefetch_factor": 4} if workers else {}
    dl = DataLoader(ds, batch_size=32, sampler=sampler, num_workers=workers,
                    multiprocessing_context=loader_context(workers), **extra)
    threads = torch.get_num_threads()
    if workers == 0:  # collate in this process with one thread, as a loader worker does
        torch.set_num_threads(1)
    try:
        it = iter(dl)
        for _ in range(4):  # start-up
            next(it)
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            n += len(next(it)["action"])
        rate = n / (time.perf_counter() - t0)
    finally:
        torch.set_num_threads(threads)
    del it, dl
    return rate


def bench_store(houses: list[Any], cache: Path, tours: int = 2, n_videos: int = 24, length: int = 64,
                seconds: float = 6.0, video_s: float = 60.0) -> dict[str, Any]:
    """Bytes per 224-px frame in the jpeg store, and quadruples/s through a 2-worker DataLoader (timed for
    `seconds`; `n_videos` of `length` steps drawn from the rendered tours; a `video_s`-second video)."""
    out: dict[str, Any] = {}
    frames, steps = _syn_frames_224(houses, tours)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        rates = {}
        for codec in ("jpeg", "npy"):
            st = FrameStore.create(root / codec, source="bench", image_size=224, views=4, codec=codec)
            labels = root / "labels"
            labels.mkdir(exist_ok=True)
            # by default 24 x 64 = 1,536 steps drawn from the rendered tours: more than one batch holds
            for k in range(n_videos):
                pick = rng.integers(0, len(frames), length)
                st.write_video(f"v{k:03d}", frames[pick], commit=False)
                np.savez(labels / f"v{k:03d}.npz", action=rng.integers(0, 3, length - 1),
                         action_conf=np.ones(length - 1, np.float32),
                         reward=(rng.random((length, 5)) < 0.1).astype(np.float32))
            st.commit()
            size = sum(_store_bytes(root / codec / sub) for sub in ("videos", "shards")
                       if (root / codec / sub).is_dir())
            out[f"store_{codec}_syn_bytes_per_frame_224"] = round(size / (st.total_frames * 4), 1)
            rates[codec] = _quadruple_rate(root / codec, labels, seconds=seconds)
            if codec == "jpeg":  # one process, no workers: what each loader core adds
                rates["jpeg_0w"] = _quadruple_rate(root / codec, labels, seconds=seconds * 2 / 3, workers=0)
        # a textured real-video-like source: the panning pattern, ingested at 224 px
        # alone in its folder (the whole folder is ingested)
        video = (cache / "store224" / "pattern_v2_1min_854x480.mp4" if video_s == 60 else
                 cache / f"store224_{video_s:g}s" / f"pattern_v2_{video_s:g}s_854x480.mp4")
        if not video.is_file():
            write_pattern_video(video, video_s, 30.0, (854, 480))
        yt = ingest_videos(video.parent, root / "yt", image_size=224, codec="jpeg", progress=False)
        wanted = yt.videos
        yt_bytes = sum((root / "yt" / p).stat().st_size for v in wanted
                       for p in (v.shard, v.shard + ".idx.npy"))
        out["store_jpeg_video_bytes_per_frame_224"] = round(yt_bytes / sum(v.length for v in wanted), 1)
    out["store_bytes_per_frame_224"] = max(out["store_jpeg_syn_bytes_per_frame_224"],
                                           out["store_jpeg_video_bytes_per_frame_224"])
    out["loader_samples_s_224"] = round(rates["jpeg"], 1)
    out["loader_raw_samples_s_224"] = round(rates["npy"], 1)
    out["loader_samples_s_224_in_process"] = round(rates["jpeg_0w"], 1)
    out["syn_steps_per_tour_224"] = round(steps, 1)
    raw = 224 * 224 * 3
    syn_frames = 85 * 300 * (PAPER_STEPS_PER_TOUR + 1) * 4
    out["paper_vsyn_raw_gb"] = round(syn_frames * raw / 1e9, 1)
    out["paper_vsyn_jpeg_gb"] = round(syn_frames * out["store_jpeg_syn_bytes_per_frame_224"] / 1e9, 1)
    out["paper_vyt_raw_gb"] = round(550_000 * raw / 1e9, 1)
    out["paper_vyt_jpeg_gb"] = round(550_000 * out["store_jpeg_video_bytes_per_frame_224"] / 1e9, 1)
    return out


def bench_ingest_workers(cache: Path, videos: int = 4, seconds: float = 60.0) -> dict[str, float]:
    """Video-seconds ingested per wall second with 1 and 2 worker processes (64 px, npy store)."""
    src = cache / f"ingest_{videos}x{seconds:g}s_320x240"
    for k in range(videos):
        if not (src / f"v{k}.mp4").is_file():
            write_pattern_video(src / f"v{k}.mp4", seconds, 30.0, (320, 240), seed=k)
    out: dict[str, float] = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            ingest_videos(src, d, image_size=64, workers=workers, progress=False)  # warm the pool
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            ingest_videos(src, d, image_size=64, workers=workers, progress=False)
            out[f"ingest_video_s_per_s_{workers}w"] = round(videos * seconds / (time.perf_counter() - t0), 1)
    out["ingest_speedup_2w"] = round(out["ingest_video_s_per_s_2w"] / out["ingest_video_s_per_s_1w"], 3)
    return out


def _bench_sources(houses: list[Any], args: argparse.Namespace, interaction_frames: int = 200,
                   walkthrough_s: float = 10.0) -> dict[str, Any]:
    out: dict[str, Any] = {}
    syn1, steps = bench_syn(houses, args.tours, 1)
    syn2, _ = bench_syn(houses, args.tours, 2)
    out.update(
        {
            "syn_frames_s_1w": round(syn1, 1),
            "syn_frames_s_2w": round(syn2, 1),
            "syn_speedup_2w": round(syn2 / syn1, 3),
            "syn_steps_per_tour": round(steps, 1),
        }
    )
    print(f"V_syn: {syn1:.1f} frames/s (1 worker), {syn2:.1f} frames/s (2 workers), {steps:.1f} steps/tour")
    inter = bench_interaction(make_split(0, "train", 1, progress=False), interaction_frames)
    wt = bench_walkthrough(houses[0], walkthrough_s)
    out.update({"interaction_frames_s_1w": round(inter, 1), "walkthrough_video_s_per_s_1w": round(wt, 3)})
    print(f"interaction: {inter:.1f} frames/s; walkthrough: {wt:.2f} video-seconds per second (1 worker)")
    return out


def _projection(out: dict[str, Any]) -> dict[str, Any]:
    """Seconds to generate every source at scale=small from the measured rates (2 workers)."""
    syn1, syn2, steps = out["syn_frames_s_1w"], out["syn_frames_s_2w"], out["syn_steps_per_tour"]
    inter, wt = out["interaction_frames_s_1w"], out["walkthrough_video_s_per_s_1w"]
    par = max(syn2 / syn1, 1.0)
    proj = {
        "interaction": SMALL["interaction_frames"] / (inter * par),
        "syn": SMALL["video"] * SMALL["tours"] * (steps + 1) * 4 / syn2,
        "walkthrough": SMALL["wt_videos"] * SMALL["wt_seconds"] / (wt * par),
        "yt_ingest": SMALL["wt_videos"]
        * SMALL["wt_seconds"]
        / 60
        * out["ingest_s_per_video_minute"]
        * (SMALL["wt_width"] * SMALL["wt_height"])
        / (854 * 480),
    }
    res: dict[str, Any] = {f"small_{k}_s": round(v, 1) for k, v in proj.items()}
    res["small_all_sources_s"] = round(sum(proj.values()), 1)
    print("projection at scale=small (2 workers): " + ", ".join(f"{k} {v:.0f} s" for k, v in proj.items()))
    return res


PAPER_STEPS_PER_TOUR = 40  # the paper's V_syn tours (the issue's ~40 steps; our tours here are shorter)
PARTS = ("sources", "ingest", "loader", "store", "ingest_workers")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench data", description=__doc__.splitlines()[0])
    ap.add_argument("--houses", type=int, default=2, help="E_video houses for the V_syn timing")
    ap.add_argument("--tours", type=int, default=2, help="tours per house for the V_syn timing")
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the ingestion test video")
    ap.add_argument(
        "--cache", default=os.environ.get("VLV_BENCH_CACHE", str(Path.home() / ".cache/vlv/bench"))
    )
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated subset of {PARTS}")
    ap.add_argument("--quick", action="store_true",
                    help="every part at its smallest sizes (sets --houses 1 --tours 1 --minutes 0.05)")
    args = ap.parse_args(argv)
    if args.quick:
        args.houses, args.tours, args.minutes = 1, 1, 0.05
    parts = {p.strip() for p in args.parts.split(",") if p.strip()}
    if parts - set(PARTS):
        raise SystemExit(f"unknown --parts {sorted(parts - set(PARTS))}; choose from {PARTS}")
    if args.houses < 1 or args.tours < 1 or args.minutes <= 0:
        raise SystemExit("--houses, --tours and --minutes must be positive")
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    houses = make_split(0, "video", args.houses, progress=False)
    out: dict[str, Any] = {"bench": "data", "quick": bool(args.quick)}
    if "sources" in parts:
        out.update(_bench_sources(houses, args, *((20, 2.0) if args.quick else ())))
    if "ingest" in parts:
        out.update(bench_ingest(cache, args.minutes))
        print(f"ingestion: {out['ingest_sampled_fps']} sampled frames/s, "
              f"{out['ingest_decoded_fps']} decoded frames/s")
    if "loader" in parts:
        out.update(bench_loader(4, 20, 3) if args.quick else bench_loader())
        print(f"loader: {out['loader_disk_2w_samples_s']} samples/s (disk, 2 workers) vs "
              f"{out['loader_memory_samples_s']} (memory): {out['loader_over_memory']}x")
    if {"sources", "ingest"} <= parts:
        out.update(_projection(out))
    if "ingest_workers" in parts:
        out.update(bench_ingest_workers(cache, 2, 3.0) if args.quick else bench_ingest_workers(cache))
        print(f"ingestion: {out['ingest_video_s_per_s_1w']} video-s/s (1 worker), "
              f"{out['ingest_video_s_per_s_2w']} (2 workers)")
    if "store" in parts:
        quick: dict[str, Any] = dict(tours=1, n_videos=4, length=8, seconds=0.3, video_s=3.0)
        out.update(bench_store(houses[:1], cache, **(quick if args.quick else {})))
        print(f"jpeg store at 224 px: {out['store_bytes_per_frame_224']} bytes/frame (V_syn "
              f"{out['store_jpeg_syn_bytes_per_frame_224']}, video "
              f"{out['store_jpeg_video_bytes_per_frame_224']}); loader {out['loader_samples_s_224']} "
              f"quadruples/s (raw store {out['loader_raw_samples_s_224']}); "
              f"paper-scale V_syn {out['paper_vsyn_jpeg_gb']} GB (raw {out['paper_vsyn_raw_gb']}), "
              f"V_yt {out['paper_vyt_jpeg_gb']} GB (raw {out['paper_vyt_raw_gb']})")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
