"""House splits as in the paper: E_train (15 houses), E_test (5) and E_video (85), all from one world seed,
and E_external (30), our stand-in for the images of COCO and ImageNet.

The paper's detector is trained on COCO and its networks start from ImageNet: images of other places,
never of the houses it navigates, films or is evaluated in. E_external plays that part. Our detector
and the learners' pretrained trunk train on its renders, and no experiment navigates, films or evaluates
in it.

`split_seeds(world_seed, split)` derives each split's house seeds with numpy's SeedSequence from
`(world_seed, split)`; the split's code sits in the two lowest bits of every seed, so the splits
are disjoint by construction, and another `world_seed` gives a wholly new set of houses. Seeds are
below 2**31 so that they suit any seeding API.
"""

from __future__ import annotations

import numpy as np
from tqdm import tqdm

from vlv.sim.generate import generate_house
from vlv.sim.house import House

SPLITS: dict[str, int] = {"train": 15, "test": 5, "video": 85, "external": 30}
_CODES = {"external": 0, "train": 1, "test": 2, "video": 3}


def _check_split(world_seed: int, split: str) -> None:
    if isinstance(world_seed, bool) or not isinstance(world_seed, (int, np.integer)) or world_seed < 0:
        raise ValueError(f"world_seed must be a non-negative integer, got {world_seed!r}")
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {tuple(SPLITS)}")


def split_seeds(world_seed: int, split: str) -> list[int]:
    """The SPLITS[split] house seeds of `split` under `world_seed` (deterministic, disjoint across splits)."""
    _check_split(world_seed, split)
    ss = np.random.SeedSequence([int(world_seed), _CODES[split]])
    seeds: list[int] = []
    draws = 0
    while len(seeds) < SPLITS[split]:
        draws += SPLITS[split]
        for v in ss.generate_state(draws, dtype=np.uint64)[draws - SPLITS[split]:]:
            s = ((int(v) >> 35) << 2) | _CODES[split]   # < 2**31: fits any int32 seed API
            if s not in seeds and len(seeds) < SPLITS[split]:
                seeds.append(s)
    return seeds


def make_split(world_seed: int, split: str, n: int | None = None, n_rooms: tuple[int, ...] = (5, 12),
               progress: bool = True, one_finish: float = 0.0, style: str = "v1") -> list[House]:
    """The first `n` houses (all when None) of `split` under `world_seed`, with a progress bar.

    `n_rooms`, `one_finish` and `style` go to `generate_house` (the config's `sim.rooms`,
    `sim.one_finish`, `sim.style`).
    """
    _check_split(world_seed, split)
    total = SPLITS[split]
    if n is None:
        n = total
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= total:
        raise ValueError(f"n must be an integer in [0, {total}] for split {split!r}, got {n!r}")
    seeds = split_seeds(world_seed, split)[:n]
    return [generate_house(s, tuple(n_rooms), one_finish=one_finish, style=style)
            for s in tqdm(seeds, desc=f"houses {split}", disable=not progress, leave=False)]
