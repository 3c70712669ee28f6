"""Every experiment and sweep composes; bad values are rejected at start with the key named."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from tests.conftest import CONF_DIR, compose_cfg
from vlv.config import ConfigError, validate

EXPERIMENTS = sorted(p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml"))
SWEEPS = sorted(p.stem for p in (Path(CONF_DIR) / "sweep").glob("*.yaml"))
ABLATIONS = sorted(p.stem for p in (Path(CONF_DIR) / "ablation").glob("*.yaml"))


@pytest.mark.parametrize("name", EXPERIMENTS)
@pytest.mark.parametrize("scale", ["tiny", "small", "paper"])
def test_every_experiment_composes_and_validates(name: str, scale: str):
    cfg = compose_cfg([f"+experiment={name}", f"scale={scale}", "paths.output_dir=/tmp/x"])
    OmegaConf.resolve(cfg)
    validate(cfg)
    assert cfg.experiment_name == name
    assert cfg.stages, "an experiment runs at least one stage"


def test_the_papers_networks_and_initialisation_by_default():
    """The paper's learners start from ImageNet: ours from the pretrained trunk (pretrain=seg), at every
    scale; scale=paper composes the paper's networks, and its detector and trunk train on E_external."""
    cfg = compose_cfg(["+experiment=vlv_yt", "paths.output_dir=/tmp/x"])
    assert cfg.pretrain.name == "seg" and cfg.model.arch == "small"
    assert cfg.pretrain.split == "external" and cfg.detector.split == "external"
    paper = compose_cfg(["+experiment=vlv_yt", "scale=paper", "paths.output_dir=/tmp/x"])
    OmegaConf.resolve(paper)
    assert paper.model.arch == "paper" and paper.pretrain.name == "seg"
    assert paper.inverse.trunk_layers == 4 and paper.inverse.width == 64
    assert compose_cfg(["+experiment=bc_yt", "scale=paper", "paths.output_dir=/tmp/x"]).model.arch == "paper"
    rl = compose_cfg(["+experiment=rl_rgb_resnet_dense", "scale=paper", "paths.output_dir=/tmp/x"])
    assert rl.model.rgb_arch == "paper"
    plain = compose_cfg(["+experiment=vlv_yt", "pretrain=none", "paths.output_dir=/tmp/x"])
    assert plain.pretrain.name == "none"


@pytest.mark.parametrize("name", SWEEPS)
def test_every_sweep_composes(name: str):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("train", overrides=[f"+sweep={name}", "scale=tiny"], return_hydra_config=True)
    assert cfg.hydra.mode.name == "MULTIRUN"
    swept = [e.strip() for e in cfg.hydra.sweeper.params["+experiment"].split(",")]
    assert swept and all(e in EXPERIMENTS for e in swept)


@pytest.mark.parametrize("name", ["vlv_yt", "vlv_syn", "strong_sup_vlv", "vlv_syn_ablation"])
def test_q_learning_rows_take_nstep_targets(name: str):
    """`model.n_step=20` (the README's n-step tables) composes and validates for every Q-learning row; a
    row whose model does not Q-learn refuses it (Hydra's error, not a silent no-op; the test below)."""
    cfg = compose_cfg([f"+experiment={name}", "model.n_step=20", "model.return_bound=true", "scale=tiny"])
    OmegaConf.resolve(cfg)
    validate(cfg)
    assert cfg.model.n_step == 20 and cfg.model.return_bound is True


def test_rows_that_do_not_q_learn_refuse_nstep():
    with pytest.raises(ConfigCompositionException, match="n_step"):
        compose_cfg(["+experiment=detection_seeker", "model.n_step=20"])


@pytest.mark.parametrize("ablation", ABLATIONS)
def test_ablations_change_what_they_name(ablation: str):
    cfg = compose_cfg(["+experiment=vlv_syn_ablation", f"ablation={ablation}", "scale=tiny"])
    base = compose_cfg(["+experiment=vlv_syn_ablation", "scale=tiny"])
    assert cfg.ablation.name == ablation
    expected = {
        "true_actions": ("ablation.true_actions", True),
        "true_detections": ("reward.source", "true_detections"),
        "true_rewards": ("reward.source", "true_rewards"),
        "no_video_noise": ("dataset.noise_prob", 0.0),
        "dcoco_score": ("nav.l2", 1.0),
        "pano360": ("model.views", 4),
    }
    if ablation in expected:
        key, value = expected[ablation]
        assert OmegaConf.select(cfg, key) == value != OmegaConf.select(base, key)


