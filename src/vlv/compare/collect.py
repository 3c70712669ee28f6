"""Find evaluated runs under sweep folders and read what vlv.compare needs: `metrics.json` and the
run's `.hydra/config.yaml` / `.hydra/overrides.yaml` (nothing else).

No run is left out in silence: a run that cannot be read (`UnreadableRun`: invalid JSON, an unreadable
file, a metrics.json not of vlv's schema, Hydra files that cannot be parsed or resolved) is `Skipped` with
its path and reason, and of two runs of one row at one seed only the newest is kept and the other is a
`Duplicate` naming both folders (`collect`). The caller prints and reports both lists (`Collection.notes`).
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError, MissingMandatoryValue

from vlv.evaluate.results import MODES
from vlv.labels.pretrain import takes_trunk


class UnreadableRun(ValueError):
    """A run vlv.compare cannot read; the message names the file and says why."""


def metrics_problem(metrics: Any) -> str | None:
    """Why a parsed metrics.json is not one of vlv's two schemas (`vlv.evaluate.results`: `summary` and a
    non-empty `per_episode` whose episodes have an `episode` and both stop modes, one SPL at least; or a
    branching run's numeric `reach_near` and `reach_far`), or None when it is one."""
    if not isinstance(metrics, dict):
        return f"not vlv's metrics.json schema: a JSON {type(metrics).__name__}, not an object"
    if "reach_near" in metrics or "reach_far" in metrics:  # the branching experiment
        bad = [k for k in ("reach_near", "reach_far") if isinstance(metrics.get(k), bool)
               or not isinstance(metrics.get(k), int | float)]
        return f"not vlv's branching schema: {' and '.join(bad)} not a number" if bad else None
    missing = [k for k in ("summary", "per_episode") if k not in metrics]
    if missing:
        keys = ", ".join(sorted(map(str, metrics))[:6]) or "none"
        return f"not vlv's metrics.json schema: no {' and no '.join(missing)} (its keys: {keys})"
    if not isinstance(metrics["summary"], dict):
        return "not vlv's metrics.json schema: summary is not an object"
    eps = metrics["per_episode"]
    if not isinstance(eps, list) or not eps:
        return "not vlv's metrics.json schema: per_episode is " + ("empty" if eps == [] else "not a list")
    for i, e in enumerate(eps):
        if not isinstance(e, dict) or "episode" not in e or any(m not in e for m in MODES):
            return (f"not vlv's metrics.json schema: per_episode[{i}] lacks episode, "
                    f"{' or '.join(MODES)}")
    if not any(isinstance(e[m], dict) and e[m].get("spl") is not None for e in eps for m in MODES):
        return "no episode has an SPL under either stop mode"
    return None


def read_metrics(path: Path) -> dict[str, Any]:
    """A metrics.json of vlv's schema (`metrics_problem`), or `UnreadableRun` naming `path` and the reason:
    a file that cannot be read, is not UTF-8 JSON, or is of another schema."""
    try:
        metrics = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise UnreadableRun(f"{path}: cannot be read ({type(e).__name__}: {e})") from e
    except json.JSONDecodeError as e:
        raise UnreadableRun(f"{path}: invalid JSON ({e})") from e
    problem = metrics_problem(metrics)
    if problem:
        raise UnreadableRun(f"{path}: {problem}")
    return cast(dict[str, Any], metrics)


# What reading a value of a saved config can expectedly raise: an interpolation into something the saved
# config lacks, or a value left `???`. Anything else is a bug and propagates.
_UNREADABLE = (InterpolationResolutionError, MissingMandatoryValue)


