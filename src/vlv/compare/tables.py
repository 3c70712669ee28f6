"""Aggregate runs (seeds pooled) into the paper's tables: Table 1, S2-S5 breakdowns, S6, branching."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vlv.compare.collect import Run
from vlv.compare.rows import DEFAULT_TABLE, LAST, ablation_rows, experiment_rows, experiment_table
from vlv.evaluate.bootstrap import two_level_ci, two_level_paired_change_ci

MODES = ("oracle_stop", "policy_stop")
METRICS = ("spl", "success")
DIFFICULTIES = ("easy", "medium", "hard")


class Seeds(str):
    """A "Seeds" cell: how many and which, "3 (0,1,2)"; `ids` keeps the seeds, so that a CSV writes them
    as two columns, `n_seeds` and `seeds` (`vlv.compare.report.write_csv`)."""

    ids: tuple[int, ...]

    def __new__(cls, seeds: list[int] | tuple[int, ...]) -> Seeds:
        ids = tuple(sorted(seeds))
        cell = super().__new__(cls, f"{len(ids)} ({','.join(map(str, ids))})")
        cell.ids = ids
        return cell


def episode_value(ep: dict[str, Any], mode: str, metric: str) -> float | None:
    """One episode's value of a metric under a stop mode (nested `ep[mode][metric]`), or None."""
    v = ep.get(mode, {})
    if isinstance(v, dict) and metric in v and v[metric] is not None:
        return float(v[metric])
    return None


@dataclass
class Cell:
    """A mean over every (seed, episode) value with its two-level 90% bootstrap interval (training seeds
    and episodes resampled), and how many seeds and distinct episodes it rests on."""

    mean: float | None = None
    ci90: tuple[float, float] | None = None
    seeds: int = 0
    episodes: int = 0

    def fmt(self) -> str:
        if self.mean is None:
            return "-"
        if self.ci90 is None:
            return f"{self.mean:.3f}"
        return f"{self.mean:.3f} [{self.ci90[0]:.3f}, {self.ci90[1]:.3f}]"


@dataclass
class Agg:
    """Pooled results of every seed of one (experiment, ablation, variant: trunk start and options)."""

    experiment: str
    ablation: str
    label: str
    variant: str = ""
    seeds: list[int] = field(default_factory=list)
    active_frames: int = 0
    table: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, dict[str, Cell]] = field(default_factory=dict)
    by_difficulty: dict[str, dict[str, dict[str, Cell]]] = field(default_factory=dict)
    by_class: dict[str, dict[str, dict[str, Cell]]] = field(default_factory=dict)
    # oracle-stop SPL by seed, then by episode (`episode_key`), so an ablation pairs with its base
    seed_os_spl: dict[int, dict[tuple, float]] = field(default_factory=dict)

    @property
    def episodes(self) -> int:
        """Distinct episodes (over all seeds) the row rests on."""
        return len({k for v in self.seed_os_spl.values() for k in v})


def episode_key(ep: dict[str, Any]) -> tuple:
    """What makes two runs' episodes the same episode: its index, house and target class."""
    return (ep.get("episode"), ep.get("house"), str(ep.get("class")))


EpisodesBySeed = dict[int, list[dict[str, Any]]]


def _cells(by_seed: EpisodesBySeed) -> dict[str, dict[str, Cell]]:
    """Each mode's and metric's Cell from the per-episode records of each seed."""
    out: dict[str, dict[str, Cell]] = {}
    for mode in MODES:
        out[mode] = {}
        for metric in METRICS:
            values = {s: {episode_key(e): v for e in eps if (v := episode_value(e, mode, metric)) is not None}
                      for s, eps in by_seed.items()}
            values = {s: v for s, v in values.items() if v}
            if not values:
                out[mode][metric] = Cell()
                continue
            mean, lo, hi = two_level_ci(values)
            n_eps = len({k for v in values.values() for k in v})
            out[mode][metric] = Cell(mean, (lo, hi), len(values), n_eps)
    return out


def _only(by_seed: EpisodesBySeed, key: str, value: str) -> EpisodesBySeed:
    return {s: [e for e in eps if str(e.get(key)) == value] for s, eps in by_seed.items()}


