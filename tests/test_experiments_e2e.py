"""Every experiment runs end to end at scale=tiny through `vlv.train.train`, sharing one stage cache
(so the later runs also exercise cache reuse), and writes a metrics.json of the documented schema.
The rows in COLD are the session's cold runs (tests/conftest.py `cold_run`), shared with the reliability
tests that compare a second cold run against them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import CONF_DIR, compose_cfg, tiny_run_overrides
from vlv.train import train

pytestmark = pytest.mark.slow

EXPERIMENTS = sorted(p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml"))


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("e2e")


def _check_nav_metrics(m: dict, n_episodes: int, modes: tuple[str, ...]) -> None:
    assert set(m) >= {"summary", "by_difficulty", "by_class", "per_episode"}
    assert len(m["per_episode"]) == n_episodes
    for mode in modes:
        s = m["summary"][mode]
        for key in ("spl", "success"):
            lo, hi = s[f"{key}_ci90"]
            assert 0.0 <= lo <= s[key] <= hi <= 1.0
        assert s["spl"] <= s["success"] + 1e-9  # SPL never exceeds success
    for ep in m["per_episode"]:
        assert ep["difficulty"] in ("easy", "medium", "hard")
        assert ep["oracle_stop"]["failure_mode"] in ("success", "stopped_wrong", "out_of_steps", "stuck")


# Behaviour cloning learns from the frames where a detection begins. The tiny detector (48 images, 20
# steps) never scores 0.5, so under the paper's reward rule no frame is a detection and BC would have no
# demonstration; these rows count every frame as one (the top 10% of all frames are then rewarded).
BC_ROWS = ("bc_yt", "bc_syn", "bc_rl_yt", "bc_rl_syn")
# Rows the reliability tests also run from a cold cache: their session-wide cold run is checked here
COLD = ("detection_seeker", "vlv_yt")
# The branching experiment sets its own sizes (not the scale's); its claim at those sizes is the committed
# sweep that tests/test_studies_branching.py checks (`make test-claims` re-executes it): here it runs through.
BRANCHING_SMOKE = ("model.steps=20", "model.batch_size=16", "branching.rollouts=2")


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_runs_end_to_end(name: str, root: Path, request: pytest.FixtureRequest):
    if name in COLD:
        cold = request.getfixturevalue(f"cold_{name}")
        run_dir = cold / "run"
        cfg = compose_cfg(tiny_run_overrides(name, cold))
        metrics = json.loads((run_dir / "returned.json").read_text())
    else:
        run_dir = root / "runs" / name
        cfg = compose_cfg([*tiny_run_overrides(name, root, run=run_dir, pictures=1),
                           *(["reward.fires_at=0.0"] if name in BC_ROWS else []),
                           *(BRANCHING_SMOKE if name == "branching" else ())])
        metrics = train(cfg)
    on_disk = json.loads((run_dir / "metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(metrics))
    if name == "branching":
        assert 0.0 <= metrics["reach_near"] <= 1.0 and 0.0 <= metrics["reach_far"] <= 1.0
        return
    modes = ("oracle_stop",) if cfg.eval.stop == "oracle" else ("oracle_stop", "policy_stop")
    _check_nav_metrics(metrics, int(cfg.eval.episodes), modes)
    assert (run_dir / "artifacts.json").is_file() and (run_dir / "resolved_config.yaml").is_file()
    # the paper's networks start from ImageNet: every learner with a ResNet trunk (value learners, BC, the
    # RL rows' RGB ResNet; BC + RL through its BC policy) depends on the pretrain stage by default
    from vlv.pipeline.cache import stage_info

    arts = json.loads((run_dir / "artifacts.json").read_text())
    if name == "laq_yt":  # latent actions from the videos alone: no interaction, no inverse model
        assert "latent" in arts and not {"interaction", "inverse"} & set(arts), arts
        from vlv.labels.pseudo import label_actions
        assert label_actions(arts["labels"])[0] == "latent"
    pretrained = cfg.model.name not in ("none", "ppo") or (
        cfg.model.name == "ppo" and cfg.model.rgb_encoder == "resnet" and cfg.model.sensors != "depth")
    if pretrained:
        learner = Path(arts["learner"])
        deps = stage_info(learner)["deps"]
        if cfg.model.get("init") == "bc":
            deps = stage_info(Path(arts["learner"]).parent / deps["bc"])["deps"]
        assert "pretrain" in deps, name


def test_pretrained_trunk_run_end_to_end(root: Path):
    """`pretrain=seg`: the pretrain stage runs, the learner depends on it and starts from its trunk."""
    import torch

    from vlv.pipeline.cache import stage_info

    run_dir = root / "runs" / "vlv_syn_ablation_pretrain_seg"
    cfg = compose_cfg(
        ["+experiment=vlv_syn_ablation", "pretrain=seg", "scale=tiny", f"paths.root={root}",
         f"paths.output_dir={run_dir}", "logger=csv", "eval.workers=1", "trainer.enable_progress_bar=false"]
    )
    metrics = train(cfg)
    _check_nav_metrics(metrics, int(cfg.eval.episodes), ("oracle_stop",))
    arts = json.loads((run_dir / "artifacts.json").read_text())
    learner, pretrain = Path(arts["learner"]), Path(arts["pretrain"])
    assert stage_info(learner)["deps"]["pretrain"] == stage_info(pretrain)["key"]
    ckpt = torch.load(next(learner.glob("*.ckpt")), map_location="cpu", weights_only=False)
    assert ckpt["hyper_parameters"]["pretrained_path"] == str(pretrain / "trunk.pt")
