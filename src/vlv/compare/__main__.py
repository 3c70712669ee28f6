"""`python -m vlv.compare DIR... [--out DIR]`: Table 1, S2-S6 and the branching result from sweep folders.

Reads only each run's metrics.json and .hydra/ files. Rows missing from the sweeps are shown as missing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vlv.compare.collect import collect
from vlv.compare.report import markdown, write_report
from vlv.compare.tables import ablation_table, aggregate, branching_table, breakdown_table, table1


def compare(dirs: list[Path], out: Path) -> dict[str, Path]:
    runs = collect(dirs)
    if not runs:
        raise FileNotFoundError(f"no metrics.json under {', '.join(map(str, dirs))}")
    aggs = aggregate(runs)
    tables = {
        "Table 1: ObjectGoal in E_test": table1(aggs),
        "Table S2: oracle stop by difficulty": breakdown_table(aggs, "difficulty", "oracle_stop"),
        "Table S3: policy stop by difficulty": breakdown_table(aggs, "difficulty", "policy_stop"),
        "Table S4: oracle stop by class": breakdown_table(aggs, "class", "oracle_stop"),
        "Table S5: policy stop by class": breakdown_table(aggs, "class", "policy_stop"),
        "Table S6: ablations (E_train, oracle stop)": ablation_table(aggs),
        "Branching environment": branching_table(runs),
    }
    paths = write_report(out, tables, aggs)
    print(markdown("Table 1: ObjectGoal in E_test", tables["Table 1: ObjectGoal in E_test"]))
    print(f"wrote {paths['markdown']}, {paths['html']} and {len(paths) - 2} CSV files")
    return paths


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.compare", description=__doc__)
    ap.add_argument("dirs", nargs="+", type=Path, help="sweep folders (e.g. multirun/2026-12-12/10-00-00)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: <first dir>/compare)")
    args = ap.parse_args(argv)
    compare(args.dirs, args.out or args.dirs[0] / "compare")


if __name__ == "__main__":
    main()
