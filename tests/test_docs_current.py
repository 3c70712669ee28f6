"""The results page says what is true now, and no page or results folder is named by the project's history.

`docs/results.md` is the page of current results (Table 1, Table S6, the branching experiment, the direction
probe), short enough to read: each study's detail lives in the README of the folder that holds its runs.
Pages and folders name things by what they are, not by the issue or session that made them ("issue 24",
"session 25", a folder `results/small/defaults_issue7/`).
"""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS_PAGE = REPO / "docs" / "results.md"
MAX_RESULTS_LINES = 260
# "issue 24", "Issue #24", "issue-24", "session 25", "sessions 26-27", and the same inside a folder name
# ("defaults_issue7"); not "tissue 3"
HISTORY = re.compile(r"(?<![a-z])(issue|session)s?[\s#_-]*\d", re.IGNORECASE)


def pages() -> list[Path]:
    """README.md, docs/*.md and every README under results/."""
    return [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")),
            *sorted((REPO / "results").rglob("README.md"))]


def history_mentions(text: str) -> list[str]:
    lines = enumerate(text.splitlines(), 1)
    return [f"line {n}: {line.strip()}" for n, line in lines if HISTORY.search(line)]


def test_history_pattern() -> None:
    for hit in ("issue 24", "Issue #43", "the issue-24 runs", "session 25", "in sessions 26-27",
                "`results/small/before_issue7/`", "(session 24)"):
        assert HISTORY.search(hit), hit
    for miss in ("an issue with the cache", "this session's machine", "another session", "tissue 3",
                 "`vlv_yt_s0_this_session`"):
        assert not HISTORY.search(miss), miss


def test_results_page_is_short() -> None:
    n = len(RESULTS_PAGE.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_RESULTS_LINES, (
        f"docs/results.md has {n} lines (at most {MAX_RESULTS_LINES}): move a study's detail to the README "
        "of the results folder that holds its runs")


def test_no_page_names_an_issue_or_session() -> None:
    found = {}
    for page in pages():
        hits = history_mentions(page.read_text(encoding="utf-8"))
        if hits:
            found[str(page.relative_to(REPO))] = hits
    assert not found, f"pages that name an issue or session by number (say what it is instead): {found}"


def test_no_results_folder_is_named_by_an_issue_or_session() -> None:
    named = sorted(str(p.relative_to(REPO)) for p in (REPO / "results").rglob("*")
                   if p.is_dir() and HISTORY.search(p.name))
    assert not named, f"results folders named by an issue or session (rename them by what they hold): {named}"
