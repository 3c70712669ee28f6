"""`python -m vlv.pipeline.plan +experiment=NAME [overrides]`: what a run would find in the cache and what it
would build, stage by stage, upstream first; nothing is built. Overrides are `vlv.train`'s.

    python -m vlv.pipeline.plan +experiment=vlv_yt scale=medium
    stage        built  artifact
    walkthrough  no     <VLV_ROOT>/.cache/vlv/walkthrough/1f0c...
    ...
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from vlv.config import compose_default, validate
from vlv.pipeline.stages import Pipeline


def plan_lines(overrides: Sequence[str]) -> list[str]:
    cfg = compose_default(overrides)
    validate(cfg)
    rows = Pipeline(cfg, "<run folder>").plan([str(s) for s in cfg.stages])
    out = [f"{'stage':<12} {'built':<6} artifact"]
    for r in rows:
        built = {None: "-", True: "yes", False: "no", "partial": "part"}[r["built"]]
        out.append(f"{r['stage']:<12} {built:<6} {r['path']}")
    return out


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m vlv.pipeline.plan", description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("overrides", nargs="*", metavar="key=value", help="vlv.train's overrides")
    args = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    print("\n".join(plan_lines(args.overrides)))


if __name__ == "__main__":
    main()
