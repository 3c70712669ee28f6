"""Which rows each table has, read from the config files that own them.

An experiment file (`conf/experiment/<name>.yaml`) owns its row: `table.row` (the label), `table.name`
(the table it belongs to: `table1`, `s6`, `branching`) and `table.order` (its place). An ablation file
(`conf/ablation/<name>.yaml`) owns its Table S6 row the same way: `ablation.label` and `ablation.order`.
Adding a row is adding one file. The sweeps ask for the rows of a table through the resolvers below
(`+experiment: ${vlv_table:table1}`, `ablation: ${vlv_ablations:}`), and `vlv.compare` lists a table's
rows in this order, marking the ones without runs as missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf

from vlv.paths import CONF_DIR

DEFAULT_TABLE = "table1"  # conf/train.yaml: a row that names no table is a Table 1 row
LAST = 1000.0  # conf/train.yaml: where a row that gives no order goes


@dataclass(frozen=True)
class RowSpec:
    """One row as its config file declares it: the experiment (or ablation) name, label and place."""

    key: str
    label: str
    order: float


def _node(path: Path, key: str) -> dict[str, Any]:
    """The `key` block of a config file as written (interpolations kept as text)."""
    node = cast(DictConfig, OmegaConf.load(path)).get(key)  # a config file is a mapping
    if not OmegaConf.is_config(node):
        return {}
    return cast(dict[str, Any], OmegaConf.to_container(node, resolve=False))


def experiment_table(name: str, conf_dir: Path = CONF_DIR) -> dict[str, Any]:
    """The `table` block of `conf/experiment/<name>.yaml` ({} when there is no such file)."""
    path = Path(conf_dir) / "experiment" / f"{name}.yaml"
    return _node(path, "table") if path.is_file() else {}


def experiment_rows(table: str, conf_dir: Path = CONF_DIR) -> list[RowSpec]:
    """The experiments whose file puts them in `table`, in their `table.order`."""
    rows = []
    for path in sorted((Path(conf_dir) / "experiment").glob("*.yaml")):
        t = _node(path, "table")
        if str(t.get("name", DEFAULT_TABLE)) == table:
            rows.append(RowSpec(path.stem, str(t.get("row", path.stem)), float(t.get("order", LAST))))
    return sorted(rows, key=lambda r: (r.order, r.key))


def ablation_rows(conf_dir: Path = CONF_DIR) -> list[RowSpec]:
    """The Table S6 rows: every ablation file that gives `ablation.order`, in that order."""
    rows = []
    for path in sorted((Path(conf_dir) / "ablation").glob("*.yaml")):
        a = _node(path, "ablation")
        if "order" in a:
            rows.append(RowSpec(str(a.get("name", path.stem)), str(a.get("label", path.stem)),
                                float(a["order"])))
    return sorted(rows, key=lambda r: (r.order, r.key))


def register_resolvers() -> None:
    """`${vlv_table:NAME}` (the experiments of a table) and `${vlv_ablations:}` (the Table S6 ablations),
    each as a comma list a Hydra sweep reads as its values."""
    if not OmegaConf.has_resolver("vlv_table"):
        OmegaConf.register_new_resolver("vlv_table", lambda t: ",".join(r.key for r in experiment_rows(t)))
    if not OmegaConf.has_resolver("vlv_ablations"):
        OmegaConf.register_new_resolver("vlv_ablations", lambda: ",".join(r.key for r in ablation_rows()))
