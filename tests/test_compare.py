"""vlv.compare on sweep folders written here: table values equal what their metrics.json files hold."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from vlv.compare.__main__ import compare
from vlv.compare.rows import experiment_rows
from vlv.evaluate.bootstrap import two_level_ci


def _episode(i: int, spl: float, success: float, cls: str, diff: str) -> dict:
    return {
        "episode": i,
        "house": 0,
        "class": cls,
        "difficulty": diff,
        "start_distance": 3.0,
        "oracle_stop": {"spl": spl, "success": success, "path_length": 4.0},
        "policy_stop": {"spl": spl / 2, "success": success / 2, "path_length": 4.0},
        "steps": 40,
        "failure_mode": "success" if success else "out_of_steps",
    }


def _write_run(root: Path, name: str, experiment: str, seed: int, spls: list[float], ablation="none",
               pretrain="seg", overrides: tuple[str, ...] = (), **config):
    run = root / name
    (run / ".hydra").mkdir(parents=True)
    eps = [
        _episode(i, s, float(s > 0), "bed" if i % 2 else "toilet", "easy" if i < 2 else "hard")
        for i, s in enumerate(spls)
    ]
    (run / "metrics.json").write_text(json.dumps({"per_episode": eps, "summary": {}}))
    cfg = {
        "experiment_name": experiment,
        "seed": seed,
        "ablation": {"name": ablation},
        "table": {"row": "VLV ablation (${ablation.name})" if ablation != "none" else experiment.upper(),
                  "paper_frames": "40K (E_train)"},
        "stages": ["evaluate"],
        "pretrain": {"name": pretrain},
        "model": {"name": "dqn"},
        **config,
    }
    (run / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    (run / ".hydra" / "overrides.yaml").write_text(
        yaml.safe_dump([f"+experiment={experiment}", f"seed={seed}", *overrides])
    )


def test_tables_match_metrics(tmp_path: Path):
    sweep = tmp_path / "multirun" / "day" / "time"
    _write_run(sweep, "0", "vlv_yt", 0, [0.5, 0.7, 0.0, 0.9])
    _write_run(sweep, "1", "vlv_yt", 1, [0.6, 0.2, 0.4, 0.0])
    _write_run(sweep, "2", "topological_exploration", 0, [0.1, 0.3, 0.0, 0.2])
    _write_run(sweep, "3", "vlv_syn_ablation", 0, [0.4, 0.4, 0.4, 0.4], ablation="pano360")
    _write_run(tmp_path / "old", "0", "vlv_yt", 1, [0.0, 0.0, 0.0, 0.0])  # an older rerun of seed 1
    import os

    os.utime(tmp_path / "old" / "0" / "metrics.json", (0, 0))
    paths = compare([sweep, tmp_path / "old"], tmp_path / "out")

    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    pooled = np.array([0.5, 0.7, 0.0, 0.9, 0.6, 0.2, 0.4, 0.0])  # both seeds pooled
    # the interval resamples the two seeds and the four episodes (columns in episode order)
    _, lo, hi = two_level_ci({0: dict(enumerate(pooled[:4])), 1: dict(enumerate(pooled[4:]))})
    assert rows["Ours (VLV), V_yt"]["OS-SPL"] == f"{pooled.mean():.3f} [{lo:.3f}, {hi:.3f}]"
    assert rows["Ours (VLV), V_yt"]["n_seeds"] == "2" and rows["Ours (VLV), V_yt"]["seeds"] == "0 1"
    assert rows["Ours (VLV), V_yt"]["Episodes"] == "4"
    assert rows["Ours (VLV), V_yt"]["OS-SPL per seed"] == "0.525 / 0.300"
    assert rows["Ours (VLV), V_yt"]["PS-SPL"].startswith(f"{pooled.mean() / 2:.3f}")
    assert rows["Topological Exploration"]["OS-SPL"].startswith("0.150")
    assert rows["Detection Seeker"]["OS-SPL"] == "missing"  # absent rows are shown, never invented
    assert rows["Ours (VLV), V_yt"]["Paper's # Active Frames"] == "40K (E_train)"  # from the config

    with paths["table_s6__ablations__e_train__oracle_stop"].open() as f:
        abl = {r["Ablation"]: r for r in csv.DictReader(f)}
    assert abl["+ 360-degree videos"]["OS-SPL"].startswith("0.400")
    assert abl["+ true actions"]["OS-SPL"] == "missing"

    with paths["table_s2__oracle_stop_by_difficulty"].open() as f:
        diff = {r["Method"]: r for r in csv.DictReader(f)}
    assert "VLV ablation (pano360)" in diff  # the saved config's interpolation resolved, named once
    assert diff["VLV_YT"]["easy SPL"].startswith(f"{np.mean([0.5, 0.7, 0.6, 0.2]):.3f}")
    html = paths["html"].read_text()
    assert "data:image/png;base64," in html and "Table 1" in html


def test_empty_folder_is_a_clear_error(tmp_path: Path):
    import pytest

    with pytest.raises(FileNotFoundError, match="no metrics.json"):
        compare([tmp_path], tmp_path / "out")


def test_rl_frames_resolved_from_the_saved_config(tmp_path: Path):
    """Hydra saves the config unresolved: an RL row's `model.frames` is `${model.budget.${scale.name}}`."""
    sweep = tmp_path / "sweep"
    _write_run(sweep, "0", "rl_rgb_resnet_dense", 0, [0.2, 0.1, 0.0, 0.3])
    cfg_path = sweep / "0" / ".hydra" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scale"] = {"name": "small", "interaction_frames": 4000}
    budget = {"tiny": 64, "small": 50000}
    cfg["model"] = {"name": "ppo", "budget": budget, "frames": "${model.budget.${scale.name}}"}
    cfg["table"] = {"row": "RL (RGB ResNet)", "paper_frames": "20M (E_train)"}
    cfg_path.write_text(yaml.safe_dump(cfg))
    paths = compare([sweep], tmp_path / "out")
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    row = rows["RL (RGB ResNet), dense"]
    assert row["# Active Frames"] == "50,000"  # the small budget, resolved through ${scale.name}
    assert row["Paper's # Active Frames"] == "20M (E_train)"

    cfg["model"]["frames"] = "${model.budget.${scale.nope}}"  # a broken interpolation names the key
    cfg_path.write_text(yaml.safe_dump(cfg))
    import pytest

    with pytest.raises(ValueError, match="model.frames"):
        compare([sweep], tmp_path / "out2")


