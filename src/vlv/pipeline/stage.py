"""What a pipeline stage is: a small object that declares what it needs and how it builds.

    class Inverse(Stage):
        name = "inverse"
        def needs(self, p): return ("interaction",)                 # built first, in this order
        def deps(self, p): return p.trained({"interaction": p.key("interaction"), ...})   # its key
        def build(self, p, out): train_inverse(FrameStore(p.get("interaction")), ..., out)

A stage's key is `stage_key({"version": <its STAGE_VERSIONS number>, **deps})`: its resolved config and
the keys of the stages it reads, computed from the config alone (`Pipeline.key`), so a key is known before
anything is built. `vlv.pipeline.stages` lists the stages and runs them; the stage classes live by what they
make: `source_stages` (interaction, walkthrough, data), `label_stages` (inverse, latent, detector, pretrain,
labels), `learner_stages` (learner, branching), `evaluation` (calibrate, evaluate).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, cast

from omegaconf import DictConfig, OmegaConf

from vlv.sim.sim_config import SimConfig


class Run(Protocol):
    """What a stage reads of the run it belongs to (`vlv.pipeline.stages.Pipeline` is the one)."""

    cfg: DictConfig
    run_dir: Path
    cache_dir: Path
    sim: SimConfig

    def key(self, name: str) -> str: ...          # another stage's key, from the config
    def get(self, name: str) -> Path: ...         # another stage's artifact, built if need be
    def world(self) -> dict[str, Any]: ...        # the sim and image size, in every world-rendering key
    def loggers(self, stage: str) -> list[Any]: ...
    def trainer_cfg(self) -> dict[str, Any]: ...
    def trained(self, deps: dict[str, Any]) -> dict[str, Any]: ...   # deps + the trainer's settings
    def by_content(self, key: str) -> Any: ...    # a config subtree with weights files named by sha256
    def dataset_cfg(self, name: str) -> dict[str, Any]: ...
    def build_source(self, ds: dict[str, Any], out: Path, **kw: Any) -> None: ...
    def pretrained(self) -> bool: ...
    def trunk_pretrained(self) -> bool: ...
    def pretrained_cfg(self) -> DictConfig: ...
    def derived(self, **subtrees: Any) -> Run: ...


class Stage:
    """One step of a run. Cached stages give `deps` (what their key holds) and `build(p, out)` (write the
    artifact into `out`); the rest (`cached = False`) give `run(p)`, which writes into the run directory."""

    name: str = ""          # its name in `stages`, `prefetch`, `rebuild` and STAGE_VERSIONS
    cached: bool = True

    def needs(self, p: Run) -> tuple[str, ...]:
        """The stages whose artifacts this one reads, built (or found) before it, in this order."""
        return ()

    def cache_name(self, p: Run) -> str:
        """Its folder under the cache (`data` is `data_<source>`)."""
        return self.name

    def deps(self, p: Run) -> dict[str, Any]:
        """What its key holds; raises ValueError when this run's config cannot have the stage."""
        raise NotImplementedError

    def build(self, p: Run, out: Path) -> None:
        raise NotImplementedError

    def run(self, p: Run) -> Path:
        raise NotImplementedError


def resolved(cfg: DictConfig, key: str) -> Any:
    """The resolved plain-Python value at `key` (None when absent)."""
    v = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v


def replaced(cfg: DictConfig, **subtrees: Any) -> DictConfig:
    """A resolved copy of `cfg` with the given top-level subtrees replaced."""
    out = cast(DictConfig, OmegaConf.create(OmegaConf.to_container(cfg, resolve=True)))  # from a DictConfig
    for key, value in subtrees.items():
        out[key] = value
    return out


def latent_actions(cfg: DictConfig) -> bool:
    """Whether a run's actions are latent actions learnt from its videos (`actions=latent`, LAQ) rather than
    psi's labels (`actions` absent or `inverse`)."""
    return OmegaConf.select(cfg, "actions.source", default="inverse") == "latent"


def uses_pretrain(cfg: DictConfig) -> bool:
    """Whether a run's trunk learners start from the pretrain stage (`pretrain` is not `none`)."""
    return OmegaConf.select(cfg, "pretrain.name", default="none") != "none"


def single_ckpt(d: Path) -> Path:
    """The single checkpoint in a stage directory."""
    found = sorted(Path(d).glob("*.ckpt"))
    if not found:
        raise FileNotFoundError(f"no checkpoint in {d}")
    return found[0]
