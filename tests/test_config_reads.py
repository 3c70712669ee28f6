"""Every value lives in conf/: no stage reads a config key with a literal fallback.

A `cfg.get("steps", 100)` in stage code is a second place for a value (and it can disagree with the YAML:
100 steps where `scale/small` says 800). Config keys are read as `cfg["steps"]` (a KeyError names a
missing key) or with `vlv.schema.plain`; a key the YAML may leave out takes its default from a named
constant beside its reader (e.g. `vlv.data.build.OPTIONAL`), not from a literal at the call.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "vlv"

# names the code gives to configs (a whole config or one of its groups)
CONFIG_NAMES = {"cfg", "config", "model", "model_cfg", "sim", "ds", "wt", "dataset", "reward", "rcfg",
                "scale", "nav", "eval", "icfg", "acfg", "pcfg", "dcfg", "wcfg", "stop_cfg", "trainer_cfg",
                "latent", "inverse", "pretrain", "detector", "logger", "ablation"}
LITERALS = (ast.Constant, ast.List, ast.Tuple, ast.Dict, ast.Set)


def literal_fallbacks(source: str) -> list[tuple[int, str]]:
    """(line, call) of every `<config>.get("key", <literal>)` in `source`."""
    hits = []
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "get"):
            continue
        if (len(node.args) != 2 or not isinstance(node.args[0], ast.Constant)
                or not isinstance(node.args[1], LITERALS)):
            continue
        if isinstance(node.args[1], ast.Constant) and node.args[1].value is None:
            continue  # .get(key, None) is .get(key): "absent" is a value the caller checks
        owner = ast.unparse(node.func.value).split(".")[-1]
        if owner in CONFIG_NAMES:
            hits.append((node.lineno, ast.unparse(node)))
    return hits


def test_the_check_finds_a_literal_fallback_and_passes_a_required_read():
    bad = ('def f(cfg, sim):\n    a = cfg.get("steps", 100)\n    b = cfg.model.get("gamma", 0.99)\n'
           '    return sim["seed"]\n')
    assert [line for line, _ in literal_fallbacks(bad)] == [2, 3]
    ok = ('def f(cfg, metrics):\n    x = cfg["steps"]\n    y = cfg.get("store_dir")\n'
          '    return metrics.get("n", 0)\n')
    assert literal_fallbacks(ok) == []


def test_no_config_is_read_with_a_literal_fallback_in_the_package():
    found = [f"{p.relative_to(SRC.parent)}:{line}: {call}"
             for p in sorted(SRC.rglob("*.py")) for line, call in literal_fallbacks(p.read_text())]
    assert not found, ("config keys read with a literal fallback (the value belongs in conf/):\n"
                       + "\n".join(found))
