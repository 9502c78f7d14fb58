"""Every ```python block of README.md and of the docs pages below runs as written.

Blocks of one page run in order in one namespace (a later block may use an earlier
one's names), in a temporary folder with the repository's root on the path, so a
block that writes files writes them there; paths into the repository
(``examples/...``) are read from the root. Pages whose blocks other tests run:
docs/look.md (tests/cli/test_docs_look.py), docs/environments.md
(tests/automata/test_minigrid.py), docs/runtime.md (tests/irl/test_reward_wrapper.py).
A link from README.md or a page to another file of the repository must resolve, the
docs site with its API reference (mkdocs.yml, docs/api.md) builds in strict mode, and
the measured tables of README (transfer) and docs/experiments.md (Figs. 6 and 7) are
their results files'.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [
    "README.md",
    "docs/task-language.md",
    "docs/mdps.md",
    "docs/engine.md",
    "docs/experiments.md",
]


def python_blocks(page: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / page).read_text(encoding="utf-8"), re.S)


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES)
def test_the_python_blocks_run(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = python_blocks(page)
    assert blocks, f"{page} has no python block"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for k, block in enumerate(blocks):
        exec(compile(block, f"{page} python block {k + 1}", "exec"), namespace)


@pytest.mark.parametrize(
    "page", [*PAGES, *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
)
def test_links_to_repository_files_resolve(page: str) -> None:
    text = (ROOT / page).read_text(encoding="utf-8")
    base = (ROOT / page).parent
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+:", target):
            continue  # a web address
        assert (base / target).exists(), f"{page} links to {target}, which does not exist"


def test_every_docs_page_is_reachable_from_the_readme() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"\]\((docs/[^)#]+\.md)", readme))
    pages = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md")}
    assert pages <= linked, f"not linked from README.md: {sorted(pages - linked)}"


def test_the_readme_transfer_table_is_the_results_file() -> None:
    """README's transfer numbers are docs/results/transfer/results.json's, to 3 decimals."""
    import json

    data = json.loads((ROOT / "docs/results/transfer/results.json").read_text(encoding="utf-8"))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("**Transfer, with defaults only**")[1].split("\n\n", 2)[1]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    rows = rows[1:]  # the header
    families = list(data["families"].values())
    assert len(rows) == len(families)
    for row, fam in zip(rows, families, strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        summary = fam["learners"]["todirl"]["summary"]
        expert = fam["expert"]["within_horizon"]
        expected = (expert, summary["mean"]["within_horizon"], summary["min"]["within_horizon"])
        assert [float(c) for c in cells[1:4]] == [round(v, 3) for v in expected], row
        assert cells[4].startswith("yes") == summary["transfers"], row


def _tables_after(page: str, heading: str) -> list[list[list[str]]]:
    """The markdown tables of ``page``'s section that starts at ``heading``, as cells,
    header first, without the rule line and without bold marks."""
    text = (ROOT / page).read_text(encoding="utf-8").split(heading, 1)[1].split("\n###")[0]
    tables: list[list[list[str]]] = [[]]
    for line in text.splitlines():
        if line.startswith("|"):
            if "---" not in line:
                tables[-1].append([c.strip().replace("**", "") for c in line.strip("|").split("|")])
        elif tables[-1]:
            tables.append([])
    return [table for table in tables if table]


def _cell(stat: dict) -> str:
    """A results file's statistic as the tables print it (gridworld.experiments)."""
    half = stat["ci95"]
    return f"{stat['mean']:.3f}" + ("" if half is None else f" ± {half:.3f}")


FIG6_ROWS = {  # docs/experiments.md's row label -> docs/results/fig6's method
    "TODIRL (a reward head per DFA state, R(obs, q))": "TODIRL",
    "memoryless IRL": "memoryless IRL",
    "memory-based BC": "memory-based BC",
    "TODIRL, one MLP R(obs, q)": "TODIRL, one MLP R(obs, q)",
    "TODIRL, the seed's network R(obs, q, a)": "TODIRL, seed's R(obs, q, a)",
}


def test_the_fig6_table_is_the_results_file() -> None:
    """docs/experiments.md's Fig. 6 numbers are docs/results/fig6/results.json's, and
    the page names the commit the file records."""
    import json

    data = json.loads((ROOT / "docs/results/fig6/results.json").read_text(encoding="utf-8"))
    header, expert, *rows = _tables_after("docs/experiments.md", "### Fig. 6")[0]
    assert header[1:] == ["training L_φ", "test L_φ", "test success within 200 steps"]
    ex = data["expert"]
    within = _cell(ex["test_within_horizon"])
    assert expert == ["expert", f"{ex['train']:.3f}", _cell(ex["test"]), within]
    assert sorted(FIG6_ROWS[row[0]] for row in rows) == sorted(data["methods"])
    for label, *cells in rows:
        m = data["methods"][FIG6_ROWS[label]]
        stats = (m["train_final"], m["test"], m["test_within_horizon"])
        assert cells == [_cell(stat) for stat in stats], label
    page = (ROOT / "docs/experiments.md").read_text(encoding="utf-8")
    assert data["commit"] and "+dirty" not in data["commit"]
    assert f"commit {data['commit'][:7]}" in page.split("### Fig. 6", 1)[1].split("###")[0]


def test_the_fig7_table_is_the_results_file() -> None:
    """docs/experiments.md's two Fig. 7 tables (L_φ, success within the horizon) are
    docs/results/fig7/results.json's (rows "(a) complete DFA", ... name its variants),
    and the page names its commit."""
    import json

    data = json.loads((ROOT / "docs/results/fig7/results.json").read_text(encoding="utf-8"))
    tables = _tables_after("docs/experiments.md", "### Fig. 7")
    assert len(tables) == 2  # L_φ, then success within the horizon
    for (header, *rows), key in zip(tables, ["results", "results_within_horizon"], strict=True):
        counts = []
        for column in header[1:]:
            count = re.match(r"\d+", column)
            assert count, column  # each column is headed by a number of demonstrations
            counts.append(count.group())
        assert counts == [str(n) for n in data["config"]["demo_counts"]]
        assert [re.sub(r"^\([a-z]\) ", "", row[0]) for row in rows] == list(data[key])
        for (label, *cells), by_n in zip(rows, data[key].values(), strict=True):
            assert cells == [_cell(by_n[n]) for n in counts], (key, label)
    page = (ROOT / "docs/experiments.md").read_text(encoding="utf-8")
    assert data["commit"] and "+dirty" not in data["commit"]
    assert f"commit {data['commit'][:7]}" in page.split("### Fig. 7", 1)[1].split("###")[0]


@pytest.mark.slow
def test_the_docs_site_and_api_reference_build_without_a_warning(tmp_path: Path) -> None:
    """``mkdocs build --strict``: a ``::: module`` that no longer imports, a cross-reference
    that resolves nowhere, or a docstring naming a parameter the signature lacks, fails."""
    site = tmp_path / "site"
    command = [sys.executable, "-m", "mkdocs", "build", "--strict"]
    build = subprocess.run(
        [*command, "-f", str(ROOT / "mkdocs.yml"), "-d", str(site)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    log = build.stdout + build.stderr
    assert "No module named mkdocs" not in log, "install the dev extra: pip install -e '.[dev]'"
    assert build.returncode == 0, log
    assert "WARNING" not in log, log
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    for name in ["spec.task.Task", "automata.dfa.DFA", "irl.todirl.TODIRL", "transfer.suite"]:
        assert f'id="{name}"' in api, f"docs/api.md renders no section for {name}"
