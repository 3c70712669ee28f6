"""The experiment pipeline: each stage a plain call into its package, cached by what it depends on.

    interaction --> inverse --.
    walkthrough --> data -----+--> labels --> learner --> calibrate --> evaluate (run dir)
                    detector -'    pretrain -'           episodes -'
(`pretrain` with `pretrain=seg`, the default: the learner's trunk starts from it. With `actions=latent`
the `latent` stage, learnt from `data` alone, replaces `interaction --> inverse`.)
The world and the data depend on `sim` and `scale`, not on `seed`, so every seed and every table row
reuses one world and one data set. The inverse model and the detector take `seed` (their configs set
`seed: ${seed}`), so each seed has its own, shared by every row of that seed; the labels, the learner
and what follows depend on them.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

from hydra.utils import get_method
from omegaconf import DictConfig, OmegaConf

from vlv.config import rebuild_stages
from vlv.data.build import build_dataset, dataset_config, store_key
from vlv.data.ingest import INGEST_LAYOUT, VIDEO_EXTENSIONS
from vlv.data.sources.tours import META_VERSION
from vlv.data.sources.walkthrough import VERSION as WALKTHROUGH_VERSION
from vlv.data.store import FrameStore
from vlv.evaluate.eval_stages import calibrate_run, evaluate_run
from vlv.fileio import write_atomic
from vlv.labels.coco import load_detector_dir, save_detector_spec
from vlv.labels.detector import train_detector
from vlv.labels.detector_data import evaluate_detector
from vlv.labels.inverse import train_inverse
from vlv.labels.latent import train_latent
from vlv.labels.pretrain import TRUNK_NAME, pretrain_trunk, takes_trunk, trunk_layers, trunk_width
from vlv.labels.pseudo import pseudo_label
from vlv.learn.learner_stage import train_value_learner
from vlv.pipeline.cache import cached_stage, stage_info
from vlv.pipeline.inputs import content_keyed, folder_listing, trainer_key
from vlv.rl.ppo import train_ppo_stage
from vlv.sim.sim_config import SimConfig
from vlv.studies.branching.experiment import run_branching
from vlv.tracking import log_summary, stage_loggers

log = logging.getLogger("vlv.pipeline")

# PPO artifacts since their sha256 is recorded (vlv.rl.agent.load_ppo refuses older ones): in the key, so
# an older cached policy is rebuilt once rather than refused.
PPO_FORMAT = 2
# The stage names `stages` (and `prefetch`) may list, in data-flow order.
STAGES = ("interaction", "walkthrough", "data", "inverse", "latent", "detector", "pretrain", "labels",
          "learner", "calibrate", "evaluate", "branching")
# Each cached stage's version, in its key: bump a stage's number when what it writes changes, and that
# stage rebuilds, with every stage whose key holds its output, and no other. All were 1 when versions
# became per stage, so the keys of earlier caches and committed results stayed as they were.
STAGE_VERSIONS: dict[str, int] = {"interaction": 1, "walkthrough": 1, "data": 1, "inverse": 1, "latent": 1,
                                  "detector": 1, "pretrain": 1, "labels": 1, "learner": 1, "calibrate": 1}


def stage_name(stage: str) -> str:
    """The `STAGES` name of a cached stage (`data_<source>` is the `data` stage)."""
    return stage.split("_")[0]


def stage_version(stage: str) -> int:
    """The version of a cached stage."""
    return STAGE_VERSIONS[stage_name(stage)]


def latent_actions(cfg: DictConfig) -> bool:
    """Whether a run's actions are latent actions learnt from its videos (`actions=latent`, LAQ) rather than
    psi's labels (`actions` absent or `inverse`)."""
    return OmegaConf.select(cfg, "actions.source", default="inverse") == "latent"


def uses_pretrain(cfg: DictConfig) -> bool:
    """Whether a run's trunk learners start from the pretrain stage (`pretrain` is not `none`)."""
    return OmegaConf.select(cfg, "pretrain.name", default="none") != "none"


