"""Find evaluated runs under sweep folders and read what vlv.compare needs: `metrics.json` and the
run's `.hydra/config.yaml` / `.hydra/overrides.yaml` (nothing else)."""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError, MissingMandatoryValue

from vlv.labels.pretrain import takes_trunk

# What reading a value of a saved config can expectedly raise: an interpolation into something the saved
# config lacks, or a value left `???`. Anything else is a bug and propagates.
_UNREADABLE = (InterpolationResolutionError, MissingMandatoryValue)


@dataclass
class Run:
    """One evaluated run: where it is, what it was, and its metrics."""

    path: Path
    experiment: str
    ablation: str
    seed: int
    learner: str | None
    metrics: dict[str, Any]
    overrides: list[str] = field(default_factory=list)
    table: dict[str, Any] = field(default_factory=dict)
    active_frames: int = 0
    pretrain: str = "seg"  # the trunk's start: seg (the default), none (random), file (a weights file)
    options: str = ""  # the run's result-changing overrides (`_set_options`), e.g. "model.tau=0.01"
    config: Any = None  # the saved config (OmegaConf, unresolved), to read option values from

    @property
    def variant(self) -> str:
        """What sets this run apart from its experiment and ablation as written: a trunk start other than
        the default pretrained one, and the options; "" for a plain run. Runs pool only with runs of the
        same variant."""
        parts = ([f"pretrain={self.pretrain}"] if self.pretrain != DEFAULT_TRUNK else []) + (
            [self.options] if self.options else [])
        return ", ".join(parts)

    @property
    def kind(self) -> str:
        """'branching' runs report reach fractions; every other run reports navigation metrics."""
        return "branching" if "reach_near" in self.metrics else "nav"


# conf/train.yaml: learners start from the pretrained trunk, as the paper's from ImageNet
DEFAULT_TRUNK = "seg"


def _has_trunk(model: dict[str, Any]) -> bool:
    """Whether the trunk's start can change a run's result: a learner with a ResNet trunk, or BC + RL,
    which starts from a BC policy with one."""
    return takes_trunk(model) or (model.get("name") == "ppo" and model.get("init") == "bc")


def _read_yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text()) if path.is_file() else None


def _override_value(overrides: list[str], key: str) -> str | None:
    for o in overrides:
        k, _, v = o.lstrip("+~").partition("=")
        if k == key:
            return v
    return None


# Overrides that say which row and seed a run is, or where and how it ran, rather than what it computed.
_NOT_OPTIONS = ("experiment", "ablation", "seed", "sweep", "pretrain", "model.pretrained_path", "prefetch")
_NOT_OPTION_PREFIXES = ("hydra", "paths", "logger", "trainer")


def _option_overrides(overrides: list[str]) -> dict[str, str]:
    """{key: override} of the overrides that can change a run's result. Left out: the row and seed keys,
    the trunk's start (its own tag), and where and how a run ran (`hydra.*`, `paths.*`, `logger`,
    `trainer.*`, worker counts, `prefetch`)."""
    keep = {}
    for o in overrides:
        key = o.lstrip("+~").partition("=")[0]
        if key in _NOT_OPTIONS or key.split(".")[0] in _NOT_OPTION_PREFIXES:
            continue
        if key.rsplit(".", 1)[-1] in ("workers", "num_workers", "progress"):
            continue
        keep[key] = o.lstrip("+")
    return keep


class _Unreadable:
    """A value that could not be read. Equal only to itself, so a run whose option cannot be read is
    never taken to repeat another run's value (which would pool two rows that may differ)."""

    def __init__(self, key: str, error: Exception) -> None:
        self.key, self.error = key, error

    def __repr__(self) -> str:
        return f"<{self.key}: {type(self.error).__name__}>"


def _value(run: Run, key: str) -> Any:
    try:
        return cast(dict[str, Any], OmegaConf.to_container(OmegaConf.create({"v": OmegaConf.select(
            run.config, key, default=None, throw_on_resolution_failure=True)}), resolve=True))["v"]
    except _UNREADABLE as e:
        return _Unreadable(key, e)


def _set_options(runs: list[Run]) -> None:
    """Fill in each run's `options`: its option overrides, sorted and comma-joined, less those that leave
    the value where a run of the same experiment and ablation without that override has it (a
    `scale.walkthrough.seconds=180` that repeats the default does not split a row). So a sweep over
    `model.return_bound=true,false` gives two rows, never one pooled row."""
    by_row: dict[tuple[str, str], list[Run]] = defaultdict(list)
    for r in runs:
        by_row[(r.experiment, r.ablation)].append(r)
    for group in by_row.values():
        options = [_option_overrides(r.overrides) for r in group]          # parsed once per run
        for r, own in zip(group, options, strict=True):
            keep = []
            for key, override in own.items():
                plain = [_value(o, key) for o, theirs in zip(group, options, strict=True)
                         if key not in theirs]
                if not plain or _value(r, key) not in plain:
                    keep.append(override)
            r.options = ", ".join(sorted(keep))


