"""ObjectGoal episodes: sampling with the paper's class and difficulty mix, and JSON storage.

Paper (supplementary, "Difficulty Distribution of Test Episodes"): 1075 test episodes, 200 / 250 /
200 / 125 / 300 for bed / chair / couch / dining table / toilet and 313 easy (<= 3 m), 324 medium
(3-5 m), 438 hard (5-15 m), the difficulty being the geodesic distance from the start to the
nearest instance of the target class. `allocate` turns these (or any) proportions into exact
per-(class, difficulty) quotas; `sample_episodes` fills them from navigable start cells.
"""

from __future__ import annotations

import json
import math
import os
import zlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vlv.fileio import atomic_write
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES, SUCCESS_DISTANCE, TARGET_CLASSES, class_of
from vlv.sim.grid import NavGrid
from vlv.sim.house import House

DIFFICULTIES: tuple[str, ...] = ("easy", "medium", "hard")
# upper bounds (metres) of each difficulty band; a band's lower bound is the previous upper bound,
# and SUCCESS_DISTANCE for "easy" (a start must not already be a success)
DIFFICULTY_BOUNDS: tuple[float, ...] = (3.0, 5.0, 15.0)
MAX_START_DISTANCE = DIFFICULTY_BOUNDS[-1]
PAPER_CLASS_COUNTS: tuple[int, ...] = (200, 250, 200, 125, 300)
PAPER_DIFFICULTY_COUNTS: tuple[int, ...] = (313, 324, 438)
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Episode:
    """One ObjectGoal episode.

    `start_distance` is the geodesic distance (metres) from the start to the nearest footprint of the
    target class. It is also the paper's SPL reference ("minimum geodesic distance to any instance of the
    target category", supplementary S3), given as `shortest_path`; `difficulty` is
    `difficulty_of(start_distance)`.
    """

    house_seed: int
    house_index: int
    split: str
    start: Pose
    target: int
    start_distance: float
    difficulty: str

    @property
    def shortest_path(self) -> float:
        """The paper's SPL reference l: the geodesic distance to the nearest instance."""
        return self.start_distance

    @property
    def target_name(self) -> str:
        return TARGET_CLASSES[self.target]


def difficulty_of(d: float) -> str:
    """'easy' for d <= 3 m, 'medium' for (3, 5], 'hard' for (5, 15]; ValueError beyond 15 m or negative."""
    if not d >= 0 or not math.isfinite(d):
        raise ValueError(f"start distance must be finite and >= 0 metres, got {d}")
    for name, hi in zip(DIFFICULTIES, DIFFICULTY_BOUNDS, strict=True):
        if d <= hi:
            return name
    raise ValueError(f"start distance {d:.3f} m exceeds the hardest band ({MAX_START_DISTANCE} m)")


def make_episode(house_seed: int, house_index: int, split: str, start: Pose, target: int,
                 start_distance: float) -> Episode:
    """An Episode with `difficulty` derived from `start_distance`."""
    if not 0 <= target < NUM_CLASSES:
        raise ValueError(f"target class index must be in [0, {NUM_CLASSES}), got {target}")
    d = float(start_distance)
    return Episode(int(house_seed), int(house_index), str(split),
                   Pose(float(start.x), float(start.y), float(start.yaw)), int(target), d,
                   difficulty_of(d))


# ---------------------------------------------------------------------- counting (pure)
def episode_seed(episode: Any, base: int = 0) -> int:
    """A seed derived from the episode's content (stable across processes, unlike hash())."""
    s = episode.start
    key = f"{base}|{episode.house_seed}|{class_of(episode.target)}|{s[0]:.4f}|{s[1]:.4f}|{s[2]:.4f}"
    return zlib.crc32(key.encode())


def largest_remainder(n: int, weights: Sequence[float]) -> list[int]:
    """Integers summing to n in proportion to `weights` (Hamilton's largest-remainder method)."""
    w = np.asarray(weights, dtype=np.float64)
    if n < 0:
        raise ValueError(f"count must be >= 0, got {n}")
    if w.ndim != 1 or w.size == 0 or (w < 0).any() or not w.sum() > 0:
        raise ValueError(f"weights must be non-negative with a positive sum, got {list(weights)}")
    quota = n * w / w.sum()
    base = np.floor(quota).astype(int)
    rest = n - int(base.sum())
    order = np.argsort(-(quota - base), kind="stable")
    base[order[:rest]] += 1
    return base.tolist()


def allocate(n: int, class_weights: Sequence[float] = PAPER_CLASS_COUNTS,
             difficulty_weights: Sequence[float] = PAPER_DIFFICULTY_COUNTS) -> np.ndarray:
    """int (len(class_weights), len(difficulty_weights)) quotas with both marginals exactly the
    largest-remainder roundings of n (rows: classes, columns: difficulties)."""
    rows = np.array(largest_remainder(n, class_weights))
    cols = np.array(largest_remainder(n, difficulty_weights))
    target = np.outer(rows, cols) / max(n, 1)
    table = np.floor(target).astype(int)
    frac = target - table
    need_r = rows - table.sum(1)
    need_c = cols - table.sum(0)
    while need_r.sum() > 0:          # a transportation fill: always feasible as the sums agree
        score = np.where((need_r[:, None] > 0) & (need_c[None, :] > 0), frac, -np.inf)
        i, j = np.unravel_index(int(np.argmax(score)), score.shape)
        table[i, j] += 1
        frac[i, j] -= 1.0
        need_r[i] -= 1
        need_c[j] -= 1
    return table


