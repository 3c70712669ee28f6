"""Find evaluated runs under sweep folders and read what vlv.compare needs: `metrics.json` and the
run's `.hydra/config.yaml` / `.hydra/overrides.yaml` (nothing else)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf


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
    pretrain: str = "none"  # the trunk's start: none (random), seg (`pretrain=seg`), file (a weights file)

    @property
    def kind(self) -> str:
        """'branching' runs report reach fractions; every other run reports navigation metrics."""
        return "branching" if "reach_near" in self.metrics else "nav"


def _read_yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text()) if path.is_file() else None


def _override_value(overrides: list[str], key: str) -> str | None:
    for o in overrides:
        k, _, v = o.lstrip("+~").partition("=")
        if k == key:
            return v
    return None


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
        except Exception:  # an interpolation into something the saved config lacks
            out[key] = value
    return out


def _resolved(cfg: DictConfig, key: str, default: Any = None) -> Any:
    """`key` of the saved (unresolved) config with its interpolations resolved, such as an RL row's
    `model.frames: ${model.budget.${scale.name}}`; `default` when absent. An interpolation that cannot be
    resolved is an error naming the key, never a silent 0."""
    try:
        return OmegaConf.select(cfg, key, default=default, throw_on_resolution_failure=True)
    except Exception as e:
        raise ValueError(f"cannot resolve {key} in the saved config: {e}") from e


def load_run(metrics_path: Path) -> Run:
    """Read one run from its metrics.json and the Hydra files beside it."""
    run_dir = metrics_path.parent
    metrics = json.loads(metrics_path.read_text())
    overrides = _read_yaml(run_dir / ".hydra" / "overrides.yaml") or []
    config = _read_yaml(run_dir / ".hydra" / "config.yaml") or {}
    experiment = config.get("experiment_name") or _override_value(overrides, "experiment") or run_dir.name
    pretrain = (config.get("pretrain") or {}).get("name") or "none"
    if pretrain == "none" and (config.get("model") or {}).get("pretrained_path"):
        pretrain = "file"  # a trunk from a weights file (model.pretrained_path)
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
    )


def collect(dirs: list[Path]) -> list[Run]:
    """Every run with a metrics.json under the given folders, in a stable order. A run repeated with the
    same experiment, ablation, initialisation, learner and seed (a rerun) counts once: the newest
    metrics.json wins, so a rerun never narrows an interval by counting the same episodes twice."""
    newest: dict[tuple[str, str, str, str | None, int], tuple[float, Run]] = {}
    for d in dirs:
        d = Path(d)
        if not d.exists():
            raise FileNotFoundError(f"no such sweep folder: {d}")
        for p in sorted(d.rglob("metrics.json")):
            run = load_run(p)
            key = (run.experiment, run.ablation, run.pretrain, run.learner, run.seed)
            mtime = p.stat().st_mtime
            if key not in newest or mtime >= newest[key][0]:
                newest[key] = (mtime, run)
    return sorted((r for _, r in newest.values()), key=lambda r: str(r.path))