def _table(config: dict[str, Any], cfg: DictConfig) -> dict[str, Any]:
    """The run's `table` block with interpolations such as `${ablation.name}` resolved against its config
    (`cfg`, the saved config as OmegaConf: Hydra saves it unresolved); a value that cannot be resolved is
    kept as written."""
    table = config.get("table") or {}
    if not isinstance(table, dict):
        return {}
    out = {}
    for key, value in table.items():
        try:
            out[key] = OmegaConf.select(cfg, f"table.{key}", throw_on_resolution_failure=True)
        except _UNREADABLE:  # kept as written: a label, not a value rows are told apart by
            out[key] = value
    return out


def _resolved(cfg: DictConfig, key: str, default: Any = None) -> Any:
    """`key` of the saved (unresolved) config with its interpolations resolved, such as an RL row's
    `model.frames: ${vlv_rl_frames:...}` (older runs: `${model.budget.${scale.name}}`); `default` when
    absent. An interpolation that cannot be resolved is an error naming the key, never a silent 0."""
    try:
        return OmegaConf.select(cfg, key, default=default, throw_on_resolution_failure=True)
    except _UNREADABLE as e:
        raise ValueError(f"cannot resolve {key} in the saved config: {e}") from e


def load_run(metrics_path: Path) -> Run:
    """Read one run from its metrics.json and the Hydra files beside it."""
    run_dir = metrics_path.parent
    metrics = json.loads(metrics_path.read_text())
    overrides = _read_yaml(run_dir / ".hydra" / "overrides.yaml") or []
    config = _read_yaml(run_dir / ".hydra" / "config.yaml") or {}
    experiment = config.get("experiment_name") or _override_value(overrides, "experiment") or run_dir.name
    pretrain = (config.get("pretrain") or {}).get("name") or "none"  # runs older than the option: random
    if pretrain == "none" and (config.get("model") or {}).get("pretrained_path"):
        pretrain = "file"  # a trunk from a weights file (model.pretrained_path)
    if not _has_trunk(config.get("model") or {}):
        pretrain = DEFAULT_TRUNK  # no trunk to start: the option changes nothing, so it splits no row
    ablation = (config.get("ablation") or {}).get("name") or _override_value(overrides, "ablation") or "none"
    seed = int(config.get("seed", _override_value(overrides, "seed") or 0))
    model = config.get("model") or {}
    stages = config.get("stages") or []
    uses_interaction = "inverse" in stages and not (config.get("ablation") or {}).get("true_actions", False)
    cfg = OmegaConf.create(config)  # once per run, for every interpolation read below
    active = int(_resolved(cfg, "scale.interaction_frames", 0)) if uses_interaction else 0
    if model.get("name") == "ppo":  # RL: every environment frame is active interaction
        active += int(_resolved(cfg, "model.frames", 0))
    return Run(
        path=run_dir,
        experiment=str(experiment),
        ablation=str(ablation),
        seed=seed,
        learner=metrics.get("learner") or model.get("name"),
        metrics=metrics,
        overrides=list(overrides),
        table=_table(config, cfg),
        active_frames=active,
        pretrain=str(pretrain),
        config=cfg,
    )


def collect(dirs: list[Path]) -> list[Run]:
    """Every run with a metrics.json under the given folders, in a stable order. A run repeated with the
    same experiment, ablation, variant (`Run.variant`), learner and seed (a rerun) counts once: the newest
    metrics.json wins, so a rerun never narrows an interval by counting the same episodes twice."""
    runs: list[tuple[float, Run]] = []
    for d in dirs:
        d = Path(d)
        if not d.exists():
            raise FileNotFoundError(f"no such sweep folder: {d}")
        runs += [(p.stat().st_mtime, load_run(p)) for p in sorted(d.rglob("metrics.json"))]
    _set_options([r for _, r in runs])
    newest: dict[tuple[str, str, str, str | None, int], tuple[float, Run]] = {}
    for mtime, run in runs:
        key = (run.experiment, run.ablation, run.variant, run.learner, run.seed)
        if key not in newest or mtime >= newest[key][0]:
            newest[key] = (mtime, run)
    return sorted((r for _, r in newest.values()), key=lambda r: str(r.path))
