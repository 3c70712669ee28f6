"""`python -m vlv.compare DIR... [--out DIR]`: Table 1, S2-S6 and the branching result from sweep folders.

Reads only each run's metrics.json and .hydra/ files. Rows missing from the sweeps are shown as missing. A
run that cannot be read is skipped, and of two runs of one row and seed the newest metrics.json is kept:
each such file is named, with the reason, on stderr and at the top of report.md. Exits non-zero when no
run can be compared.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vlv.compare.collect import collect
from vlv.compare.report import markdown, write_report
from vlv.compare.tables import ablation_table, aggregate, branching_table, breakdown_table, table1


class NothingToCompare(ValueError):
    """Metrics files were found under the folders, and none of them could be compared."""


def compare(dirs: list[Path], out: Path) -> dict[str, Path]:
    """Write the report of the runs under `dirs` into `out` and return its paths. Skipped and duplicate
    runs are printed on stderr and listed in the report; `FileNotFoundError` when there is no metrics.json,
    `NothingToCompare` (naming each file and why) when none can be read."""
    found = collect(dirs)
    where = ", ".join(map(str, dirs))
    if not found.found:
        raise FileNotFoundError(f"no metrics.json under {where}")
    notes = found.notes()
    if not found.runs:
        raise NothingToCompare(f"no run under {where} can be compared:\n" + "\n".join(notes[1:]))
    print("\n".join(f"vlv.compare: {n}" for n in notes), file=sys.stderr)
    runs = found.runs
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
    paths = write_report(out, tables, aggs, notes)
    print(markdown("Table 1: ObjectGoal in E_test", tables["Table 1: ObjectGoal in E_test"]))
    print(f"wrote {paths['markdown']}, {paths['html']} and {len(paths) - 2} CSV files")
    return paths


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.compare", description=__doc__)
    ap.add_argument("dirs", nargs="+", type=Path, help="sweep folders (e.g. multirun/2026-12-12/10-00-00)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: <first dir>/compare)")
    args = ap.parse_args(argv)
    try:
        compare(args.dirs, args.out or args.dirs[0] / "compare")
    except (FileNotFoundError, NothingToCompare) as e:
        raise SystemExit(f"python -m vlv.compare: {e}") from e


if __name__ == "__main__":
    main()
