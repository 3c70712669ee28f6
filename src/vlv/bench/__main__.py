"""`python -m vlv.bench {sim,data,labels,learn,nav,rl,all} [args...]`: run one benchmark (or all in turn)."""

from __future__ import annotations

import importlib
import sys

BENCHES = ("sim", "data", "labels", "learn", "nav", "rl")


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return
    name, rest = argv[0], argv[1:]
    names = BENCHES if name == "all" else (name,)
    for n in names:
        if n not in BENCHES:
            raise SystemExit(f"unknown benchmark {n!r}; choose one of {BENCHES} or 'all'")
        importlib.import_module(f"vlv.bench.{n}").main(rest)


if __name__ == "__main__":
    main()
