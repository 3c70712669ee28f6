"""The low-level policy (supplementary S1): map-and-plan toward one short-term goal.

Given the high-level policy's k candidate goals, it keeps the first one that is feasible on the
current map (traversible after dilating obstacles by the agent radius, and reachable with unknown
space counted as free), plans to it with fast marching, follows the distance field with the
robot's discrete actions, and replans whenever new obstacles enter the map. It returns control
(a `Status` instead of an action) when
  a) it is within `tolerance` of the goal (REACHED),
  b) it has spent its step budget, estimated from the first plan as ceil(2 d0 / 0.25 m + 6)
     (one turn per forward step plus a half turn) (TIMEOUT),
  c) the goal turned out to be an obstacle (INFEASIBLE), or unreachable or much further than first
     estimated: remaining > too_far_ratio * d0 + 0.5 m (TOO_FAR),
  d) it made no progress for `stuck_steps` steps (STUCK).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence

import numpy as np

from vlv.nav.mapping import OccupancyMap
from vlv.nav.planner import DistanceField, choose_action, distance_field
from vlv.nav.timing import Timers
from vlv.sim.classes import AGENT_RADIUS, FORWARD_M


class Status(enum.Enum):
    """Why the low-level policy handed control back."""

    REACHED = "reached"
    TIMEOUT = "timeout"
    INFEASIBLE = "infeasible"
    TOO_FAR = "too_far"
    STUCK = "stuck"


BAND_SLACK_M = 0.5  # a replan's band reaches this far past the best remaining distance so far


def step_budget(d0: float) -> int:
    """Steps allowed for a goal first estimated `d0` metres away (turns included)."""
    return int(math.ceil(2.0 * d0 / FORWARD_M + 6))


class LowLevelPolicy:
    """Plans on `omap` (owned by the agent, updated before each call) toward one short-term goal."""

    def __init__(
        self,
        omap: OccupancyMap,
        radius: float = AGENT_RADIUS + 0.05,
        tolerance: float = 0.3,
        too_far_ratio: float = 1.5,
        lookahead: float = 0.5,
        stuck_steps: int = 8,
        timers: Timers | None = None,
    ) -> None:
        self.omap = omap
        self.radius = radius
        self.tolerance = tolerance
        self.too_far_ratio = too_far_ratio
        self.lookahead = lookahead
        self.stuck_steps = stuck_steps
        self.timers = timers or Timers()
        self.goal: tuple[float, float] | None = None
        self.d0 = math.inf
        self.budget = 0
        self.steps = 0
        self._field: DistanceField | None = None
        self._version = -1
        self._best = math.inf
        self._since_progress = 0
        self._agent_cache: tuple[tuple, DistanceField] | None = None
        self._remaining = math.inf  # the field's value at the agent on the last step
        self._band = math.inf  # the narrow band of the current field (< the give-up limit: a tight one)
        self._planned_at: tuple[float, float] = (0.0, 0.0)  # the agent's position when it was planned

    # ------------------------------------------------------------------ goals
    def agent_field(
        self, x: float, y: float, points: Sequence[tuple[float, float]], narrow: float | None = None
    ) -> DistanceField:
        """Geodesic distance on the current map from the agent at (x, y), over a window holding `points`
        (`inf` beyond `narrow` metres when given). The last field is reused while the agent and the
        map's obstacles are unchanged and it covers every point."""
        key = (x, y, self.omap.version, narrow)
        cached = self._agent_cache
        if cached is not None and cached[0] == key:
            field = cached[1]
            h, w = field.values.shape
            if all(0 <= a < h and 0 <= b < w for a, b in (field.local(*p) for p in points)):
                return field
        with self.timers("planning"):
            field = distance_field(self.omap, (x, y), list(points), self.radius, agent=(x, y), narrow=narrow)
        self._agent_cache = (key, field)
        return field

    def start(self, goals: Sequence[tuple[float, float]], x: float, y: float) -> bool:
        """Adopt the first feasible goal of `goals`; False when none is (control stays with the caller).

        Feasible: traversible on the current map, reachable, and not a long detour (geodesic at most
        too_far_ratio * straight-line distance + 1 m: "too far away", S1).
        """
        self.goal = None
        if len(goals) == 0:
            return False
        field = self.agent_field(x, y, goals)
        for g in goals:
            d = field.at(*g)
            detour = self.too_far_ratio * math.hypot(g[0] - x, g[1] - y) + 1.0
            if field.free_at(*g) and math.isfinite(d) and d <= detour:
                self.goal = (float(g[0]), float(g[1]))
                self.d0 = max(d, 1e-6)
                self.budget = step_budget(d)
                self.steps = 0
                self._version = -1
                self._field = None
                self._best = math.inf
                self._since_progress = 0
                self._band = self._remaining = math.inf
                return True
        return False

    def _limit(self) -> float:
        """Beyond the give-up distance nothing matters: the field's values stop there."""
        return self.too_far_ratio * self.d0 + 1.0

    def _plan(self, x: float, y: float, band: float) -> DistanceField:
        assert self.goal is not None
        with self.timers("planning"):
            field = distance_field(self.omap, self.goal, [(x, y)], self.radius, agent=(x, y), narrow=band)
        self._band, self._planned_at = band, (x, y)
        return field

    def _replan(self, x: float, y: float) -> Status | None:
        assert self.goal is not None
        limit = self._limit()
        # Fast marching in a band of half-width L gives exactly the values below L of a wider band (and
        # inf above), and its cost grows with the band's area. Acting from a cell whose value is below L
        # reads only cells below L or chooses the same way whatever they hold (see `step`), so a band
        # just wider than the last remaining distance plans as the give-up-limit band does; where the
        # agent's value is not below it, the wide band is planned instead.
        hint = self._remaining if math.isfinite(self._remaining) else self.d0
        field = self._plan(x, y, min(limit, hint + BAND_SLACK_M))
        self._version = self.omap.version
        if not field.free_at(*self.goal):
            return Status.INFEASIBLE
        remaining = field.at(x, y)
        if self._band < limit and not remaining < self._band:
            field = self._plan(x, y, limit)
            remaining = field.at(x, y)
        if not math.isfinite(remaining) or remaining > self.too_far_ratio * self.d0 + 0.5:
            return Status.TOO_FAR
        self._field = field
        return None

    # ------------------------------------------------------------------ acting
    def step(self, x: float, y: float, yaw: float) -> int | Status:
        """The next action toward the goal, or the Status that returns control."""
        if self.goal is None:
            raise RuntimeError("LowLevelPolicy.step() before a successful start()")
        if math.hypot(x - self.goal[0], y - self.goal[1]) <= self.tolerance:
            return Status.REACHED
        if self.steps >= self.budget:
            return Status.TIMEOUT
        if self._field is None or self.omap.version != self._version:
            status = self._replan(x, y)
            if status is not None:
                return status
        assert self._field is not None
        remaining = self._field.at(x, y)
        if self._band < self._limit() and not remaining < self._band:
            # moved out of the tight band since it was planned: the same plan with the wide band
            self._field = self._plan(*self._planned_at, self._limit())
            remaining = self._field.at(x, y)
        self._remaining = remaining
        if remaining < self._best - 1e-3:
            self._best, self._since_progress = remaining, 0
        else:
            self._since_progress += 1
            if self._since_progress > self.stuck_steps:
                return Status.STUCK
        with self.timers("planning"):
            action = choose_action(self._field, x, y, yaw, self.lookahead)
        self.steps += 1
        return action


def sample_goals(
    rng: np.random.Generator,
    x: float,
    y: float,
    yaw: float,
    k: int = 100,
    spread_deg: float = 7.0,
    r_min: float = 1.0,
    r_max: float = 2.0,
) -> list[tuple[float, float]]:
    """k short-term goals within +-spread_deg of heading `yaw`, r_min..r_max metres from (x, y)."""
    if k < 1 or r_min < 0 or r_max < r_min:
        raise ValueError(
            f"sample_goals: need k >= 1 and 0 <= r_min <= r_max, got k={k}, r=({r_min}, {r_max})"
        )
    a = yaw + np.radians(rng.uniform(-spread_deg, spread_deg, size=k))
    r = rng.uniform(r_min, r_max, size=k)
    return [(float(x + ri * math.cos(ai)), float(y + ri * math.sin(ai))) for ai, ri in zip(a, r, strict=True)]