def aggregate(runs: list[Run]) -> list[Agg]:
    """Pool the per-episode results of all seeds of each (experiment, ablation, variant): a run whose trunk
    was pretrained or that set other options (`Run.variant`) is a row of its own, labelled
    `[pretrain=seg]`, `[model.return_bound=true]` and so on, never pooled with the plain one. Two runs of
    one row at the same seed (another learner) would be one training draw twice, and are refused."""
    groups: dict[tuple[str, str, str], list[Run]] = defaultdict(list)
    for r in runs:
        if r.kind == "nav":
            groups[(r.experiment, r.ablation, r.variant)].append(r)
    aggs = []
    for (exp, abl, var), rs in sorted(groups.items()):
        by_seed: EpisodesBySeed = {}
        for r in rs:
            if r.seed in by_seed:
                raise ValueError(f"two runs of one row ({exp}, {abl}, {var or 'plain'}) at seed {r.seed}: "
                                 f"{r.path} and another; compare them in separate folders")
            by_seed[r.seed] = list(r.metrics.get("per_episode", []))
        label = str(rs[0].table.get("row") or exp) + (f" [{var}]" if var else "")
        agg = Agg(exp, abl, label, var, sorted(by_seed), max(r.active_frames for r in rs), rs[0].table)
        agg.summary = _cells(by_seed)
        for s, eps in by_seed.items():
            agg.seed_os_spl[s] = {episode_key(e): v for e in eps
                                  if (v := episode_value(e, "oracle_stop", "spl")) is not None}
        for d in DIFFICULTIES:
            agg.by_difficulty[d] = _cells(_only(by_seed, "difficulty", d))
        for c in sorted({str(e.get("class")) for eps in by_seed.values() for e in eps}):
            agg.by_class[c] = _cells(_only(by_seed, "class", c))
        aggs.append(agg)
    return aggs


def _find(aggs: list[Agg], experiment: str, ablation: str | None = None, variant: str = "") -> Agg | None:
    for a in aggs:
        if a.experiment != experiment or a.variant != variant:
            continue
        if ablation is None or a.ablation == ablation:
            return a
    return None


HEAD = ["Method", "# Active Frames", "Paper's # Active Frames", "Other", "Seeds", "Episodes",
        "OS-SPL", "OS-SR", "PS-SPL", "PS-SR", "OS-SPL per seed"]


def _row(label: str, agg: Agg | None) -> list[str]:
    if agg is None:
        return [label, "", "", "", *["missing"] * (len(HEAD) - 4)]
    s = agg.summary
    return [
        label,
        f"{agg.active_frames:,}" if agg.active_frames else "-",  # this run's interaction frames
        # the paper's figure, from the experiment config (runs made before the rename call it active_frames)
        str(agg.table.get("paper_frames", agg.table.get("active_frames", "-"))),
        str(agg.table.get("other", "-")),
        Seeds(agg.seeds),
        str(agg.episodes),
        s["oracle_stop"]["spl"].fmt(),
        s["oracle_stop"]["success"].fmt(),
        s["policy_stop"]["spl"].fmt(),
        s["policy_stop"]["success"].fmt(),
        per_seed(agg),
    ]


def per_seed(agg: Agg) -> str:
    """Each seed's OS-SPL, in seed order ("0.300 / 0.260 / 0.314")."""
    return " / ".join(f"{np.mean(list(v.values())):.3f}" if v else "-"
                      for _, v in sorted(agg.seed_os_spl.items()))


def table_of(agg: Agg) -> str:
    """The table a row belongs to: the one its run recorded (`table.name`), else the one its experiment file
    names (runs made before `table.name`), else Table 1."""
    return str(agg.table.get("name") or experiment_table(agg.experiment).get("name") or DEFAULT_TABLE)


def table1(aggs: list[Agg]) -> tuple[list[str], list[list[str]]]:
    """The paper's Table 1: the experiments whose files name `table1`, in their order and with their labels,
    missing rows marked as missing, never invented; then rows of Table 1 that no file here declares
    (labelled as their runs recorded) and the variants (`[pretrain=none]`, options)."""
    specs = experiment_rows(DEFAULT_TABLE)
    declared = {r.key for r in specs}
    mine = [a for a in aggs if table_of(a) == DEFAULT_TABLE]
    plain = [a for a in mine if not a.variant and a.ablation in ("none", "base")]
    rows = [_row(r.label, _find(plain, r.key)) for r in specs]
    extra = [a for a in mine if a.experiment not in declared or a.variant]
    extra.sort(key=lambda a: (float(a.table.get("order", LAST)), a.experiment, a.variant))
    rows += [_row(a.label, a) for a in extra]
    return HEAD, rows


def vs_base(agg: Agg, base: Agg | None) -> str:
    """OS-SPL relative to the base of the same variant on the same episodes at the same seeds, with its
    two-level paired 90% interval ("+15% [+3%, +28%]"); "-" when the base lacks one of the seeds (pooled
    means over other seeds would mix seed noise into the change) or shares no episode with it."""
    if base is None or agg is base or not set(agg.seed_os_spl) <= set(base.seed_os_spl):
        return "-"
    try:
        change, lo, hi, _, _ = two_level_paired_change_ci(agg.seed_os_spl, base.seed_os_spl)
    except ValueError:  # no shared episode, or a base with zero SPL: no ratio to give
        return "-"
    return fmt_change(change, lo, hi)


