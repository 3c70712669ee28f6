"""Tabulate and plot `python -m vlv.bench rooms` results side by side.

    python scripts/rooms_table.py NAME=rooms.json [NAME=rooms.json ...] [--plot rooms.png]

Prints one markdown table (top-1 and per-type recall of every classifier of every file, with the
majority-class baseline) and, with --plot, a bar chart of top-1 per input, one bar per file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vlv.sim.classes import ROOM_TYPES


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="NAME=FILE")
    ap.add_argument("--plot", default="")
    args = ap.parse_args(argv)
    runs = {}
    for item in args.runs:
        name, sep, path = item.partition("=")
        if not sep:
            ap.error(f"{item!r} is not NAME=FILE")
        runs[name] = json.loads(Path(path).read_text())
    print("| houses | input | top-1 | " + " | ".join(ROOM_TYPES) + " |")
    print("| --- " * (len(ROOM_TYPES) + 3) + "|")
    for name, run in runs.items():
        for inp, r in run["results"].items():
            rec = " | ".join("-" if v is None else f"{v:.2f}" for v in (r["recall"][t] for t in ROOM_TYPES))
            print(f"| {name} | {inp} | {r['top1']:.3f} | {rec} |")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        order = ("majority", "colour", "objects")
        inputs = sorted({k for run in runs.values() for k in run["results"]},
                        key=lambda k: (order.index(k) if k in order else 3, k))
        fig, ax = plt.subplots(figsize=(7, 3.6))
        width = 0.8 / len(runs)
        for i, (name, run) in enumerate(runs.items()):
            vals = [run["results"].get(k, {}).get("top1", np.nan) for k in inputs]
            ax.bar(np.arange(len(inputs)) + i * width, vals, width, label=name)
        ax.axhline(1 / len(ROOM_TYPES), color="grey", ls=":", lw=1, label="chance (1/8)")
        ax.axhline(0.75, color="k", ls="--", lw=1, label="goal at 64 px")
        ax.set_xticks(np.arange(len(inputs)) + 0.4 - width / 2, inputs)
        ax.set_ylabel("E_test top-1")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=130)


if __name__ == "__main__":
    main()
