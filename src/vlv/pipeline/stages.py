"""The experiment pipeline: its stages, cached by what they depend on, and the run that resolves them.

    interaction --> inverse --.
    walkthrough --> data -----+--> labels --> learner --> calibrate --> evaluate (run dir)
                    detector -'    pretrain -'           episodes -'
(`pretrain` with `pretrain=seg`, the default: the learner's trunk starts from it. With `actions=latent`
the `latent` stage, learnt from `data` alone, replaces `interaction --> inverse`.)
Each stage is a small object (`vlv.pipeline.stage.Stage`) that declares the stages it needs, what its key
holds and how it builds; `Pipeline.key(stage)` is known from the config alone, before anything is built.
The world and the data depend on `sim` and `scale`, not on `seed`, so every seed and every table row
reuses one world and one data set. The inverse model and the detector take `seed` (their configs set
`seed: ${seed}`), so each seed has its own, shared by every row of that seed; the labels, the learner
and what follows depend on them.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from vlv.config import rebuild_stages
from vlv.data.build import build_dataset, dataset_config
from vlv.labels.pretrain import TRUNK_NAME, takes_trunk
from vlv.pipeline import evaluation, label_stages, learner_stages, source_stages
from vlv.pipeline.cache import cached_stage, is_complete, partial_dir, stage_key
from vlv.pipeline.inputs import content_keyed, trainer_key
from vlv.pipeline.stage import Run, Stage, latent_actions, replaced, resolved, uses_pretrain
from vlv.sim.sim_config import SimConfig
from vlv.tracking import stage_loggers

log = logging.getLogger("vlv.pipeline")

__all__ = ["STAGES", "STAGE_VERSIONS", "Pipeline", "latent_actions", "stage_name", "stage_version",
           "uses_pretrain"]

# Each stage name `stages` (and `prefetch`, `rebuild`) may list, in data-flow order, with the object that
# builds it for a run (the learner's depends on the model: PPO or a value learner).
STAGE_TYPES: dict[str, Callable[[Run], Stage]] = {
    "interaction": lambda p: source_stages.Interaction(),
    "walkthrough": lambda p: source_stages.Walkthrough(),
    "data": lambda p: source_stages.Data(),
    "inverse": lambda p: label_stages.Inverse(),
    "latent": lambda p: label_stages.Latent(),
    "detector": lambda p: label_stages.Detector(),
    "pretrain": lambda p: label_stages.Pretrain(),
    "labels": lambda p: label_stages.Labels(),
    "learner": learner_stages.learner_stage,
    "calibrate": lambda p: evaluation.Calibrate(),
    "evaluate": lambda p: evaluation.Evaluate(),
    "branching": lambda p: learner_stages.Branching(),
}
STAGES = tuple(STAGE_TYPES)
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


class Pipeline:
    """Resolves and runs the stages of one run: `key(stage)` from the config, `get(stage)` the artifact
    directory (its needs first, then the cache or a build). The stage objects read the run through it."""

    def __init__(self, cfg: DictConfig, run_dir: str | Path):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.cache_dir = Path(cfg.paths.cache_dir).resolve()
        self.sim = SimConfig.of(cfg.sim)
        self._paths: dict[str, Path] = {}
        self._keys: dict[str, str] = {}

    def stage(self, name: str) -> Stage:
        if name not in STAGE_TYPES:
            raise ValueError(f"unknown stage {name!r} in `stages`; expected some of {list(STAGES)}")
        return STAGE_TYPES[name](self)

    def key(self, name: str) -> str:
        """The cache key of stage `name` for this run, computed from the config (nothing is built)."""
        if name not in self._keys:
            stage = self.stage(name)
            if not stage.cached:
                raise ValueError(f"stage {name!r} is not cached: it has no key")
            self._deps(name, stage)
        return self._keys[name]

    def _deps(self, name: str, stage: Stage) -> dict[str, Any]:
        """`stage.deps`, its key remembered (a run that cannot have the stage fails here)."""
        deps = stage.deps(self)
        self._keys[name] = stage_key({"version": stage_version(name), **deps})
        return deps

    def get(self, name: str) -> Path:
        """The artifact directory of stage `name` (the run directory for evaluate and branching)."""
        if name not in self._paths:
            stage = self.stage(name)
            if not stage.cached:
                self._paths[name] = stage.run(self)
            else:
                deps = self._deps(name, stage)   # first: a run that cannot have it fails before building
                for need in stage.needs(self):
                    self.get(need)
                self._paths[name] = self.cached(stage.cache_name(self), deps, partial(stage.build, self))
        return self._paths[name]

    def plan(self, names: list[str]) -> list[dict[str, Any]]:
        """The stages `names` need, upstream first, each with its cache folder and `built`: True, False, or
        "partial" (a build that stopped, which `get` resumes); None for the uncached stages. Nothing is
        built: what `get` would find and what it would build."""
        order: list[str] = []

        def visit(name: str) -> None:
            if name in order:
                return
            stage = self.stage(name)
            if stage.cached:
                self.key(name)   # a run that cannot have the stage fails here, as in `get`
                for need in stage.needs(self):
                    visit(need)
            order.append(name)

        for name in names:
            visit(name)
        rows: list[dict[str, Any]] = []
        for name in order:
            stage = self.stage(name)
            if not stage.cached:
                rows.append({"stage": name, "path": str(self.run_dir), "built": None})
                continue
            path = self.cache_dir / stage.cache_name(self) / self.key(name)
            built: bool | str = is_complete(path)
            if not built and partial_dir(path).exists():
                built = "partial"
            rows.append({"stage": name, "path": str(path), "built": built})
        return rows

    def artifact_paths(self) -> dict[str, str]:
        return {k: str(v) for k, v in self._paths.items()}

    def cached(self, stage: str, deps: dict[str, Any], build: Callable[[Path], None]) -> Path:
        """`cached_stage` of `stage`; one listed in `rebuild` is built afresh if it was completed before
        this run started (when vlv.train wrote the run's resolved config, which its prefetch shares)."""
        since = None
        if stage_name(stage) in rebuild_stages(self.cfg, STAGES):
            started = self.run_dir / "resolved_config.yaml"
            since = started.stat().st_mtime if started.is_file() else time.time()
        return cached_stage(self.cache_dir, stage, {"version": stage_version(stage), **deps}, build, log.info,
                            rebuild_before=since, warn=log.warning)

    # -- what stages read ----------------------------------------------------------------------
    def world(self) -> dict[str, Any]:
        return {"sim": resolved(self.cfg, "sim"), "image_size": resolved(self.cfg, "scale.image_size")}

    def loggers(self, stage: str) -> list[Any]:
        return stage_loggers(self.cfg, self.run_dir, stage)

    def trainer_cfg(self) -> dict[str, Any]:
        return dict(resolved(self.cfg, "trainer") or {})

    def trained(self, deps: dict[str, Any]) -> dict[str, Any]:
        """`deps` of a stage the Lightning trainer builds, with the trainer settings that change its
        result."""
        return {**deps, "trainer": trainer_key(self.trainer_cfg())}

    def by_content(self, key: str) -> Any:
        """The config subtree at `key` for a stage key: weights files named by sha256, not by path."""
        return content_keyed(resolved(self.cfg, key), self.cache_dir)

    def dataset_cfg(self, name: str) -> dict[str, Any]:
        """`conf/dataset/<name>.yaml` resolved for this run: its own `dataset`, or another source it
        needs (the interaction data, the walkthrough corpus) resolved against its `scale`."""
        if self.cfg.dataset.name == name:
            return resolved(self.cfg, "dataset")
        return dataset_config(name, self.cfg.scale)

    def build_source(self, ds: dict[str, Any], out: Path, **kw: Any) -> None:
        build_dataset(ds, self.cfg.scale, self.cfg.sim, out, **kw)

    def pretrained(self) -> bool:
        """Whether this run's trunk learners start from the pretrain stage (`uses_pretrain`)."""
        return uses_pretrain(self.cfg)

    def trunk_pretrained(self) -> bool:
        """Whether this run's learner starts its trunk from the pretrain stage: `pretrain` is not `none` and
        the model has a trunk that takes it (`takes_trunk`)."""
        if not self.pretrained() or not takes_trunk(resolved(self.cfg, "model") or {}):
            return False
        if OmegaConf.select(self.cfg, "model.pretrained_path", default=None):
            raise ValueError("pretrain=seg and model.pretrained_path are both set; the trunk can start from "
                             "one of them only (use pretrain=none with a weights file)")
        return True

    def pretrained_cfg(self) -> DictConfig:
        """This run's config with `model.pretrained_path` set to the pretrain stage's trunk when
        `trunk_pretrained()`; otherwise the config itself."""
        if not self.trunk_pretrained():
            return self.cfg
        model = {**resolved(self.cfg, "model"), "pretrained_path": str(self.get("pretrain") / TRUNK_NAME)}
        return replaced(self.cfg, model=model)

    def derived(self, **subtrees: Any) -> Pipeline:
        """A pipeline over this run's config with some subtrees replaced (e.g. `model=` the BC config
        that initialises BC+RL, `dataset=` the yt source of strong_vlv); it shares the cache, so its
        stages are the very artifacts the corresponding table row builds."""
        return Pipeline(replaced(self.cfg, **subtrees), self.run_dir)
