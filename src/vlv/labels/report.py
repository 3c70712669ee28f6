"""How good the reward labels are: `python -m vlv.labels.report LABELS_DIR [--json OUT]`.

A labels stage over data with the simulator's ground truth (V_syn) records, for every detector reward
rule (`vlv.labels.rewards.RULES`), each class's precision, recall and reward rate against the true
visibility of the class in the frame (`summary.json`, `reward_quality`). This prints them as one
Markdown table, rule by rule, with the true visibility rate beside them, and the inverse model's
action accuracy where the data has true actions.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from vlv.sim.classes import TARGET_CLASSES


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


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.labels.report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("labels_dir", type=Path, help="a labels stage directory (.cache/vlv/labels/<key>)")
    ap.add_argument("--json", type=Path, default=None, help="also write the table's values as JSON here")
    args = ap.parse_args(argv)
    summary = load_summary(args.labels_dir)
    print(f"reward rules against true visibility, {summary.get('frames')} frames of {args.labels_dir}")
    print(markdown(summary))
    if args.json is not None:
        args.json.write_text(json.dumps({"frames": summary.get("frames"),
                                         "reward_quality": summary["reward_quality"],
                                         "true_visible_rate": summary.get("true_visible_rate")}, indent=2))


if __name__ == "__main__":
    main()
