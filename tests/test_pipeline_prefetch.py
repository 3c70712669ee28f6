"""`prefetch`: stages built in a second process are the artifacts the run would have built itself."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from vlv.pipeline.cache import MARKER
from vlv.pipeline.prefetch import LOG_NAME, Prefetch, prefetch_stages
from vlv.pipeline.stages import Pipeline


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["prefetch=[pretrain,detecter]"], "unknown stage"),
        (["prefetch=[pretrain]", "pretrain=none"], "pretrain=none"),
        (["prefetch=[evaluate]"], "cannot build 'evaluate'"),
        (["prefetch=detector"], "must be a list"),
    ],
)
def test_bad_prefetch_is_named(tiny_cfg, overrides, message):
    with pytest.raises(ValueError, match=message):
        prefetch_stages(tiny_cfg(*overrides))


def test_no_prefetch_by_default(tiny_cfg):
    assert prefetch_stages(tiny_cfg()) == []


def _state(ckpt: Path) -> dict[str, torch.Tensor]:
    return torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"]


@pytest.mark.slow
def test_prefetched_detector_is_the_one_built_here(tiny_cfg, tmp_path):
    """The second process builds the detector and the run reuses it; its weights and E_test scores equal
    those of a build in this process alone (same key, same seed, this process's thread count)."""
    cfg = tiny_cfg("prefetch=[detector]", f"paths.cache_dir={tmp_path / 'cache_a'}")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    resolved = run_dir / "resolved_config.yaml"  # as vlv.train writes it
    resolved.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    prefetch = Prefetch(resolved, run_dir, prefetch_stages(cfg))
    assert prefetch.finish() == 0, (run_dir / LOG_NAME).read_text()[-3000:]
    assert "[cache] detector: building" in (run_dir / LOG_NAME).read_text()
    shared = Pipeline(cfg, run_dir).get("detector")  # reused, not built again
    assert sorted(p.name for p in shared.parent.iterdir() if not p.name.endswith(".lock")) == [shared.name]
    assert (shared / MARKER).is_file()

    alone = Pipeline(tiny_cfg(f"paths.cache_dir={tmp_path / 'cache_b'}"), tmp_path / "run_b").get("detector")
    assert alone.name == shared.name  # the same key
    a, b = _state(shared / "detector.ckpt"), _state(alone / "detector.ckpt")
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert (json.loads((shared / "detector_eval.json").read_text())
            == json.loads((alone / "detector_eval.json").read_text()))
