"""f_comb, the direction heap, the stop criterion and its calibration arithmetic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlv.evaluate.calibrate import spl_by_threshold
from vlv.nav.high_level import Direction, DirectionHeap, f_comb
from vlv.nav.low_level import sample_goals, step_budget
from vlv.nav.stopping import StopCriterion, load_thresholds, save_thresholds


def test_f_comb_hand_values() -> None:
    # l = (1, 1, 1): f + 1[D >= 0.5](1 + D) + 0.05 max(10 - d, 0)
    assert f_comb(0.3, 0.6, 4.0, 1, 1, 1) == pytest.approx(0.3 + 1.6 + 0.3)
    assert f_comb(0.3, 0.4, 4.0, 1, 1, 1) == pytest.approx(0.3 + 0.0 + 0.3)  # detector below 0.5
    assert f_comb(0.3, 0.6, 12.0, 1, 1, 1) == pytest.approx(0.3 + 1.6)  # beyond 10 m: no bonus
    assert f_comb(0.3, 0.6, math.inf, 1, 1, 1) == pytest.approx(1.9)  # unreachable
    assert f_comb(0.9, 0.9, 0.0, 0, 0, 1) == pytest.approx(0.5)  # topological exploration
    assert f_comb(0.9, 0.9, 0.0, 0, 1, 1) == pytest.approx(1.9 + 0.5)  # detection seeker


def test_heap_pops_in_f_comb_order_after_rescoring() -> None:
    rng = np.random.default_rng(0)
    heap = DirectionHeap(1.0, 1.0, 1.0, rng=np.random.default_rng(1))
    dirs = []
    for n in range(4):
        for k in range(12):
            d = Direction(n, k, k * math.pi / 6, (float(n), 0.0), float(rng.random()), float(rng.random()))
            dirs.append(d)
            heap.push(d)
    assert len(heap) == 48

    def dist(goals: list[tuple[float, float]]) -> list[float]:  # Euclidean from the point (10, 0)
        return [math.hypot(x - 10.0, y) for x, y in goals]

    heap.rescore(dist)
    popped = [heap.pop() for _ in range(len(dirs))]
    scores = [f_comb(d.value, d.det, math.hypot(d.goal[0] - 10.0, d.goal[1]), 1, 1, 1) for d in popped]
    assert all(a >= b - 1e-12 for a, b in zip(scores, scores[1:], strict=False))
    assert max(scores) == pytest.approx(scores[0])
    with pytest.raises(IndexError):
        heap.pop()


def test_sample_goals_within_spread_and_ring() -> None:
    goals = sample_goals(np.random.default_rng(0), 1.0, 2.0, math.pi / 3, k=100, spread_deg=7.0)
    assert len(goals) == 100
    for x, y in goals:
        r = math.hypot(x - 1.0, y - 2.0)
        a = math.degrees(math.atan2(y - 2.0, x - 1.0) - math.pi / 3)
        assert 1.0 <= r <= 2.0 and abs(a) <= 7.0 + 1e-9
    assert step_budget(1.5) == math.ceil(2 * 1.5 / 0.25 + 6)


def test_stop_criterion_median_depth_and_tau(tmp_path) -> None:
    depth = np.full((10, 10), 5.0, dtype=np.float32)
    depth[:4, :4] = np.arange(16, dtype=np.float32).reshape(4, 4) / 10.0  # median 0.75
    near = np.zeros((10, 10), bool)
    near[:4, :4] = True
    far = np.zeros((10, 10), bool)
    far[6:, 6:] = True
    stop = StopCriterion({"toilet": 1.0, "bed": 0.5}, tau=0.75)
    assert stop.proxy([(4, 0.9, near), (4, 0.9, far)], depth, 4) == pytest.approx(0.75)
    assert stop.proxy([(4, 0.7, near)], depth, 4) == math.inf  # below tau
    assert stop.proxy([(0, 0.9, near)], depth, 4) == math.inf  # other class
    assert stop.fires(0.75, 4) and not stop.fires(0.75, 0)
    save_thresholds(tmp_path / "stop.json", stop.thresholds)
    assert load_thresholds(tmp_path / "stop.json")["bed"] == 0.5
    with pytest.raises(FileNotFoundError, match="missing.json"):
        load_thresholds(tmp_path / "missing.json")


def test_spl_by_threshold_hand_worked() -> None:
    # checks at (step, proxy, path so far, within 1 m?): far detection, then near but not yet
    # within 1 m, then near and within 1 m
    probes = [(10, 1.8, 2.0, False), (20, 1.2, 3.0, False), (30, 0.7, 4.0, True)]
    out = spl_by_threshold(probes, shortest=3.0, d_grid=np.array([0.5, 1.0, 1.5, 2.0]))
    assert out.tolist() == [0.0, pytest.approx(0.75), 0.0, 0.0]  # d=0.5 never fires; 1.0 fires at step 30
