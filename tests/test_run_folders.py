"""Where a run's files go and what it prints: one folder per run, nothing in $HOME, a quiet console, the
files shared as the umask says, the machine recorded, bit-identical stages on one machine, and the
start-time errors and warnings."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import torch

from tests.conftest import compose_cfg
from vlv.checkpoints import load_checkpoint
from vlv.config import ConfigError, validate
from vlv.fileio import write_atomic
from vlv.paths import new_dir
from vlv.pipeline.projection import paper_cpu_warning
from vlv.provenance import provenance

REPO = Path(__file__).resolve().parents[1]


def test_new_dir_takes_the_next_name(tmp_path) -> None:
    base = tmp_path / "outputs" / "12-00-00"
    assert new_dir(str(base)) == str(base)
    assert new_dir(str(base)) == str(base) + "-2"
    assert new_dir(str(base)) == str(base) + "-3"


def test_new_dir_under_threads_gives_distinct_folders(tmp_path) -> None:
    base, got = str(tmp_path / "same"), []
    threads = [threading.Thread(target=lambda: got.append(new_dir(base))) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(got)) == 8 and all(Path(p).is_dir() for p in got)


def test_results_files_follow_the_umask(tmp_path) -> None:
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "metrics.json", "{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "metrics.json").stat().st_mode) == 0o644


def test_provenance_names_the_machine_and_versions() -> None:
    p = provenance()
    assert p["cpu"] and p["cores"] == os.cpu_count()
    assert p["torch"] == torch.__version__ and p["numpy"]
    assert p["torch_threads"] == torch.get_num_threads()
    assert p["git_commit"] is None or len(p["git_commit"].removesuffix("+dirty")) == 40


def test_zero_episodes_fails_validation_naming_the_key() -> None:
    cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", "eval.episodes=0"])
    with pytest.raises(ConfigError, match=r"eval\.episodes=0"):
        validate(cfg)


def test_empty_class_list_fails_validation() -> None:
    cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", "eval.classes=[]"])
    with pytest.raises(ConfigError, match=r"eval\.classes"):
        validate(cfg)


@pytest.mark.skipif(torch.cuda.is_available(), reason="the warning is for machines without a GPU")
def test_paper_scale_without_gpu_warns_with_a_projection() -> None:
    warning = paper_cpu_warning(compose_cfg(["+experiment=vlv_yt", "scale=paper"]))
    assert warning is not None and "300000 updates" in warning and "h on this CPU" in warning
    assert "meant for a GPU" in paper_cpu_warning(compose_cfg(["+experiment=bc_yt", "scale=paper"]))
    assert paper_cpu_warning(compose_cfg(["+experiment=vlv_yt", "scale=tiny"])) is None


def _run(tmp: Path, home: Path, cache: str) -> subprocess.Popen:
    """A tiny run of the interaction and inverse stages (Lightning, W&B offline), into the shared run
    folder name `<tmp>/outputs/same`, with its own cache."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("WANDB_", "XDG_", "VLV_", "MPLCONFIGDIR", "TORCH_HOME"))}
    env.update(HOME=str(home), VLV_ROOT=str(tmp), WANDB_MODE="offline", PYTHONPATH=str(REPO / "src"))
    cmd = [sys.executable, "-m", "vlv.train", "+experiment=vlv_yt", "scale=tiny", "stages=[inverse]",
           f"paths.cache_dir={tmp / cache}", f"hydra.run.dir=${{vlv_new_dir:{tmp}/outputs/same}}"]
    return subprocess.Popen(cmd, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


@pytest.mark.slow
def test_two_runs_at_once_two_folders_nothing_in_home_same_bytes(tmp_path) -> None:
    home = tmp_path / "home"
    home.mkdir()
    home.chmod(0o555)  # read-only (root writes anyway: the check is that it stays empty)
    procs = [_run(tmp_path, home, "cache_a"), _run(tmp_path, home, "cache_b")]
    outs = [p.communicate(timeout=600)[0] for p in procs]
    for p, out in zip(procs, outs, strict=True):
        assert p.returncode == 0, out[-3000:]
    # one folder per run, each with its own log that names it
    folders = sorted((tmp_path / "outputs").iterdir())
    assert [f.name for f in folders] == ["same", "same-2"]
    for f in folders:
        log = (f / "train.log").read_text()
        assert log.count("run folder: ") == 1 and f"run folder: {f}" in log
        assert (f / ".hydra" / "config.yaml").is_file()
    # nothing written to $HOME; the libraries' caches are under VLV_ROOT
    assert list(home.iterdir()) == []
    assert (tmp_path / ".cache" / "wandb").is_dir() and (tmp_path / ".cache" / "matplotlib").is_dir()
    # the console keeps vlv's lines; Lightning's banners and library warnings are in the log only
    for out in outs:
        assert "[cache] inverse" in out and "run folder: " in out
        assert "GPU available" not in out and "Tip:" not in out and "wandb: WARNING" not in out
    assert "GPU available" in (folders[0] / "train.log").read_text()
    # the same stage built twice on one machine: the same bytes
    a, b = (next((tmp_path / c / "inverse").glob("*/inverse.ckpt")) for c in ("cache_a", "cache_b"))
    assert a.parent.name == b.parent.name  # the same key
    sa, sb = (load_checkpoint(p)["state_dict"] for p in (a, b))
    assert sa.keys() == sb.keys()
    assert all(sa[k].numpy().tobytes() == sb[k].numpy().tobytes() for k in sa)
    ia, ib = (next((tmp_path / c / "interaction").glob("*/index.json")).parent
              for c in ("cache_a", "cache_b"))
    files = sorted(p.relative_to(ia) for p in ia.rglob("*") if p.is_file() and not p.name.startswith("."))
    assert files and all((ia / f).read_bytes() == (ib / f).read_bytes() for f in files)
