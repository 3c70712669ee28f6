"""Score an evaluated run again under another SPL reference, from its own per-episode records.

    python -m vlv.evaluate.rescore results/ [--reference nearest_instance] [--check]

SPL needs only each episode's success, path length and reference length l, and l follows from the
recorded `start_distance` (`vlv.sim.metrics.reference_length`), so a run evaluated under one
reference is scored under another without running an episode again: the trajectories are the same, and
only the credit changes. Every `metrics.json` under the given paths that has `per_episode` records is
rewritten (atomically) with per-episode SPL, summaries and intervals under `--reference`;
`meta.spl_reference` records the rule, and `meta.rescored_from` the one it was evaluated under.

One thing a rescore cannot change: a Policy Stop run's per-class stop thresholds were calibrated under
the reference in force when it ran (`meta.calibrated_under`), and a recalibration might choose others.

`--check` rewrites nothing: it recomputes each file's summary SPL from its records under the reference
the file names and exits 1 if any differs from what the file reports.
"""

from __future__ import annotations

import argparse
import copy
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vlv.evaluate.results import MODES, read_metrics, summarize, write_metrics
from vlv.sim.metrics import SPL_REFERENCES, reference_length, spl

# what a metrics.json written before `meta.spl_reference` existed was scored under
LEGACY_REFERENCE = "success_boundary"


def file_reference(metrics: dict[str, Any]) -> str:
    """The SPL reference a metrics.json was scored under."""
    return str(metrics.get("meta", {}).get("spl_reference", LEGACY_REFERENCE))


def rescored(metrics: dict[str, Any], reference: str = "nearest_instance") -> dict[str, Any]:
    """A copy of `metrics` with every episode's SPL, and every summary, under `reference`."""
    if reference not in SPL_REFERENCES:
        raise ValueError(f"--reference must be one of {SPL_REFERENCES}, got {reference!r}")
    records = copy.deepcopy(metrics.get("per_episode") or [])
    if not records:
        raise ValueError("rescore: the file has no per_episode records")
    for r in records:
        l = reference_length(float(r["start_distance"]), reference)
        for mode in MODES:
            out = r.get(mode)
            if out is not None:
                out["spl"] = spl(bool(out["success"]), l, float(out["path_length"]))
    meta = {k: v for k, v in metrics.get("meta", {}).items() if k != "episodes"}
    was = file_reference(metrics)
    meta["calibrated_under"] = meta.get("calibrated_under", was)
    if was != reference:
        meta["rescored_from"] = was
    meta["spl_reference"] = reference
    new = summarize(records, int(meta.get("bootstrap", 1000)), 0, meta=meta)
    return {**{k: v for k, v in metrics.items() if k not in new}, **new}


def summary_matches(metrics: dict[str, Any], tol: float = 1e-9) -> bool:
    """Whether the reported summary SPLs equal the means recomputed from the records under the file's
    own reference (`start_distance`, `path_length`, `success`)."""
    records = metrics.get("per_episode") or []
    ref = file_reference(metrics)
    for mode in MODES:
        reported = (metrics.get("summary", {}).get(mode) or {}).get("spl")
        outs = [(r, r[mode]) for r in records if r.get(mode) is not None]
        if reported is None or not outs:
            continue
        mean = sum(spl(bool(o["success"]), reference_length(float(r["start_distance"]), ref),
                       float(o["path_length"])) for r, o in outs) / len(outs)
        if not math.isclose(mean, float(reported), abs_tol=tol):
            return False
    return True


def metrics_files(paths: Iterable[Path]) -> list[Path]:
    """Every metrics.json with per-episode records at or under `paths`, sorted."""
    found: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"no such file or folder: {p}")
        found += [p] if p.is_file() else sorted(p.rglob("metrics.json"))
    return [f for f in found if read_metrics(f).get("per_episode")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vlv.evaluate.rescore", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="+", type=Path, help="metrics.json files or folders holding them")
    ap.add_argument("--reference", choices=SPL_REFERENCES, default="nearest_instance")
    ap.add_argument("--check", action="store_true", help="verify, rewrite nothing")
    args = ap.parse_args(argv)
    bad = 0
    for f in metrics_files(args.paths):
        m = read_metrics(f)
        if args.check:
            ok = summary_matches(m)
            bad += not ok
            print(f"{'ok ' if ok else 'BAD'} {file_reference(m):16s} {f}")
            continue
        before = m["summary"]["oracle_stop"]["spl"]
        new = rescored(m, args.reference)
        write_metrics(new, f.parent, f.name)
        after = new["summary"]["oracle_stop"]["spl"]
        print(f"{f}: OS-SPL {before:.3f} ({file_reference(m)}) -> {after:.3f} ({args.reference})"
              if before is not None else f"{f}: rescored")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
