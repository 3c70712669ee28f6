"""Re-evaluate a trained run with other navigation weights or stop settings.

    python -m vlv.evaluate --run outputs/2026-01-01/12-00-00 --nav detection_seeker --stop oracle
    python -m vlv.evaluate --run RUN --value-fn oracle --detector true   # the perfect value function
    python -m vlv.evaluate --value-fn PATH --detector PATH --episodes EPISODES.json [--out DIR]
    python -m vlv.evaluate --run RUN eval.workers=1 nav.l2=1              # config overrides follow

`--run` reads RUN/resolved_config.yaml (else RUN/.hydra/config.yaml) and RUN/artifacts.json. The
trailing `key=value` arguments override keys of that config (or of the default one without `--run`),
as on vlv.train's command line. `python -m vlv.evaluate --help` lists every flag.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf

from vlv.config import compose_default, load_run_config, validate
from vlv.evaluate.eval_stages import STOP_FILE, agent_factory, evaluate_with, house_worlds, split_episodes
from vlv.evaluate.results import retire_metrics
from vlv.nav.stopping import DEFAULT_D, load_thresholds
from vlv.paths import CONF_DIR
from vlv.sim.episodes import load_episodes


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m vlv.evaluate", description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--run", help="a run folder: its config and artifacts (learner, detector, calibration)")
    ap.add_argument("--nav", help="a conf/nav name (navigation weights)")
    ap.add_argument("--stop", choices=("oracle", "policy", "both"))
    ap.add_argument("--value-fn", help='a value checkpoint, "oracle" (true distances) or "none"')
    ap.add_argument("--detector", help='a detector checkpoint or "true" (true detections)')
    ap.add_argument("--thresholds", help="a stop.json (default: the run's calibration)")
    ap.add_argument("--episodes", help="an episodes JSON file (default: the config's eval split)")
    ap.add_argument("--out", help="output folder (default: RUN/reeval/<nav>_<stop>/)")
    ap.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides (eval.workers=1)")
    return ap


def parse_args(argv: list[str]) -> tuple[dict[str, str], list[str]]:
    """The flags that were given (as {"run_dir", "nav", "stop", "value_fn", ...}) and the overrides."""
    ns = parser().parse_args(argv)
    bad = [o for o in ns.overrides if "=" not in o]
    if bad:
        raise ValueError(f"argument(s) {bad} are not key=value overrides (see python -m vlv.evaluate --help)")
    given = {k: v for k, v in vars(ns).items() if k != "overrides" and v is not None}
    flags = {"run_dir" if k == "run" else k: v for k, v in given.items()}
    return flags, list(ns.overrides)


def load_config(args: dict[str, str], dotted: list[str]) -> tuple[DictConfig, dict[str, str]]:
    """The run's resolved config with nav / stop / dotted overrides, and its artifact paths.

    A run's config is laid over today's defaults for its model and nav, so a run written before a
    key existed still has every key (and the `_target_`s) the evaluation builds from."""
    artifacts: dict[str, str] = {}
    if "run_dir" in args:
        run = Path(args["run_dir"])
        cfg = load_run_config(run)
        if (run / "artifacts.json").is_file():
            artifacts = json.loads((run / "artifacts.json").read_text())
    else:
        cfg = compose_default([])
    if "nav" in args:
        if not (CONF_DIR / "nav" / f"{args['nav']}.yaml").is_file():
            raise FileNotFoundError(f"unknown nav config {args['nav']!r}: no {args['nav']}.yaml in "
                                    f"{CONF_DIR / 'nav'}")
        cfg.nav = compose_default([f"nav={args['nav']}"]).nav
    if "stop" in args:
        cfg = cast(DictConfig, OmegaConf.merge(cfg, {"eval": {"stop": args["stop"]}}))
    if dotted:
        absent = object()
        unknown = [o for o in dotted if not o.startswith("+")
                   and OmegaConf.select(cfg, o.split("=", 1)[0], default=absent) is absent]
        if unknown:
            raise ValueError(f"override(s) {unknown} name no key of the run's config (add a new key with +)")
        cfg = cast(DictConfig, OmegaConf.merge(cfg, OmegaConf.from_dotlist([o.lstrip("+") for o in dotted])))
    return cfg, artifacts


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args, dotted = parse_args(list(sys.argv[1:] if argv is None else argv))
    cfg, artifacts = load_config(args, dotted)
    validate(cfg)  # the same typed value checks as vlv.train, before anything is loaded
    learner = artifacts.get("learner")
    detector = args.get("detector", artifacts.get("detector"))
    factory = agent_factory(
        cfg, Path(learner) if learner else None, Path(detector) if detector else None, None
    )
    if "value_fn" in args:
        if not hasattr(factory, "value_fn"):
            raise ValueError(f"--value-fn applies to the hierarchical agent, not to model={cfg.model.name}")
        factory.value_fn = None if args["value_fn"] == "none" else args["value_fn"]
    if "detector" in args:
        factory.detector = args["detector"]
    stop = str(cfg.eval.stop)
    if stop != "oracle":
        tpath = args.get("thresholds") or (
            str(Path(artifacts["calibrate"]) / STOP_FILE) if "calibrate" in artifacts else None
        )
        factory.thresholds = load_thresholds(tpath) if tpath else DEFAULT_D
    split = str(cfg.eval.split)
    if "episodes" in args:
        episodes = load_episodes(args["episodes"])
        worlds = house_worlds(cfg, [])
    else:
        episodes, worlds = split_episodes(cfg, split, int(cfg.eval.episodes), int(cfg.eval.seed))
    name = f"{cfg.nav.name}_{stop}"
    out = Path(args["out"]) if "out" in args else Path(args.get("run_dir", ".")) / "reeval" / name
    meta = {
        "split": split,
        "nav": OmegaConf.to_container(cfg.nav, resolve=True),
        "value_fn": getattr(factory, "value_fn", None),
        "detector": factory.detector,
    }
    retire_metrics(out / "metrics.json")  # a killed re-evaluation must not leave an older result in place
    metrics = evaluate_with(cfg, factory, episodes, worlds, out, stop, meta)
    s = metrics["summary"]
    print(
        json.dumps(
            {
                "out": str(out / "metrics.json"),
                **{m: {"spl": s[m]["spl"], "success": s[m]["success"]} for m in s},
            }
        )
    )
    return metrics


if __name__ == "__main__":
    main()