def _replaced(cfg: DictConfig, **subtrees: Any) -> DictConfig:
    """A resolved copy of `cfg` with the given top-level subtrees replaced."""
    out = cast(DictConfig, OmegaConf.create(OmegaConf.to_container(cfg, resolve=True)))  # from a DictConfig
    for key, value in subtrees.items():
        out[key] = value
    return out


def _c(cfg: DictConfig, key: str) -> Any:
    """The resolved plain-Python value at `key` (None when absent)."""
    v = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v


class Pipeline:
    """Resolves and runs the stages of one run; `get(stage)` returns the stage's artifact directory."""

    def __init__(self, cfg: DictConfig, run_dir: Path):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.cache_dir = Path(cfg.paths.cache_dir).resolve()
        self.sim = SimConfig.of(cfg.sim)
        self._paths: dict[str, Path] = {}
        self._stages: dict[str, Callable[[], Path]] = {name: getattr(self, f"_{name}") for name in STAGES}

    # -- plumbing -------------------------------------------------------------------------------
    def get(self, stage: str) -> Path:
        if stage not in self._stages:
            raise ValueError(f"unknown stage {stage!r} in `stages`; expected some of {list(self._stages)}")
        if stage not in self._paths:
            self._paths[stage] = self._stages[stage]()
        return self._paths[stage]

    def artifact_paths(self) -> dict[str, str]:
        return {k: str(v) for k, v in self._paths.items()}

    def key(self, stage: str) -> str:
        return stage_info(self.get(stage))["key"]

    def cached(self, stage: str, deps: dict[str, Any], build: Callable[[Path], None]) -> Path:
        """`cached_stage` of `stage`; one listed in `rebuild` is built afresh if it was completed before
        this run started (when vlv.train wrote the run's resolved config, which its prefetch shares)."""
        since = None
        if stage_name(stage) in rebuild_stages(self.cfg, STAGES):
            started = self.run_dir / "resolved_config.yaml"
            since = started.stat().st_mtime if started.is_file() else time.time()
        return cached_stage(self.cache_dir, stage, {"version": stage_version(stage), **deps}, build, log.info,
                            rebuild_before=since, warn=log.warning)

    def world(self) -> dict[str, Any]:
        return {"sim": _c(self.cfg, "sim"), "image_size": _c(self.cfg, "scale.image_size")}

    def loggers(self, stage: str) -> list[Any]:
        return stage_loggers(self.cfg, self.run_dir, stage)

    def trainer_cfg(self) -> dict[str, Any]:
        return dict(_c(self.cfg, "trainer") or {})

    def trained(self, deps: dict[str, Any]) -> dict[str, Any]:
        """`deps` of a stage the Lightning trainer builds, with the trainer settings that change its
        result."""
        return {**deps, "trainer": trainer_key(self.trainer_cfg())}

    def by_content(self, key: str) -> Any:
        """The config subtree at `key` for a stage key: weights files named by sha256, not by path."""
        return content_keyed(_c(self.cfg, key), self.cache_dir)

    def dataset_cfg(self, name: str) -> dict[str, Any]:
        """`conf/dataset/<name>.yaml` resolved for this run: its own `dataset`, or another source it
        needs (the interaction data, the walkthrough corpus) resolved against its `scale`."""
        if self.cfg.dataset.name == name:
            return _c(self.cfg, "dataset")
        return dataset_config(name, self.cfg.scale)

    def _build_source(self, ds: dict[str, Any], out: Path, **kw: Any) -> None:
        build_dataset(ds, self.cfg.scale, self.cfg.sim, out, **kw)

    # -- stages ---------------------------------------------------------------------------------
    def _interaction(self) -> Path:
        ds = self.dataset_cfg("interaction")
        deps = {
            **self.world(),
            "dataset": ds,
            "houses": _c(self.cfg, "scale.houses.train"),
            "frames": _c(self.cfg, "scale.interaction_frames"),
        }
        return self.cached("interaction", deps, lambda out: self._build_source(ds, out))

    def _walkthrough(self) -> Path:
        ds = self.dataset_cfg("walkthrough")
        deps = {
            **self.world(),
            "dataset": ds,   # resolved: its houses, videos, length, frame size, render interval
            "render_version": WALKTHROUGH_VERSION,
        }
        return self.cached("walkthrough", deps, lambda out: self._build_source(ds, out))

    def _data(self) -> Path:
        """The videos the value function learns from: V_syn, or real-video ingestion (V_yt)."""
        ds = self.dataset_cfg(self.cfg.dataset.name)
        deps: dict[str, Any] = {
            "dataset": _c(self.cfg, "dataset"),
            "image_size": _c(self.cfg, "scale.image_size"),
        }
        if ds.get("store_dir"):  # a store `python -m vlv.data.ingest` made: named by its videos, not its path
            deps["dataset"] = {k: v for k, v in deps["dataset"].items() if k != "store_dir"}
            deps["store"] = store_key(ds["store_dir"])
            return self.cached(f"data_{ds['name']}", deps, lambda out: self._build_source(ds, out))
        kw: dict[str, Any] = {}
        if ds["name"] == "yt":
            deps["dataset"] = content_keyed(deps["dataset"], self.cache_dir)  # filter weights by sha256
            deps["layout"] = INGEST_LAYOUT  # a V_yt cached in an earlier layout is built again
            video_dir = ds.get("video_dir")
            if video_dir:  # the user's folder: named by what it holds, so a moved folder is a hit
                deps["dataset"] = {k: v for k, v in deps["dataset"].items() if k != "video_dir"}
                exts = ds.get("extensions") or VIDEO_EXTENSIONS  # what ingestion reads when unset
                deps["videos"] = folder_listing(video_dir, exts, self.cache_dir)
            else:  # default input: our walkthrough corpus, the YouTube stand-in, named by its key
                video_dir = str(self.get("walkthrough"))  # (not its path, so a moved cache stays valid)
                deps["walkthrough"] = self.key("walkthrough")
            kw["video_dir"] = video_dir
        else:
            deps.update(self.world())
            deps["houses"] = _c(self.cfg, "scale.houses.video")
            deps["tours"] = _c(self.cfg, "scale.tours_per_house")
            deps["meta_version"] = META_VERSION
        return self.cached(f"data_{ds['name']}", deps, lambda out: self._build_source(ds, out, **kw))

    def _inverse(self) -> Path:
        icfg = _c(self.cfg, "inverse")
        deps = self.trained({"interaction": self.key("interaction"), "inverse": self.by_content("inverse")})
        store = self.get("interaction")

        def build(out: Path) -> None:
            train_inverse(FrameStore(store), icfg, self.trainer_cfg(), out, logger=self.loggers("inverse"))

        return self.cached("inverse", deps, build)

    def _detector(self) -> Path:
        """Ours: trained on E_external renders (the COCO stand-in) with true masks. coco_maskrcnn: COCO
        weights from a local file. Either way the directory records its config (detector.json) and the
        E_test evaluation."""
        dcfg = _c(self.cfg, "detector")
        deps = {**self.world(), "detector": self.by_content("detector")}
        # `_target_`: train_detector (ours) trains a net here; save_detector_spec (coco_maskrcnn) only
        # records the local weights, which every stage directory does after its detector is in place
        trains = get_method(dcfg["_target_"]) is train_detector
        if not trains and get_method(dcfg["_target_"]) is not save_detector_spec:
            raise ValueError(f"detector._target_={dcfg['_target_']!r}: expected "
                             "vlv.labels.detector.train_detector or vlv.labels.coco.save_detector_spec")
        if trains:
            deps = self.trained(deps)

        def build(out: Path) -> None:
            if trains:
                train_detector(
                    self.sim.world_seed,
                    int(dcfg["houses"]),
                    int(dcfg["images"]),
                    int(self.cfg.scale.image_size),
                    dcfg,
                    out,
                    self.trainer_cfg(),
                    logger=self.loggers("detector"),
                    **self.sim.house_options(),
                )
            save_detector_spec(dcfg, out)
            report = evaluate_detector(
                load_detector_dir(out),
                self.sim.world_seed,
                int(dcfg["eval_images"]),
                image_size=int(self.cfg.scale.image_size),
                **self.sim.house_options(),
            )
            write_atomic(out / "detector_eval.json", json.dumps(report, indent=2, default=float))
            log.info("detector on E_test: %s", {k: v for k, v in report.items() if not isinstance(v, dict)})

        return self.cached("detector", deps, build)

    def _pretrain(self) -> Path:
        """The learners' trunk pretrained on segmentation of E_external renders (`vlv.labels.pretrain`)."""
        if not self.pretrained():
            raise ValueError("stage 'pretrain' needs pretrain=seg (this run has pretrain=none)")
        pcfg = _c(self.cfg, "pretrain")
        model = _c(self.cfg, "model") or {}
        width, layers = trunk_width(model), trunk_layers(model)
        deps = self.trained({**self.world(), "pretrain": pcfg, "width": width, "layers": layers})

        def build(out: Path) -> None:
            pretrain_trunk(self.sim.world_seed, int(pcfg["houses"]), int(self.cfg.scale.image_size),
                           width, pcfg, out, self.trainer_cfg(), logger=self.loggers("pretrain"),
                           layers=layers, **self.sim.house_options())

        return self.cached("pretrain", deps, build)

    def pretrained(self) -> bool:
        """Whether this run's trunk learners start from the pretrain stage (`uses_pretrain`)."""
        return uses_pretrain(self.cfg)

    def pretrained_cfg(self, deps: dict[str, Any]) -> DictConfig:
        """This run's config with `model.pretrained_path` set to the pretrain stage's trunk when
        `pretrain` is not `none` and the model has a trunk that takes it (`takes_trunk`; the stage's key
        is added to `deps`); otherwise the config itself."""
        if not self.pretrained() or not takes_trunk(_c(self.cfg, "model") or {}):
            return self.cfg
        if OmegaConf.select(self.cfg, "model.pretrained_path", default=None):
            raise ValueError("pretrain=seg and model.pretrained_path are both set; the trunk can start from "
                             "one of them only (use pretrain=none with a weights file)")
        deps["pretrain"] = self.key("pretrain")
        model = {**_c(self.cfg, "model"), "pretrained_path": str(self.get("pretrain") / TRUNK_NAME)}
        return _replaced(self.cfg, model=model)

    def _latent(self) -> Path:
        """K latent actions learnt from the run's own videos (`actions=latent`): no interaction, no psi."""
        if not latent_actions(self.cfg):
            raise ValueError("stage 'latent' needs actions=latent (this run's actions come from psi)")
        acfg = _c(self.cfg, "actions")
        deps = self.trained({"data": self.key("data"), "actions": acfg})
        store = self.get("data")

        def build(out: Path) -> None:
            train_latent(FrameStore(store), acfg, self.trainer_cfg(), out, logger=self.loggers("latent"))

        return self.cached("latent", deps, build)

    def _latent_labels(self) -> Path:
        """The labels stage with latent actions: the latent model's codes instead of psi's moves."""
        if OmegaConf.select(self.cfg, "ablation.true_actions", default=False):
            raise ValueError("ablation.true_actions and actions=latent exclude each other: one action source")
        reward = _c(self.cfg, "reward")
        deps: dict[str, Any] = {"data": self.key("data"), "reward": reward, "latent": self.key("latent")}
        if reward["source"] == "detector":
            deps["detector"] = self.key("detector")
        data = self.get("data")

        def build(out: Path) -> None:
            det = load_detector_dir(self.get("detector")) if "detector" in deps else None
            pseudo_label(FrameStore(data), None, reward, det, out, latent_ckpt=self.get("latent"))

        return self.cached("labels", deps, build)

    def _labels(self) -> Path:
        if latent_actions(self.cfg):
            return self._latent_labels()
        true_actions = bool(OmegaConf.select(self.cfg, "ablation.true_actions", default=False))
        reward = _c(self.cfg, "reward")
        deps: dict[str, Any] = {"data": self.key("data"), "reward": reward, "true_actions": true_actions}
        if not true_actions:
            deps["inverse"] = self.key("inverse")
        if reward["source"] == "detector":
            deps["detector"] = self.key("detector")
        data = self.get("data")

        def build(out: Path) -> None:
            inv = None if true_actions else _ckpt(self.get("inverse"))
            det = load_detector_dir(self.get("detector")) if "detector" in deps else None
            pseudo_label(FrameStore(data), inv, reward, det, out, true_actions=true_actions)

        return self.cached("labels", deps, build)

    def derived(self, **subtrees: Any) -> Pipeline:
        """A pipeline over this run's config with some subtrees replaced (e.g. `model=` the BC config
        that initialises BC+RL, `dataset=` the yt source of strong_vlv); it shares the cache, so its
        stages are the very artifacts the corresponding table row builds."""
        return Pipeline(_replaced(self.cfg, **subtrees), self.run_dir)

    def _learner(self) -> Path:
        model = _c(self.cfg, "model")
        name = model["name"]
        if name == "none":
            raise ValueError("model=none has no learner stage; remove 'learner' from `stages`")
        if name == "ppo":
            return self._ppo(model)
        deps: dict[str, Any] = self.trained({"model": self.by_content("model"),
                                             "seed": int(self.cfg.seed), "data": self.key("data")})
        cfg = self.pretrained_cfg(deps)
        if name != "strong":
            deps["labels"] = self.key("labels")
        yt = None
        if name == "strong_vlv":  # strong targets from V_syn + the Q-learning loss on pseudo-labelled V_yt
            yt = self.derived(dataset=self.dataset_cfg("yt"))
            deps["vlv_data"], deps["vlv_labels"] = yt.key("data"), yt.key("labels")

        def build(out: Path) -> None:
            labels = self.get("labels") if name != "strong" else None
            extra = {"vlv_data_dir": yt.get("data"), "vlv_labels_dir": yt.get("labels")} if yt else {}
            train_value_learner(cfg, self.get("data"), labels, out, self.loggers("learner"), **extra)

        return self.cached("learner", deps, build)

    def _ppo(self, model: dict[str, Any]) -> Path:
        """End-to-end RL by direct interaction (optionally initialised from the BC learner: BC+RL)."""
        deps: dict[str, Any] = {
            "model": self.by_content("model"),
            "format": PPO_FORMAT,
            "seed": int(self.cfg.seed),
            **self.world(),
            "houses": _c(self.cfg, "scale.houses"),
        }
        bc = None
        cfg = self.pretrained_cfg(deps)  # an RGB ResNet encoder starts from the pretrained trunk
        if model.get("init") == "bc":  # ... unless the BC policy, which took that trunk, initialises it
            bc = self.derived(model=model["bc"])
            deps["bc"] = bc.key("learner")

        def build(out: Path) -> None:
            train_ppo_stage(cfg, out, self.loggers("learner"), bc.get("learner") if bc else None)

        return self.cached("learner", deps, build)

    def _branching(self) -> Path:
        """The branching experiment: its own small world, trained and probed in the run directory."""
        run_branching(self.cfg, self.run_dir)
        return self.run_dir

    def _calibrate(self) -> Path:
        learned = _c(self.cfg, "model.name") != "none"
        deps = {
            **self.world(),
            "nav": self.by_content("nav"),
            "eval": _c(self.cfg, "eval"),
            "learner": self.key("learner") if learned else None,
            "detector": self.key("detector"),
            "episodes": _c(self.cfg, "scale.calib_episodes"),
            "seed": int(self.cfg.seed),
        }

        def build(out: Path) -> None:
            calibrate_run(self.cfg, self.get("learner") if learned else None, self.get("detector"), out)

        return self.cached("calibrate", deps, build)

    def _evaluate(self) -> Path:
        """Not cached: writes metrics.json (and pictures) into the run directory."""
        from lightning.fabric.utilities.seed import seed_everything

        learned = _c(self.cfg, "model.name") != "none"
        calib = self.get("calibrate") if "calibrate" in self.cfg.stages else None
        learner, detector = self.get("learner") if learned else None, self.get("detector")
        seed_everything(int(self.cfg.seed), workers=True, verbose=False)  # whatever was built before
        metrics = evaluate_run(self.cfg, learner, detector, calib, self.run_dir)
        log_summary(self.cfg, self.run_dir, metrics)
        return self.run_dir


def _ckpt(d: Path) -> Path:
    """The single checkpoint in a stage directory."""
    found = sorted(Path(d).glob("*.ckpt"))
    if not found:
        raise FileNotFoundError(f"no checkpoint in {d}")
    return found[0]
