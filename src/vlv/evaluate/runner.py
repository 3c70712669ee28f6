"""`evaluate(...)`: run an agent over episodes and write metrics.json; the World factory workers use."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vlv.evaluate.loop import STOP_MODES, run_episodes
from vlv.evaluate.results import summarize, write_metrics
from vlv.provenance import provenance
from vlv.sim.generate import generate_house
from vlv.sim.house import House
from vlv.sim.world import World


@dataclass
class HouseWorlds:
    """Picklable `house_seed -> World` factory for worker processes.

    Houses given in `houses` (e.g. hand-made fixtures) are used as they are; any other seed is
    generated with `vlv.sim.generate.generate_house(seed, n_rooms, one_finish=one_finish, style=style)`.
    """

    img_size: int = 64
    renderer: str = "tiny"
    grid_resolution: float = 0.05
    houses: dict[int, House] = field(default_factory=dict)
    n_rooms: tuple[int, int] = (5, 12)
    one_finish: float = 0.0
    style: str = "v1"

    def __call__(self, house_seed: int) -> Any:
        house = self.houses.get(int(house_seed))
        if house is None:
            house = generate_house(int(house_seed), tuple(self.n_rooms), one_finish=self.one_finish,
                                       style=self.style)
        return World(house, self.img_size, self.renderer, self.grid_resolution)


def evaluate(
    agent_factory: Callable[[], Any],
    episodes: Sequence[Any],
    world_factory: Callable[[int], Any],
    workers: int = 1,
    out_dir: str | Path | None = None,
    *,
    stop: str = "both",
    max_steps: int = 500,
    bootstrap: int = 1000,
    seed: int = 0,
    spl_reference: str = "nearest_instance",
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Evaluate `agent_factory()` on `episodes`; returns (and writes to out_dir/metrics.json) the metrics.

    `stop` is "oracle", "policy" or "both" (one run measures both; see `vlv.evaluate.loop`).
    The 90% intervals use `bootstrap` resamples with a fixed `seed`; SPL's reference length follows
    `spl_reference` (`vlv.sim.metrics.reference_length`; the paper's by default).
    """
    if stop not in STOP_MODES:
        raise ValueError(f"eval.stop must be one of {STOP_MODES}, got {stop!r}")
    results = run_episodes(
        agent_factory,
        episodes,
        world_factory,
        workers=workers,
        stop=stop,
        max_steps=max_steps,
        desc=f"evaluate ({stop} stop)",
        spl_reference=spl_reference,
    )
    info = {"stop": stop, "max_steps": int(max_steps), "bootstrap": int(bootstrap),
            "spl_reference": spl_reference, **dict(meta or {})}
    metrics = summarize([r.record() for r in results], bootstrap, seed, meta=info)
    # machine, versions, threads, commit (vlv.provenance), and when: vlv.compare keeps the newest of two
    metrics["provenance"] = {**provenance(), "finished_unix": round(time.time(), 3)}
    if out_dir is not None:
        write_metrics(metrics, out_dir)
    return metrics
