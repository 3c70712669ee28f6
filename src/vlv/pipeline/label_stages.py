"""The stages that label the videos and start the learners: the inverse model psi (or latent actions), the
object detector, the pretrained trunk, and the labels (actions and rewards per frame) they give."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from hydra.utils import get_method
from omegaconf import OmegaConf

from vlv.data.store import FrameStore
from vlv.fileio import write_atomic
from vlv.labels.coco import load_detector_dir, save_detector_spec
from vlv.labels.detector import train_detector
from vlv.labels.detector_data import evaluate_detector
from vlv.labels.inverse import train_inverse
from vlv.labels.latent import train_latent
from vlv.labels.pretrain import pretrain_trunk, trunk_layers, trunk_width
from vlv.labels.pseudo import pseudo_label
from vlv.pipeline.stage import Run, Stage, latent_actions, resolved, single_ckpt

log = logging.getLogger("vlv.pipeline")


class Inverse(Stage):
    """psi, the inverse model, trained on the interaction data; it pseudo-labels the videos' actions."""

    name = "inverse"

    def needs(self, p: Run) -> tuple[str, ...]:
        return ("interaction",)

    def deps(self, p: Run) -> dict[str, Any]:
        return p.trained({"interaction": p.key("interaction"), "inverse": p.by_content("inverse")})

    def build(self, p: Run, out: Path) -> None:
        train_inverse(FrameStore(p.get("interaction")), resolved(p.cfg, "inverse"), p.trainer_cfg(), out,
                      logger=p.loggers("inverse"))


class Latent(Stage):
    """K latent actions learnt from the run's own videos (`actions=latent`): no interaction, no psi."""

    name = "latent"

    def needs(self, p: Run) -> tuple[str, ...]:
        return ("data",)

    def deps(self, p: Run) -> dict[str, Any]:
        if not latent_actions(p.cfg):
            raise ValueError("stage 'latent' needs actions=latent (this run's actions come from psi)")
        return p.trained({"data": p.key("data"), "actions": resolved(p.cfg, "actions")})

    def build(self, p: Run, out: Path) -> None:
        train_latent(FrameStore(p.get("data")), resolved(p.cfg, "actions"), p.trainer_cfg(), out,
                     logger=p.loggers("latent"))


class Detector(Stage):
    """Ours: trained on E_external renders (the COCO stand-in) with true masks. coco_maskrcnn: COCO weights
    from a local file. Either way the directory records its config (detector.json) and the E_test
    evaluation."""

    name = "detector"

    def _trains(self, p: Run) -> bool:
        # `_target_`: train_detector (ours) trains a net here; save_detector_spec (coco_maskrcnn) only
        # records the local weights, which every stage directory does after its detector is in place
        target = get_method(resolved(p.cfg, "detector._target_"))
        if target is not train_detector and target is not save_detector_spec:
            raise ValueError(f"detector._target_={resolved(p.cfg, 'detector._target_')!r}: expected "
                             "vlv.labels.detector.train_detector or vlv.labels.coco.save_detector_spec")
        return target is train_detector

    def deps(self, p: Run) -> dict[str, Any]:
        deps = {**p.world(), "detector": p.by_content("detector")}
        return p.trained(deps) if self._trains(p) else deps

    def build(self, p: Run, out: Path) -> None:
        dcfg, size = resolved(p.cfg, "detector"), int(p.cfg.scale.image_size)
        if self._trains(p):
            train_detector(p.sim.world_seed, int(dcfg["houses"]), int(dcfg["images"]), size, dcfg, out,
                           p.trainer_cfg(), logger=p.loggers("detector"), **p.sim.house_options())
        save_detector_spec(dcfg, out)
        report = evaluate_detector(load_detector_dir(out), p.sim.world_seed, int(dcfg["eval_images"]),
                                   image_size=size, **p.sim.house_options())
        write_atomic(out / "detector_eval.json", json.dumps(report, indent=2, default=float))
        log.info("detector on E_test: %s", {k: v for k, v in report.items() if not isinstance(v, dict)})


class Pretrain(Stage):
    """The learners' trunk pretrained on segmentation of E_external renders (`vlv.labels.pretrain`)."""

    name = "pretrain"

    def _shape(self, p: Run) -> tuple[int, int]:
        model = resolved(p.cfg, "model") or {}
        return trunk_width(model), trunk_layers(model)

    def deps(self, p: Run) -> dict[str, Any]:
        if not p.pretrained():
            raise ValueError("stage 'pretrain' needs pretrain=seg (this run has pretrain=none)")
        width, layers = self._shape(p)
        return p.trained({**p.world(), "pretrain": resolved(p.cfg, "pretrain"), "width": width,
                          "layers": layers})

    def build(self, p: Run, out: Path) -> None:
        pcfg, (width, layers) = resolved(p.cfg, "pretrain"), self._shape(p)
        pretrain_trunk(p.sim.world_seed, int(pcfg["houses"]), int(p.cfg.scale.image_size), width, pcfg, out,
                       p.trainer_cfg(), logger=p.loggers("pretrain"), layers=layers, **p.sim.house_options())


class Labels(Stage):
    """Each frame's action (psi's, the true one with ablation.true_actions, or the latent model's code with
    actions=latent) and reward (the detector's, or the true one)."""

    name = "labels"

    def _actions(self, p: Run) -> str:
        """latent | true | inverse: where the actions come from."""
        true_actions = bool(OmegaConf.select(p.cfg, "ablation.true_actions", default=False))
        if latent_actions(p.cfg):
            if true_actions:
                raise ValueError("ablation.true_actions and actions=latent exclude each other: one action "
                                 "source")
            return "latent"
        return "true" if true_actions else "inverse"

    def _detects(self, p: Run) -> bool:
        return resolved(p.cfg, "reward.source") == "detector"

    def needs(self, p: Run) -> tuple[str, ...]:
        actions = self._actions(p)   # psi's stage is `inverse`, the latent model's `latent`
        return ("data", *(() if actions == "true" else (actions,)),
                *(("detector",) if self._detects(p) else ()))

    def deps(self, p: Run) -> dict[str, Any]:
        actions = self._actions(p)
        deps: dict[str, Any] = {"data": p.key("data"), "reward": resolved(p.cfg, "reward")}
        if actions == "latent":
            deps["latent"] = p.key("latent")
        else:
            deps["true_actions"] = actions == "true"
            if actions == "inverse":
                deps["inverse"] = p.key("inverse")
        if self._detects(p):
            deps["detector"] = p.key("detector")
        return deps

    def build(self, p: Run, out: Path) -> None:
        actions = self._actions(p)
        det = load_detector_dir(p.get("detector")) if self._detects(p) else None
        data, reward = FrameStore(p.get("data")), resolved(p.cfg, "reward")
        if actions == "latent":
            pseudo_label(data, None, reward, det, out, latent_ckpt=p.get("latent"))
        else:
            inv = single_ckpt(p.get("inverse")) if actions == "inverse" else None
            pseudo_label(data, inv, reward, det, out, true_actions=actions == "true")