def test_trunk_starts_other_than_the_default_are_their_own_rows(tmp_path: Path):
    """Learners start from the pretrained trunk by default (the paper's ImageNet start). A random-init run
    (`pretrain=none`, as every run made before that default) or one from a weights file, of the same
    experiment, ablation and seed, neither replaces nor pools with the plain run: it gets rows of its own
    in Table 1 and Table S6. A row without a trunk (Detection Seeker) is never split by the option."""
    sweep = tmp_path / "sweep"
    _write_run(sweep, "0", "vlv_yt", 0, [0.5, 0.5], pretrain="none")
    _write_run(sweep, "1", "vlv_yt", 0, [0.9, 0.9])
    _write_run(sweep, "2", "vlv_syn_ablation", 0, [0.2, 0.2], ablation="base", pretrain="none")
    _write_run(sweep, "3", "vlv_syn_ablation", 0, [0.3, 0.3], ablation="base")
    _write_run(sweep, "4", "vlv_yt", 0, [0.7, 0.7], pretrain="none")  # a trunk from a weights file
    _write_run(sweep, "5", "detection_seeker", 0, [0.4, 0.4], pretrain="none", model={"name": "none"})
    cfg_path = sweep / "4" / ".hydra" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["model"] = {"name": "dqn", "pretrained_path": "/weights/resnet18.pth"}
    cfg_path.write_text(yaml.safe_dump(cfg))
    paths = compare([sweep], tmp_path / "out")
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    assert rows["Ours (VLV), V_yt"]["OS-SPL"].startswith("0.900")
    assert rows["VLV_YT [pretrain=none]"]["OS-SPL"].startswith("0.500")
    assert rows["VLV_YT [pretrain=file]"]["OS-SPL"].startswith("0.700")
    assert rows["Detection Seeker"]["OS-SPL"].startswith("0.400")
    assert not any("ablation" in m for m in rows)  # E_train ablation runs stay out of Table 1
    with paths["table_s6__ablations__e_train__oracle_stop"].open() as f:
        abl = {r["Ablation"]: r for r in csv.DictReader(f)}
    base = next(k for k in abl if k.startswith("Base") and "pretrain" not in k)
    assert abl[base]["OS-SPL"].startswith("0.300")
    assert abl[base + " [pretrain=none]"]["OS-SPL"].startswith("0.200")
    assert abl["+ true rewards [pretrain=none]"]["OS-SPL"] == "missing"


