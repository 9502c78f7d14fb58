"""docs/look.md ("Look at your task") shows what the commands really print and do."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

import spec
from todirl.cli import main

ROOT = Path(__file__).parents[2]
SECTION = ROOT.joinpath("docs", "look.md").read_text()


def _transcripts() -> list[tuple[str, str]]:
    blocks = re.findall(r"```\n(\$ todirl .*?)```", SECTION, flags=re.S)
    return [(b.splitlines()[0][2:], "\n".join(b.splitlines()[1:]) + "\n") for b in blocks]


def test_the_section_has_transcripts() -> None:
    assert len(_transcripts()) >= 3


@pytest.mark.parametrize(
    ("command", "expected"), _transcripts(), ids=[c.split()[1] for c, _ in _transcripts()]
)
def test_transcript_matches_the_real_output(
    command: str, expected: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = shlex.split(command)[1:]
    if any(a.endswith((".svg", ".png", ".pdf")) for a in args) and not shutil.which("dot"):
        pytest.skip("graphviz's dot is not installed")
    args = [str(ROOT / a) if a.startswith("examples/") else a for a in args]
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, args, catch_exceptions=False)
    assert result.stdout == expected


def test_the_python_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    code = SECTION.split("**From Python.**")[1].split("```python")[1].split("```")[0]
    monkeypatch.chdir(ROOT)
    code = code.replace('"complete.png"', repr(str(tmp_path / "complete.png")))
    if not shutil.which("dot"):
        code = code.replace("render(complete", "(lambda *a, **k: None)(complete")
    scope: dict[str, object] = {}
    exec(compile(code, "README.md", "exec"), scope)
    edited = scope["edited"]
    assert isinstance(edited, spec.Task)
    assert edited.source == "F (O1 & F (O2 & F O3))"


def test_the_embedded_pictures_exist() -> None:
    names = re.findall(r"\]\((img/[^)]+)\)", SECTION)
    assert names
    for name in names:
        assert (ROOT / "docs" / name).is_file(), name