# ---------------------------------------------------------------------- sampling
def _grid_of(item: object, resolution: float) -> tuple[House, NavGrid]:
    """(house, grid) of a World or a House."""
    if isinstance(item, House):
        return item, NavGrid.from_house(item, resolution=resolution)
    house, grid = getattr(item, "house", None), getattr(item, "grid", None)
    if isinstance(house, House) and isinstance(grid, NavGrid):
        return house, grid
    raise ValueError(f"expected a World or a House, got {type(item).__name__}")


def _band(d: int) -> tuple[float, float]:
    lo = SUCCESS_DISTANCE if d == 0 else DIFFICULTY_BOUNDS[d - 1]
    return lo, DIFFICULTY_BOUNDS[d]


def sample_episodes(worlds_or_houses: Sequence[object], n: int, seed: int,
                    class_counts: Sequence[float] | None = None,
                    difficulty_mix: Sequence[float] | None = None, split: str = "test",
                    resolution: float = 0.05) -> list[Episode]:
    """Sample n episodes over the given Worlds (or Houses), `house_index` = position in the list.

    `class_counts` / `difficulty_mix` are weights over the 5 classes / 3 difficulties (default: the
    paper's 200/250/200/125/300 and 313/324/438), rounded to exact per-(class, difficulty) quotas by
    `allocate`. Each episode picks a house uniformly among those with start cells in the band, a
    uniform navigable start cell there (distance in (1, 15] m of the class) and a uniform yaw.
    A band no house offers gives its quota to the nearest band of the same class, so class counts
    stay exact and only the difficulty mix may drift. Deterministic given `seed`.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0 episodes, got {n}")
    items = list(worlds_or_houses)
    if not items:
        raise ValueError("sample_episodes needs at least one world or house")
    cw = PAPER_CLASS_COUNTS if class_counts is None else class_counts
    dw = PAPER_DIFFICULTY_COUNTS if difficulty_mix is None else difficulty_mix
    if len(cw) != NUM_CLASSES:
        raise ValueError(f"class_counts needs {NUM_CLASSES} weights ({TARGET_CLASSES}), got {len(cw)}")
    if len(dw) != len(DIFFICULTIES):
        raise ValueError(f"difficulty_mix needs {len(DIFFICULTIES)} weights {DIFFICULTIES}, got {len(dw)}")
    quotas = allocate(n, cw, dw)
    pairs = [_grid_of(it, resolution) for it in items]
    rng = np.random.default_rng(seed)
    episodes: list[Episode] = []
    for c in range(NUM_CLASSES):
        if quotas[c].sum() == 0:
            continue
        cells = []                       # cells[h][d]: (k, 2) candidate start cells
        for _, grid in pairs:
            field = grid.class_distance(c)
            nav = grid.largest_component
            cells.append([np.argwhere(nav & (field > lo) & (field <= hi)) for lo, hi in map(_band, range(3))])
        avail = np.array([[len(cells[h][d]) > 0 for d in range(3)] for h in range(len(pairs))])
        if not avail.any():
            raise ValueError(f"no house offers a start for class {TARGET_CLASSES[c]!r} "
                             f"within ({SUCCESS_DISTANCE}, {MAX_START_DISTANCE}] m")
        q = quotas[c].copy()
        for d in range(3):
            if q[d] and not avail[:, d].any():
                near = min((e for e in range(3) if avail[:, e].any()), key=lambda e: (abs(e - d), -e))
                q[near] += q[d]
                q[d] = 0
        for d in range(3):
            houses = np.flatnonzero(avail[:, d])
            for _ in range(int(q[d])):
                h = int(houses[rng.integers(len(houses))])
                house, grid = pairs[h]
                i, j = cells[h][d][rng.integers(len(cells[h][d]))]
                x, y = grid.cell_to_world(int(i), int(j))
                dist = float(grid.class_distance(c)[i, j])
                yaw = float(math.pi - rng.uniform(0.0, 2 * math.pi))   # (-pi, pi]
                episodes.append(make_episode(house.seed, h, split, Pose(x, y, yaw), c, dist))
    order = rng.permutation(len(episodes))
    return [episodes[k] for k in order]


# ---------------------------------------------------------------------- storage
def _to_json(ep: Episode) -> dict:
    d = asdict(ep)
    d["start"] = list(ep.start)
    return d


def save_episodes(path: str | os.PathLike, eps: Sequence[Episode]) -> Path:
    """Write episodes as JSON (floats round-trip exactly), atomically (temporary file + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"version": FORMAT_VERSION, "episodes": [_to_json(e) for e in eps]}
    atomic_write(path, lambda f: f.write(json.dumps(doc).encode()))
    return path


def load_episodes(path: str | os.PathLike) -> list[Episode]:
    """Read episodes written by `save_episodes` (FileNotFoundError / ValueError name the problem)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"episode file not found: {path}")
    try:
        doc = json.loads(path.read_text())
        if doc.get("version") != FORMAT_VERSION:
            raise ValueError(f"unsupported episode file version {doc.get('version')!r}")
        out = []
        for e in doc["episodes"]:
            e = dict(e)
            e["start"] = Pose(*(float(v) for v in e["start"]))
            e.pop("shortest_path", None)  # files written before the reference became start_distance
            out.append(Episode(**e))
        return out
    except (KeyError, TypeError, json.JSONDecodeError) as err:
        raise ValueError(f"malformed episode file {path}: {err}") from err
