"""Typed checks of a composed config, run before any stage starts.

Hydra already rejects unknown groups, options and keys (configs are struct). This module rejects bad
*values* (a negative size, an unknown class name, a probability above 1) with a message naming the key,
so a sweep fails at its start, not an hour in. `compose_default` and `load_run_config` give the commands
that act on a run (vlv.evaluate, vlv.studies.probe) the config it ran with, rather than flags that
re-declare it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from vlv.sim.classes import TARGET_CLASSES


class ConfigError(ValueError):
    """A config value that cannot be used; the message names the key."""


def _positive_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v > 0


def _non_negative_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _probability(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and 0.0 <= float(v) <= 1.0


def _non_negative(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and float(v) >= 0.0


def _positive(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and float(v) > 0.0


def _one_of(*options: str | int) -> Callable[[Any], bool]:
    def check(v: Any) -> bool:
        return v in options

    check.__doc__ = f"one of {options}"
    return check


def _class_list(v: Any) -> bool:
    return isinstance(v, list | tuple) and all(c in TARGET_CLASSES for c in v)


# (key, check, what is expected). Keys absent from a config are skipped: not every run has every group.
RULES: list[tuple[str, Callable[[Any], bool], str]] = [
    ("seed", _non_negative_int, "an integer >= 0"),
    ("sim.world_seed", _non_negative_int, "an integer >= 0"),
    ("torch_threads", lambda v: v is None or _positive_int(v), "null or a positive integer"),
    ("sim.renderer", _one_of("tiny", "egl"), "'tiny' or 'egl'"),
    ("sim.grid_resolution", _positive, "a positive number of metres"),
    ("sim.one_finish", _probability, "a probability in [0, 1]"),
    ("sim.style", _one_of("v1", "v2"), "'v1' or 'v2' (vlv.sim.decor)"),
    ("scale.image_size", _positive_int, "a positive integer (pixels)"),
    ("scale.houses.train", _positive_int, "a positive integer"),
    ("scale.houses.test", _positive_int, "a positive integer"),
    ("scale.houses.video", _positive_int, "a positive integer"),
    ("scale.houses.external", _positive_int, "a positive integer"),
    ("scale.net.arch", _one_of("small", "paper"), "'small' or 'paper'"),
    ("scale.interaction_frames", _positive_int, "a positive integer"),
    ("scale.tours_per_house", _positive_int, "a positive integer"),
    ("scale.walkthrough.videos", _positive_int, "a positive integer"),
    ("scale.walkthrough.seconds", _positive, "a positive number of seconds"),
    ("scale.inverse.steps", _positive_int, "a positive integer"),
    ("scale.inverse.batch", _positive_int, "a positive integer"),
    ("scale.detector.images", _positive_int, "a positive integer"),
    ("scale.detector.steps", _positive_int, "a positive integer"),
    ("scale.learner.steps", _positive_int, "a positive integer"),
    ("scale.learner.batch", _positive_int, "a positive integer"),
    ("scale.bc.steps", _positive_int, "a positive integer"),
    ("scale.bc.batch", _positive_int, "a positive integer"),
    ("scale.test_episodes", _positive_int, "a positive integer"),
    ("scale.calib_episodes", _positive_int, "a positive integer"),
    ("scale.max_steps", _positive_int, "a positive integer"),
    ("dataset.noise_prob", _probability, "a probability in [0, 1]"),
    ("dataset.sample_every_s", _positive, "a positive number of seconds"),
    ("reward.quantile", _probability, "a fraction in [0, 1]"),
    ("reward.rule", _one_of("top_detections", "fixed", "top_frames"),
     "'top_detections' (the paper's), 'fixed' or 'top_frames'"),
    ("reward.fires_at", _probability, "a detector score in [0, 1]"),
    ("reward.thresholds", lambda v: isinstance(v, list) and len(v) == 5 and all(_probability(t) for t in v),
     "five detector scores in [0, 1], one per class"),
    ("model.gamma", _probability, "a discount in [0, 1]"),
    ("model.lr", _positive, "a positive learning rate"),
    ("model.views", _one_of(1, 4), "1 (one view) or 4 (360-degree panorama)"),
    ("model.fusion", _one_of("early", "late"), "'early' or 'late' (where 4 views join)"),
    ("model.trunk", _one_of("finetune", "frozen"), "'finetune' (end to end) or 'frozen' (the trunk fixed)"),
    ("model.frames", _positive_int, "a positive number of environment frames"),
    ("model.n_envs", _positive_int, "a positive integer"),
    ("model.sensors", _one_of("rgbd", "rgb", "depth"), "'rgbd', 'rgb' or 'depth'"),
    ("model.reward", _one_of("sparse", "dense"), "'sparse' or 'dense'"),
    ("model.snapshots", lambda v: isinstance(v, list) and all(_positive_int(s) for s in v),
     "a list of positive step numbers"),
    ("model.return_bound", lambda v: isinstance(v, bool), "true or false"),
    ("model.n_step", _positive_int, "a positive integer (1: the paper's one-step target)"),
    ("pretrain.name", _one_of("none", "seg"), "'none' or 'seg'"),
    ("pretrain.images", _positive_int, "a positive integer"),
    ("pretrain.steps", _positive_int, "a positive integer"),
    ("pretrain.batch", _positive_int, "a positive integer"),
    ("pretrain.eval_images", _non_negative_int, "an integer >= 0"),
    ("nav.l1", _non_negative, "a weight >= 0"),
    ("nav.l2", _non_negative, "a weight >= 0"),
    ("nav.l3", _non_negative, "a weight >= 0"),
    ("nav.k", _positive_int, "a positive integer"),
    ("eval.tau", _probability, "a detector score in [0, 1]"),
    ("eval.workers", _positive_int, "a positive integer"),
    ("eval.classes", lambda v: _class_list(v) and len(v) > 0,
     f"a non-empty list of class names from {TARGET_CLASSES}"),
    ("eval.episodes", _positive_int, "a positive number of episodes"),
    ("eval.calib_episodes", _positive_int, "a positive number of episodes"),
    ("eval.max_steps", _positive_int, "a positive number of steps"),
    ("eval.bootstrap", _positive_int, "a positive number of resamples"),
    ("eval.split", _one_of("train", "test", "video"), "'train', 'test' or 'video'"),
    ("eval.step_policy", _one_of("sample", "greedy"), "'sample' or 'greedy'"),
    ("eval.spl_reference", _one_of("nearest_instance", "success_boundary"),
     "'nearest_instance' or 'success_boundary'"),
]


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError naming every key whose value is unusable, or that a schema (vlv.schema)
    requires and no YAML file set (`???`)."""
    problems = [f"{key} is not set (`???`): its conf/ file or the experiment must give it"
                for key in sorted(OmegaConf.missing_keys(cfg))]
    for key, check, expected in RULES:
        value = OmegaConf.select(cfg, key, default="__absent__", throw_on_missing=False)
        if isinstance(value, str) and value == "__absent__":
            continue
        if OmegaConf.is_config(value):
            value = OmegaConf.to_container(value, resolve=True)
        if not check(value):
            problems.append(f"{key}={value!r} is invalid: expected {expected}")
    problems += _accelerator_problems(cfg)
    if problems:
        raise ConfigError("bad config value(s):\n  " + "\n  ".join(problems))


