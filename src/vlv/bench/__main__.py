"""`python -m vlv.bench {sim,data,labels,learn,nav,rl,rooms,all} [--quick] [args...]`: run one (or all).

`all` runs every speed benchmark in turn at its default sizes (`make bench`); it takes no other arguments,
since each benchmark has its own. `--quick` runs a benchmark (or all of them) at its smallest sizes
(`QUICK`), a check that it runs whose figures mean little; arguments after it override those sizes.
`rooms` (how well a view's room type can be recognised) is a measurement of the world rather than of
speed, about an hour at its defaults, so `all` leaves it out. Each benchmark prints figures and, as its
last line, one JSON object.
"""

from __future__ import annotations

import importlib
import sys

BENCHES = ("sim", "data", "labels", "learn", "nav", "rl")   # what `all` runs
MEASURES = ("rooms",)                                       # run one at a time

# The smallest run of each benchmark: what `--quick` (and the entry-point tests) run.
QUICK: dict[str, list[str]] = {
    "sim": ["--frames", "0.04", "--gen-houses", "1", "--sizes", "64"],
    "data": ["--quick"],
    "labels": ["--scale", "tiny", "--seconds", "0.05", "--threads", "1"],
    "learn": ["--steps", "2", "--warmup", "1", "--rounds", "1", "--archs", "small", "--settings", "eager",
              "--image-size", "32", "--batch", "4", "--workers", "1"],
    "nav": ["--episodes", "1", "--max-steps", "20", "--workers", "1"],
    "rl": ["--size", "32", "--frames", "8", "--env-steps", "4", "--houses", "1", "--procs", "1"],
    "rooms": ["--train-views", "120", "--test-views", "40", "--sizes", "16", "--epochs", "1",
              "--feature-epochs", "1", "--threads", "1"],
}


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: {__doc__.split('`')[1]}\n\n{__doc__.split(': run one (or all).', 1)[1].strip()}")
        return
    name, rest = argv[0], argv[1:]
    quick = "--quick" in rest[:1]
    if quick:
        rest = rest[1:]
    names = BENCHES if name == "all" else (name,)
    if name == "all" and rest:
        raise SystemExit(f"`all` takes no benchmark arguments (each benchmark has its own), got {rest}")
    for n in names:
        if n not in BENCHES + MEASURES:
            raise SystemExit(f"unknown benchmark {n!r}; choose one of {BENCHES + MEASURES} or 'all'")
        importlib.import_module(f"vlv.bench.{n}").main([*(QUICK[n] if quick else []), *rest])


if __name__ == "__main__":
    main()
