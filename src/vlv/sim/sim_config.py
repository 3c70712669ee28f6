"""`SimConfig`: a run's `sim` group as one typed value, the way every stage receives the world.

`SimConfig.of(cfg.sim)` reads each key of `conf/sim/default.yaml` once (a missing key is an error that
names it, never a guessed default); stages then take `sim.world_seed`, `sim.house_options()` (the
generator's keyword arguments) or `sim.split(name, n)` from it, instead of an int in one place and a
dict with fallbacks in another.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import OmegaConf

from vlv.sim.house import House
from vlv.sim.splits import SPLITS, make_split


@dataclass(frozen=True)
class SimConfig:
    """The world generator and renderer of a run (conf/sim/default.yaml)."""

    world_seed: int              # all houses derive from it
    renderer: str                # tiny | egl
    image_size: int              # px (the scale's)
    grid_resolution: float       # metres per occupancy cell
    rooms: tuple[int, int]       # rooms per house (min, max)
    one_finish: float            # probability of one floor and wall finish in every room
    style: str                   # v1 | v2 (vlv.sim.decor)
    # `sim.splits` (house counts of E_train, E_test, E_video) is checked, not stored: the counts are
    # vlv.sim.splits.SPLITS, fixed because every house seed derives from them

    @classmethod
    def of(cls, sim: Any) -> SimConfig:
        """From a `sim` config node (DictConfig, resolved against its run) or a plain mapping."""
        d = OmegaConf.to_container(sim, resolve=True) if OmegaConf.is_config(sim) else sim
        if not isinstance(d, Mapping):
            raise TypeError(f"sim config must be a mapping, got {type(sim).__name__}")
        missing = [k for k in ("world_seed", "renderer", "image_size", "grid_resolution", "rooms",
                               "one_finish", "style", "splits") if k not in d]
        if missing:
            raise KeyError(f"sim config lacks {missing} (compose it from conf/sim, e.g. via vlv.train)")
        paper = {k: SPLITS[k] for k in ("train", "test", "video")}
        if dict(d["splits"]) != paper:
            raise ValueError(f"sim.splits={dict(d['splits'])}: the splits are the paper's, {paper} (every "
                             "house seed derives from them); use scale.houses to use fewer houses")
        lo, hi = d["rooms"]
        return cls(int(d["world_seed"]), str(d["renderer"]), int(d["image_size"]),
                   float(d["grid_resolution"]), (int(lo), int(hi)), float(d["one_finish"]), str(d["style"]))

    def house_options(self) -> dict[str, Any]:
        """`generate_house`'s options as keyword arguments for `make_split`, the data sources, the
        renders and the envs."""
        return {"n_rooms": self.rooms, "one_finish": self.one_finish, "style": self.style}

    def split(self, split: str, n: int | None = None, progress: bool = True) -> list[House]:
        """The first `n` houses of `split` in this world."""
        return make_split(self.world_seed, split, n, progress=progress, **self.house_options())
