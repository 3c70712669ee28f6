"""One evaluation loop for every agent: run ObjectGoal episodes, serially or in worker processes.

Both stop settings come from ONE run (`stop="both"`):
- Policy Stop: the episode ends at the agent's first STOP (success iff within 1 m geodesic of the
  target class then) or after `max_steps` actions (the STOP counts as an action).
- Oracle Stop: the same trajectory with STOP ignored; success iff the agent comes within 1 m at
  any time within `max_steps` moves, path length measured up to that first arrival.
The agent's stop criterion does not change what it does before it fires (it only emits STOP), so
after a STOP the loop disarms it (obs["stop_armed"] = False) and keeps stepping: the poses that
follow are exactly those of an Oracle Stop run. `stop="oracle"` or `"policy"` run one setting only.

Episodes are independent: each is seeded from its own content and every worker builds its own
World, so parallel and serial runs give identical results (sorted by episode index).
Workers fail loudly: an agent that cannot be built in a worker (a bad checkpoint) raises
`EvaluationWorkerError` with the factory and the cause at the first episode, and a worker that dies
(killed, out of memory) breaks the pool at once with an error naming the episodes it may have held.
"""

from __future__ import annotations

import math
import os
import queue as queue_mod
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import torch
from tqdm import tqdm

from vlv.data.parallel import spawn_context
from vlv.evaluate.outcomes import Probe, Trajectory, oracle_outcome, policy_outcome
from vlv.nav.interface import Agent, Observation
from vlv.nav.timing import Timers
from vlv.sim.agent import Pose
from vlv.sim.classes import HFOV_DEG, STOP, SUCCESS_DISTANCE, TARGET_CLASSES, class_of
from vlv.sim.episodes import Episode, difficulty_of
from vlv.sim.metrics import reference_length
from vlv.sim.world import Frame, World

STOP_MODES = ("oracle", "policy", "both")


@dataclass
class EpisodeResult:
    """Outcome of one episode under each stop setting that was measured."""

    index: int
    house: int
    cls: str
    difficulty: str
    start_distance: float
    steps: int
    oracle_stop: dict[str, Any] | None
    policy_stop: dict[str, Any] | None
    probes: list[Probe] = field(default_factory=list)  # step, proxy, path, reached
    timers: dict[str, float] = field(default_factory=dict)

    def record(self) -> dict[str, Any]:
        """The per_episode entry of metrics.json."""
        return {
            "episode": self.index,
            "house": self.house,
            "class": self.cls,
            "difficulty": self.difficulty,
            "start_distance": self.start_distance,
            "steps": self.steps,
            "oracle_stop": self.oracle_stop,
            "policy_stop": self.policy_stop,
        }


def make_obs(frame: Frame, pose: Pose, c: int, stop_armed: bool) -> Observation:
    """The observation dict agents receive."""
    return {
        "rgb": frame.rgb,
        "depth": frame.depth,
        "seg": frame.seg,
        "pose": (pose[0], pose[1], pose[2]),
        "goal": c,
        "stop_armed": stop_armed,
    }