@dataclass
class Run:
    """One evaluated run: where it is, what it was, and its metrics."""

    path: Path
    experiment: str
    ablation: str
    seed: int
    learner: str | None
    metrics: dict[str, Any]
    overrides: list[str] = field(default_factory=list)
    table: dict[str, Any] = field(default_factory=dict)
    active_frames: int = 0
    pretrain: str = "seg"  # the trunk's start: seg (the default), none (random), file (a weights file)
    options: str = ""  # the run's result-changing overrides (`_set_options`), e.g. "model.tau=0.01"
    config: Any = None  # the saved config (OmegaConf, unresolved), to read option values from

    @property
    def variant(self) -> str:
        """What sets this run apart from its experiment and ablation as written: a trunk start other than
        the default pretrained one, and the options; "" for a plain run. Runs pool only with runs of the
        same variant."""
        parts = ([f"pretrain={self.pretrain}"] if self.pretrain != DEFAULT_TRUNK else []) + (
            [self.options] if self.options else [])
        return ", ".join(parts)

    @property
    def kind(self) -> str:
        """'branching' runs report reach fractions; every other run reports navigation metrics."""
        return "branching" if "reach_near" in self.metrics else "nav"

    @property
    def row(self) -> str:
        """The row this run is a seed of, in words: "vlv_yt", "vlv_syn_ablation (pano360) [pretrain=none]",
        "branching (dqn, true actions)"."""
        text = self.experiment + (f" ({self.ablation})" if self.ablation != "none" else "")
        if self.kind == "branching":
            text += f" ({self.learner}, {self.metrics.get('actions', 'true')} actions)"
        return text + (f" [{self.variant}]" if self.variant else "")

    @property
    def draw(self) -> tuple[str, int]:
        """The row and seed, what makes two runs one training draw: a table row holds each seed once."""
        return self.row, self.seed


# conf/train.yaml: learners start from the pretrained trunk, as the paper's from ImageNet
DEFAULT_TRUNK = "seg"


def _has_trunk(model: dict[str, Any]) -> bool:
    """Whether the trunk's start can change a run's result: a learner with a ResNet trunk, or BC + RL,
    which starts from a BC policy with one."""
    return takes_trunk(model) or (model.get("name") == "ppo" and model.get("init") == "bc")


def _read_yaml(path: Path) -> Any:
    """The parsed YAML file, None when absent; `UnreadableRun` when it cannot be read or parsed."""
    if not path.is_file():
        return None
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise UnreadableRun(f"{path}: cannot be read as YAML ({type(e).__name__}: {e})") from e


def _override_value(overrides: list[str], key: str) -> str | None:
    for o in overrides:
        k, _, v = o.lstrip("+~").partition("=")
        if k == key:
            return v
    return None


# Overrides that say which row and seed a run is, or where and how it ran, rather than what it computed.
_NOT_OPTIONS = ("experiment", "ablation", "seed", "sweep", "pretrain", "model.pretrained_path", "prefetch",
                "rebuild", "eval.pictures")
_NOT_OPTION_PREFIXES = ("hydra", "paths", "logger", "trainer")


def _option_overrides(overrides: list[str]) -> dict[str, str]:
    """{key: override} of the overrides that can change a run's result. Left out: the row and seed keys,
    the trunk's start (its own tag), and where and how a run ran (`hydra.*`, `paths.*`, `logger`,
    `trainer.*`, worker counts, `prefetch`, how many episodes get pictures)."""
    keep = {}
    for o in overrides:
        key = o.lstrip("+~").partition("=")[0]
        if key in _NOT_OPTIONS or key.split(".")[0] in _NOT_OPTION_PREFIXES:
            continue
        if key.rsplit(".", 1)[-1] in ("workers", "num_workers", "progress"):
            continue
        keep[key] = o.lstrip("+")
    return keep


class _Unreadable:
    """A value that could not be read. Equal only to itself, so a run whose option cannot be read is
    never taken to repeat another run's value (which would pool two rows that may differ)."""

    def __init__(self, key: str, error: Exception) -> None:
        self.key, self.error = key, error

    def __repr__(self) -> str:
        return f"<{self.key}: {type(self.error).__name__}>"


def _value(run: Run, key: str) -> Any:
    try:
        return cast(dict[str, Any], OmegaConf.to_container(OmegaConf.create({"v": OmegaConf.select(
            run.config, key, default=None, throw_on_resolution_failure=True)}), resolve=True))["v"]
    except _UNREADABLE as e:
        return _Unreadable(key, e)


