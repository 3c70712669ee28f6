"""The hierarchical policy's settings, as `conf/nav/*.yaml` builds them (`_target_` NavParams).

Every value lives in `conf/nav/vlv.yaml` (the other nav files start from it and change the weights), so
the dataclass has no defaults: a missing key is an error, not a silent fallback.
f_comb = l1 f(I,c) + l2 1[D(I,c) >= 0.5] (1 + D(I,c)) + 0.05 l3 max(10 - d, 0) (supplementary S1).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from hydra.utils import instantiate


@dataclass(frozen=True)
class NavParams:
    """Weights of f_comb, short-term goal sampling, node spacing, the low level and the occupancy map."""

    name: str
    l1: float               # learned value f(I, c)
    l2: float               # detector score D(I, c)
    l3: float               # spatial consistency (distance from the node)
    k: int                  # short-term goals sampled per chosen direction
    spread_deg: float       # ... within +- this many degrees of it
    goal_min: float         # ... between goal_min and goal_max metres from its node
    goal_max: float
    goal_fallback_min: float  # ... else between this and goal_min
    node_min_sep: float     # no new 12-view scan within this distance (m) of a node
    goal_tolerance: float   # the low level has reached a goal within this distance (m)
    too_far_ratio: float    # ... and gives up past ratio * first estimate + 0.5 m
    map_size: float         # metres, square occupancy map centred on the start
    map_resolution: float
    max_range: float        # depth beyond this (m) is not mapped

    def __post_init__(self) -> None:
        for f in fields(self):  # YAML ints (l1: 1) become floats, as the maths expects
            if f.type == "float":
                object.__setattr__(self, f.name, float(getattr(self, f.name)))
        object.__setattr__(self, "k", int(self.k))
        if self.k < 1:
            raise ValueError(f"nav.k={self.k}: at least one short-term goal per direction")
        if not 0 < self.goal_min <= self.goal_max:
            raise ValueError(f"nav.goal_min={self.goal_min}, nav.goal_max={self.goal_max}: "
                             "need 0 < goal_min <= goal_max")


def nav_params(nav: NavParams | Mapping[str, Any]) -> NavParams:
    """`nav` as NavParams: a `conf/nav` config (with its `_target_`) is built by Hydra."""
    if isinstance(nav, NavParams):
        return nav
    if "_target_" not in nav:
        raise ValueError("nav config lacks `_target_` (compose it from conf/nav, e.g. nav=vlv)")
    built = instantiate(dict(nav))
    if not isinstance(built, NavParams):
        raise ValueError(f"nav._target_={nav['_target_']!r} does not build NavParams")
    return built