def test_ablation_base_uses_the_papers_weights():
    cfg = compose_cfg(["+experiment=vlv_syn_ablation", "scale=tiny"])
    assert (cfg.nav.l1, cfg.nav.l2, cfg.nav.l3) == (1, 0, 1)
    assert cfg.eval.split == "train" and cfg.dataset.name == "syn"


@pytest.mark.parametrize(
    "override, key",
    [
        ("scale.image_size=-4", "scale.image_size"),
        ("dataset.noise_prob=1.5", "dataset.noise_prob"),
        ("sim.renderer=vulkan", "sim.renderer"),
        ("eval.classes=[bed,sofa]", "eval.classes"),
        ("model.gamma=2", "model.gamma"),
        ("eval.step_policy=argmax", "eval.step_policy"),
        ("model.snapshots=[0,100]", "model.snapshots"),
        ("model.return_bound=maybe", "model.return_bound"),   # a bool in vlv.schema: fails at compose
        ("model.n_step=0", "model.n_step"),
        ("sim.one_finish=1.5", "sim.one_finish"),
        ("sim.style=v3", "sim.style"),
        ("model.fusion=middle", "model.fusion"),
        ("eval.spl_reference=start", "eval.spl_reference"),
        ("reward.rule=median", "reward.rule"),
        ("reward.thresholds=[0.5]", "reward.thresholds"),
        ("scale.net.arch=huge", "scale.net.arch"),
    ],
)
def test_bad_values_name_the_key(override: str, key: str):
    # a value of the wrong type fails at compose (the schemas); a typed but unusable one in validate
    with pytest.raises((ConfigError, ConfigCompositionException), match=key.replace(".", r"\.")):
        validate(compose_cfg(["+experiment=vlv_syn", "scale=tiny", "paths.output_dir=/tmp/x", override]))


def test_unknown_experiment_group_or_key_is_hydras_error():
    with pytest.raises(ConfigCompositionException):
        compose_cfg(["+experiment=no_such_row"])
    with pytest.raises(ConfigCompositionException):
        compose_cfg(["scale=huge"])
    with pytest.raises(ConfigCompositionException):
        compose_cfg(["model.no_such_key=1"])


@pytest.mark.parametrize("launcher", ["joblib", "slurm"])
def test_launchers_compose(launcher: str):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(
            "train", overrides=[f"hydra/launcher={launcher}", "+sweep=table1"], return_hydra_config=True
        )
    target = cfg.hydra.launcher._target_
    assert target.endswith("JoblibLauncher" if launcher == "joblib" else "SlurmLauncher")
    assert cfg.hydra.mode.name == "MULTIRUN"


def test_trainer_scales_out_through_config():
    cfg = compose_cfg(
        ["+experiment=vlv_yt", "trainer.devices=4", "trainer.strategy=ddp", "trainer.precision=16-mixed"]
    )
    assert (cfg.trainer.devices, cfg.trainer.strategy, cfg.trainer.accelerator) == (4, "ddp", "auto")


def test_one_finish_and_style_enter_the_world_key(tmp_path: Path):
    from vlv.data.store import config_hash
    from vlv.pipeline.stages import Pipeline

    def world(*extra: str) -> dict:
        cfg = compose_cfg(["+experiment=vlv_syn_ablation", "scale=tiny", f"paths.output_dir={tmp_path}",
                           *extra])
        validate(cfg)
        return Pipeline(cfg, tmp_path).world()

    plain, one = world(), world("sim.one_finish=1.0")
    assert plain["sim"]["one_finish"] == 0.0 and one["sim"]["one_finish"] == 1.0
    assert {k: v for k, v in one["sim"].items() if k != "one_finish"} == {
        k: v for k, v in plain["sim"].items() if k != "one_finish"}
    assert config_hash(plain) != config_hash(one)
    v2 = world("sim.style=v2")
    assert plain["sim"]["style"] == "v1" and v2["sim"]["style"] == "v2"
    assert config_hash(plain) != config_hash(v2)