def test_runs_with_other_options_are_their_own_rows(tmp_path: Path):
    """A learner option set on the command line (`model.return_bound=true`) makes a row of its own in
    Table 1 and Table S6, pooled over its seeds. Overrides that only say where or how a run ran
    (`hydra.*`, `trainer.*`, worker counts, pictures), or that repeat the value the plain runs have, do not
    split a row."""
    sweep = tmp_path / "sweep"
    how = ("hydra.sweep.dir=multirun/x", "trainer.accelerator=cpu", "eval.workers=1", "eval.pictures=0",
           "+sweep=ablations")
    plain, bound = {"return_bound": False, "target_sync": 1000}, {"return_bound": True, "target_sync": 1000}
    scale = {"walkthrough": {"seconds": 180}}
    _write_run(sweep, "0", "vlv_yt", 0, [0.5, 0.5], model=plain, scale=scale)
    _write_run(sweep, "1", "vlv_yt", 1, [0.3, 0.3], model=plain, scale=scale,      # pools with seed 0
               overrides=(*how, "scale.walkthrough.seconds=180"))
    _write_run(sweep, "2", "vlv_yt", 0, [0.9, 0.9], model=bound, scale=scale,
               overrides=("model.return_bound=true",))
    _write_run(sweep, "3", "vlv_yt", 1, [0.7, 0.7], model=bound, scale=scale,
               overrides=("model.return_bound=true", *how))
    _write_run(sweep, "4", "vlv_syn_ablation", 0, [0.2, 0.2], ablation="true_rewards", model=plain)
    _write_run(sweep, "5", "vlv_syn_ablation", 0, [0.6, 0.6], ablation="true_rewards",
               model={**plain, "target_sync": 250, "tau": 0.0},
               overrides=("model.target_sync=250", "+model.tau=0.0"))
    paths = compare([sweep], tmp_path / "out")
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    assert rows["Ours (VLV), V_yt"]["OS-SPL"].startswith("0.400")
    assert rows["Ours (VLV), V_yt"]["seeds"] == "0 1"
    assert rows["VLV_YT [model.return_bound=true]"]["OS-SPL"].startswith("0.800")
    assert rows["VLV_YT [model.return_bound=true]"]["seeds"] == "0 1"
    assert len(rows) == len(experiment_rows("table1")) + 1
    with paths["table_s6__ablations__e_train__oracle_stop"].open() as f:
        abl = {r["Ablation"]: r for r in csv.DictReader(f)}
    assert abl["+ true rewards"]["OS-SPL"].startswith("0.200")
    assert abl["+ true rewards [model.target_sync=250, model.tau=0.0]"]["OS-SPL"].startswith("0.600")
    assert abl["+ true actions [model.target_sync=250, model.tau=0.0]"]["OS-SPL"] == "missing"