def _set_options(runs: list[Run]) -> None:
    """Fill in each run's `options`: its option overrides, sorted and comma-joined, less those that leave
    the value where a run of the same experiment and ablation without that override has it (a
    `scale.walkthrough.seconds=180` that repeats the default does not split a row). So a sweep over
    `model.return_bound=true,false` gives two rows, never one pooled row."""
    by_row: dict[tuple[str, str], list[Run]] = defaultdict(list)
    for r in runs:
        by_row[(r.experiment, r.ablation)].append(r)
    for group in by_row.values():
        options = [_option_overrides(r.overrides) for r in group]          # parsed once per run
        for r, own in zip(group, options, strict=True):
            keep = []
            for key, override in own.items():
                plain = [_value(o, key) for o, theirs in zip(group, options, strict=True)
                         if key not in theirs]
                if not plain or _value(r, key) not in plain:
                    keep.append(override)
            r.options = ", ".join(sorted(keep))


def _table(config: dict[str, Any], cfg: DictConfig) -> dict[str, Any]:
    """The run's `table` block with interpolations such as `${ablation.name}` resolved against its config
    (`cfg`, the saved config as OmegaConf: Hydra saves it unresolved); a value that cannot be resolved is
    kept as written."""
    table = config.get("table") or {}
    if not isinstance(table, dict):
        return {}
    out = {}
    for key, value in table.items():
        try:
            out[key] = OmegaConf.select(cfg, f"table.{key}", throw_on_resolution_failure=True)
        except _UNREADABLE:  # kept as written: a label, not a value rows are told apart by
            out[key] = value
    return out


def _resolved(cfg: DictConfig, key: str, default: Any = None) -> Any:
    """`key` of the saved (unresolved) config with its interpolations resolved, such as an RL row's
    `model.frames: ${vlv_rl_frames:...}` (older runs: `${model.budget.${scale.name}}`); `default` when
    absent. An interpolation that cannot be resolved is `UnreadableRun` naming the key, never a silent 0."""
    try:
        return OmegaConf.select(cfg, key, default=default, throw_on_resolution_failure=True)
    except _UNREADABLE as e:
        raise UnreadableRun(f"cannot resolve {key} in the saved config (.hydra/config.yaml): {e}") from e


def load_run(metrics_path: Path) -> Run:
    """Read one run from its metrics.json and the Hydra files beside it; `UnreadableRun` (naming the file
    and the reason) when any of them cannot be read or is not what vlv writes."""
    run_dir = metrics_path.parent
    metrics = read_metrics(metrics_path)
    overrides = _read_yaml(run_dir / ".hydra" / "overrides.yaml") or []
    config = _read_yaml(run_dir / ".hydra" / "config.yaml") or {}
    if not isinstance(overrides, list) or not isinstance(config, dict):
        raise UnreadableRun(f"{run_dir / '.hydra'}: overrides.yaml is not a list or config.yaml is not "
                            "a mapping")
    experiment = config.get("experiment_name") or _override_value(overrides, "experiment") or run_dir.name
    pretrain = (config.get("pretrain") or {}).get("name") or "none"  # runs older than the option: random
    if pretrain == "none" and (config.get("model") or {}).get("pretrained_path"):
        pretrain = "file"  # a trunk from a weights file (model.pretrained_path)
    if not _has_trunk(config.get("model") or {}):
        pretrain = DEFAULT_TRUNK  # no trunk to start: the option changes nothing, so it splits no row
    ablation = (config.get("ablation") or {}).get("name") or _override_value(overrides, "ablation") or "none"
    seed = int(config.get("seed", _override_value(overrides, "seed") or 0))
    model = config.get("model") or {}
    stages = config.get("stages") or []
    uses_interaction = "inverse" in stages and not (config.get("ablation") or {}).get("true_actions", False)
    cfg = OmegaConf.create(config)  # once per run, for every interpolation read below
    active = int(_resolved(cfg, "scale.interaction_frames", 0)) if uses_interaction else 0
    if model.get("name") == "ppo":  # RL: every environment frame is active interaction
        active += int(_resolved(cfg, "model.frames", 0))
    return Run(
        path=run_dir,
        experiment=str(experiment),
        ablation=str(ablation),
        seed=seed,
        learner=metrics.get("learner") or model.get("name"),
        metrics=metrics,
        overrides=list(overrides),
        table=_table(config, cfg),
        active_frames=active,
        pretrain=str(pretrain),
        config=cfg,
    )


