"""`python -m vlv.train +experiment=NAME`: run every stage an experiment needs, end to end.

`train(cfg)` is the plain function; `main` is the thin Hydra entry that returns the metric a sweeper
optimises (oracle-stop SPL).
"""

from __future__ import annotations

import json
import logging
import traceback
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from vlv.compare.rows import register_resolvers
from vlv.config import rebuild_stages, validate
from vlv.console import quiet_console
from vlv.evaluate.results import retire_metrics
from vlv.fileio import write_atomic
from vlv.paths import register_run_dir_resolver, route_caches
from vlv.sweep_report import FAILED
from vlv.threads import pinned_threads

log = logging.getLogger("vlv.train")


def run_dir_of(cfg: DictConfig) -> Path:
    """The run's output directory: `paths.output_dir`, else Hydra's run directory."""
    if cfg.paths.get("output_dir"):
        return Path(cfg.paths.output_dir).resolve()
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def train(cfg: DictConfig, run_dir: Path | None = None) -> dict[str, Any]:
    """Run the stages listed in `cfg.stages` (and what they depend on); return the run's metrics."""
    # Deferred, with lightning: the pipeline imports every stage's packages (lightning, torchvision, sb3),
    # which `--help` and Hydra's own config errors need not wait for (about 3 s instead of 6 s on 2 cores).
    from lightning.pytorch import seed_everything

    from vlv.pipeline.prefetch import Prefetch, prefetch_stages
    from vlv.pipeline.projection import paper_cpu_warning
    from vlv.pipeline.stages import STAGES, Pipeline

    validate(cfg)
    if warning := paper_cpu_warning(cfg):
        log.warning(warning)
    ahead = prefetch_stages(cfg)  # a bad `prefetch` fails here, before anything is written
    rebuild_stages(cfg, STAGES)   # and a bad `rebuild`
    run_dir = Path(run_dir) if run_dir is not None else run_dir_of(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = run_dir / "metrics.json"
    retire_metrics(metrics_path)
    resolved = run_dir / "resolved_config.yaml"
    write_atomic(resolved, OmegaConf.to_yaml(cfg, resolve=True))
    seed_everything(int(cfg.seed), workers=True)
    threads = cfg.get("torch_threads")
    pipeline = Pipeline(cfg, run_dir)
    with pinned_threads(None if threads is None else int(threads)):
        # a second process from the same config and threads (vlv.pipeline.prefetch)
        prefetch = Prefetch(resolved, run_dir, ahead) if ahead else None
        try:
            for stage in cfg.stages:
                pipeline.get(str(stage))
        except BaseException:
            if prefetch is not None:
                prefetch.stop()
            raise
        if prefetch is not None:
            prefetch.finish()
    metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    write_atomic(run_dir / "artifacts.json", json.dumps(pipeline.artifact_paths(), indent=2))
    return metrics


def _in_sweep() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


register_resolvers()  # ${vlv_table:...} and ${vlv_ablations:} in the sweep configs


register_run_dir_resolver()  # ${vlv_new_dir:...}: conf/hydra/default.yaml's run and sweep folders


@hydra.main(version_base="1.3", config_path="../../conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    route_caches(cfg.paths.root)  # W&B, matplotlib, torch hub and textures under VLV_ROOT, not $HOME
    quiet_console()               # third-party chatter to <run>/train.log only
    run_dir = run_dir_of(cfg)
    try:
        metrics = train(cfg)
    except Exception:
        if not _in_sweep():
            log.error("run failed; its folder: %s", run_dir)
            raise
        # In a sweep one failing job must not stop the others: record it and let the sweeper go on.
        write_atomic(run_dir / FAILED, traceback.format_exc())
        log.exception("job failed (recorded in %s); the sweep goes on", run_dir / FAILED)
        return None
    spl = metrics.get("summary", {}).get("oracle_stop", {}).get("spl")
    if spl is not None:
        log.info("oracle-stop SPL %.3f", spl)
    log.info("run folder: %s", run_dir)
    return spl


if __name__ == "__main__":
    main()
