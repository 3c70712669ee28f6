"""Picklable agent factories: what each evaluation worker process calls to build its own agent."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vlv.nav.agents import HierarchicalAgent
from vlv.nav.oracle_values import OracleValueFunction, TrueDetector
from vlv.nav.stopping import StopCriterion


def load_value_fn(spec: str | None) -> Any:
    """None / "none" -> None; "oracle" -> OracleValueFunction; anything else a checkpoint path."""
    if spec is None or spec == "none":
        return None
    if spec == "oracle":
        return OracleValueFunction()
    from vlv.learn.value_fn import load_value_function

    return load_value_function(spec)


def load_detector_spec(spec: str | None) -> Any:
    """None / "none" -> None; "true" -> TrueDetector (segmentation); anything else a checkpoint path."""
    if spec is None or spec == "none":
        return None
    if spec == "true":
        return TrueDetector()
    from vlv.labels.detector import load_detector

    return load_detector(spec)


@dataclass
class AgentFactory:
    """Builds a `HierarchicalAgent` from paths (loaded inside the calling process).

    `value_fn`: checkpoint path, "oracle" or None; `detector`: checkpoint path, "true" or None;
    `thresholds`: per-class d_c (None: no stop criterion; the agent then never stops by itself).
    """

    nav: dict[str, Any]
    value_fn: str | None = None
    detector: str | None = None
    thresholds: dict[str, float] | float | None = None
    tau: float = 0.75
    seed: int = 0
    keep_images: bool = False

    def __call__(self) -> HierarchicalAgent:
        nav = dict(self.nav)
        value_fn = load_value_fn(self.value_fn) if float(nav.get("l1", 1.0)) != 0 else None
        detector = load_detector_spec(self.detector)
        stop = StopCriterion(self.thresholds, self.tau) if self.thresholds is not None and detector else None
        return HierarchicalAgent(value_fn, detector, nav, stop, seed=self.seed, keep_images=self.keep_images)
