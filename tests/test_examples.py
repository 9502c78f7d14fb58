"""Every script in examples/ runs as is (as a subprocess) and exits 0.

Scripts are discovered by glob, so examples added later are run too. A script
that needs Gymnasium is skipped when Gymnasium is not installed. The three MDP
examples must also print their L_phi lines, the task-optimal one equal to 1.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
TIMEOUT_S = 300
# script -> the marker of the line whose L_phi must be 1 (the task-optimal policy)
OPTIMAL_LINE = {
    "custom_mdp.py": "optimal (hard VI)",
    "frozenlake.py": "optimal for the task",
    "taxi.py": "optimal for the task",
}


def needs_gymnasium(path: Path) -> bool:
    return "gymnasium" in path.read_text(encoding="utf-8")


def test_the_mdp_examples_exist() -> None:
    assert set(OPTIMAL_LINE) <= {p.name for p in EXAMPLES}


@pytest.mark.slow
@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script: Path, tmp_path: Path) -> None:
    if needs_gymnasium(script) and importlib.util.find_spec("gymnasium") is None:
        pytest.skip("Gymnasium is not installed (pip install 'todirl[gym]')")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,  # scripts must not depend on the working directory
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    out = proc.stdout
    assert proc.returncode == 0, f"{script.name} failed:\n{out[-3000:]}\n{proc.stderr[-3000:]}"
    assert out.strip(), f"{script.name} printed nothing"
    marker = OPTIMAL_LINE.get(script.name)
    if marker is not None:
        lines = [ln for ln in out.splitlines() if "L_phi" in ln]
        assert len(lines) == 3, out
        optimal = [ln for ln in lines if marker in ln]
        assert len(optimal) == 1 and "1.0000" in optimal[0], out
