"""W&B stays offline through a whole sweep process: no login is ever asked for."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

CONF = Path(__file__).resolve().parents[1] / "conf"

# One sweep process: job 0 reuses every cached stage and only logs its summary (wandb.init), job 1 then
# trains and opens a Lightning WandbLogger, job 2 logs its summary again.
SCRIPT = f"""
import sys
from pathlib import Path
from hydra import compose, initialize_config_dir
from vlv.tracking import finish_wandb, log_summary, stage_loggers
with initialize_config_dir(config_dir={str(CONF)!r}, version_base="1.3"):
    cfg = compose("train", overrides=["scale=tiny"])
root = Path(sys.argv[1])
log_summary(cfg, root / "job0", {{"summary": {{"oracle_stop": {{"spl": 0.5}}}}}})
[wb] = [lg for lg in stage_loggers(cfg, root / "job1", "learner") if type(lg).__name__ == "WandbLogger"]
wb.log_metrics({{"train/loss": 1.0}}, step=0)
print("mode", wb.experiment.settings.mode)
finish_wandb()
log_summary(cfg, root / "job2", {{"summary": {{"oracle_stop": {{"spl": 0.25}}}}}})
"""


def test_wandb_runs_offline_after_an_earlier_run_in_the_same_process(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_")}
    env["HOME"] = str(tmp_path / "home")  # no ~/.netrc, no saved API key
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], env=env, capture_output=True,
                         text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "mode offline" in out.stdout
    for job in ("job0", "job1", "job2"):
        assert list((tmp_path / job / "wandb").glob("offline-run-*")), f"{job} wrote no offline W&B run"
