"""`prefetch`: stages built in a second process are the artifacts the run would have built itself."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from vlv.pipeline.cache import MARKER
from vlv.pipeline.prefetch import LOG_NAME, prefetch_stages, start_prefetch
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


def test_no_prefetch_starts_nothing(tiny_cfg, tmp_path):
    assert prefetch_stages(tiny_cfg()) == []
    assert start_prefetch(tiny_cfg(), tmp_path) is None


def _state(ckpt: Path) -> dict[str, torch.Tensor]:
    return torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"]


@pytest.mark.slow
def test_prefetched_detector_is_the_one_built_here(tiny_cfg, tmp_path):
    """The second process builds the detector and the run reuses it; its weights and E_test scores equal
    those of a build in this process alone (same key, same seed, this process's thread count)."""
    cfg = tiny_cfg("prefetch=[detector]", f"paths.cache_dir={tmp_path / 'cache_a'}")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    prefetch = start_prefetch(cfg, run_dir)
    assert prefetch is not None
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
