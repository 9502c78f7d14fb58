"""Every ```python block of README.md and of the docs pages below runs as written.

Blocks of one page run in order in one namespace (a later block may use an earlier
one's names), in a temporary folder with the repository's root on the path, so a
block that writes files writes them there; paths into the repository
(``examples/...``) are read from the root. Pages whose blocks other tests run:
docs/look.md (tests/cli/test_docs_look.py), docs/environments.md
(tests/automata/test_minigrid.py), docs/runtime.md (tests/irl/test_reward_wrapper.py).
A link from README.md or a page to another file of the repository must resolve, and
the docs site with its API reference (mkdocs.yml, docs/api.md) builds in strict mode.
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
        expected = (fam["expert"]["within_horizon"], summary["mean"]["within_horizon"])
        expected += (summary["min"]["within_horizon"],)
        assert [float(c) for c in cells[1:4]] == [round(v, 3) for v in expected], row
        assert cells[4].startswith("yes") == summary["transfers"], row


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
