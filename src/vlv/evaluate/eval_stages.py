"""The pipeline's calibrate and evaluate stages (called by `vlv.pipeline.stages`).

Episodes are sampled with `eval.seed` (not the run seed), so every method and every seed of a
table is evaluated on the same episodes; the agents' own random choices also follow the run seed.
Calibration uses `eval.calib_episodes` E_train episodes.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from vlv.evaluate.calibrate import calibrate_stop
from vlv.evaluate.pictures import save_episode_pictures
from vlv.evaluate.runner import HouseWorlds, evaluate
from vlv.nav.factory import AgentFactory, StepPolicyFactory
from vlv.nav.params import nav_params
from vlv.nav.stopping import DEFAULT_D, load_thresholds
from vlv.rl.agent import PPOAgentFactory
from vlv.schema import plain
from vlv.sim.classes import class_index
from vlv.sim.episodes import sample_episodes
from vlv.sim.sim_config import SimConfig

log = logging.getLogger("vlv.evaluate")
STOP_FILE = "stop.json"
AGENT_SEED_STRIDE = 1000  # agent seed = eval.seed + stride * run seed (seed 0 keeps eval.seed)


def split_houses(cfg: DictConfig, split: str) -> list[Any]:
    """The houses of `split` this scale uses."""
    n = int(plain(cfg, f"scale.houses.{split}"))
    return SimConfig.of(cfg.sim).split(split, n)


def split_episodes(cfg: DictConfig, split: str, n: int, seed: int) -> tuple[list[Any], HouseWorlds]:
    """`n` episodes over the split's houses and a World factory holding those houses."""
    houses = split_houses(cfg, split)
    episodes = sample_episodes(
        houses, int(n), int(seed), split=split, resolution=float(plain(cfg, "sim.grid_resolution"))
    )
    return episodes, house_worlds(cfg, houses)


def house_worlds(cfg: DictConfig, houses: list[Any]) -> HouseWorlds:
    """The World factory of a run's sim settings over `houses` (others are generated on demand)."""
    sim = SimConfig.of(cfg.sim)
    return HouseWorlds(sim.image_size, sim.renderer, sim.grid_resolution, {h.seed: h for h in houses},
                       **sim.house_options())


def evaluate_with(cfg: DictConfig, factory: Any, episodes: list[Any], worlds: HouseWorlds, out: Path,
                  stop: str, meta: dict[str, Any]) -> dict[str, Any]:
    """`evaluate` with the run's `eval` settings (workers, step limit, bootstrap, seed)."""
    return evaluate(
        factory,
        episodes,
        worlds,
        int(cfg.eval.workers),
        out,
        stop=stop,
        max_steps=int(cfg.eval.max_steps),
        bootstrap=int(cfg.eval.bootstrap),
        seed=int(plain(cfg, "eval.seed")),
        spl_reference=str(cfg.eval.spl_reference),
        meta=meta,
    )


