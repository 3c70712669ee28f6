"""SPL / success on hand-worked episodes, bootstrap intervals, and the metrics.json schema."""

from __future__ import annotations

import numpy as np
import pytest

from vlv.evaluate.bootstrap import bootstrap_ci, paired_change_ci, two_level_ci, two_level_paired_change_ci
from vlv.evaluate.results import summarize
from vlv.sim.metrics import reference_length, spl, success


def test_spl_hand_worked_episodes() -> None:
    assert spl(True, 4.0, 4.0) == 1.0  # optimal path
    assert spl(True, 4.0, 5.0) == pytest.approx(0.8)  # 5 m walked for a 4 m shortest path
    assert spl(True, 3.0, 12.0) == pytest.approx(0.25)
    assert spl(False, 4.0, 4.0) == 0.0  # failed: no credit however short the path
    assert spl(True, 2.0, 1.5) == 1.0  # max(p, l) in the denominator
    assert success(True) == 1.0 and success(False) == 0.0
    # mean over the set (Anderson et al. 2018): (1 + 0.8 + 0 + 0.25) / 4
    eps = [(True, 4.0, 4.0), (True, 4.0, 5.0), (False, 2.0, 9.0), (True, 3.0, 12.0)]
    assert np.mean([spl(*e) for e in eps]) == pytest.approx(2.05 / 4)


def test_spl_rejects_bad_lengths() -> None:
    with pytest.raises(ValueError, match="shortest"):
        spl(True, float("inf"), 1.0)
    with pytest.raises(ValueError, match="path_length"):
        spl(True, 1.0, -1.0)


def test_bootstrap_contains_mean_narrows_and_is_deterministic() -> None:
    rng = np.random.default_rng(3)
    small = rng.random(20)
    large = rng.random(2000)
    lo, hi = bootstrap_ci(small, resamples=1000, seed=0)
    assert lo <= small.mean() <= hi
    lo2, hi2 = bootstrap_ci(large, resamples=1000, seed=0)
    assert lo2 <= large.mean() <= hi2
    assert (hi2 - lo2) < (hi - lo) / 3  # ~ 1/sqrt(n): 10x the episodes, ~1/3 the width
    assert bootstrap_ci(small, seed=0) == bootstrap_ci(small, seed=0)
    assert bootstrap_ci([0.5]) == (0.5, 0.5)
    with pytest.raises(ValueError, match="no values"):
        bootstrap_ci([])


def test_paired_change_interval_cancels_what_both_settings_share() -> None:
    """An exact doubling on every episode is +100% with a zero-width interval; a 10% gain under episode
    noise that both settings share is resolved by pairing, where separate intervals would overlap."""
    base = np.array([0.1, 0.4, 0.0, 0.8, 0.3])
    assert paired_change_ci(2 * base, base) == pytest.approx((1.0, 1.0, 1.0))
    rng = np.random.default_rng(0)
    theirs = rng.random(150)                                # hard and easy episodes alike
    mine = 1.1 * theirs + rng.normal(0.0, 0.01, 150)
    change, lo, hi = paired_change_ci(mine, theirs)
    assert 0.0 < lo <= change <= hi and lo < 0.1 < hi and hi - lo < 0.05
    assert bootstrap_ci(mine)[0] < bootstrap_ci(theirs)[1]  # unpaired, the two intervals overlap
    assert paired_change_ci(mine, theirs) == paired_change_ci(mine, theirs)
    with pytest.raises(ValueError, match="equal"):
        paired_change_ci([0.1, 0.2], [0.1])
    with pytest.raises(ValueError, match="reference mean"):
        paired_change_ci([0.1], [0.0])


def _record(i: int, cls: str, diff: str, ok: bool, s: float, policy: bool = True) -> dict:
    out = {"success": float(ok), "spl": s, "path_length": 3.0, "steps": 20, "failure_mode": "success"}
    return {
        "episode": i,
        "house": 0,
        "class": cls,
        "difficulty": diff,
        "start_distance": 3.0,
        "steps": 20,
        "oracle_stop": out,
        "policy_stop": dict(out) if policy else None,
    }


