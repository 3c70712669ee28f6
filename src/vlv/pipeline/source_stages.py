"""The stages that make videos: the robot's interaction data, the walkthrough corpus, and the data set the
value function learns from (V_syn, or V_yt ingested from the walkthroughs or the user's folder)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vlv.data.build import store_key
from vlv.data.ingest import INGEST_LAYOUT, VIDEO_EXTENSIONS
from vlv.data.sources.tours import META_VERSION
from vlv.data.sources.walkthrough import VERSION as WALKTHROUGH_VERSION
from vlv.pipeline.inputs import content_keyed, folder_listing
from vlv.pipeline.stage import Run, Stage, resolved


class Interaction(Stage):
    """E_train interaction (random actions, true labels): what psi learns the actions from."""

    name = "interaction"

    def deps(self, p: Run) -> dict[str, Any]:
        return {
            **p.world(),
            "dataset": p.dataset_cfg("interaction"),
            "houses": resolved(p.cfg, "scale.houses.train"),
            "frames": resolved(p.cfg, "scale.interaction_frames"),
        }

    def build(self, p: Run, out: Path) -> None:
        p.build_source(p.dataset_cfg("interaction"), out)


class Walkthrough(Stage):
    """E_video houses filmed like a person with a phone, written as mp4 files: the YouTube stand-in."""

    name = "walkthrough"

    def deps(self, p: Run) -> dict[str, Any]:
        return {
            **p.world(),
            "dataset": p.dataset_cfg("walkthrough"),   # resolved: houses, videos, length, size, interval
            "render_version": WALKTHROUGH_VERSION,
        }

    def build(self, p: Run, out: Path) -> None:
        p.build_source(p.dataset_cfg("walkthrough"), out)


class Data(Stage):
    """The frames the value function learns from: V_syn, a store `python -m vlv.data.ingest` made, or V_yt
    ingested from a folder of videos (the user's, or by default the walkthrough corpus)."""

    name = "data"

    def _source(self, p: Run) -> dict[str, Any]:
        return p.dataset_cfg(p.cfg.dataset.name)

    def _walkthrough_input(self, p: Run) -> bool:
        ds = self._source(p)
        return ds["name"] == "yt" and not ds.get("store_dir") and not ds.get("video_dir")

    def needs(self, p: Run) -> tuple[str, ...]:
        return ("walkthrough",) if self._walkthrough_input(p) else ()

    def cache_name(self, p: Run) -> str:
        return f"data_{self._source(p)['name']}"

    def deps(self, p: Run) -> dict[str, Any]:
        ds = self._source(p)
        deps: dict[str, Any] = {"dataset": resolved(p.cfg, "dataset"),
                                "image_size": resolved(p.cfg, "scale.image_size")}
        if ds.get("store_dir"):  # a store `python -m vlv.data.ingest` made: named by its videos, not its path
            deps["dataset"] = {k: v for k, v in deps["dataset"].items() if k != "store_dir"}
            deps["store"] = store_key(ds["store_dir"])
        elif ds["name"] == "yt":
            deps["dataset"] = content_keyed(deps["dataset"], p.cache_dir)  # filter weights by sha256
            deps["layout"] = INGEST_LAYOUT  # a V_yt cached in an earlier layout is built again
            if ds.get("video_dir"):  # the user's folder: named by what it holds, so a moved folder is a hit
                deps["dataset"] = {k: v for k, v in deps["dataset"].items() if k != "video_dir"}
                exts = ds.get("extensions") or VIDEO_EXTENSIONS  # what ingestion reads when unset
                deps["videos"] = folder_listing(ds["video_dir"], exts, p.cache_dir)
            else:  # default input: our walkthrough corpus, the YouTube stand-in, named by its key
                deps["walkthrough"] = p.key("walkthrough")   # (not its path, so a moved cache stays valid)
        else:
            deps.update(p.world())
            deps["houses"] = resolved(p.cfg, "scale.houses.video")
            deps["tours"] = resolved(p.cfg, "scale.tours_per_house")
            deps["meta_version"] = META_VERSION
        return deps

    def build(self, p: Run, out: Path) -> None:
        # a user's `video_dir` is in the dataset config, which build_dataset reads; the corpus is passed
        kw = {"video_dir": str(p.get("walkthrough"))} if self._walkthrough_input(p) else {}
        p.build_source(self._source(p), out, **kw)