def test_ablation_table_by_difficulty_and_against_the_base_at_the_same_seeds(tmp_path: Path):
    """Table S6 has the paper's columns (SPL and success by difficulty, then overall), the OS-SPL of each
    seed, and the change against the base over the seeds the ablation ran, not the base's pooled mean."""
    sweep = tmp_path / "sweep"
    _write_run(sweep, "0", "vlv_syn_ablation", 0, [0.1, 0.1, 0.1, 0.1], ablation="base")
    _write_run(sweep, "1", "vlv_syn_ablation", 1, [0.5, 0.5, 0.5, 0.5], ablation="base")
    _write_run(sweep, "2", "vlv_syn_ablation", 0, [0.4, 0.2, 0.0, 0.2], ablation="true_rewards")
    _write_run(sweep, "3", "vlv_syn_ablation", 2, [0.3, 0.3, 0.3, 0.3], ablation="pano360")
    paths = compare([sweep], tmp_path / "out")
    with paths["table_s6__ablations__e_train__oracle_stop"].open() as f:
        abl = {r["Ablation"]: r for r in csv.DictReader(f)}
    tr = abl["+ true rewards"]
    assert tr["easy SPL"].startswith("0.300") and tr["hard SPL"].startswith("0.100")
    assert tr["medium SPL"] == "-"                        # no medium episodes: nothing invented
    assert tr["easy SR"].startswith("1.000") and tr["hard SR"].startswith("0.500")
    assert tr["OS-SPL"].startswith("0.200") and tr["OS-SPL per seed"] == "0.200"
    assert tr["vs base"] == "+100% [+0%, +200%]"          # against seed 0's base (0.1), not pooled 0.3;
    # the interval pairs each episode with the base's: resampling [0.4, 0.2, 0.0, 0.2] over 0.1 throughout
    base = next(r for k, r in abl.items() if k.startswith("Base"))
    assert base["OS-SPL per seed"] == "0.100 / 0.500" and base["vs base"] == "-"
    assert abl["+ 360-degree videos"]["vs base"] == "-"   # the base has no seed 2
    assert abl["+ true actions"]["vs base"] == "missing"


def test_paired_tool_matches_episodes_across_folders(tmp_path: Path):
    """`vlv.compare.paired` pairs each run folder with its base folder episode by episode: an exact
    doubling is +100% with a zero-width interval overall and by difficulty, an episode only one side
    has is left out, and folders with nothing in common are an error that names them."""
    from vlv.compare.paired import main, paired_rows

    _write_run(tmp_path, "base", "vlv_syn_ablation", 0, [0.1, 0.2, 0.3, 0.4], ablation="base")
    _write_run(tmp_path, "mine", "vlv_syn_ablation", 0, [0.2, 0.4, 0.6, 0.8, 0.9], ablation="pano360")
    rows = {r["group"]: r for r in paired_rows([tmp_path / "mine"], [tmp_path / "base"])}
    assert rows["overall"]["pairs"] == 4                       # the fifth episode has no partner
    assert rows["overall"]["change"] == pytest.approx(1.0)
    assert rows["overall"]["ci90"] == pytest.approx((1.0, 1.0))
    assert rows["easy"]["base"] == pytest.approx(0.15) and rows["hard"]["runs"] == pytest.approx(0.7)
    assert "medium" not in rows
    main(["--runs", str(tmp_path / "mine"), "--base", str(tmp_path / "base")])
    other = tmp_path / "other"
    other.mkdir()
    (other / "metrics.json").write_text(json.dumps({"summary": {}, "per_episode": [
        {"episode": 0, "house": 7, "class": "bed", "oracle_stop": {"spl": 0.5}, "policy_stop": None}]}))
    with pytest.raises(ValueError, match="share no episode"):
        paired_rows([other], [tmp_path / "base"])
    with pytest.raises(ValueError, match="as many folders"):
        paired_rows([other, other], [tmp_path / "base"])
    with pytest.raises(FileNotFoundError, match="no metrics.json"):
        paired_rows([tmp_path], [tmp_path / "base"])


def test_an_option_that_cannot_be_read_never_pools_two_runs(tmp_path: Path):
    """Two runs whose `model.gamma` cannot be resolved at compare time (an environment variable that is
    not set now) may differ: the one that set it on its command line stays a row of its own."""
    sweep = tmp_path / "sweep"
    _write_run(sweep, "0", "vlv_yt", 0, [0.5, 0.5], model={"gamma": "${oc.env:VLV_UNSET_GAMMA_A}"})
    _write_run(sweep, "1", "vlv_yt", 1, [0.9, 0.9], model={"gamma": "${oc.env:VLV_UNSET_GAMMA_B}"},
               overrides=("model.gamma=${oc.env:VLV_UNSET_GAMMA_B}",))
    paths = compare([sweep], tmp_path / "out")
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    assert rows["Ours (VLV), V_yt"]["OS-SPL"].startswith("0.500")
    assert rows["VLV_YT [model.gamma=${oc.env:VLV_UNSET_GAMMA_B}]"]["OS-SPL"].startswith("0.900")


