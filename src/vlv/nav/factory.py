"""Picklable agent factories: what each evaluation worker process calls to build its own agent."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vlv.labels.coco import load_detector_dir
from vlv.learn.bc import load_bc_policy
from vlv.learn.value_fn import load_value_function
from vlv.nav.agents import HierarchicalAgent, StepStopAgent
from vlv.nav.oracle_values import OracleValueFunction, TrueDetector
from vlv.nav.params import NavParams, nav_params
from vlv.nav.stopping import StopCriterion


def load_value_fn(spec: str | None, oracle_gamma: float | None = None) -> Any:
    """None / "none" -> None; "oracle" -> OracleValueFunction with discount `oracle_gamma`
    (`eval.oracle_gamma`; required then); anything else a checkpoint path."""
    if spec is None or spec == "none":
        return None
    if spec == "oracle":
        if oracle_gamma is None:
            raise ValueError("value_fn='oracle' needs its discount (eval.oracle_gamma)")
        return OracleValueFunction(gamma=float(oracle_gamma))
    return load_value_function(spec)


def load_detector_spec(spec: str | None) -> Any:
    """None / "none" -> None; "true" -> TrueDetector (segmentation); anything else a detector-stage
    directory (ours or COCO Mask R-CNN) or a checkpoint path."""
    if spec is None or spec == "none":
        return None
    if spec == "true":
        return TrueDetector()
    return load_detector_dir(spec)


@dataclass
class AgentFactory:
    """Builds a `HierarchicalAgent` from paths (loaded inside the calling process).

    `value_fn`: checkpoint path, "oracle" or None; `detector`: checkpoint path, "true" or None;
    `thresholds`: per-class d_c (None: no stop criterion; the agent then never stops by itself);
    `oracle_gamma`: the oracle's discount when `value_fn` is "oracle" (`eval.oracle_gamma`).
    """

    nav: NavParams
    value_fn: str | None = None
    detector: str | None = None
    thresholds: dict[str, float] | float | None = None
    tau: float = 0.75
    seed: int = 0
    keep_images: bool = False
    oracle_gamma: float | None = None

    def __call__(self) -> HierarchicalAgent:
        nav = nav_params(self.nav)
        value_fn = load_value_fn(self.value_fn, self.oracle_gamma) if nav.l1 != 0 else None
        detector = load_detector_spec(self.detector)
        stop = StopCriterion(self.thresholds, self.tau) if self.thresholds is not None and detector else None
        return HierarchicalAgent(value_fn, detector, nav, stop, seed=self.seed, keep_images=self.keep_images)


@dataclass
class StepPolicyFactory:
    """Builds a step-level policy (behaviour cloning) with the stop criterion checked at every step.

    `kind` "bc": `vlv.learn.bc.load_bc_policy(path)`, with its own STOP masked (it never ends an
    episode here), greedy or, with `sample`, sampling its action distribution. Without `thresholds`
    (Oracle Stop only) the policy runs alone; with them it is wrapped in `StepStopAgent` (S1).
    """

    path: str
    kind: str = "bc"
    detector: str | None = None
    thresholds: dict[str, float] | float | None = None
    tau: float = 0.75
    sample: bool = False
    seed: int = 0

    def __call__(self) -> Any:
        if self.kind != "bc":
            raise ValueError(f"StepPolicyFactory: unknown policy kind {self.kind!r}; expected 'bc'")
        policy = load_bc_policy(self.path, sample=self.sample, moves_only=True, seed=self.seed)
        detector = load_detector_spec(self.detector)
        if self.thresholds is None or detector is None:
            return policy
        return StepStopAgent(policy, detector, StopCriterion(self.thresholds, self.tau))