def test_summarize_schema_and_groups() -> None:
    recs = [
        _record(0, "bed", "easy", True, 1.0),
        _record(1, "bed", "hard", False, 0.0),
        _record(2, "toilet", "easy", True, 0.5),
    ]
    m = summarize(recs, resamples=200)
    assert set(m) >= {"summary", "by_difficulty", "by_class", "per_episode"}
    for mode in ("oracle_stop", "policy_stop"):
        s = m["summary"][mode]
        assert set(s) == {"spl", "spl_ci90", "success", "success_ci90"}
        assert s["spl"] == pytest.approx(0.5) and s["success"] == pytest.approx(2 / 3)
        assert s["spl_ci90"][0] <= s["spl"] <= s["spl_ci90"][1]
    assert set(m["by_difficulty"]) == {"easy", "medium", "hard"}
    assert m["by_difficulty"]["easy"]["oracle_stop"]["spl"] == pytest.approx(0.75)
    assert m["by_difficulty"]["medium"]["oracle_stop"]["spl"] is None  # no medium episode
    assert m["by_class"]["bed"]["policy_stop"]["success"] == pytest.approx(0.5)
    assert set(m["by_class"]) == {"bed", "chair", "couch", "dining_table", "toilet"}
    assert len(m["per_episode"]) == 3
    # a stop setting that was not measured is null
    m2 = summarize([_record(0, "bed", "easy", True, 1.0, policy=False)], resamples=50)
    assert m2["summary"]["policy_stop"]["spl"] is None
    assert m2["summary"]["oracle_stop"]["spl"] == 1.0


def test_spl_reference_rules() -> None:
    """The paper's reference is the start's geodesic distance to the nearest instance; the stricter one
    takes off the 1 m success radius (and never goes below zero)."""
    assert reference_length(4.25) == 4.25
    assert reference_length(4.25, "success_boundary") == pytest.approx(3.25)
    assert reference_length(0.4, "success_boundary") == 0.0
    # a 3.5 m walk from a start 4 m away: 4 / 4 under the paper's reference, 3 / 3.5 under the stricter one
    assert spl(True, reference_length(4.0), 3.5) == 1.0
    assert spl(True, reference_length(4.0, "success_boundary"), 3.5) == pytest.approx(3.0 / 3.5)
    with pytest.raises(ValueError, match="spl_reference"):
        reference_length(4.0, "start")
    with pytest.raises(ValueError, match="distance"):
        reference_length(-1.0)


def test_two_level_interval_carries_the_variance_between_training_seeds() -> None:
    """Three seeds whose models differ (every episode 0.2, 0.3 or 0.4 by seed) and no episode variance:
    resampling the 450 values as independent gives an interval of width ~0; the two-level bootstrap
    gives the spread of the mean of three seeds drawn from {0.2, 0.3, 0.4}: its 5% and 95% points are
    0.2333 and 0.3667 (P(all three the lowest) = 1/27 < 5% < P(at most one above) = 7/27)."""
    by_seed = {s: {e: 0.2 + 0.1 * s for e in range(150)} for s in range(3)}
    pooled = [v for d in by_seed.values() for v in d.values()]
    lo, hi = bootstrap_ci(pooled)
    assert hi - lo < 0.02
    mean, lo2, hi2 = two_level_ci(by_seed)
    assert mean == pytest.approx(0.3)
    assert lo2 == pytest.approx(0.7 / 3) and hi2 == pytest.approx(1.1 / 3)
    # one seed: the episode bootstrap again (same mean, about the same width)
    one = {0: dict(enumerate(np.random.default_rng(1).random(200)))}
    m1, a, b = two_level_ci(one)
    a0, b0 = bootstrap_ci(list(one[0].values()))
    assert m1 == pytest.approx(np.mean(list(one[0].values())))
    assert abs((b - a) - (b0 - a0)) < 0.2 * (b0 - a0)
    # a missing cell is left out of the mean, not counted as zero
    assert two_level_ci({0: {0: 1.0, 1: 1.0}, 1: {0: 1.0}})[0] == 1.0
    with pytest.raises(ValueError, match="no values"):
        two_level_ci({})


def test_two_level_paired_change_cancels_seed_and_episode_difficulty() -> None:
    """A method 10% better than its base on every (seed, episode), under large seed and episode variation,
    is +10% with a zero-width paired interval; seeds or episodes only one side has are left out."""
    rng = np.random.default_rng(0)
    theirs = {s: {e: float(rng.random() * (s + 1)) for e in range(50)} for s in range(3)}
    mine = {s: {e: 1.1 * v for e, v in d.items()} for s, d in theirs.items()}
    mine[3] = {0: 5.0}                   # a seed the base lacks
    mine[0][99] = 5.0                    # an episode the base lacks
    change, lo, hi, seeds, eps = two_level_paired_change_ci(mine, theirs)
    assert change == pytest.approx(0.1) and lo == pytest.approx(0.1) and hi == pytest.approx(0.1)
    assert (seeds, eps) == (3, 50)
    # where the seeds disagree the interval widens: seed 0 a wash, seed 1 doubles, seed 2 halves
    mixed = {0: dict(theirs[0]), 1: {e: 2 * v for e, v in theirs[1].items()},
             2: {e: 0.5 * v for e, v in theirs[2].items()}}
    _, lo, hi, _, _ = two_level_paired_change_ci(mixed, theirs)
    assert lo < -0.2 and hi > 0.2
    with pytest.raises(ValueError, match="share no"):
        two_level_paired_change_ci({5: {0: 1.0}}, theirs)