def _table1(paths: dict[str, Path]) -> dict[str, dict[str, str]]:
    with paths["table_1__objectgoal_in_e_test"].open() as f:
        return {r["Method"]: r for r in csv.DictReader(f)}


def test_two_runs_of_one_row_and_seed_keep_the_newest_and_name_both(tmp_path: Path, capsys):
    """A single run and the same row and seed in a sweep are one training draw twice: the newest
    metrics.json (modification time) is the row's seed 0, the other is left out, and both folders are
    named on stderr and in report.md. Swapping the times swaps the choice, so it is the rule, not order;
    on equal times the later path is kept."""
    import os

    single, sweep = tmp_path / "outputs", tmp_path / "multirun"
    _write_run(single, "a", "vlv_yt", 0, [0.2, 0.2])
    _write_run(sweep, "0", "vlv_yt", 0, [0.8, 0.8])
    _write_run(sweep, "1", "vlv_yt", 1, [0.4, 0.4])
    old, new = single / "a", sweep / "0"
    # equal times: the later path in sorted order, outputs/a after multirun/0
    for (t_old, t_new), seed0, why in (((100, 200), 0.8, "newer metrics.json"),
                                       ((200, 100), 0.2, "newer metrics.json"),
                                       ((100, 100), 0.2, "metrics.json as new; the later path")):
        os.utime(old / "metrics.json", (t_old, t_old))
        os.utime(new / "metrics.json", (t_new, t_new))
        kept, dropped = (new, old) if seed0 == 0.8 else (old, new)
        out = tmp_path / f"out{t_old}{t_new}"
        paths = compare([single, sweep], out)
        row = _table1(paths)["Ours (VLV), V_yt"]
        assert row["OS-SPL"].startswith(f"{(2 * seed0 + 2 * 0.4) / 4:.3f}")   # seed 0 once, not twice
        assert row["OS-SPL per seed"] == f"{seed0:.3f} / 0.400" and row["n_seeds"] == "2"
        note = (f"duplicate: vlv_yt, seed 0, has runs in {kept} and {dropped}; kept {kept} "
                f"({why}), left out {dropped}")
        assert note in capsys.readouterr().err
        report = (out / "report.md").read_text()
        assert f"- {note}" in report and "3 metrics.json found: 2 compared, 0 skipped" in report


