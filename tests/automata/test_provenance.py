"""automata.provenance: the commit a results file records, clean or +dirty, in a scratch repo."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from automata import provenance


def git(root: Path, *args: str) -> str:
    command = ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t", *args]
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout.strip()


@pytest.fixture
def repo(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    for name in ("GIT_INDEX_FILE", "GIT_DIR", "GIT_WORK_TREE"):  # the scratch repo's own
        monkeypatch.delenv(name, raising=False)
    git(tmp_path, "init", "-q")
    (tmp_path / "irl").mkdir()
    (tmp_path / "irl" / "code.py").write_text("x = 1\n")
    (tmp_path / "notes.txt").write_text("not a source\n")
    git(tmp_path, "add", ".")
    git(tmp_path, "commit", "-q", "-m", "start")
    monkeypatch.setattr(provenance, "ROOT", tmp_path)
    return tmp_path


def test_a_clean_checkout_records_its_head(repo: Path) -> None:
    assert provenance.source_commit() == git(repo, "rev-parse", "HEAD")
    (repo / "notes.txt").write_text("edited, but not a source\n")
    (repo / "irl" / "new.py").write_text("untracked\n")
    assert provenance.source_commit() == git(repo, "rev-parse", "HEAD")


def test_an_edited_source_marks_the_commit_dirty(repo: Path) -> None:
    (repo / "irl" / "code.py").write_text("x = 2\n")
    assert provenance.source_commit() == git(repo, "rev-parse", "HEAD") + "+dirty"


def test_a_stale_index_does_not_make_a_clean_tree_dirty(repo: Path) -> None:
    """Engineers who commit through a private index leave the shared one behind HEAD."""
    (repo / "irl" / "code.py").write_text("x = 3\n")
    git(repo, "add", "irl/code.py")
    git(repo, "commit", "-q", "-m", "second")
    git(repo, "read-tree", "HEAD~1")  # the index as it was before "second"
    head = git(repo, "rev-parse", "HEAD")
    assert re.fullmatch(r"[0-9a-f]{40}", head)
    assert provenance.source_commit() == head


def test_outside_a_checkout_there_is_no_commit(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(provenance, "ROOT", tmp_path)
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert provenance.source_commit() is None


def test_an_installed_copy_inside_another_checkout_has_no_commit(repo: Path, monkeypatch) -> None:
    """A wheel installed into a virtual environment inside a checkout is not that checkout."""
    (repo / ".gitignore").write_text("venv/\n")
    git(repo, "add", ".gitignore")
    git(repo, "commit", "-q", "-m", "ignore the venv")
    site = repo / "venv" / "site-packages"
    (site / "irl").mkdir(parents=True)
    (site / "irl" / "code.py").write_text("x = 1\n")
    monkeypatch.setattr(provenance, "ROOT", site)
    assert provenance.source_commit() is None


def test_the_command_line_runs_again_in_a_shell() -> None:
    assert shlex.split(provenance.command_line()) == sys.argv
