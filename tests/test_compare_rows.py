"""A table's rows come from the files that own them: the sweeps list them, vlv.compare shows them."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from tests.conftest import CONF_DIR, compose_cfg, tiny_run_overrides
from vlv.compare.__main__ import compare
from vlv.compare.rows import ablation_rows, experiment_rows

SRC = Path(__file__).resolve().parents[1] / "src"

# The paper's Table 1, top to bottom, and Table S6's ablations: what the files must declare.
PAPER_TABLE1 = ["topological_exploration", "detection_seeker", "rl_rgbd_resnet_sparse_100k",
                "rl_rgbd_resnet_dense", "rl_rgbd_3cnn_dense", "rl_rgb_resnet_dense", "rl_depth_3cnn_dense",
                "bc_yt", "bc_rl_yt", "vlv_yt", "bc_syn", "bc_rl_syn", "vlv_syn", "strong_sup",
                "strong_sup_vlv"]
# Rows beyond the paper, after its own (issue 45: LAQ on V_yt)
BEYOND_TABLE1 = ["laq_yt"]
PAPER_S6 = ["base", "true_actions", "true_detections", "true_rewards", "no_video_noise", "dcoco_score",
            "pano360"]


def _sweep_params(name: str) -> dict[str, str]:
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("train", overrides=[f"+sweep={name}"], return_hydra_config=True)
    return dict(cfg.hydra.sweeper.params)


def test_the_sweeps_run_the_rows_the_files_declare_in_the_papers_order():
    assert [r.key for r in experiment_rows("table1")] == PAPER_TABLE1 + BEYOND_TABLE1
    assert _sweep_params("table1")["+experiment"].split(",") == PAPER_TABLE1 + BEYOND_TABLE1
    assert [r.key for r in ablation_rows()] == PAPER_S6
    assert _sweep_params("ablations")["ablation"].split(",") == PAPER_S6
    labels = {r.key: r.label for r in experiment_rows("table1")}
    assert labels["vlv_yt"] == "Ours (VLV), V_yt"
    assert len(set(labels.values())) == len(labels)  # every row tells itself apart


@pytest.mark.slow
def test_a_new_experiment_file_alone_is_a_row_of_table_1(tmp_path: Path, cold_vlv_yt: Path):
    """One YAML file in a config folder of its own (on Hydra's search path, as a user's would be) runs
    with `+experiment=NEW scale=tiny`, and `vlv.compare` shows it under its `table.row` label."""
    extra = tmp_path / "conf" / "experiment"
    extra.mkdir(parents=True)
    (extra / "wall_follower.yaml").write_text(
        "# @package _global_\n"
        "defaults:\n  - override /model: none\n  - override /nav: topological_exploration\n"
        "experiment_name: wall_follower\n"
        "stages: [detector, calibrate, evaluate]\n"
        'table: {row: "Exploration, my variant"}\n'
    )
    root = tmp_path / "root"
    shutil.copytree(cold_vlv_yt / ".cache", root / ".cache")  # the tiny detector: a hit
    run = root / "run"
    search = f"hydra.searchpath=[file://{tmp_path / 'conf'}]"
    cfg = compose_cfg([*tiny_run_overrides("wall_follower", root), search])
    assert cfg.table.name == "table1" and cfg.table.row == "Exploration, my variant"
    subprocess.run([sys.executable, "-m", "vlv.train", "+experiment=wall_follower", "scale=tiny", search,
                    f"paths.root={root}", f"hydra.run.dir={run}", "logger=csv", "eval.workers=1",
                    "eval.pictures=0"],
                   check=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(SRC)})
    paths = compare([run], tmp_path / "out")
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    mine = rows["Exploration, my variant [scale=tiny]"]  # a tiny run is a row apart from small ones
    assert mine["n_seeds"] == "1" and mine["seeds"] == "0" and mine["OS-SPL"] != "missing"
    assert rows["Ours (VLV), V_yt"]["OS-SPL"] == "missing"  # the declared rows stay, marked missing
    declared = [r.label for r in experiment_rows("table1")]
    assert list(rows)[: len(declared)] == declared