def fmt_change(change: float, lo: float, hi: float) -> str:
    """A relative change with its interval, as the tables print it: "+15% [+3%, +28%]"."""
    return f"{change:+.0%} [{lo:+.0%}, {hi:+.0%}]"


def ablation_table(aggs: list[Agg]) -> tuple[list[str], list[list[str]]]:
    """Table S6 in the paper's layout: oracle-stop SPL and success on E_train by difficulty and overall for
    each ablation, with the per-seed OS-SPL and the paired change against the base at the same seeds."""
    head = (["Ablation", "Seeds", "Episodes"] + [f"{d} SPL" for d in DIFFICULTIES] + ["OS-SPL"]
            + [f"{d} SR" for d in DIFFICULTIES] + ["OS-SR", "OS-SPL per seed", "vs base"])
    rows = []
    # the plain rows, then (only where such runs exist) the same rows for each variant
    variants = [""] + sorted({a.variant for a in aggs if a.experiment == "vlv_syn_ablation"} - {""})
    specs = ablation_rows()  # the ablation files, read once for every variant
    for var in variants:
        suffix = f" [{var}]" if var else ""
        base = _find(aggs, "vlv_syn_ablation", "base", var)
        for spec in specs:
            name, label = spec.key, spec.label
            a = _find(aggs, "vlv_syn_ablation", name, var)
            if a is None:
                rows.append([label + suffix] + ["missing"] * (len(head) - 1))
                continue
            cells = [a.by_difficulty.get(d, {}).get("oracle_stop", {}) for d in DIFFICULTIES]
            s = a.summary["oracle_stop"]
            rows.append([label + suffix, Seeds(a.seeds), str(a.episodes)]
                        + [c.get("spl", Cell()).fmt() for c in cells] + [s["spl"].fmt()]
                        + [c.get("success", Cell()).fmt() for c in cells] + [s["success"].fmt()]
                        + [per_seed(a), vs_base(a, base)])
    return head, rows


def breakdown_table(aggs: list[Agg], by: str, mode: str) -> tuple[list[str], list[list[str]]]:
    """Tables S2-S5: SPL and success per difficulty (`by="difficulty"`) or per class under one stop mode."""
    keys = list(DIFFICULTIES) if by == "difficulty" else sorted({c for a in aggs for c in a.by_class})
    head = ["Method"] + [f"{k} {m}" for k in keys for m in ("SPL", "SR")]
    rows = []
    for a in aggs:
        parts = a.by_difficulty if by == "difficulty" else a.by_class
        plain = a.ablation in ("none", "base") or f"({a.ablation})" in a.label
        row = [a.label if plain else f"{a.label} ({a.ablation})"]
        for k in keys:
            cells = parts.get(k, {}).get(mode, {})
            row += [cells.get("spl", Cell()).fmt(), cells.get("success", Cell()).fmt()]
        rows.append(row)
    return head, rows


def branching_table(runs: list[Run]) -> tuple[list[str], list[list[str]]]:
    """The branching experiment: fraction of greedy rollouts reaching G_near / G_far per learner, one row
    per learner, action source (true or pseudo labels) and variant; each seed's values stay visible."""
    head = ["Learner", "Actions", "Seeds", "reach G_near", "reach G_far", "per seed (near/far)"]
    groups: dict[tuple[str, str, str], list[Run]] = defaultdict(list)
    for r in runs:
        if r.kind == "branching":
            actions = str(r.metrics.get("actions", "true"))
            # the learner and the action source have their own columns
            variant = ", ".join(p for p in r.variant.split(", ")
                                if p and not p.startswith("model=") and "branching.actions" not in p)
            groups[(str(r.metrics.get("learner") or r.learner), actions, variant)].append(r)
    rows = []
    keys = sorted(groups, key=lambda k: (k[1] != "true", k[2], ("dqn", "td0", "mc").index(k[0])
                                         if k[0] in ("dqn", "td0", "mc") else 9, k[0]))
    for learner in ("dqn", "td0", "mc"):
        if not any(k[0] == learner for k in keys):
            rows.append([learner, "-", "missing", "missing", "missing", "-"])
    for learner, actions, variant in keys:
        rs = sorted(groups[(learner, actions, variant)], key=lambda r: r.seed)
        near = float(np.mean([r.metrics["reach_near"] for r in rs]))
        far = float(np.mean([r.metrics["reach_far"] for r in rs]))
        per = " ".join(f"s{r.seed}:{r.metrics['reach_near']:.2f}/{r.metrics['reach_far']:.2f}" for r in rs)
        label = f"{learner} ({variant})" if variant else learner
        rows.append([label, actions, Seeds([r.seed for r in rs]), f"{near:.2f}", f"{far:.2f}", per])
    return head, rows
