"""Every value lives in conf/: no stage reads a config key with a literal fallback, and every key of a
composed experiment is read by something.

A `cfg.get("steps", 100)` in stage code is a second place for a value (and it can disagree with the YAML:
100 steps where `scale/small` says 800). Config keys are read as `cfg["steps"]` (a KeyError names a
missing key) or with `vlv.schema.plain`; a key the YAML may leave out takes its default from a named
constant beside its reader (e.g. `vlv.data.build.OPTIONAL`), not from a literal at the call.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.paths import CONF_DIR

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


# Hydra's own keys, read by `hydra.utils.instantiate`
HYDRA_KEYS = {"_target_", "_partial_", "_recursive_", "_convert_"}
# Keys known to be read by nothing (none now; a key listed here must say why it stays)
KNOWN_UNREAD: set[str] = set()


def code_names(src: Path = SRC) -> set[str]:
    """Every name the package could read a config key by: identifiers inside string constants
    (`cfg["steps"]`, `plain(cfg, "scale.houses.test")`), attribute names (`cfg.sim.style`), argument and
    keyword names (a key `instantiate` passes to a constructor)."""
    names: set[str] = set()
    for p in src.rglob("*.py"):
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.Constant) and isinstance(n.value, str):
                names.update(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", n.value))
            elif isinstance(n, ast.Attribute):
                names.add(n.attr)
            elif isinstance(n, (ast.arg, ast.keyword)) and n.arg:
                names.add(n.arg)
    return names


def conf_interpolations(conf: Path = CONF_DIR) -> set[str]:
    """The dotted keys conf/ reads itself through `${...}` (e.g. `${scale.learner.steps}`)."""
    found: set[str] = set()
    for p in conf.rglob("*.yaml"):
        found.update(re.findall(r"\$\{(?:oc\.select:)?([A-Za-z0-9_.]+)", p.read_text()))
    return found


def unread_keys(cfg: dict[str, Any], names: set[str], interpolated: set[str], prefix: str = "") -> list[str]:
    """Leaf keys of a composed config whose name no code holds and no interpolation reads."""
    out = []
    for k, v in cfg.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out += unread_keys(v, names, interpolated, path + ".")
        elif k not in names and k not in HYDRA_KEYS and path not in interpolated:
            out.append(path)
    return out


def test_the_unread_check_finds_a_key_nothing_reads():
    names = code_names()
    cfg = {"model": {"gamma": 0.99, "gammma_typo_nobody_reads": 1}, "scale": {"learner": {"steps": 4}}}
    assert unread_keys(cfg, names, {"scale.learner.steps"}) == ["model.gammma_typo_nobody_reads"]


def test_every_key_of_every_experiment_is_read_by_something():
    names, interpolated = code_names(), conf_interpolations()
    unread: dict[str, list[str]] = {}
    for path in sorted((CONF_DIR / "experiment").glob("*.yaml")):
        cfg = OmegaConf.to_container(compose_cfg([f"+experiment={path.stem}"]), resolve=False)
        assert isinstance(cfg, dict)
        for key in unread_keys(cfg, names, interpolated):
            unread.setdefault(key, []).append(path.stem)
    assert set(unread) == KNOWN_UNREAD, (
        "config keys nothing in src/vlv or conf/ reads (remove them, or read them):\n"
        + "\n".join(f"{k} ({', '.join(v)})" for k, v in sorted(unread.items()) if k not in KNOWN_UNREAD)
        + f"\nand no longer unread (drop from KNOWN_UNREAD): {sorted(KNOWN_UNREAD - set(unread))}")
