"""Every command the documentation names runs (issue 44, item 9).

`ENTRY_POINTS` says, for each `python -m vlv...` module that README.md or docs/*.md name, which test runs it
at its smallest size, and `BENCH_PARTS` the same for each part of `python -m vlv.bench`. A command named in
the docs with no row here, a row whose module does not exist or cannot run as `python -m`, and a row whose
test is gone all fail `test_every_documented_command_exists_and_has_a_smoke_test`, so a newly documented
command cannot go untested. The commands no other file runs are run here: every benchmark at its smallest
sizes (`python -m vlv.bench all --quick`), and, on one `python -m vlv.train` run made from the session's
cold vlv_yt cache, `vlv.compare` on its run folder, `vlv.studies.probe` on its learner and
`vlv.data.pair_sheet`.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tests.conftest import tiny_run_overrides

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
HERE = "tests/test_entry_points.py"

# module -> the test that runs it (`file::test`), at its smallest size
ENTRY_POINTS: dict[str, str] = {
    "vlv.train": "tests/test_compare_rows.py::test_a_new_experiment_file_alone_is_a_row_of_table_1",
    "vlv.bench": f"{HERE}::test_bench_all_quick_prints_every_benchmarks_figures",
    "vlv.compare": f"{HERE}::test_compare_cli_tables_a_pipeline_run",
    "vlv.compare.paired": "tests/test_compare.py::test_paired_tool_matches_episodes_across_folders",
    "vlv.data.ingest": ("tests/test_data_ingest_cli.py::"
                        "test_acceptance_folder_keeps_120_and_40_frames_and_skips_the_broken"),
    "vlv.data.pair_sheet": f"{HERE}::test_pair_sheet_builds_a_store_and_draws_its_pairs",
    "vlv.data.sources.fetch": ("tests/test_data_fetch.py::"
                               "test_fetch_records_every_failure_then_ingests_and_resumes"),
    "vlv.evaluate": "tests/test_eval_stage.py::test_calibrate_then_evaluate_then_reevaluate",
    "vlv.evaluate.rescore": "tests/test_eval_rescore.py::test_rescore_hand_worked",
    # `Prefetch` runs `python -m vlv.pipeline.prefetch` in a second process
    "vlv.pipeline.prefetch": ("tests/test_pipeline_prefetch.py::"
                              "test_prefetched_detector_is_the_one_built_here"),
    "vlv.pipeline.plan": "tests/test_pipeline_inputs.py::test_plan_cli_lists_what_a_run_would_build",
    "vlv.sim.show": "tests/test_sim_world.py::test_show_writes_map_and_views",
    "vlv.studies.branching": "tests/test_studies_branching.py::test_cli_figure_draws_a_sweeps_value_maps",
    "vlv.studies.ceiling": "tests/test_studies_ceiling.py::test_cli_smoke",
    "vlv.studies.probe": f"{HERE}::test_probe_cli_scores_the_runs_learner",
    "vlv.studies.reach": "tests/test_studies_reach.py::test_cli_takes_the_discount_of_a_run",
    "vlv.studies.reward_report": "tests/test_studies_reward_report.py::test_threshold_sweep_known_counts",
}
# part of `python -m vlv.bench` -> the test that runs it
BENCH_PARTS: dict[str, str] = {
    "sim": "tests/test_sim_env.py::test_sim_benchmark_prints_the_json_figures",
    "labels": "tests/test_labels_config.py::test_bench_prints_json_last",
    "rooms": "tests/test_bench_rooms.py::test_rooms_bench_quick_prints_every_input_and_json_last",
    **dict.fromkeys(("data", "learn", "nav", "rl", "all"),
                    f"{HERE}::test_bench_all_quick_prints_every_benchmarks_figures"),
}


def documented_modules() -> dict[str, list[str]]:
    """{module: [files naming it]} for every `python -m vlv...` in README.md and docs/*.md."""
    found: dict[str, list[str]] = {}
    for doc in DOCS:
        for mod in re.findall(r"python -m (vlv(?:\.\w+)*)", doc.read_text(encoding="utf-8")):
            found.setdefault(mod, []).append(doc.name)
    return found


def documented_bench_parts() -> set[str]:
    """The parts named after `python -m vlv.bench` (`{sim,data,...}` or one name) in the docs."""
    parts: set[str] = set()
    for doc in DOCS:
        for group, one in re.findall(r"python -m vlv\.bench (?:\{([\w,]+)\}|([a-z]\w*))",
                                     doc.read_text(encoding="utf-8")):
            parts.update(group.split(",") if group else [one])
    return parts


def runs_as_main(module: str) -> bool:
    """Whether `python -m module` runs something: a package with `__main__`, or a module with a
    `__name__ == "__main__"` block."""
    try:
        spec = importlib.util.find_spec(module)
    except ModuleNotFoundError:  # a parent package is missing
        return False
    if spec is None or spec.origin is None:
        return False
    if spec.submodule_search_locations is not None:  # a package
        return importlib.util.find_spec(f"{module}.__main__") is not None
    return '__name__ == "__main__"' in Path(spec.origin).read_text(encoding="utf-8")


def test_every_documented_command_exists_and_has_a_smoke_test() -> None:
    from vlv.bench.__main__ import BENCHES, MEASURES

    documented = documented_modules()
    assert {"vlv.train", "vlv.bench", "vlv.compare"} <= set(documented)  # the parser finds them at all
    untested = {m: docs for m, docs in documented.items() if m not in ENTRY_POINTS}
    assert not untested, f"documented commands with no smoke test in ENTRY_POINTS: {untested}"
    missing = [m for m in documented if not runs_as_main(m)]
    assert not missing, f"documented commands whose module does not exist or does not run as -m: {missing}"
    parts = documented_bench_parts()
    assert {"learn", "nav"} <= parts
    known = {*BENCHES, *MEASURES, "all"}
    assert parts <= known, f"documented benchmarks that vlv.bench lacks: {parts - known}"
    assert set(BENCH_PARTS) == known, "every part of vlv.bench needs a row in BENCH_PARTS"
    for name, where in [*ENTRY_POINTS.items(), *((f"vlv.bench.{k}", v) for k, v in BENCH_PARTS.items())]:
        path, _, test = where.partition("::")
        text = (REPO / path).read_text(encoding="utf-8")
        assert re.search(rf"^def {test}\(", text, re.M), f"{name}: {where} does not exist"
        parent, _, leaf = name.rpartition(".")
        names = [name, f"from {parent} import {leaf}", *(["vlv.bench.__main__"] * (parent == "vlv.bench"))]
        assert any(n in text for n in names), f"{name}: {path} never names the module ({names})"


# Commands whose command line is Hydra's (overrides, and Hydra's --help); every other one takes argparse flags
# for its own options, with trailing key=value config overrides where it composes a run's config.
HYDRA_COMMANDS = {"vlv.train", "vlv.studies.branching"}


def test_every_other_command_takes_flags_and_answers_help_with_its_usage(capsys) -> None:
    for name in sorted(set(ENTRY_POINTS) - HYDRA_COMMANDS):
        spec = importlib.util.find_spec(name)
        assert spec is not None
        module = importlib.import_module(f"{name}.__main__" if spec.submodule_search_locations else name)
        try:
            module.main(["--help"])
        except SystemExit as stop:
            assert stop.code in (0, None), name
        out = capsys.readouterr().out
        assert out.startswith(f"usage: python -m {name} "), f"{name} --help: {out[:120]!r}"


def test_bench_rejects_arguments_for_all_and_unknown_names(capsys) -> None:
    from vlv.bench.__main__ import main

    with pytest.raises(SystemExit, match="takes no benchmark arguments"):
        main(["all", "--steps", "3"])
    with pytest.raises(SystemExit, match="unknown benchmark 'gpu'"):
        main(["gpu"])
    main(["--help"])
    assert "--quick" in capsys.readouterr().out


@pytest.mark.slow
def test_bench_all_quick_prints_every_benchmarks_figures(tmp_path) -> None:
    """`python -m vlv.bench all --quick`: each benchmark at its smallest sizes, each ending in its JSON
    line. The nav benchmark is the one the planner's speed work was judged by (its mapping + planning
    share); the figures are only checked for what holds at any speed."""
    from vlv.bench.__main__ import BENCHES, QUICK

    # Its own process, as a user runs it, with its temporary stores in a short temp dir of its own (loader
    # workers open a socket under it, whose path holds 107 bytes: tmp_path can be longer than that allows).
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        env = {**os.environ, "VLV_BENCH_CACHE": str(tmp_path / "cache"), "TMPDIR": tmp,
               "PYTHONPATH": str(REPO / "src")}  # the cache: the data benchmark's test videos
        r = subprocess.run([sys.executable, "-m", "vlv.bench", "all", "--quick"], capture_output=True,
                           text=True, env=env, timeout=900, cwd=REPO)
    assert r.returncode == 0, r.stderr[-4000:]
    out = r.stdout
    figures = {}
    for line in out.splitlines():
        if line.startswith("{"):
            d = json.loads(line)
            figures[d["bench"]] = d
    assert list(figures) == list(BENCHES)
    assert out.rstrip().endswith(json.dumps(figures["rl"]))

    nav = figures["nav"]
    assert nav["episodes"] == 1 and nav["max_steps"] == 20 and "episodes_per_min_2w" not in nav  # QUICK
    shares = [v for k, v in nav.items() if k.startswith("share_") and k != "share_mapping_planning"]
    assert len(shares) == 6 and sum(shares) == pytest.approx(1.0, abs=0.01)
    map_plan = nav["share_mapping_planning"]
    assert map_plan == pytest.approx(nav["share_mapping"] + nav["share_planning"], abs=1e-3)
    assert 0 < map_plan < 1 and 1 <= nav["mean_steps"] <= 20
    assert f"mapping + planning share of a navigation step (1 worker): {map_plan:.3f}" in out

    learn = figures["learn"]
    assert learn["settings"] == ["eager"] and learn["batch"] == 4 and learn["image_size"] == 32
    assert learn["small_memory_sps"] > 0 and learn["small_loader_over_memory"] == pytest.approx(
        learn["small_loader_sps"] / learn["small_memory_sps"], rel=0.02)
    rl = figures["rl"]
    assert rl["image_size"] == 32 and rl["train_fps_1proc"] > 0 and "train_fps_2proc" not in rl
    assert rl["hours_per_100k_frames"] == pytest.approx(1e5 / rl["train_fps_1proc"] / 3600, abs=0.01)
    data = figures["data"]
    assert data["quick"] and data["syn_frames_s_1w"] > 0 and data["loader_over_memory"] > 0
    assert data["ingest_kept"] >= 1 and data["store_bytes_per_frame_224"] > 0
    assert data["small_all_sources_s"] == pytest.approx(
        sum(v for k, v in data.items() if k.startswith("small_") and k != "small_all_sources_s"), abs=0.2)
    assert figures["sim"]["raw_fps_64"] > 0 and figures["labels"]["scale"] == "tiny"
    assert QUICK["nav"] == ["--episodes", "1", "--max-steps", "20", "--workers", "1"]


# ------------------------------------------------------------------ commands on a pipeline run


@pytest.fixture(scope="module")
def hydra_run(tmp_path_factory: pytest.TempPathFactory, cold_vlv_yt: Path) -> Path:
    """A `python -m vlv.train +experiment=vlv_yt scale=tiny` run folder (`.hydra/` and all), every stage a
    cache hit on a copy of the session's cold vlv_yt cache (only evaluation runs again)."""
    root = tmp_path_factory.mktemp("entry_points")
    shutil.copytree(cold_vlv_yt / ".cache", root / ".cache")
    run = root / "sweep" / "vlv_yt_s0"
    overrides = [o for o in tiny_run_overrides("vlv_yt", root) if not o.startswith("paths.output_dir")]
    subprocess.run([sys.executable, "-m", "vlv.train", *overrides, f"hydra.run.dir={run}"], check=True,
                   cwd=root, env={**os.environ, "PYTHONPATH": str(SRC)}, capture_output=True, text=True)
    return run


@pytest.mark.slow
def test_compare_cli_tables_a_pipeline_run(hydra_run: Path, tmp_path: Path, capsys) -> None:
    """`python -m vlv.compare DIR --out OUT` on a sweep folder: Table 1 holds the run as a row of its own
    (a tiny run), with its own OS-SPL, and the declared rows it lacks are marked missing."""
    from vlv.compare.__main__ import main

    main([str(hydra_run.parent), "--out", str(tmp_path / "report")])
    printed = capsys.readouterr().out
    assert "Table 1" in printed and "wrote " in printed
    with (tmp_path / "report" / "table_1__objectgoal_in_e_test.csv").open() as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    mine = rows["Ours (VLV), V_yt [scale=tiny]"]
    spl = json.loads((hydra_run / "metrics.json").read_text())["summary"]["oracle_stop"]["spl"]
    assert mine["n_seeds"] == "1" and mine["seeds"] == "0" and mine["OS-SPL"].startswith(f"{spl:.3f}")
    assert rows["Detection Seeker"]["OS-SPL"] == "missing"
    assert (tmp_path / "report" / "report.md").is_file()


@pytest.mark.slow
def test_probe_cli_scores_the_runs_learner(hydra_run: Path, capsys) -> None:
    """`python -m vlv.studies.probe NAME=LEARNER_DIR`: one JSON line for chance and one for the learner, named
    EXPERIMENT_sSEED so it carries its experiment and seed, over the poses asked for."""
    from vlv.studies.probe import main

    learner = json.loads((hydra_run / "artifacts.json").read_text())["learner"]
    assert main([f"vlv_yt_s0={learner}", "--houses", "1", "--per-house", "4", "--img-size", "32"]) == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.strip().splitlines()]
    assert [d["name"] for d in lines] == ["chance", "vlv_yt_s0"]
    chance, vlv = lines
    assert chance["within_30"] == pytest.approx(0.25)
    assert vlv["experiment"] == "vlv_yt" and vlv["seed"] == 0 and 1 <= vlv["n"] <= 4
    assert 0.0 <= vlv["within_30"] <= vlv["within_60"] <= 1.0


@pytest.mark.slow
def test_pair_sheet_builds_a_store_and_draws_its_pairs(hydra_run: Path, tmp_path: Path, capsys) -> None:
    """`python -m vlv.data.pair_sheet --out DIR dataset=syn` (at tiny sizes) builds V_syn under DIR and draws
    a contact sheet of its pairs; `--store` draws the run's own frame store."""
    from vlv.data.pair_sheet import main
    from vlv.data.store import FrameStore

    png = main(["--out", str(tmp_path), "--pairs", "4", "dataset=syn", "scale=tiny", "scale.houses.video=1"])
    assert png == tmp_path / "syn_pairs.png" and png.stat().st_size > 5000
    built = FrameStore(tmp_path / "store_syn")
    assert built.source == "syn" and built.views == 4 and len(built.videos) == 2  # 1 house x 2 tours
    store = json.loads((hydra_run / "artifacts.json").read_text())["data"]
    png = main(["--store", store, "--out", str(tmp_path / "run"), "--pairs", "2"])
    assert png.parent == tmp_path / "run" and png.stat().st_size > 2000
    assert capsys.readouterr().out.split() == [str(tmp_path / "syn_pairs.png"), str(png)]
    with pytest.raises(SystemExit):   # argparse: "the following arguments are required: --out"
        main(["dataset=syn"])
