"""The stages that learn: a value learner (Double DQN and the other offline learners, BC, strong
supervision) on the data and its labels, end-to-end RL by interaction (PPO, optionally from BC), and the
branching experiment in its own world."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vlv.learn.learner_stage import train_value_learner
from vlv.pipeline.stage import Run, Stage, resolved
from vlv.rl.ppo import train_ppo_stage
from vlv.studies.branching.experiment import run_branching

# PPO artifacts since their sha256 is recorded (vlv.rl.agent.load_ppo refuses older ones): in the key, so
# an older cached policy is rebuilt once rather than refused.
PPO_FORMAT = 2


def _model(p: Run) -> dict[str, Any]:
    return resolved(p.cfg, "model")


class ValueLearner(Stage):
    """An offline learner on `data` (and its `labels`, but strong supervision reads true values), its trunk
    started from `pretrain` when the run has one. strong_vlv adds the Q-learning loss on pseudo-labelled V_yt,
    the very data and labels the vlv_yt row builds."""

    name = "learner"

    def _vlv_yt(self, p: Run) -> Run | None:
        return p.derived(dataset=p.dataset_cfg("yt")) if _model(p)["name"] == "strong_vlv" else None

    def needs(self, p: Run) -> tuple[str, ...]:
        labelled = () if _model(p)["name"] == "strong" else ("labels",)
        return ("data", *(("pretrain",) if p.trunk_pretrained() else ()), *labelled)

    def deps(self, p: Run) -> dict[str, Any]:
        name = _model(p)["name"]
        if name == "none":
            raise ValueError("model=none has no learner stage; remove 'learner' from `stages`")
        pretrained = p.trunk_pretrained()   # first: it refuses pretrain=seg beside a weights file
        deps = p.trained({"model": p.by_content("model"), "seed": int(p.cfg.seed), "data": p.key("data")})
        if pretrained:
            deps["pretrain"] = p.key("pretrain")
        if name != "strong":
            deps["labels"] = p.key("labels")
        yt = self._vlv_yt(p)
        if yt is not None:
            deps["vlv_data"], deps["vlv_labels"] = yt.key("data"), yt.key("labels")
        return deps

    def build(self, p: Run, out: Path) -> None:
        labels = p.get("labels") if _model(p)["name"] != "strong" else None
        yt = self._vlv_yt(p)
        extra = {"vlv_data_dir": yt.get("data"), "vlv_labels_dir": yt.get("labels")} if yt else {}
        train_value_learner(p.pretrained_cfg(), p.get("data"), labels, out, p.loggers("learner"), **extra)


class PPO(Stage):
    """End-to-end RL by direct interaction; `model.init=bc` starts it from the BC learner (BC+RL), whose
    stage is the one the bc row builds. An RGB ResNet encoder otherwise starts from the pretrained trunk."""

    name = "learner"

    def _bc(self, p: Run) -> Run | None:
        model = _model(p)
        return p.derived(model=model["bc"]) if model.get("init") == "bc" else None

    def needs(self, p: Run) -> tuple[str, ...]:
        return ("pretrain",) if p.trunk_pretrained() else ()

    def deps(self, p: Run) -> dict[str, Any]:
        pretrained = p.trunk_pretrained()   # first: it refuses pretrain=seg beside a weights file
        deps: dict[str, Any] = {"model": p.by_content("model"), "format": PPO_FORMAT, "seed": int(p.cfg.seed),
                                **p.world(), "houses": resolved(p.cfg, "scale.houses")}
        if pretrained:
            deps["pretrain"] = p.key("pretrain")
        bc = self._bc(p)
        if bc is not None:
            deps["bc"] = bc.key("learner")
        return deps

    def build(self, p: Run, out: Path) -> None:
        bc = self._bc(p)
        train_ppo_stage(p.pretrained_cfg(), out, p.loggers("learner"), bc.get("learner") if bc else None)


def learner_stage(p: Run) -> Stage:
    """The `learner` stage of this run: PPO for model=ppo, a value learner otherwise."""
    return PPO() if _model(p)["name"] == "ppo" else ValueLearner()


class Branching(Stage):
    """The branching experiment: its own small world, trained and probed in the run directory."""

    name = "branching"
    cached = False

    def run(self, p: Run) -> Path:
        run_branching(p.cfg, p.run_dir)
        return p.run_dir