def agent_factory(
    cfg: DictConfig,
    learner_dir: Path | None,
    detector_dir: Path | None,
    thresholds: dict[str, float] | float | None,
) -> Any:
    """The run's agent factory: the hierarchical policy (nav weights from `nav`, value function from
    the learner stage), or, for `model=bc` / `model=ppo`, the step-level policy with the stop
    criterion checked at every step."""
    # `eval.detector=true` on a Hydra command line arrives as the boolean True
    det = str(plain(cfg, "eval.detector")).lower()
    if det not in ("learned", "true"):
        raise ValueError(f"eval.detector must be 'learned' or 'true', got {det!r}")
    val = str(plain(cfg, "eval.value_fn")).lower()
    if val not in ("learned", "oracle"):
        raise ValueError(f"eval.value_fn must be 'learned' or 'oracle', got {val!r}")
    detector = "true" if det == "true" else (str(detector_dir) if detector_dir is not None else None)
    tau = float(cfg.eval.tau)
    # the episodes come from eval.seed alone (paired across runs); the agent's own random choices
    # (goal sampling, PPO actions) also follow the run seed, so seeds differ for every method
    seed = int(plain(cfg, "eval.seed")) + AGENT_SEED_STRIDE * int(plain(cfg, "seed"))
    model = str(plain(cfg, "model.name"))
    if model in ("bc", "ppo"):
        if learner_dir is None:
            raise ValueError(f"model={model} needs its learner stage (no learner directory given)")
        if model == "bc":
            sample = str(plain(cfg, "eval.step_policy")) == "sample"  # checked by vlv.config
            return StepPolicyFactory(str(learner_dir), "bc", detector, thresholds, tau, sample, seed)
        deterministic = bool(plain(cfg, "model.deterministic"))
        return PPOAgentFactory(str(learner_dir), detector, thresholds, tau, seed, deterministic)
    value = "oracle" if val == "oracle" else (str(learner_dir) if learner_dir is not None else None)
    oracle_gamma = float(plain(cfg, "eval.oracle_gamma")) if value == "oracle" else None
    return AgentFactory(nav_params(plain(cfg, "nav")), value, detector, thresholds, tau, seed,
                        oracle_gamma=oracle_gamma)


def calibrate_run(cfg: DictConfig, learner_dir: Path | None, detector_dir: Path | None, out: Path) -> Path:
    """Choose d_c per class on E_train episodes; writes out/stop.json."""
    seed = int(plain(cfg, "eval.seed")) + 1
    episodes, worlds = split_episodes(cfg, "train", int(cfg.eval.calib_episodes), seed)
    factory = agent_factory(cfg, learner_dir, detector_dir, DEFAULT_D)
    calibrate_stop(
        factory,
        episodes,
        worlds,
        list(cfg.eval.d_grid),
        int(cfg.eval.max_steps),
        int(cfg.eval.workers),
        out_path=Path(out) / STOP_FILE,
        spl_reference=str(cfg.eval.spl_reference),
    )
    return Path(out) / STOP_FILE


def evaluate_run(
    cfg: DictConfig,
    learner_dir: Path | None,
    detector_dir: Path | None,
    calib_dir: Path | None,
    run_dir: Path,
) -> dict[str, Any]:
    """Evaluate the run's agent on `eval.split` and write run_dir/metrics.json."""
    split = str(cfg.eval.split)
    episodes, worlds = split_episodes(cfg, split, int(cfg.eval.episodes), int(plain(cfg, "eval.seed")))
    classes = plain(cfg, "eval.classes")
    if classes is not None:  # the same episodes as a full run, restricted to these classes
        keep = {class_index(c) for c in classes}
        episodes = [e for e in episodes if e.target in keep]
        if not episodes:
            raise ValueError(f"eval.classes={classes} leaves no episodes to evaluate")
    stop = str(cfg.eval.stop)
    thresholds: dict[str, float] | float | None = None
    if stop != "oracle":
        if calib_dir is not None:
            thresholds = load_thresholds(Path(calib_dir) / STOP_FILE)
        else:
            log.warning("no calibrate stage: Policy Stop uses d_c = %.2f m for every class", DEFAULT_D)
            thresholds = DEFAULT_D
    factory = agent_factory(cfg, learner_dir, detector_dir, thresholds)
    meta = {
        "split": split,
        "model": plain(cfg, "model.name"),
        "nav": plain(cfg, "nav"),
        "thresholds": thresholds,
        "value_fn": getattr(factory, "value_fn", None),
        "detector": factory.detector,
    }
    metrics = evaluate_with(cfg, factory, episodes, worlds, run_dir, stop, meta)
    n_pics = int(plain(cfg, "eval.pictures") or 0)
    if n_pics > 0:
        save_episode_pictures(
            factory, episodes[:n_pics], worlds, Path(run_dir) / "pictures", stop, int(cfg.eval.max_steps)
        )
    return metrics