def test_unreadable_and_foreign_metrics_are_skipped_with_path_and_reason(tmp_path: Path, capsys):
    """Beside a valid run: a truncated metrics.json of the same row and seed (newer, as a damaged rerun
    is), one of another schema, one with no episodes, a folder named metrics.json, and a run whose Hydra
    config is not YAML. Each is listed with its path and reason on stderr and in report.md, the valid run
    is the row, and the command exits 0."""
    import os

    from vlv.compare.__main__ import main

    sweep = tmp_path / "sweep"
    _write_run(sweep, "good", "vlv_yt", 0, [0.6, 0.4])
    for name in ("corrupt", "foreign", "empty", "badyaml"):
        _write_run(sweep, name, "vlv_yt", 0, [0.0, 0.0])
    (sweep / "corrupt" / "metrics.json").write_text('{"summary": {"oracle_stop": ')
    (sweep / "foreign" / "metrics.json").write_text(json.dumps({"accuracy": 0.9, "loss": 0.1}))
    (sweep / "empty" / "metrics.json").write_text(json.dumps({"summary": {}, "per_episode": []}))
    (sweep / "badyaml" / ".hydra" / "config.yaml").write_text("seed: [0\n")
    (sweep / "dir" / "metrics.json").mkdir(parents=True)
    os.utime(sweep / "good" / "metrics.json", (0, 0))  # the damaged runs are newer
    main([str(sweep), "--out", str(tmp_path / "out")])      # returns: exit status 0
    err = capsys.readouterr().err
    report = (tmp_path / "out" / "report.md").read_text()
    reasons = {
        "corrupt": "invalid JSON (Expecting value: line 1 column 29 (char 28))",
        "foreign": "not vlv's metrics.json schema: no summary and no per_episode (its keys: accuracy, loss)",
        "empty": "not vlv's metrics.json schema: per_episode is empty",
        "dir": "cannot be read (IsADirectoryError",
        "badyaml": f"{sweep / 'badyaml' / '.hydra' / 'config.yaml'}: cannot be read as YAML (ParserError",
    }
    for name, reason in reasons.items():
        line = f"skipped {sweep / name / 'metrics.json'}: {reason}"
        assert line in err and f"- {line}" in report, name
    assert "6 metrics.json found: 1 compared, 5 skipped" in report and "duplicate" not in report
    row = _table1({"table_1__objectgoal_in_e_test": tmp_path / "out" / "table_1__objectgoal_in_e_test.csv"})
    assert row["Ours (VLV), V_yt"]["OS-SPL"].startswith("0.500") and row["Ours (VLV), V_yt"]["seeds"] == "0"


def test_nothing_readable_exits_non_zero_naming_every_file(tmp_path: Path):
    from vlv.compare.__main__ import NothingToCompare, main

    _write_run(tmp_path, "a", "vlv_yt", 0, [0.5])
    _write_run(tmp_path, "b", "vlv_yt", 1, [0.5])
    (tmp_path / "a" / "metrics.json").write_text("not json")
    (tmp_path / "b" / "metrics.json").write_text("[1, 2]")
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path), "--out", str(tmp_path / "out")])
    msg = str(exc.value.code)  # a message, not 0: Python exits with status 1 and prints it on stderr
    assert msg.startswith(f"python -m vlv.compare: no run under {tmp_path} can be compared:")
    assert f"skipped {tmp_path / 'a' / 'metrics.json'}: invalid JSON" in msg
    assert f"skipped {tmp_path / 'b' / 'metrics.json'}: not vlv's metrics.json schema: a JSON list" in msg
    with pytest.raises(NothingToCompare):
        compare([tmp_path], tmp_path / "out")
    assert not (tmp_path / "out").exists()  # no report that looks like a result


def test_schema_check_knows_both_of_vlvs_schemas():
    from vlv.compare.collect import metrics_problem

    ep = {"episode": 0, "oracle_stop": {"spl": 0.5}, "policy_stop": None}
    assert metrics_problem({"summary": {}, "per_episode": [ep], "meta": {}}) is None
    assert metrics_problem({"reach_near": 0.9, "reach_far": 0.1, "learner": "dqn"}) is None
    assert metrics_problem({"reach_near": 0.9}) == "not vlv's branching schema: reach_far not a number"
    assert metrics_problem({"summary": [], "per_episode": [ep]}) == (
        "not vlv's metrics.json schema: summary is not an object")
    assert metrics_problem({"summary": {}, "per_episode": [{"episode": 0, "spl": 0.5}]}) == (
        "not vlv's metrics.json schema: per_episode[0] lacks episode, oracle_stop or policy_stop")
    none = {"episode": 0, "oracle_stop": None, "policy_stop": None}
    assert metrics_problem({"summary": {}, "per_episode": [none]}) == (
        "no episode has an SPL under either stop mode")


