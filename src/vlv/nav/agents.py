"""Agents for the ObjectGoal evaluation: `reset(episode, world)` and `act(obs) -> action` only.

`HierarchicalAgent` is the paper's navigation policy (supplementary S1): a high-level policy that
scans 12 views at each semantic reasoning node, scores them with f_comb, keeps every direction in a
priority heap and hands k short-term goals in the best direction to the map-and-plan low-level
policy. With weights (1, 1, 1) it is VLV, (0, 1, 1) Detection Seeker, (0, 0, 1) Topological
Exploration, (1, 0, 1) the ablation base. `StepStopAgent` adds the stop criterion, checked at
every step, to a step-level policy (BC, RL).

An observation is a dict: rgb (H, W, 3) uint8, depth (H, W) float32 metres, pose (x, y, yaw),
goal (class index), optionally seg (H, W) (used only by ground-truth detectors) and stop_armed
(whether a STOP would end the episode; the evaluation disarms it to also measure Oracle Stop).
Whenever the agent checks the stop criterion it appends the proxy distance to `self.probes`.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Generator, Mapping
from typing import Any

import numpy as np
import torch

from vlv.nav.high_level import NUM_VIEWS, Direction, DirectionHeap, Node
from vlv.nav.low_level import LowLevelPolicy, Status, sample_goals
from vlv.nav.mapping import OccupancyMap
from vlv.nav.params import NavParams, nav_params
from vlv.nav.stopping import StopCriterion
from vlv.nav.timing import Timers
from vlv.sim.classes import FORWARD, HFOV_DEG, LEFT, STOP, class_of
from vlv.sim.episodes import episode_seed


def detect(detector: Any, rgb: np.ndarray, seg: np.ndarray | None) -> Any:
    """Call `detector.detect` on a batch, passing the segmentation to ground-truth detectors."""
    if getattr(detector, "needs_seg", False):
        return detector.detect(rgb, seg=seg)
    return detector.detect(rgb)


def value_batch(value_fn: Any, rgbs: np.ndarray, c: int, poses: np.ndarray,
                depth: np.ndarray | None = None, seg: np.ndarray | None = None) -> np.ndarray:
    """f(I, c) for the 12 views of a node, (12,) float. Four-view value functions get, per view k,
    the views k, k+3, k+6, k+9 (front/left/back/right) stacked on channels.

    Value functions that see more than RGB (`needs_frames`, the probe's ceiling measurements in
    `vlv.studies.ceiling`) also get the views' depth (12, H, W) and segmentation (12, H, W), so they
    must be passed here; every other value function ignores them."""
    imgs = torch.from_numpy(np.ascontiguousarray(rgbs)).permute(0, 3, 1, 2)  # (12, 3, H, W) uint8
    views = int(getattr(value_fn, "views", 1))
    if views == 4:
        idx = [[(k + o) % NUM_VIEWS for o in (0, 3, 6, 9)] for k in range(NUM_VIEWS)]
        imgs = torch.stack([imgs[i].reshape(-1, *imgs.shape[2:]) for i in idx])  # (12, 12, H, W)
    elif views != 1:
        raise ValueError(f"value function has views={views}; expected 1 or 4")
    classes = torch.full((imgs.shape[0],), c, dtype=torch.long)
    with torch.no_grad():
        if getattr(value_fn, "needs_frames", False):
            if depth is None or seg is None:
                raise ValueError("value_batch: this value function needs_frames: pass depth and seg")
            out = value_fn.values(imgs, classes, poses=poses, depth=depth, seg=seg)
        elif getattr(value_fn, "needs_poses", False):
            out = value_fn.values(imgs, classes, poses=poses)
        else:
            out = value_fn.values(imgs, classes)
    return torch.as_tensor(out).detach().float().cpu().numpy().reshape(-1)


def reset_policy(policy: Any, episode: Any, world: Any) -> None:
    """`policy.reset(episode, world)`, or `policy.reset(episode)` for policies that take no world."""
    params: Mapping[str, inspect.Parameter]
    try:
        params = inspect.signature(policy.reset).parameters
    except (TypeError, ValueError):
        params = {}
    if len(params) >= 2 or any(p.kind == p.VAR_POSITIONAL for p in params.values()):
        policy.reset(episode, world)
    else:
        policy.reset(episode)


def _pose(obs: Mapping[str, Any]) -> tuple[float, float, float]:
    p = obs["pose"]
    return float(p[0]), float(p[1]), float(p[2])


class HierarchicalAgent:
    """The paper's hierarchical policy; see the module docstring."""

    _obs: dict[str, Any]  # the observation last sent to the policy generator (set in _policy)

    def __init__(
        self,
        value_fn: Any,
        detector: Any,
        nav: NavParams | Mapping[str, Any],
        stop_cfg: StopCriterion | Mapping[str, Any] | None = None,
        seed: int = 0,
        hfov: float = HFOV_DEG,
        keep_images: bool = False,
        timers: Timers | None = None,
    ) -> None:
        self.cfg = nav_params(nav)
        if self.cfg.l1 != 0 and value_fn is None:
            raise ValueError("HierarchicalAgent: nav.l1 != 0 needs a value function (value_fn is None)")
        if self.cfg.l2 != 0 and detector is None:
            raise ValueError("HierarchicalAgent: nav.l2 != 0 needs a detector (detector is None)")
        self.value_fn = value_fn
        self.detector = detector
        if isinstance(stop_cfg, Mapping):
            stop_cfg = StopCriterion(**stop_cfg)   # thresholds (and tau), StopCriterion's defaults else
        if stop_cfg is not None and detector is None:
            raise ValueError("HierarchicalAgent: the stop criterion needs a detector (detector is None)")
        self.stopper: StopCriterion | None = stop_cfg
        self.seed = seed
        self.hfov = hfov
        self.keep_images = keep_images
        self.timers = timers or Timers()
        self._gen: Generator[int, dict, None] | None = None

    # ------------------------------------------------------------------ interface
    def reset(self, episode: Any, world: Any = None) -> None:
        """Start a new episode (seeded from its content); binds ground-truth components to `world`."""
        for comp in (self.value_fn, self.detector):
            if comp is not None and hasattr(comp, "bind"):
                comp.bind(world)
        self.c = class_of(episode.target)
        s = episode.start
        self.rng = np.random.default_rng(episode_seed(episode, self.seed))
        cfg = self.cfg
        self.map = OccupancyMap(
            (float(s[0]), float(s[1])),
            cfg.map_size,
            cfg.map_resolution,
            max_range=cfg.max_range,
            hfov_deg=self.hfov,
        )
        self.low = LowLevelPolicy(
            self.map, tolerance=cfg.goal_tolerance, too_far_ratio=cfg.too_far_ratio, timers=self.timers
        )
        self.heap = DirectionHeap(cfg.l1, cfg.l2, cfg.l3, rng=self.rng)
        self.nodes: list[Node] = []
        self.chosen: list[dict[str, Any]] = []
        self.rejected: list[dict[str, Any]] = []  # popped directions without a feasible goal
        self.trajectory: list[tuple[float, float, float]] = []
        self.probes: list[float] = []
        self._last: tuple[tuple[float, float, float], int] | None = None
        self._gen = self._policy()
        next(self._gen)

    def act(self, obs: Mapping[str, Any]) -> int:
        """The next action for observation `obs` (see the module docstring for its keys)."""
        if self._gen is None:
            raise RuntimeError("HierarchicalAgent.act() before reset()")
        self._observe(obs)
        action = self._gen.send(dict(obs))
        self._last = (_pose(obs), action)
        return int(action)

    # ------------------------------------------------------------------ internals
    def _observe(self, obs: Mapping[str, Any]) -> None:
        x, y, yaw = _pose(obs)
        self.trajectory.append((x, y, yaw))
        with self.timers("mapping"):
            if self._last is not None:
                (px, py, pyaw), a = self._last
                if a == FORWARD and math.hypot(x - px, y - py) < 1e-6:
                    self.map.mark_collision(px, py, pyaw)
            self.map.mark_free_disc(x, y)
            self.map.integrate(np.asarray(obs["depth"]), x, y, yaw)

    def _check_stop(self, obs: Mapping[str, Any], dets: Any) -> bool:
        """Record the stop proxy for this view; True when the criterion fires and STOP is honoured."""
        if self.stopper is None or dets is None:
            return False
        p = self.stopper.proxy(dets.masks[0], np.asarray(obs["depth"]), self.c)
        self.probes.append(p)
        return bool(obs.get("stop_armed", True)) and self.stopper.fires(p, self.c)

    def _scan(self) -> Generator[int, dict, Node]:
        """Take the 12 views of a reasoning node (12 LEFT turns), checking the stop criterion at each."""
        obs = self._obs
        rgbs, poses, dets_c = [], [], []
        need_det = self.detector is not None and (self.cfg.l2 != 0 or self.stopper is not None)
        for _ in range(NUM_VIEWS):
            x, y, yaw = _pose(obs)
            rgbs.append(np.asarray(obs["rgb"]))
            poses.append((x, y, yaw))
            dets = None
            if need_det:
                seg = obs.get("seg")
                with self.timers("detection"):
                    dets = detect(
                        self.detector,
                        np.asarray(obs["rgb"])[None],
                        None if seg is None else np.asarray(seg)[None],
                    )
                dets_c.append(float(np.asarray(dets.scores)[0, self.c]))
            else:
                dets_c.append(0.0)
            if self._check_stop(obs, dets):
                obs = yield STOP
            obs = yield LEFT
            self._obs = obs
        rgb = np.stack(rgbs)
        pose_arr = np.asarray(poses)
        values = np.zeros(NUM_VIEWS, dtype=np.float32)
        if self.cfg.l1 != 0:
            with self.timers("values"):
                values = value_batch(self.value_fn, rgb, self.c, pose_arr)
        return Node(
            poses[0][0],
            poses[0][1],
            pose_arr[:, 2].copy(),
            values,
            np.asarray(dets_c, np.float32),
            rgb if self.keep_images else None,
            step=len(self.trajectory),
        )

    def _distances(self, goals: list[tuple[float, float]]) -> list[float]:
        x, y, _ = _pose(self._obs)
        field = self.low.agent_field(x, y, goals)  # shared with low.start's feasibility check
        return [field.at(*g) for g in goals]

    def _policy(self) -> Generator[int, dict, None]:
        """The high-level loop, one yielded action per step (a generator reads top to bottom)."""
        self._obs = yield  # type: ignore[misc]
        cfg = self.cfg
        while True:
            x, y, _ = _pose(self._obs)
            if all(math.hypot(x - n.x, y - n.y) >= cfg.node_min_sep for n in self.nodes):
                node = yield from self._scan()
                self.nodes.append(node)
                idx = len(self.nodes) - 1
                for k in range(NUM_VIEWS):
                    self.heap.push(
                        Direction(
                            idx,
                            k,
                            float(node.yaws[k]),
                            (node.x, node.y),
                            float(node.values[k]),
                            float(node.dets[k]),
                        )
                    )
            # choose a direction whose sampled goals are feasible
            x, y, _ = _pose(self._obs)
            started = False
            while len(self.heap) and not started:
                self.heap.rescore(self._distances)
                d = self.heap.pop()
                ring = (cfg.goal_min, cfg.goal_max)
                goals = sample_goals(self.rng, *d.origin, d.yaw, cfg.k, cfg.spread_deg, *ring)
                started = self.low.start(goals, x, y)
                if not started and cfg.goal_fallback_min < cfg.goal_min:
                    # the direction is blocked within 1-2 m (often by the very object sought):
                    # try the nearer stretch of it before giving the direction up
                    ring = (cfg.goal_fallback_min, cfg.goal_min)
                    goals = sample_goals(self.rng, *d.origin, d.yaw, cfg.k, cfg.spread_deg, *ring)
                    started = self.low.start(goals, x, y)
                if not started:
                    self.rejected.append(
                        {
                            "node": d.node,
                            "view": d.view,
                            "score": d.score,
                            "d": d.d,
                            "step": len(self.trajectory),
                        }
                    )
                if started:
                    self.chosen.append(
                        {
                            "node": d.node,
                            "view": d.view,
                            "goal": self.low.goal,
                            "score": d.score,
                            "step": len(self.trajectory),
                        }
                    )
            if not started:
                # every stored direction is spent: explore around the agent, else turn in place
                goals = sample_goals(
                    self.rng,
                    x,
                    y,
                    float(self.rng.uniform(-math.pi, math.pi)),
                    cfg.k,
                    180.0,
                    cfg.goal_min,
                    cfg.goal_max,
                )
                if not self.low.start(goals, x, y):
                    self._obs = yield LEFT
                    continue
                self.chosen.append(
                    {
                        "node": -1,
                        "view": -1,
                        "goal": self.low.goal,
                        "score": 0.0,
                        "step": len(self.trajectory),
                    }
                )
            while True:
                x, y, yaw = _pose(self._obs)
                a = self.low.step(x, y, yaw)
                if isinstance(a, Status):
                    self.chosen[-1]["status"] = a.value
                    break
                self._obs = yield a


class StepStopAgent:
    """Adds the stop criterion, checked at every step, to a step-level policy (BC, RL).

    The inner policy's own STOP is replaced by a LEFT turn: as in the paper, every method stops by
    the detector criterion.
    """

    def __init__(self, policy: Any, detector: Any, stopper: StopCriterion) -> None:
        self.policy = policy
        self.detector = detector
        self.stopper = stopper
        self.probes: list[float] = []

    def reset(self, episode: Any, world: Any = None) -> None:
        self.c = class_of(episode.target)
        self.probes = []
        if hasattr(self.detector, "bind"):
            self.detector.bind(world)
        reset_policy(self.policy, episode, world)

    def act(self, obs: Mapping[str, Any]) -> int:
        seg = obs.get("seg")
        dets = detect(
            self.detector, np.asarray(obs["rgb"])[None], None if seg is None else np.asarray(seg)[None]
        )
        p = self.stopper.proxy(dets.masks[0], np.asarray(obs["depth"]), self.c)
        self.probes.append(p)
        if obs.get("stop_armed", True) and self.stopper.fires(p, self.c):
            return STOP
        a = int(self.policy.act(obs))
        return LEFT if a == STOP else a
