"""How good the reward labels are: `python -m vlv.studies.reward_report LABELS_DIR [--json OUT]`.

A labels stage over data with the simulator's ground truth (V_syn) records, for every detector reward
rule (`vlv.labels.rewards.RULES`), each class's precision, recall and reward rate against the true
visibility of the class in the frame (`summary.json`, `reward_quality`). This prints them as one
Markdown table, rule by rule, with the true visibility rate beside them, and the inverse model's
action accuracy where the data has true actions.

`--store DATA_DIR` adds a sweep of fixed score thresholds (`--thresholds`) over the per-frame detector
scores the labels stage saved (`det_score` of each `<video>.npz`), against the store's true visibility:
per class and threshold the reward rate, precision, recall, F1 and the median geodesic distance to the
class of the frames it would reward (beside that of the frames that truly show it). It says at which
operating point the detector's rewards agree with what the frames show, and how far from the object
they reach.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from vlv.labels.rewards import agreement
from vlv.sim.classes import TARGET_CLASSES

THRESHOLDS = (0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99)


def load_summary(labels_dir: str | Path) -> dict[str, Any]:
    """The `summary.json` of a labels stage directory; an error names what is missing."""
    path = Path(labels_dir) / "summary.json"
    if not path.is_file():
        raise FileNotFoundError(f"no labels summary at {path} (give a labels stage directory)")
    summary = json.loads(path.read_text())
    if "reward_quality" not in summary:
        raise ValueError(f"{path} has no reward_quality: the data has no true visibility (real videos), "
                         "or the rewards came from a ground-truth source instead of the detector")
    return summary


def quality_rows(summary: dict[str, Any]) -> list[list[str]]:
    """[rule, class, precision, recall, reward rate, true visibility rate] rows."""
    visible = summary.get("true_visible_rate", {})
    rows = []
    for rule, per_class in summary["reward_quality"].items():
        for cls in TARGET_CLASSES:
            q = per_class[cls]
            rows.append([rule, cls, f"{q['precision']:.3f}", f"{q['recall']:.3f}", f"{q['rate']:.3f}",
                         f"{visible.get(cls, float('nan')):.3f}"])
    return rows


def markdown(summary: dict[str, Any]) -> str:
    head = ["rule", "class", "precision", "recall", "reward rate", "visible rate"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in quality_rows(summary)]
    if summary.get("psi_accuracy") is not None:
        lines.append(f"\ninverse model action accuracy on these frames: {summary['psi_accuracy']:.3f}")
    return "\n".join(lines)


def threshold_sweep(scores: np.ndarray, visible: np.ndarray, dist: np.ndarray | None = None,
                    thresholds: tuple[float, ...] = THRESHOLDS) -> list[dict[str, Any]]:
    """Per class and threshold t, the frames with score >= t against the truly visible frames.

    scores float (N, 5), visible bool (N, 5), dist float (N, 5) geodesic metres to the class or None ->
    one dict per (class, threshold): rate, precision, recall, f1, and with `dist` the median distance of
    the rewarded frames (`median_dist`) and of the visible ones (`visible_median_dist`).
    """
    scores, visible = np.asarray(scores, np.float64), np.asarray(visible, bool)
    if scores.shape != visible.shape or scores.ndim != 2 or scores.shape[1] != len(TARGET_CLASSES):
        raise ValueError(f"scores {scores.shape} and visible {visible.shape} must both be (N, "
                         f"{len(TARGET_CLASSES)})")
    dists = None if dist is None else np.asarray(dist, np.float64)
    rows = []
    for c, cls in enumerate(TARGET_CLASSES):
        t = visible[:, c]
        for thr in thresholds:
            p = scores[:, c] >= thr
            q = agreement(p, t)
            prec, rec = q["precision"], q["recall"]
            row: dict[str, Any] = {"class": cls, "threshold": float(thr), "rate": q["rate"],
                                   "precision": prec, "recall": rec,
                                   "f1": 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0}
            if dists is not None:
                row["median_dist"] = float(np.median(dists[p, c])) if p.any() else None
                row["visible_median_dist"] = float(np.median(dists[t, c])) if t.any() else None
            rows.append(row)
    return rows


def load_scores(labels_dir: str | Path, store_root: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(scores, visible, dist), each (N, 5) over every video of the store, from a labels stage directory
    (`det_score`) and the frame store it labelled (`visible`, `dist` meta); errors name what is missing."""
    from vlv.data.store import FrameStore

    store = FrameStore(store_root)
    s, v, d = [], [], []
    for info in store.videos:
        path = Path(labels_dir) / f"{info.name}.npz"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: {labels_dir} does not label the store {store_root}")
        with np.load(path) as z:
            s.append(np.asarray(z["det_score"]))
        meta = store.meta(info.name, ("visible", "dist"))
        if "visible" not in meta or "dist" not in meta:
            raise ValueError(f"video {info.name!r} of {store_root} has no true 'visible'/'dist' meta "
                             "(real videos carry no ground truth)")
        v.append(np.asarray(meta["visible"], bool))
        d.append(np.asarray(meta["dist"], np.float64))
    if not s:
        raise ValueError(f"the store {store_root} has no videos")
    return np.concatenate(s), np.concatenate(v), np.concatenate(d)


def sweep_markdown(rows: list[dict[str, Any]]) -> str:
    head = ["class", "score >=", "reward rate", "precision", "recall", "F1", "median dist (m)",
            "visible median dist (m)"]

    def m(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += [f"| {r['class']} | {r['threshold']:.2f} | {r['rate']:.3f} | {r['precision']:.3f} | "
              f"{r['recall']:.3f} | {r['f1']:.3f} | {m(r.get('median_dist'))} | "
              f"{m(r.get('visible_median_dist'))} |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.studies.reward_report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("labels_dir", type=Path, help="a labels stage directory (.cache/vlv/labels/<key>)")
    ap.add_argument("--json", type=Path, default=None, help="also write the table's values as JSON here")
    ap.add_argument("--store", type=Path, default=None,
                    help="the frame store labelled: add the threshold sweep against its ground truth")
    ap.add_argument("--thresholds", type=float, nargs="+", default=list(THRESHOLDS),
                    help="score thresholds of the sweep (default: %(default)s)")
    args = ap.parse_args(argv)
    summary = load_summary(args.labels_dir)
    print(f"reward rules against true visibility, {summary.get('frames')} frames of {args.labels_dir}")
    print(markdown(summary))
    out: dict[str, Any] = {"frames": summary.get("frames"), "reward_quality": summary["reward_quality"],
                           "true_visible_rate": summary.get("true_visible_rate")}
    if args.store is not None:
        rows = threshold_sweep(*load_scores(args.labels_dir, args.store), thresholds=tuple(args.thresholds))
        print(f"\nfixed score thresholds against true visibility ({args.store})")
        print(sweep_markdown(rows))
        out["threshold_sweep"] = rows
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
