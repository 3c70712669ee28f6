"""Paired change of one setting against another on the same episodes: `python -m vlv.compare.paired`.

    python -m vlv.compare.paired --runs A_s0 A_s1 A_s2 --base B_s0 B_s1 B_s2 [--mode oracle_stop]

Each argument is a folder holding a `metrics.json` (a run, or a `vlv.evaluate` re-evaluation, which has
no `.hydra/` and so no row in `vlv.compare`'s tables). The i-th `--runs` folder pairs with the i-th
`--base` folder, episode by episode (`episode_key`: index, house, class), so give them in the same seed
order: each pair of folders is one training draw. Prints, overall and by difficulty, both mean SPLs and
the relative change with its two-level paired 90% interval (`two_level_paired_change_ci`: seeds and
episodes resampled, the same draw on both sides), and how many seeds, distinct episodes and pairs it rests on.
A metrics.json that cannot be read or is not vlv's schema is an error naming it and why, and so is a folder
given twice on one side; two folders of one side whose `.hydra/` records the same row and seed (one
training draw counted twice) are named in a warning on stderr and under the table.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from vlv.compare.collect import UnreadableRun, _option_overrides, load_run, read_metrics
from vlv.compare.tables import DIFFICULTIES, MODES, episode_key, episode_value, fmt_change
from vlv.evaluate.bootstrap import two_level_paired_change_ci


def _episodes(folder: Path) -> list[dict[str, Any]]:
    path = folder / "metrics.json"
    if not path.is_file():
        raise FileNotFoundError(f"no metrics.json in {folder}")
    eps = read_metrics(path).get("per_episode") or []  # UnreadableRun names the file and why
    if not eps:
        raise ValueError(f"{path} has no per_episode results")
    return eps


def _once(folders: list[Path], side: str) -> None:
    """ValueError when one folder is given twice on a side: its draw would count twice."""
    seen: dict[str, Path] = {}
    for f in folders:
        real = os.path.realpath(f)
        if real in seen:
            raise ValueError(f"{seen[real]} and {f} are the same folder, given twice in {side}: "
                             "one training draw would count twice")
        seen[real] = f


def repeated_draws(folders: list[Path], side: str) -> list[str]:
    """A warning for each two folders of a side whose `.hydra/` records the same row (experiment, ablation,
    trunk start, result-changing overrides) and seed: one training draw twice, unless the runs differ in
    what their files do not record. Folders without a readable `.hydra/config.yaml` record nothing and are
    not compared."""
    seen: dict[tuple, Path] = {}
    out = []
    for f in folders:
        if not (f / ".hydra" / "config.yaml").is_file():
            continue
        try:
            r = load_run(f / "metrics.json")
        except UnreadableRun:  # its metrics were read (`pairs`); only its Hydra files are unreadable
            continue
        key = (r.experiment, r.ablation, r.pretrain, tuple(sorted(_option_overrides(r.overrides).values())),
               r.seed)
        if key in seen:
            out.append(f"{seen[key]} and {f} in {side} record the same row ({r.experiment}, {r.ablation}) "
                       f"and seed {r.seed}: one training draw may count twice")
        else:
            seen[key] = f
    return out


def pairs(runs: list[Path], base: list[Path], mode: str = "oracle_stop",
          metric: str = "spl") -> list[tuple[int, tuple, float, float, str]]:
    """(draw, episode key, mine, theirs, difficulty) for every episode both folders of the draw-th pair
    evaluated under `mode`."""
    if len(runs) != len(base) or not runs:
        raise ValueError(f"--runs and --base need as many folders each, got {len(runs)} and {len(base)}")
    _once(runs, "--runs")
    _once(base, "--base")
    out = []
    for i, (a, b) in enumerate(zip(runs, base, strict=True)):
        theirs = {episode_key(e): e for e in _episodes(b)}
        matched = 0
        for e in _episodes(a):
            other = theirs.get(episode_key(e))
            if other is None:
                continue
            va, vb = episode_value(e, mode, metric), episode_value(other, mode, metric)
            if va is not None and vb is not None:
                out.append((i, episode_key(e), va, vb, str(e.get("difficulty"))))
                matched += 1
        if matched == 0:
            raise ValueError(f"{a} and {b} share no episode evaluated under {mode}")
    return out


def paired_rows(runs: list[Path], base: list[Path], mode: str = "oracle_stop") -> list[dict[str, Any]]:
    """One row per group (overall, then each difficulty): means, change, its interval, and the seeds,
    distinct episodes and pairs it rests on."""
    ps = pairs(runs, base, mode)
    rows = []
    for group in ("overall", *DIFFICULTIES):
        sel = [p for p in ps if group in ("overall", p[4])]
        if not sel or sum(p[3] for p in sel) <= 0.0:
            continue
        mine: dict[int, dict[tuple, float]] = {}
        theirs: dict[int, dict[tuple, float]] = {}
        for i, key, va, vb, _ in sel:
            mine.setdefault(i, {})[key] = va
            theirs.setdefault(i, {})[key] = vb
        change, lo, hi, seeds, episodes = two_level_paired_change_ci(mine, theirs)
        rows.append({"group": group, "runs": float(np.mean([p[2] for p in sel])),
                     "base": float(np.mean([p[3] for p in sel])), "change": change, "ci90": (lo, hi),
                     "seeds": seeds, "episodes": episodes, "pairs": len(sel)})
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.compare.paired", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", nargs="+", type=Path, required=True, help="folders of the setting to judge")
    ap.add_argument("--base", nargs="+", type=Path, required=True,
                    help="folders of the reference, in the same order")
    ap.add_argument("--mode", choices=MODES, default="oracle_stop")
    args = ap.parse_args(argv)
    try:
        rows = paired_rows(args.runs, args.base, args.mode)
        warnings = repeated_draws(args.runs, "--runs") + repeated_draws(args.base, "--base")
    except (FileNotFoundError, ValueError) as e:  # UnreadableRun is a ValueError
        raise SystemExit(f"python -m vlv.compare.paired: {e}") from e
    for w in warnings:
        print(f"vlv.compare.paired: warning: {w}", file=sys.stderr)
    print("| episodes | SPL, runs | SPL, base | change [90% CI, seeds x episodes, paired] "
          "| seeds | distinct episodes | pairs |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        change = fmt_change(r["change"], *r["ci90"])
        print(f"| {r['group']} | {r['runs']:.3f} | {r['base']:.3f} | {change} | {r['seeds']} "
              f"| {r['episodes']} | {r['pairs']} |")
    for w in warnings:
        print(f"\nWarning: {w}.")


if __name__ == "__main__":
    main()
