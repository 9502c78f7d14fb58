"""The package boundaries of docs/CONTRACTS.md: what importing each layer loads."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

TASK = Path(__file__).parents[1] / "examples" / "tasks" / "temporal_gridworld.task"


def loaded_after(code: str) -> set[str]:
    probe = code + "\nimport sys\nprint(' '.join(sorted(m.split('.')[0] for m in sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


@pytest.mark.parametrize(
    "code",
    [
        "import spec, automata",
        "import todirl.cli",
        f"import spec; spec.load({str(TASK)!r})",
    ],
    ids=["import", "cli", "compile"],
)
def test_spec_and_automata_never_load_torch_or_scipy(code: str) -> None:
    """`todirl compile` must start fast: the task layer needs neither torch nor scipy."""
    loaded = loaded_after(code)
    assert "torch" not in loaded
    assert "scipy" not in loaded


def test_automata_never_imports_spec_or_irl() -> None:
    loaded = loaded_after("import automata; automata.FiniteMDP; automata.product; automata.to_dot")
    assert "scipy" in loaded  # the MDP layer did load, lazily
    assert not {"spec", "irl", "gridworld", "torch"} & loaded
