"""`build_dataset(cfg_dataset, cfg_scale, cfg_sim, out_dir)`: one call per source, by `cfg_dataset.name`.

- `interaction` -> `generate_interaction` (a frame store),
- `syn` -> `generate_syn` (a 4-view frame store),
- `walkthrough` -> `generate_walkthrough` (a folder of .mp4 files; returns that Path),
- `yt` -> `ingest_videos` of `video_dir` (keyword or config); when both are null the walkthrough
  corpus of `conf/dataset/walkthrough.yaml` is built first, in `<out_dir>/../walkthrough_<hash>`.
  With `store_dir` (a store `python -m vlv.data.ingest` made) that store is linked in instead.

Optional keys of the store-building sources (absent from `conf/dataset/*.yaml`, so default stage
keys are unchanged): `codec: jpeg` and `quality` for a compressed store (`vlv.data.store`),
`workers` for yt ingestion processes.

Configs are the `conf/dataset/*.yaml` files (DictConfig or plain mappings, resolved here).
Unknown keys raise a ValueError that names them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

from vlv.data.filters import FilterConfig, load_person_detector
from vlv.data.ingest import ingest_videos
from vlv.data.sources import interaction, tours
from vlv.data.sources.interaction import generate_interaction
from vlv.data.sources.tours import generate_syn
from vlv.data.sources.videographer import Videographer
from vlv.data.sources.walkthrough import generate_walkthrough
from vlv.data.store import FrameStore, config_hash
from vlv.paths import conf_file
from vlv.sim.sim_config import SimConfig

KEYS: dict[str, set[str]] = {
    "interaction": {
        "name",
        "split",
        "n_houses",
        "n_frames",
        "action_probs",
        "episode_len",
        "seed",
        "workers",
        "codec",
        "quality",
    },
    "syn": {
        "name",
        "split",
        "n_houses",
        "tours_per_house",
        "noise_prob",
        "min_geodesic",
        "max_geodesic",
        "visible_fraction",
        "seed",
        "workers",
        "codec",
        "quality",
    },
    "walkthrough": {
        "name",
        "split",
        "n_houses",
        "videos",
        "seconds",
        "fps",
        "render_every",
        "width",
        "height",
        "seed",
        "workers",
        "videographer",
    },
    "yt": {
        "name",
        "video_dir",
        "sample_every_s",
        "extensions",
        "min_frames",
        "filters",
        "person_detector",
        "split",
        "workers",
        "codec",
        "quality",
        "store_dir",
    },
}

# The keys a dataset may have that its YAML leaves out (added with `+dataset.<key>=`, so that the default
# stage keys stay as they are), with the value a build uses when a key is absent. Every other value comes
# from conf/dataset/<name>.yaml and is required.
OPTIONAL: dict[str, Any] = {"yt_workers": 1, "codec": "npy", "quality": 90}


def _plain(cfg: Any) -> dict[str, Any]:
    if cfg is None:
        return {}
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(cfg):
            return dict(OmegaConf.to_container(cfg, resolve=True))  # type: ignore[arg-type]
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if not isinstance(cfg, Mapping):
        raise ValueError(f"expected a mapping config, got {type(cfg).__name__}")
    return dict(cfg)


def _check(name: str, ds: dict[str, Any]) -> None:
    unknown = sorted(set(ds) - KEYS[name])
    if unknown:
        raise ValueError(f"dataset {name!r}: unknown key(s) {unknown}; expected some of {sorted(KEYS[name])}")


def _need(ds: Mapping[str, Any], key: str, name: str) -> Any:
    """`ds[key]`, or a ValueError naming the config and the key: every value lives in conf/, none here."""
    if ds.get(key) is None:
        where = name if name in ("sim", "scale") else f"dataset {name!r}"
        raise ValueError(f"{where}: missing key {key!r}")
    return ds[key]


def dataset_config(name: str, cfg_scale: Any) -> dict[str, Any]:
    """`conf/dataset/<name>.yaml` resolved against a `scale` config (plain dict).

    For a source a run needs besides its own `dataset` (e.g. the interaction data): it replaces
    the dataset keys rather than merging them into another dataset's config.
    """
    from omegaconf import OmegaConf

    merged = OmegaConf.merge({"scale": _plain(cfg_scale)}, {"dataset": conf_file("dataset", name)})
    return dict(OmegaConf.to_container(merged.dataset, resolve=True))  # type: ignore[arg-type]


def build_dataset(
    cfg_dataset: Any,
    cfg_scale: Any,
    cfg_sim: Any,
    out_dir: str | os.PathLike[str],
    *,
    video_dir: str | os.PathLike[str] | None = None,
) -> FrameStore | Path:
    """Build the source named by `cfg_dataset.name` into `out_dir` (resuming what is there)."""
    ds, scale, sim = _plain(cfg_dataset), _plain(cfg_scale), _plain(cfg_sim)
    name = ds.get("name")
    if name not in KEYS:
        raise ValueError(f"unknown dataset name {name!r}; expected one of {sorted(KEYS)}")
    _check(name, ds)
    image_size = int(_need(scale, "image_size", "scale"))
    world = SimConfig.of(sim)
    world_seed = world.world_seed
    common = {"renderer": world.renderer, "grid_resolution": world.grid_resolution, **world.house_options()}
    if name != "yt":  # the generators' processes (yt's decoding workers are an optional key, OPTIONAL)
        common["workers"] = int(_need(ds, "workers", name))
    codec, quality = ds.get("codec"), ds.get("quality")
    if codec is not None and name in ("interaction", "syn"):  # the generators fill a store made here
        src_name, views = (interaction.SOURCE, 1) if name == "interaction" else (tours.SOURCE, 4)
        FrameStore.create(out_dir, source=src_name, image_size=image_size, views=views, codec=str(codec),
                          quality=None if quality is None else int(quality))
    if name == "interaction":
        return generate_interaction(
            out_dir,
            world_seed,
            int(_need(ds, "n_houses", name)),
            int(_need(ds, "n_frames", name)),
            image_size,
            int(_need(ds, "seed", name)),
            action_probs=_need(ds, "action_probs", name),
            episode_len=_need(ds, "episode_len", name),
            split=_need(ds, "split", name),
            **common,
        )
    if name == "syn":
        return generate_syn(
            out_dir,
            world_seed,
            int(_need(ds, "n_houses", name)),
            int(_need(ds, "tours_per_house", name)),
            image_size,
            int(_need(ds, "seed", name)),
            noise_prob=float(_need(ds, "noise_prob", name)),
            min_geodesic=float(_need(ds, "min_geodesic", name)),
            max_geodesic=float(_need(ds, "max_geodesic", name)),
            visible_fraction=float(_need(ds, "visible_fraction", name)),
            split=_need(ds, "split", name),
            **common,
        )
    if name == "walkthrough":
        vg_kw: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in (ds.get("videographer") or {}).items()
        }
        vg = Videographer(**vg_kw)
        return generate_walkthrough(
            out_dir,
            world_seed,
            int(_need(ds, "n_houses", name)),
            int(_need(ds, "videos", name)),
            float(_need(ds, "seconds", name)),
            int(_need(ds, "seed", name)),
            fps=float(_need(ds, "fps", name)),
            render_every=int(_need(ds, "render_every", name)),
            width=int(_need(ds, "width", name)),
            height=int(_need(ds, "height", name)),
            split=_need(ds, "split", name),
            videographer=vg,
            **common,
        )
    # yt
    if ds.get("store_dir"):
        return link_store(ds["store_dir"], out_dir, image_size)
    src = video_dir if video_dir is not None else ds.get("video_dir")
    if src is None:
        wt = dataset_config("walkthrough", scale)
        check_fresh_samples(wt, float(_need(ds, "sample_every_s", name)))
        key = config_hash({"walkthrough": wt, "sim": sim})[:12]
        # a walkthrough builds a folder of videos (a Path), not a FrameStore
        src = cast(Path, build_dataset(wt, scale, sim, Path(out_dir).resolve().parent / f"walkthrough_{key}"))
    return ingest_videos(
        src,
        out_dir,
        image_size=image_size,
        sample_every_s=float(_need(ds, "sample_every_s", name)),
        filters=FilterConfig.from_mapping(ds.get("filters")),
        person_detector=load_person_detector(ds.get("person_detector")),
        extensions=tuple(_need(ds, "extensions", name)),
        min_frames=int(_need(ds, "min_frames", name)),
        workers=int(ds.get("workers", OPTIONAL["yt_workers"])),
        codec=str(codec or OPTIONAL["codec"]),
        quality=int(quality or OPTIONAL["quality"]),
    )


def check_fresh_samples(wt: Mapping[str, Any], sample_every_s: float) -> None:
    """Raise a ValueError naming both keys unless every frame ingestion samples from the walkthrough
    (one every `sample_every_s` s at its `fps`) is a fresh render (one every `render_every` frames):
    otherwise some samples repeat the frame before them and the filters drop them as duplicates."""
    step = sample_every_s * float(_need(wt, "fps", "walkthrough"))
    every = int(_need(wt, "render_every", "walkthrough"))
    if abs(step - round(step)) > 1e-6 or round(step) % every:
        raise ValueError(
            f"dataset.sample_every_s={sample_every_s} samples the walkthrough every {step:g} frames, "
            f"not a multiple of its render_every={every} (scale.walkthrough.render_every): some sampled "
            f"frames would repeat the one before; set render_every to a divisor of {step:g}")


def store_key(store_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """What names an existing store in a stage key: its videos (names, lengths, content and frames
    hashes) and format, not its path, so a moved store is the same input and a re-ingested one is not."""
    st = FrameStore(store_dir)
    videos = [[v.name, v.length, v.hash, v.frames_sha256] for v in st.videos]
    return {"codec": st.codec, "image_size": st.image_size, "views": st.views, "videos": config_hash(videos)}


def link_store(
    store_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], image_size: int
) -> FrameStore:
    """Make `out_dir` a copy of the store at `store_dir` by hard links (a copy where the two are on
    different file systems): the cached stage then holds exactly the frames it was keyed by, even if
    the user's store is ingested into again later (store writes replace files, never edit them)."""
    import shutil

    src = FrameStore(store_dir)
    if src.image_size != image_size:
        raise ValueError(
            f"store {store_dir} has image_size {src.image_size}, the run's scale has {image_size}; "
            f"ingest again with image_size={image_size} or pick that scale"
        )
    out = Path(out_dir)
    for v in src.videos:
        for rel in (v.shard, v.meta_file, *((v.shard + ".idx.npy",) if src.codec == "jpeg" else ())):
            dst = out / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            if dst.exists():
                continue
            try:
                os.link(src.root / rel, dst)
            except OSError:
                shutil.copy2(src.root / rel, dst)
    shutil.copy2(src.root / "index.json", out / "index.json")  # last: the commit point
    return FrameStore(out)