def run_episode(
    agent: Agent,
    world: World,
    episode: Episode,
    index: int = 0,
    stop: str = "both",
    max_steps: int = 500,
    hfov: float = HFOV_DEG,
    probe_floor: float | None = None,
    timers: Timers | None = None,
    spl_reference: str = "nearest_instance",
) -> EpisodeResult:
    """Run one episode, recording its `Trajectory`; its outcomes come from `vlv.evaluate.outcomes`. See
    the module docstring for the stop settings.

    `stop="probe"` (stop calibration) never honours STOP and runs to `max_steps`, recording every
    stop-criterion check (agent.probes) with the step, path length and success at that moment; it
    ends early once a proxy <= `probe_floor` was seen (every candidate threshold has fired).
    """
    if stop not in (*STOP_MODES, "probe"):
        raise ValueError(f"eval.stop must be one of {STOP_MODES}, got {stop!r}")
    timers = timers or Timers()
    c = class_of(episode.target)
    grid = world.grid
    pose = episode.start
    agent.reset(episode, world)
    agent_timers = getattr(agent, "timers", None)
    if agent_timers is not None:
        agent_timers.total.clear()
    start_distance = float(episode.start_distance)
    t = Trajectory(reference_length(start_distance, spl_reference), positions=[(pose[0], pose[1])])
    want_policy = stop in ("policy", "both")
    with timers("rendering"):
        frame = world.observe(pose, hfov=hfov)
    while True:
        reached = grid.distance_to_class(pose[0], pose[1], c) <= SUCCESS_DISTANCE
        if reached and t.reached_at is None:
            t.reached_at = (t.moves, t.path)
        if _finished(t, stop, max_steps):
            break
        armed = want_policy and t.stop_at is None and t.actions < max_steps
        n_probes = len(getattr(agent, "probes", ()))
        with timers("agent"):
            a: int | None = int(agent.act(make_obs(frame, pose, c, armed)))
        new_probes = getattr(agent, "probes", ())[n_probes:]
        t.probes.extend((t.moves, float(p), t.path, bool(reached)) for p in new_probes)
        # every candidate threshold has fired (the earlier checks were all above the floor, or it would have)
        if stop == "probe" and probe_floor is not None and any(float(p) <= probe_floor for p in new_probes):
            break
        if a == STOP:
            if armed:
                t.actions += 1
                t.stop_at = (t.actions, t.path, bool(reached))
                continue
            a = None  # a STOP that ends nothing: a no-op that still costs a step
        if stop != "oracle" and t.stop_at is None:
            t.actions += 1
        t.moves += 1
        if a is not None:
            new_pose, _ = world.step(pose, a)
            t.path += math.hypot(new_pose[0] - pose[0], new_pose[1] - pose[1])
            if new_pose != pose:
                with timers("rendering"):
                    frame = world.observe(new_pose, hfov=hfov)
            pose = new_pose
        t.positions.append((pose[0], pose[1]))
    timings = dict(timers.total)
    timings.update(getattr(getattr(agent, "timers", None), "total", {}))
    diff = getattr(episode, "difficulty", None) or difficulty_of(start_distance)
    return EpisodeResult(
        index,
        int(episode.house_seed),
        TARGET_CLASSES[c],
        str(diff),
        start_distance,
        t.moves,
        oracle_outcome(t) if stop in ("oracle", "both", "probe") else None,
        policy_outcome(t) if want_policy else None,
        t.probes,
        timings,
    )


def _finished(t: Trajectory, stop: str, max_steps: int) -> bool:
    """Whether the run under `stop` is over: Oracle Stop at the first arrival or after `max_steps` moves,
    Policy Stop at its STOP or after `max_steps` actions, "both" when both are, "probe" after `max_steps`."""
    oracle_done = t.reached_at is not None or t.moves >= max_steps
    policy_done = t.stop_at is not None or t.actions >= max_steps
    return {"oracle": oracle_done, "policy": policy_done, "both": oracle_done and policy_done,
            "probe": t.moves >= max_steps}[stop]


# ---------------------------------------------------------------------------------- workers
_WORKER: dict[str, Any] = {}


class EvaluationWorkerError(RuntimeError):
    """An evaluation worker could not build its agent, or died while it ran episodes."""


AgentFactory = Callable[[], Agent]  # picklable (vlv.nav.factory): each worker builds its own agent
WorldFactory = Callable[[int], World]  # house seed -> World


def _init_worker(agent_factory: AgentFactory, world_factory: WorldFactory, options: dict[str, Any]) -> None:
    torch.set_num_threads(1)
    _WORKER.clear()
    _WORKER.update(agent=agent_factory(), world_factory=world_factory, worlds={}, options=options)


def _init_pool_worker(
    agent_factory: AgentFactory, world_factory: WorldFactory, options: dict[str, Any], started: Any
) -> None:
    """`_init_worker` in a pool process. A failure is kept and raised by the first episode, because
    an initializer that raises only logs in the child and the pool reports a nameless broken pool."""
    try:
        _init_worker(agent_factory, world_factory, options)
    except Exception as e:  # not swallowed: `_run_one` raises it, with its traceback, in the parent
        _WORKER["init_error"] = (f"{agent_factory!r} failed: {type(e).__name__}: {e}", traceback.format_exc())
    _WORKER["started"] = started


def _world(house: int) -> World:
    worlds = _WORKER["worlds"]
    if house not in worlds:
        for old in list(worlds):
            worlds.pop(old).close()
        worlds[house] = _WORKER["world_factory"](house)
    return worlds[house]