def test_seeds_say_how_many_and_which(tmp_path: Path):
    """Markdown and HTML: "2 (0,2)"; CSV: `n_seeds` 2 and `seeds` "0 2"; a missing row: 0 and ""."""
    sweep = tmp_path / "sweep"
    _write_run(sweep, "0", "vlv_yt", 2, [0.5, 0.5])
    _write_run(sweep, "1", "vlv_yt", 0, [0.3, 0.3])
    _write_run(sweep, "2", "vlv_syn_ablation", 1, [0.2, 0.2], ablation="base")
    paths = compare([sweep], tmp_path / "out")
    md = paths["markdown"].read_text()
    assert "| Ours (VLV), V_yt | - | 40K (E_train) | - | 2 (0,2) | 2 |" in md
    assert "<td>2 (0,2)</td>" in paths["html"].read_text()
    rows = _table1(paths)
    assert (rows["Ours (VLV), V_yt"]["n_seeds"], rows["Ours (VLV), V_yt"]["seeds"]) == ("2", "0 2")
    assert (rows["Detection Seeker"]["n_seeds"], rows["Detection Seeker"]["seeds"]) == ("0", "")
    assert "Seeds" not in rows["Detection Seeker"]
    with paths["table_s6__ablations__e_train__oracle_stop"].open() as f:
        base = next(r for r in csv.DictReader(f) if r["Ablation"].startswith("Base"))
    assert (base["n_seeds"], base["seeds"]) == ("1", "1")


def test_paired_names_a_bad_file_a_folder_given_twice_and_a_repeated_seed(tmp_path: Path, capsys):
    from vlv.compare.collect import UnreadableRun
    from vlv.compare.paired import main, paired_rows

    _write_run(tmp_path, "b0", "vlv_syn_ablation", 0, [0.1, 0.2], ablation="base")
    _write_run(tmp_path, "b1", "vlv_syn_ablation", 1, [0.1, 0.2], ablation="base")
    _write_run(tmp_path, "m0", "vlv_syn_ablation", 0, [0.2, 0.4], ablation="pano360")
    _write_run(tmp_path, "m0copy", "vlv_syn_ablation", 0, [0.2, 0.4], ablation="pano360")
    _write_run(tmp_path, "bad", "vlv_syn_ablation", 1, [0.2, 0.4], ablation="pano360")
    (tmp_path / "bad" / "metrics.json").write_text("{")
    with pytest.raises(UnreadableRun, match=f"^{tmp_path / 'bad' / 'metrics.json'}: invalid JSON"):
        paired_rows([tmp_path / "m0", tmp_path / "bad"], [tmp_path / "b0", tmp_path / "b1"])
    with pytest.raises(SystemExit, match="bad/metrics.json: invalid JSON"):
        main(["--runs", str(tmp_path / "m0"), str(tmp_path / "bad"),
              "--base", str(tmp_path / "b0"), str(tmp_path / "b1")])
    with pytest.raises(ValueError, match="given twice in --base"):
        paired_rows([tmp_path / "m0", tmp_path / "m0copy"], [tmp_path / "b0", tmp_path / "b0"])
    main(["--runs", str(tmp_path / "m0"), str(tmp_path / "m0copy"),
          "--base", str(tmp_path / "b0"), str(tmp_path / "b1")])
    out, err = capsys.readouterr()
    warning = (f"{tmp_path / 'm0'} and {tmp_path / 'm0copy'} in --runs record the same row "
               "(vlv_syn_ablation, pano360) and seed 0: one training draw may count twice")
    assert warning in err and f"Warning: {warning}." in out and "| overall |" in out


def test_the_recorded_finish_time_beats_the_file_time(tmp_path: Path):
    """A metrics.json that records when it was written (`provenance.finished_unix`) is dated by that, not
    by its file time (a checkout or copy resets file times)."""
    import os

    from vlv.compare.collect import collect

    _write_run(tmp_path / "outputs", "a", "vlv_yt", 0, [0.2, 0.2])
    _write_run(tmp_path / "multirun", "0", "vlv_yt", 0, [0.8, 0.8])
    a, b = tmp_path / "outputs" / "a" / "metrics.json", tmp_path / "multirun" / "0" / "metrics.json"
    doc = json.loads(a.read_text())
    a.write_text(json.dumps({**doc, "provenance": {"finished_unix": 300.0}}))
    os.utime(a, (100, 100))
    os.utime(b, (200, 200))  # newer on disk, but a says it finished later
    got = collect([tmp_path])
    assert [r.path for r in got.runs] == [a.parent]
    assert [d.dropped for d in got.duplicates] == [b.parent]
