"""The direction probe against training data: `within_30_hidden` (90% Wilson interval) per learner and house
style against the frames it learnt from, from the probe records themselves.

    python scripts/probe_curve.py results/medium/probe_curve.json --plot results/medium/probe_vs_frames.png

The spec lists series, each a label and points `{"frames": N, "file": "<jsonl>", "record": "<name>"}`
(paths relative to the repository). The script prints one markdown row per point and, per series with
two or more frame counts, a least-squares line of within_30_hidden on log10(frames) over the per-count
means, with the frames at which that line would reach `--goal` (an extrapolation of the measured points,
labelled as such; none when the slope is not positive).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def load_record(file: str, name: str) -> dict:
    for line in (REPO / file).read_text().splitlines():
        rec = json.loads(line)
        if rec.get("name") == name:
            return rec
    raise KeyError(f"no record {name!r} in {file}")


def series_points(spec: dict) -> list[tuple[str, list[dict]]]:
    out = []
    for s in spec["series"]:
        pts = []
        for p in s["points"]:
            rec = load_record(p["file"], p["record"])
            lo, hi = rec["within_30_hidden_ci"]
            pts.append({**p, "hidden": rec["within_30_hidden"], "lo": lo, "hi": hi,
                        "visible": rec.get("within_30_visible"), "n": rec.get("n")})
        out.append((s["label"], pts))
    return out


def fit(points: list[dict], goal: float) -> tuple[float, float, float | None] | None:
    """(slope per decade, intercept, frames at `goal`) of the line through the per-count means."""
    by: dict[int, list[float]] = {}
    for p in points:
        by.setdefault(int(p["frames"]), []).append(p["hidden"])
    if len(by) < 2:
        return None
    x = np.log10(np.array(sorted(by), dtype=float))
    y = np.array([np.mean(by[k]) for k in sorted(by)])
    slope, intercept = np.polyfit(x, y, 1)
    cross = 10 ** ((goal - intercept) / slope) if slope > 0 else None
    return float(slope), float(intercept), cross


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", type=Path)
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--goal", type=float, default=0.40)
    args = ap.parse_args()
    spec = json.loads(args.spec.read_text())
    data = series_points(spec)
    print("| series | frames | record | within_30_hidden [90%] | in sight |")
    print("| --- | --- | --- | --- | --- |")
    for label, pts in data:
        for p in pts:
            print(f"| {label} | {p['frames']:,} | `{p['record']}` | {p['hidden']:.3f} [{p['lo']:.2f}, "
                  f"{p['hi']:.2f}] | {p['visible']:.2f} |")
    print()
    fits = {label: fit(pts, args.goal) for label, pts in data}
    for label, f in fits.items():
        if f is None:
            continue
        slope, _, cross = f
        where = f"{cross:,.0f} frames" if cross is not None else "never (slope not positive)"
        print(f"- {label}: {slope:+.3f} per tenfold frames; the line reaches {args.goal:.2f} at {where}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        for i, (label, pts) in enumerate(data):
            colour = f"C{i}"
            xs = np.array([p["frames"] for p in pts], dtype=float)
            ys = np.array([p["hidden"] for p in pts])
            err = np.array([[p["hidden"] - p["lo"] for p in pts], [p["hi"] - p["hidden"] for p in pts]])
            jitter = 1 + 0.04 * (np.arange(len(xs)) - (len(xs) - 1) / 2) * (len(set(xs)) < len(xs))
            ax.errorbar(xs * jitter, ys, yerr=err, fmt="o", color=colour, capsize=3, label=label)
            f = fits[label]
            if f is not None:
                slope, intercept, _ = f
                lx = np.linspace(math.log10(xs.min()), math.log10(xs.max()), 20)
                ax.plot(10 ** lx, slope * lx + intercept, "-", color=colour, alpha=0.6)
        ax.axhline(0.25, color="grey", ls=":", label="chance (0.25)")
        ax.axhline(args.goal, color="k", ls="--", lw=0.8, label=f"goal ({args.goal:.2f})")
        ax.set_xscale("log")
        ax.set_xlabel("training frames (log)")
        ax.set_ylabel("within 30 deg, target hidden")
        ax.set_title(spec.get("title", "direction probe against data"))
        ax.legend(fontsize=8, loc="upper left")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main()