def _run_one(item: tuple[int, Episode]) -> EpisodeResult:
    index, episode = item
    if "init_error" in _WORKER:
        cause, tb = _WORKER["init_error"]
        raise EvaluationWorkerError(f"evaluation worker (pid {os.getpid()}) could not build its agent: "
                                    f"{cause}\n--- worker traceback ---\n{tb}")
    if _WORKER.get("started") is not None:
        _WORKER["started"].put(index)
    return run_episode(
        _WORKER["agent"], _world(int(episode.house_seed)), episode, index, **_WORKER["options"]
    )


def _close_worlds() -> None:
    for w in _WORKER.get("worlds", {}).values():
        w.close()
    _WORKER.clear()


def run_episodes(
    agent_factory: AgentFactory,
    episodes: Sequence[Episode],
    world_factory: WorldFactory,
    workers: int = 1,
    stop: str = "both",
    max_steps: int = 500,
    hfov: float = HFOV_DEG,
    probe_floor: float | None = None,
    desc: str = "episodes",
    spl_reference: str = "nearest_instance",
) -> list[EpisodeResult]:
    """Run every episode (tqdm bar); `workers` > 1 uses that many spawned processes. Sorted by index."""
    if workers < 1:
        raise ValueError(f"eval.workers must be >= 1, got {workers}")
    if len(episodes) == 0:
        raise ValueError("run_episodes: no episodes to evaluate")
    options = {"stop": stop, "max_steps": int(max_steps), "hfov": hfov, "probe_floor": probe_floor,
               "spl_reference": spl_reference}
    # house-major order keeps each worker's World cache warm
    items = sorted(enumerate(episodes), key=lambda it: (int(it[1].house_seed), it[0]))
    results: list[EpisodeResult] = []
    if workers == 1:
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # same arithmetic as in a worker: identical results
        try:
            _init_worker(agent_factory, world_factory, options)
            for it in tqdm(items, desc=desc, unit="ep"):
                results.append(_run_one(it))
        finally:
            _close_worlds()
            torch.set_num_threads(threads)
    else:
        results = _run_in_pool(agent_factory, world_factory, options, items, workers, desc)
    return sorted(results, key=lambda r: r.index)


def _run_in_pool(agent_factory: AgentFactory, world_factory: WorldFactory, options: dict[str, Any],
                 items: list[tuple[int, Episode]], workers: int, desc: str) -> list[EpisodeResult]:
    """Every item in `workers` spawned processes; the first failure ends the run (see module doc)."""
    ctx = spawn_context()
    started = ctx.Queue()  # episode indices as workers begin them: what a dead worker may have held
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_pool_worker,
                               initargs=(agent_factory, world_factory, options, started))
    results: list[EpisodeResult] = []
    futures: list[Future] = []
    begun: set[int] = set()
    try:
        futures = [pool.submit(_run_one, it) for it in items]
        for f in tqdm(as_completed(futures), total=len(items), desc=desc, unit="ep"):
            results.append(f.result())
            _drain(started, begun, 0.0)  # read as we go: a full pipe would stall a worker's exit
    except BrokenProcessPool as e:
        _drain(started, begun, 0.1)
        raise EvaluationWorkerError(_died(items, results, begun, agent_factory)) from e
    finally:  # after a failure: pending episodes dropped, running ones end (at once if the agent is broken)
        pool.shutdown(wait=True, cancel_futures=True)
        started.close()
    return results


def _drain(q: Any, into: set[int], timeout: float) -> None:
    while True:
        try:
            into.add(int(q.get(timeout=timeout) if timeout else q.get_nowait()))
        except (queue_mod.Empty, EOFError, OSError):  # nothing more, or a writer died mid-message
            return


def _died(items: list[tuple[int, Episode]], done: list[EpisodeResult], begun: set[int],
          factory: AgentFactory) -> str:
    """What to say when a worker died: the episodes begun but not finished (one was the dead
    worker's), how far the run got, and the agent it ran."""
    finished = {r.index for r in done}
    by_index = dict(items)
    held = [f"#{i} (house {by_index[i].house_seed}, {TARGET_CLASSES[class_of(by_index[i].target)]})"
            for i in sorted(begun - finished)]
    return (f"an evaluation worker died (killed, or crashed e.g. out of memory) after {len(done)} of "
            f"{len(items)} episodes; episodes in progress then: {', '.join(held) or 'none recorded'}; "
            f"agent: {factory!r}")
