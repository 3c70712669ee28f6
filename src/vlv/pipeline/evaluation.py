"""The stages that navigate: calibration of the stop threshold and the ObjectGoal evaluation on E_test
(`vlv.evaluate.eval_stages` does the work)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vlv.evaluate.eval_stages import calibrate_run, evaluate_run
from vlv.pipeline.stage import Run, Stage, resolved
from vlv.tracking import log_summary

# The `eval` keys that calibration does not read, left out of its key: how many workers run the episodes
# (serial and parallel give the same episodes), and what only the E_test evaluation reads.
EVAL_ONLY = ("workers", "episodes", "split", "classes", "stop", "bootstrap", "pictures")


def _learned(p: Run) -> bool:
    """Whether the run's policy has a learner (model is not `none`)."""
    return resolved(p.cfg, "model.name") != "none"


class Calibrate(Stage):
    """The stop threshold and navigation settings fitted on calibration episodes (`scale.calib_episodes`)."""

    name = "calibrate"

    def needs(self, p: Run) -> tuple[str, ...]:
        return (*(("learner",) if _learned(p) else ()), "detector")

    def deps(self, p: Run) -> dict[str, Any]:
        return {
            **p.world(),
            "nav": p.by_content("nav"),
            "eval": {k: v for k, v in resolved(p.cfg, "eval").items() if k not in EVAL_ONLY},
            "learner": p.key("learner") if _learned(p) else None,
            "detector": p.key("detector"),
            "seed": int(p.cfg.seed),
        }

    def build(self, p: Run, out: Path) -> None:
        calibrate_run(p.cfg, p.get("learner") if _learned(p) else None, p.get("detector"), out)


class Evaluate(Stage):
    """Not cached: the E_test episodes, written as metrics.json (and pictures) into the run directory."""

    name = "evaluate"
    cached = False

    def run(self, p: Run) -> Path:
        from lightning.fabric.utilities.seed import seed_everything

        calib = p.get("calibrate") if "calibrate" in p.cfg.stages else None
        learner, detector = p.get("learner") if _learned(p) else None, p.get("detector")
        seed_everything(int(p.cfg.seed), workers=True, verbose=False)  # whatever was built before
        metrics = evaluate_run(p.cfg, learner, detector, calib, p.run_dir)
        log_summary(p.cfg, p.run_dir, metrics)
        return p.run_dir
