"""Build some of a run's stages in a second process while the run goes on (`prefetch: [pretrain, detector]`).

A cold run spends its first minutes on stages that need nothing else (rendering the walkthrough videos,
pretraining the trunk, training the detector) one after the other. With `prefetch`, `vlv.train` starts
`python -m vlv.pipeline.prefetch` on the resolved config the run wrote, which builds the listed stages
into the same cache while the run builds its own. The cache's build locks (`vlv.pipeline.cache`) make each
artifact be built once: whichever process reaches a stage first builds it and the other waits and reuses it.

The second process uses the run's torch thread count, so what it builds is what the run would have built
itself (same key, same seed, same arithmetic). It is only a head start: if it fails, the run builds what it
needs itself, and the failure is logged with the path of the second process's log.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import cast

import torch
from lightning.pytorch import seed_everything
from omegaconf import DictConfig, OmegaConf

from vlv.pipeline.stages import STAGES, Pipeline, uses_pretrain

log = logging.getLogger("vlv.pipeline")

LOG_NAME = "prefetch.log"


def prefetch_stages(cfg: DictConfig) -> list[str]:
    """The stages `cfg.prefetch` asks for, checked: known stage names, each needed-able by this config."""
    raw = OmegaConf.select(cfg, "prefetch", default=None)
    raw = OmegaConf.to_container(raw) if OmegaConf.is_config(raw) else raw
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise ValueError(f"prefetch={raw!r} must be a list of stage names, e.g. prefetch=[pretrain,detector]")
    stages = [str(s) for s in raw]
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        raise ValueError(f"prefetch={stages!r}: unknown stage(s) {unknown}; expected some of {list(STAGES)}")
    if "pretrain" in stages and not uses_pretrain(cfg):
        raise ValueError("prefetch lists 'pretrain' but this run has pretrain=none: nothing to pretrain")
    for s in ("evaluate", "calibrate"):
        if s in stages:
            raise ValueError(f"prefetch cannot build {s!r}: it writes into the run directory; "
                             "prefetch the stages that feed it instead")
    return stages


class Prefetch:
    """The second process building `stages`; `finish()` waits for it, `stop()` ends it early."""

    def __init__(self, config_path: Path, run_dir: Path, stages: list[str]):
        """`config_path`: the run's resolved config (`vlv.train` writes `resolved_config.yaml`);
        `stages`: as `prefetch_stages` checked them."""
        self.stages = stages
        self.log_path = Path(run_dir) / LOG_NAME
        env = dict(os.environ)
        # Its intra-op threads sleep when they wait instead of spinning: it shares the cores with the run.
        env.setdefault("OMP_WAIT_POLICY", "PASSIVE")
        cmd = [sys.executable, "-m", "vlv.pipeline.prefetch", str(config_path), str(run_dir),
               "--threads", str(torch.get_num_threads()), *stages]
        with open(self.log_path, "ab") as out:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                         start_new_session=True)
        log.info("prefetch: building %s in process %d beside this run (log: %s)", stages, self.proc.pid,
                 self.log_path)

    def finish(self) -> int:
        """Wait for the second process; log (not raise) a failure: the run has built what it needed."""
        rc = self.proc.wait()
        if rc == 0:
            log.info("prefetch: %s built", self.stages)
        else:
            log.warning("prefetch: the process building %s exited with status %d (see %s); the run built "
                        "what it needed itself", self.stages, rc, self.log_path)
        return rc

    def stop(self) -> None:
        """End the second process (the run failed or was interrupted); its partial builds stay resumable."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.pipeline.prefetch",
                                 description="Build pipeline stages of a resolved run config (vlv.train's "
                                             "`prefetch`).")
    ap.add_argument("config", help="the run's resolved config (YAML)")
    ap.add_argument("run_dir", help="the run directory (stage loggers write under it)")
    ap.add_argument("stages", nargs="+")
    ap.add_argument("--threads", type=int, required=True, help="torch intra-op threads: the run's own")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    torch.set_num_threads(args.threads)
    cfg = cast(DictConfig, OmegaConf.load(args.config))  # a run config is a mapping
    seed_everything(int(cfg.seed), workers=True)
    pipeline = Pipeline(cfg, Path(args.run_dir))
    for stage in args.stages:
        pipeline.get(stage)


if __name__ == "__main__":
    main()
