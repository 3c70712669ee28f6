"""Typed config schemas (vlv.schema) and the objects the configs name (`_target_`)."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException
from hydra.utils import get_method, instantiate
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.config import ConfigError, validate
from vlv.labels.coco import save_detector_spec
from vlv.labels.detector import train_detector
from vlv.learn.fit import build_learner
from vlv.nav.params import NavParams, nav_params
from vlv.paths import CONF_DIR
from vlv.schema import TRAINING_KEYS, plain, rl_frames
from vlv.tracking import make_loggers


def _experiment(tmp_path: Path, name: str, body: str) -> str:
    """A conf/experiment/<name>.yaml in a folder of its own; returns the search-path override."""
    folder = tmp_path / "conf" / "experiment"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.yaml").write_text("# @package _global_\n" + body)
    return f"hydra.searchpath=[file://{tmp_path / 'conf'}]"


def test_a_misspelt_key_in_an_experiment_file_fails_at_compose(tmp_path: Path):
    ok = _experiment(tmp_path, "ok", "defaults:\n  - override /model: dqn\nmodel:\n  n_step: 20\n")
    assert compose_cfg(["+experiment=ok", ok]).model.n_step == 20
    bad = _experiment(tmp_path, "typo", "defaults:\n  - override /model: dqn\nmodel:\n  n_stepp: 20\n")
    with pytest.raises(ConfigCompositionException):
        compose_cfg(["+experiment=typo", bad])
    for name, body in (("navtypo", "nav:\n  l4: 1.0\n"), ("evaltypo", "eval:\n  episodez: 10\n"),
                       ("simtypo", "sim:\n  world_sed: 3\n"), ("pretraintypo", "pretrain:\n  stepz: 3\n"),
                       ("datasettypo", "dataset:\n  sample_every: 2.0\n"),
                       ("rewardtypo", "reward:\n  quantil: 0.2\n"),
                       ("scaletypo", "scale:\n  learner: {stepz: 10}\n"),
                       ("ablationtypo", "ablation:\n  true_action: true\n")):
        path = _experiment(tmp_path, name, body)
        with pytest.raises(ConfigCompositionException):
            compose_cfg([f"+experiment={name}", path])


def test_a_misspelt_key_or_wrong_type_on_the_command_line_fails_at_compose():
    with pytest.raises(ConfigCompositionException, match="model.lrr"):
        compose_cfg(["model.lrr=1e-3"])
    with pytest.raises(ConfigCompositionException, match="nav.k"):
        compose_cfg(["nav.k=many"])
    with pytest.raises(ConfigCompositionException, match="detector.width"):
        compose_cfg(["detector.width=wide"])
    for key in ("dataset.sample_every_s=often", "reward.quantile=most", "scale.houses.video=many",
                "dataset.filters.blur_threshold=sharp", "ablation.true_actions=maybe"):
        with pytest.raises(ConfigCompositionException, match=key.split("=")[0]):
            compose_cfg([key])


def test_a_key_no_file_sets_is_reported_by_validate():
    cfg = compose_cfg(["scale=tiny"])
    OmegaConf.update(cfg, "nav.map_size", "???")
    with pytest.raises(ConfigError, match=r"nav\.map_size is not set"):
        validate(cfg)


@pytest.mark.parametrize("model", ["dqn", "td0", "mc", "strong", "strong_vlv", "bc"])
def test_each_learner_config_builds_the_class_it_names_with_every_key(model: str):
    m = plain(compose_cfg([f"model={model}", "scale=tiny"]), "model")
    learner = build_learner(m, image_size=16)
    assert f"{type(learner).__module__}.{type(learner).__name__}" == m["_target_"]
    assert learner.learner_name == m["name"]
    for key in set(m) - TRAINING_KEYS:   # every constructor key reached the learner
        assert key == "views" or learner.hparams[key] == m[key], key  # BC keeps no views (always 1)


def test_a_target_that_disagrees_with_the_name_is_an_error():
    m = plain(compose_cfg(["model=dqn", "scale=tiny"]), "model")
    with pytest.raises(ValueError, match="model.name='td0'"):
        build_learner({**m, "name": "td0"}, image_size=16)
    with pytest.raises(ValueError, match="lacks `_target_`"):
        build_learner({k: v for k, v in m.items() if k != "_target_"}, image_size=16)
    with pytest.raises(TypeError):   # a constructor key the class does not take is not dropped
        build_learner({**plain(compose_cfg(["model=bc", "scale=tiny"]), "model"), "tau": 0.1}, image_size=16)


@pytest.mark.parametrize("nav", ["vlv", "detection_seeker", "topological_exploration", "ablation_base"])
def test_nav_configs_build_nav_params_from_one_set_of_defaults(nav: str):
    cfg = compose_cfg([f"nav={nav}"])
    params = instantiate(cfg.nav)
    assert isinstance(params, NavParams) and params.name == nav
    weights = {"vlv": (1, 1, 1), "detection_seeker": (0, 1, 1), "topological_exploration": (0, 0, 1),
               "ablation_base": (1, 0, 1)}[nav]
    assert (params.l1, params.l2, params.l3) == weights
    base = OmegaConf.load(CONF_DIR / "nav" / "vlv.yaml")   # everything but the weights comes from vlv.yaml
    for key in ("k", "spread_deg", "goal_min", "goal_max", "map_size", "max_range", "too_far_ratio"):
        assert getattr(params, key) == base[key]
    assert nav_params(plain(cfg, "nav")) == params
    with pytest.raises(ValueError, match="lacks `_target_`"):
        nav_params({k: v for k, v in plain(cfg, "nav").items() if k != "_target_"})


def test_logger_and_detector_configs_name_what_they_build():
    for logger in ("wandb", "csv", "tensorboard"):
        built = instantiate(compose_cfg([f"logger={logger}"]).logger)
        assert isinstance(built, partial) and built.func is make_loggers
    assert get_method(compose_cfg(["detector=ours"]).detector._target_) is train_detector
    assert get_method(compose_cfg(["detector=coco_maskrcnn"]).detector._target_) is save_detector_spec


def test_rl_frames_follow_the_paper_row_and_the_scale():
    assert rl_frames(100_000, 50_000, 100_000) == 100_000      # small: the paper's 100K row runs whole
    assert rl_frames(10_000_000, 50_000, 100_000) == 50_000    # ... the others at 50K
    assert rl_frames(38_000_000, None, None) == 38_000_000     # paper: every row its own
    assert rl_frames(100_000, 64, 0) == 64                     # tiny: 64 everywhere
    with pytest.raises(ValueError, match="scale.rl.frames is null"):
        rl_frames(10_000_000, None, 100_000)
    frames = {s: compose_cfg(["+experiment=rl_rgbd_resnet_sparse_100k", f"scale={s}"]).model.frames
              for s in ("tiny", "small", "paper")}
    assert frames == {"tiny": 64, "small": 100_000, "paper": 100_000}
    frames = {s: compose_cfg(["+experiment=rl_depth_3cnn_dense", f"scale={s}"]).model.frames
              for s in ("tiny", "small", "paper")}
    assert frames == {"tiny": 64, "small": 50_000, "paper": 38_000_000}


def test_plain_names_an_absent_key():
    with pytest.raises(KeyError, match="model.no_such_key"):
        plain({"model": {"name": "dqn"}}, "model.no_such_key")
    assert plain({"model": {"init": None}}, "model.init") is None


def test_a_new_scale_is_one_file(tmp_path: Path):
    """conf/scale/NEW.yaml alone (here small's keys with other sizes) composes every kind of row."""
    folder = tmp_path / "conf" / "scale"
    folder.mkdir(parents=True)
    text = (CONF_DIR / "scale" / "small.yaml").read_text().replace("name: small", "name: wide")
    (folder / "wide.yaml").write_text(text.replace("frames: 50000,", "frames: 200000,"))
    search = f"hydra.searchpath=[file://{tmp_path / 'conf'}]"
    for experiment in ("vlv_yt", "bc_rl_yt", "rl_depth_3cnn_dense", "strong_sup_vlv", "detection_seeker"):
        cfg = compose_cfg([f"+experiment={experiment}", "scale=wide", search])
        validate(cfg)
        resolved = OmegaConf.to_container(cfg, resolve=True)
        assert resolved["scale"]["name"] == "wide"
    assert compose_cfg(["+experiment=rl_depth_3cnn_dense", "scale=wide", search]).model.frames == 200_000
