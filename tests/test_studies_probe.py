"""The direction probe against known answers: the perfect value function, a constant and its inverse."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vlv.nav.oracle_values import OracleValueFunction
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World
from vlv.studies.probe import (
    best_direction,
    direction_probe,
    main,
    probe_poses,
    probe_views,
    rank_correlation,
    render_probes,
)

TOILET = 4


@pytest.fixture(scope="module")
def worlds():
    with World(two_room_house(), img_size=32) as w:
        yield [w]


class Constant:
    """Every view scores the same: argmax picks view 0 (east)."""

    def values(self, images: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
        return torch.zeros(len(images))


class Negated(OracleValueFunction):
    """The oracle turned upside down: it points away from the target."""

    def values(self, images, classes, poses=None):
        return -super().values(images, classes, poses)


def test_best_direction_points_at_the_toilet(worlds) -> None:
    # (6.0, 0.4): the toilet's west edge is 1.5 m due east (yaw 0 = direction 0)
    assert best_direction(worlds[0], 6.0, 0.4, TOILET) == 0


def test_probe_known_answers(worlds) -> None:
    poses = probe_poses(worlds, per_world=16, seed=3)
    assert len(poses) >= 12 and all(0 <= p.best < 12 for p in poses)
    assert probe_poses(worlds, per_world=16, seed=3) == poses  # seeded
    oracle = direction_probe(OracleValueFunction(gamma=0.99), worlds, poses, progress=False)
    assert oracle["n"] == len(poses)
    assert oracle["within_60"] >= 0.9 and oracle["mean_error_deg"] <= 30.0, oracle
    assert oracle["contrast"] > 0.0 and oracle["distance_rank_corr"] > 0.8, oracle
    views = probe_views(worlds, poses, progress=False)  # rendered once, the same answer
    assert direction_probe(OracleValueFunction(gamma=0.99), worlds, poses, views, progress=False) == oracle
    # a constant always picks view 0, so its errors are the true directions' distances from view 0
    const = direction_probe(Constant(), worlds, poses, progress=False)
    err = np.array([min(p.best, 12 - p.best) for p in poses])
    assert const["within_30"] == pytest.approx(np.mean(err <= 1))
    assert const["mean_error_deg"] == pytest.approx(30.0 * err.mean())
    assert const["contrast"] == 0.0 and const["distance_rank_corr"] == 0.0
    away = direction_probe(Negated(gamma=0.99), worlds, poses, progress=False)
    assert away["mean_error_deg"] >= 120.0 and away["within_30"] < oracle["within_30"], away
    assert away["distance_rank_corr"] < -0.8


def test_probe_split_by_sight(worlds) -> None:
    poses = probe_poses(worlds, per_world=16, seed=3)
    views, visible = render_probes(worlds, poses, progress=False)
    assert np.array_equal(views, probe_views(worlds, poses, progress=False))
    assert visible.shape == (len(poses), 12) and visible.dtype == bool
    in_sight = visible.any(axis=1)
    assert 0 < in_sight.sum() < len(poses)  # the fixture has poses with and without the toilet in view
    # a constant picks view 0, so it shows the target exactly where view 0 does
    const = direction_probe(Constant(), worlds, poses, views, progress=False, visible=visible)
    assert const["n_visible"] == int(in_sight.sum())
    assert const["shows_target"] == pytest.approx(visible[in_sight, 0].mean())
    assert const["shows_target_chance"] == pytest.approx(visible[in_sight].mean(axis=1).mean())
    err = np.array([min(p.best, 12 - p.best) for p in poses])
    assert const["within_30_visible"] == pytest.approx(np.mean(err[in_sight] <= 1))
    assert const["within_30_hidden"] == pytest.approx(np.mean(err[~in_sight] <= 1))
    # the oracle looks at the target whenever it is in sight far more often than chance
    oracle = direction_probe(OracleValueFunction(gamma=0.99), worlds, poses, views, progress=False,
                             visible=visible)
    assert oracle["shows_target"] > oracle["shows_target_chance"] + 0.2, oracle
    with pytest.raises(ValueError, match="visible must have shape"):
        direction_probe(Constant(), worlds, poses, views, progress=False, visible=visible[:, :6])


def test_rank_correlation_known_answers() -> None:
    assert rank_correlation([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert rank_correlation([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert rank_correlation([1, 1, 1], [1, 2, 3]) == 0.0
    # ties take their average rank: ranks (0.5, 0.5, 2) against (0, 1, 2)
    r = np.corrcoef([0.5, 0.5, 2.0], [0.0, 1.0, 2.0])[0, 1]
    assert rank_correlation([5, 5, 9], [1, 2, 3]) == pytest.approx(r)


def test_probe_errors(worlds, capsys) -> None:
    with pytest.raises(ValueError, match="per_world"):
        probe_poses(worlds, per_world=0, seed=0)
    with pytest.raises(ValueError, match="no probe poses"):
        direction_probe(Constant(), worlds, [], progress=False)
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        main(["base=/nonexistent/learner"])
    with pytest.raises(SystemExit):
        main(["no_equals_sign"])
    assert "NAME=CHECKPOINT" in capsys.readouterr().err


def test_cli_prints_one_json_line_per_value_function(capsys) -> None:
    assert main(["oracle=oracle", "--houses", "1", "--per-house", "4", "--img-size", "32"]) == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.strip().splitlines()]
    assert [d["name"] for d in lines] == ["chance", "oracle"]
    assert lines[0]["within_30"] == pytest.approx(0.25)
    assert lines[1]["n"] >= 1 and lines[1]["within_60"] >= 0.75
    assert lines[1]["n_visible"] <= lines[1]["n"] and "within_30_hidden" in lines[1]


def test_probe_intervals_and_record_names(worlds) -> None:
    from vlv.studies.probe import name_fields

    poses = probe_poses(worlds, per_world=16, seed=3)
    views, visible = render_probes(worlds, poses, progress=False)
    out = direction_probe(OracleValueFunction(gamma=0.99), worlds, poses, views, progress=False,
                          visible=visible)
    for key in ("within_30", "within_30_visible", "within_30_hidden"):
        lo, hi = out[key + "_ci"]
        assert 0.0 <= lo <= out[key] <= hi <= 1.0
    assert name_fields("vlv_yt_s2") == {"experiment": "vlv_yt", "seed": 2}
    assert name_fields("vlv_syn_ablation_base_s0") == {"experiment": "vlv_syn_ablation_base", "seed": 0}
    assert name_fields("oracle") == {}


def test_cli_reads_the_sim_of_a_run_folder(tmp_path, capsys) -> None:
    """`--run DIR` probes the houses and image size the run used: the same lines as the flags that spell
    them out; a flag beside --run is refused."""
    from tests.conftest import saved_run

    run = saved_run(tmp_path / "run", ["scale=tiny", "sim.world_seed=2"])
    common = ["oracle=oracle", "--houses", "1", "--per-house", "4"]
    assert main([*common, "--run", str(run)]) == 0
    from_run = capsys.readouterr().out
    assert main([*common, "--world-seed", "2", "--img-size", "32"]) == 0
    assert capsys.readouterr().out == from_run
    with pytest.raises(SystemExit):
        main([*common, "--run", str(run), "--style", "v2"])
    assert "--run gives the sim settings" in capsys.readouterr().err