def _accelerator_problems(cfg: DictConfig) -> list[str]:
    """`trainer.accelerator` naming a device this machine lacks (gpu/cuda without CUDA, mps without
    MPS): caught here, before a stage makes its `.partial` folder and Lightning fails inside it."""
    acc = OmegaConf.select(cfg, "trainer.accelerator", default=None)
    if not isinstance(acc, str) or acc.lower() not in ("gpu", "cuda", "mps"):
        return []
    import torch

    if acc.lower() == "mps":
        if torch.backends.mps.is_available():
            return []
        return [f"trainer.accelerator={acc!r} is invalid: this machine has no MPS device "
                "(use trainer.accelerator=cpu or auto)"]
    if torch.cuda.is_available() or (acc.lower() == "gpu" and torch.backends.mps.is_available()):
        return []
    return [f"trainer.accelerator={acc!r} is invalid: torch sees no CUDA GPU on this machine "
            "(use trainer.accelerator=cpu or auto)"]


def rebuild_stages(cfg: DictConfig, known: Sequence[str]) -> list[str]:
    """The stage names `rebuild` lists (none when unset), checked against `known` (vlv.pipeline's
    STAGES, which this layer cannot import); a ConfigError names a bad value."""
    raw = OmegaConf.select(cfg, "rebuild", default=None)
    if raw is None:
        return []
    names = OmegaConf.to_container(raw, resolve=True) if OmegaConf.is_config(raw) else raw
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ConfigError(f"rebuild={names!r} is invalid: expected a list of stage names, "
                          "e.g. rebuild=[learner]")
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigError(f"rebuild={names!r} is invalid: unknown stage(s) {unknown}; "
                          f"expected some of {list(known)}")
    return list(names)


def compose_default(overrides: Sequence[str] = ()) -> DictConfig:
    """`conf/train.yaml` composed with `overrides`, as `vlv.train` would."""
    from hydra import compose, initialize_config_dir

    from vlv.paths import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("train", overrides=list(overrides))


def load_run_config(run: str | Path) -> DictConfig:
    """The config a run folder ran with (`resolved_config.yaml`, which vlv.train writes, else Hydra's
    `.hydra/config.yaml`), laid over today's defaults for its model and nav, so a run written before a
    key existed still has every key (and the `_target_`s) a command builds from."""
    run = Path(run)
    path = run / "resolved_config.yaml"
    if not path.is_file():
        path = run / ".hydra" / "config.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"run config not found: {path} (nor resolved_config.yaml beside it)")
    run_cfg = OmegaConf.load(path)
    base = compose_default([f"model={OmegaConf.select(run_cfg, 'model.name', default='none')}",
                            f"nav={OmegaConf.select(run_cfg, 'nav.name', default='vlv')}"])
    merged = OmegaConf.merge(OmegaConf.to_container(base), run_cfg)
    assert isinstance(merged, DictConfig)
    return merged
