"""Write the comparison as Markdown, CSV and one self-contained HTML page with plots."""

from __future__ import annotations

import base64
import csv
import html
import io
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from vlv.compare.tables import Agg, Seeds  # noqa: E402
from vlv.fileio import write_atomic  # noqa: E402

Table = tuple[list[str], list[list[str]]]
STYLE = (
    "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
    "td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px}"
)


def markdown(title: str, table: Table) -> str:
    head, rows = table
    lines = [f"## {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _csv_cells(head: str, cell: str) -> list[str]:
    """A "Seeds" column as two machine-readable ones, `n_seeds` and `seeds` ("3", "0 1 2"; "0", "" for a
    missing row); any other cell as it is."""
    if head != "Seeds":
        return [cell]
    if isinstance(cell, Seeds):
        return [str(len(cell.ids)), " ".join(map(str, cell.ids))]
    return ["0", ""]


def write_csv(path: Path, table: Table) -> None:
    """The table as CSV, its "Seeds" column split into `n_seeds` and `seeds` (`_csv_cells`)."""
    head, rows = table
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow([c for h in head for c in (["n_seeds", "seeds"] if h == "Seeds" else [h])])
    w.writerows([c for h, cell in zip(head, r, strict=True) for c in _csv_cells(h, cell)] for r in rows)
    write_atomic(path, buf.getvalue())


def _html_table(title: str, table: Table) -> str:
    head, rows = table
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<h2>{html.escape(title)}</h2><table><tr>{th}</tr>{trs}</table>"


def _png(fig: plt.Figure) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def spl_bars(aggs: list[Agg], mode: str = "oracle_stop") -> plt.Figure:
    """SPL by method with 90% CI bars."""
    items = [a for a in aggs if a.summary.get(mode, {}).get("spl") is not None]
    items = [a for a in items if a.summary[mode]["spl"].mean is not None]
    fig, ax = plt.subplots(figsize=(max(4, 0.7 * len(items) + 2), 3.5))
    for i, a in enumerate(items):
        c = a.summary[mode]["spl"]
        assert c.mean is not None  # items without a mean are left out above
        lo, hi = c.ci90 or (c.mean, c.mean)
        ax.bar(i, c.mean, color="tab:blue" if a.experiment.startswith("vlv") else "tab:gray")
        ax.errorbar(i, c.mean, yerr=[[c.mean - lo], [hi - c.mean]], color="k", capsize=4)
    labels = [a.label if a.ablation in ("none", "base") else f"{a.label}\n({a.ablation})" for a in items]
    ax.set_xticks(range(len(items)), labels, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel(f"{mode.replace('_', ' ')} SPL (90% CI)")
    ax.set_ylim(0, 1)
    return fig


def spl_vs_frames(aggs: list[Agg]) -> plt.Figure:
    """Oracle-stop SPL against the number of active interaction frames (the paper's Figure S2)."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for a in aggs:
        c = a.summary.get("oracle_stop", {}).get("spl")
        if c is None or c.mean is None:
            continue
        x = max(a.active_frames, 1)
        ax.scatter(x, c.mean)
        ax.annotate(a.experiment, (x, c.mean), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xlabel("# active interaction frames (log; 1 = none)")
    ax.set_ylabel("oracle-stop SPL")
    ax.set_ylim(0, 1)
    return fig


NOTES = "Runs read, skipped and left out"


def write_report(out: Path, tables: dict[str, Table], aggs: list[Agg],
                 notes: Sequence[str] = ()) -> dict[str, Path]:
    """Write report.md, one CSV per table and report.html (plots embedded); return the paths. `notes`
    (`Collection.notes`: how many runs were read, each skipped file and each duplicate) open both pages."""
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    md = ["# vlv comparison", ""]
    parts = []
    if notes:
        md += [f"## {NOTES}", "", *[f"- {n}" for n in notes], ""]
        items = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
        parts.append(f"<h2>{NOTES}</h2><ul>{items}</ul>")
    for title, table in tables.items():
        md.append(markdown(title, table))
        parts.append(_html_table(title, table))
        slug = "".join(ch if ch.isalnum() else "_" for ch in title.lower()).strip("_")
        p = out / f"{slug}.csv"
        write_csv(p, table)
        paths[slug] = p
    write_atomic(out / "report.md", "\n".join(md))
    paths["markdown"] = out / "report.md"
    figures = [spl_bars(aggs, "oracle_stop"), spl_bars(aggs, "policy_stop"), spl_vs_frames(aggs)]
    figs = "".join(f'<img src="data:image/png;base64,{_png(f)}"/>' for f in figures)
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>vlv comparison</title>"
        f"<style>{STYLE}</style></head><body><h1>vlv comparison</h1>"
        f"{''.join(parts)}<h2>Plots</h2>{figs}</body></html>"
    )
    write_atomic(out / "report.html", page)
    paths["html"] = out / "report.html"
    return paths