@dataclass(frozen=True)
class Skipped:
    """A metrics.json that was found and not compared, and why."""

    path: Path
    reason: str


@dataclass(frozen=True)
class Duplicate:
    """A run left out because another run of the same row and seed (`Run.draw`) was kept."""

    row: str
    seed: int
    kept: Path
    dropped: Path
    why: str  # how the rule chose: "newer metrics.json", or the tie-break on equal times


@dataclass
class Collection:
    """What `collect` found: the runs to compare, and every metrics.json it did not use."""

    runs: list[Run]
    skipped: list[Skipped] = field(default_factory=list)
    duplicates: list[Duplicate] = field(default_factory=list)

    @property
    def found(self) -> int:
        """How many metrics.json files were found."""
        return len(self.runs) + len(self.skipped) + len(self.duplicates)

    def notes(self) -> list[str]:
        """One line for the count, then one per skipped file (path: reason) and per duplicate (both folders
        and which was kept), as printed on stderr and written into report.md."""
        lines = [f"{self.found} metrics.json found: {len(self.runs)} compared, {len(self.skipped)} skipped "
                 f"(unreadable or not vlv's schema), {len(self.duplicates)} left out as a second run of "
                 f"the same row and seed (of such runs the newest metrics.json, by the time it records or "
                 f"else its modification time, is kept: a seed counts once in a row)."]
        lines += [f"skipped {s.path}: {s.reason}" for s in self.skipped]
        lines += [f"duplicate: {d.row}, seed {d.seed}, has runs in {d.kept} and {d.dropped}; kept {d.kept} "
                  f"({d.why}), left out {d.dropped}" for d in self.duplicates]
        return lines


def finished_at(run: Run, metrics_path: Path) -> float:
    """When a run's metrics.json was written: the `provenance.finished_unix` it records, else (files
    written before that was recorded) the file's modification time."""
    t = (run.metrics.get("provenance") or {}).get("finished_unix")
    return float(t) if isinstance(t, int | float) else metrics_path.stat().st_mtime


def _newest(group: list[tuple[float, Run]]) -> tuple[Run, list[Duplicate]]:
    """The run with the newest metrics.json (`finished_at`; on equal times the last path in sorted order)
    and a Duplicate for each other run of the group."""
    mtime, kept = max(group, key=lambda t: (t[0], str(t[1].path)))
    dups = [Duplicate(kept.row, kept.seed, kept.path, r.path,
                      "newer metrics.json" if mtime > t else "metrics.json as new; the later path")
            for t, r in sorted(group, key=lambda t: str(t[1].path)) if r is not kept]
    return kept, dups


def collect(dirs: list[Path]) -> Collection:
    """Every run with a metrics.json under the given folders, in path order, less two kinds of file that
    are listed instead: those that cannot be read (`Skipped`, with the reason), and second runs of the same
    row and seed (`Run.draw`: a rerun, or a single run beside the same seed in a sweep), of which the
    newest metrics.json (`finished_at`) is kept (`Duplicate`, naming both folders), so that no seed
    counts twice in a row's interval. A file reached twice through overlapping folders is read once."""
    found: dict[Path, Path] = {}
    for d in dirs:
        d = Path(d)
        if not d.exists():
            raise FileNotFoundError(f"no such sweep folder: {d}")
        for p in sorted(d.rglob("metrics.json")):
            found.setdefault(Path(os.path.realpath(p)), p)
    read: list[tuple[float, Run]] = []
    skipped = []
    for p in found.values():
        try:
            run = load_run(p)
            read.append((finished_at(run, p), run))
        except UnreadableRun as e:
            skipped.append(Skipped(p, str(e).removeprefix(f"{p}: ")))
    _set_options([r for _, r in read])
    by_draw: dict[tuple[str, int], list[tuple[float, Run]]] = defaultdict(list)
    for t, run in read:
        by_draw[run.draw].append((t, run))
    runs, duplicates = [], []
    for group in by_draw.values():
        kept, dups = _newest(group)
        runs.append(kept)
        duplicates += dups
    return Collection(sorted(runs, key=lambda r: str(r.path)), skipped,
                      sorted(duplicates, key=lambda d: (d.row, d.seed, str(d.dropped))))
