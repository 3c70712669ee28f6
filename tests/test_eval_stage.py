"""The pipeline's calibrate / evaluate stages and the re-evaluation CLI, at scale=tiny."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from vlv.evaluate.__main__ import main as cli_main
from vlv.evaluate.eval_stages import agent_factory, calibrate_run, evaluate_run
from vlv.nav.factory import load_value_fn

CONF = Path(__file__).resolve().parents[1] / "conf"


@pytest.fixture(scope="module")
def cfg():
    overrides = [
        "scale=tiny",
        "eval.value_fn=oracle",
        "eval.detector=true",
        "eval.episodes=2",
        "eval.calib_episodes=2",
        "eval.workers=1",
        "eval.max_steps=60",
        "eval.bootstrap=100",
        "scale.houses.train=1",
        "eval.pictures=1",
    ]
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="train", overrides=overrides)


def test_calibrate_then_evaluate_then_reevaluate(cfg, tmp_path) -> None:
    calib = tmp_path / "calib"
    path = calibrate_run(cfg, None, None, calib)
    thresholds = json.loads(path.read_text())["thresholds"]
    assert set(thresholds) == {"bed", "chair", "couch", "dining_table", "toilet"}
    assert all(v in list(cfg.eval.d_grid) or v == 1.0 for v in thresholds.values())

    run = tmp_path / "run"
    metrics = evaluate_run(cfg, None, None, calib, run)
    on_disk = json.loads((run / "metrics.json").read_text())
    assert on_disk["summary"] == metrics["summary"]
    assert len(on_disk["per_episode"]) == 2
    assert metrics["summary"]["policy_stop"]["spl"] is not None  # eval.stop = both
    assert metrics["meta"]["thresholds"] == thresholds
    assert (run / "pictures" / f"episode000_{on_disk['per_episode'][0]['class']}_trajectory.png").is_file()

    # re-evaluate the run with Topological Exploration weights and Oracle Stop only
    (run / ".hydra").mkdir()
    (run / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    (run / "artifacts.json").write_text(json.dumps({"calibrate": str(calib)}))
    out = tmp_path / "reeval"
    again = cli_main(["--run", str(run), "--nav", "topological_exploration", "--stop", "oracle",
                      "--out", str(out)])
    assert (out / "metrics.json").is_file()
    assert again["summary"]["policy_stop"]["spl"] is None
    assert again["meta"]["nav"]["l1"] == 0.0 and again["meta"]["nav"]["l3"] == 1.0
    assert [r["start_distance"] for r in again["per_episode"]] == [
        r["start_distance"] for r in metrics["per_episode"]
    ]


def test_cli_rejects_bad_arguments(tmp_path) -> None:
    with pytest.raises(ValueError, match="key=value"):
        cli_main(["nonsense"])
    with pytest.raises(FileNotFoundError, match="run config not found"):
        cli_main(["--run", str(tmp_path)])
    with pytest.raises(FileNotFoundError, match="unknown nav config"):
        cli_main(["--nav", "nope", "eval.episodes=1"])
    with pytest.raises(ValueError, match=r"eval\.step_policy"):  # vlv.config's typed checks, as in vlv.train
        cli_main(["eval.step_policy=argmax", "eval.episodes=1"])
    with pytest.raises(ValueError, match="run_dir=x.*no key"):   # the old key=value flag names the mismatch
        cli_main(["run_dir=x", "eval.episodes=1"])


def test_agent_seed_follows_the_run_seed_and_episodes_do_not(cfg) -> None:
    """Seed 0 keeps eval.seed; other run seeds change the agent's own random choices only."""
    from vlv.evaluate.eval_stages import AGENT_SEED_STRIDE, agent_factory, split_episodes

    seeds = {}
    for s in (0, 2):
        c = OmegaConf.merge(cfg, {"seed": s})
        seeds[s] = agent_factory(c, None, None, None).seed
    assert seeds[0] == int(cfg.eval.seed)
    assert seeds[2] == int(cfg.eval.seed) + 2 * AGENT_SEED_STRIDE
    a, _ = split_episodes(cfg, "test", 3, int(cfg.eval.seed))
    b, _ = split_episodes(OmegaConf.merge(cfg, {"seed": 2}), "test", 3, int(cfg.eval.seed))
    assert a == b


def test_the_oracles_discount_comes_from_the_config(cfg) -> None:
    """eval.value_fn=oracle builds gamma ** (actions to success) with eval.oracle_gamma, no other value."""
    assert cfg.eval.oracle_gamma == pytest.approx(0.95)
    other = OmegaConf.merge(cfg, {"eval": {"oracle_gamma": 0.5}})
    agent = agent_factory(other, None, None, 1.0)()
    assert agent.value_fn.gamma == pytest.approx(0.5)
    with pytest.raises(ValueError, match="eval.oracle_gamma"):
        load_value_fn("oracle")
