"""Fig. 7's row "incomplete DFA + inferred clauses", on a tiny configuration."""

from __future__ import annotations

import json

import pytest
import torch

from gridworld.experiments import Fig7Config, run_fig7
from gridworld.fig7_inferred import INFERRED, inferred_task

torch.set_num_threads(1)


@pytest.mark.slow
def test_fig7_gains_the_row_and_it_learns_on_the_inferred_task(tmp_path) -> None:
    config = Fig7Config.make(seeds=1, demo_counts=(20,), test_grids=1, iterations=2, progress=False)
    result = run_fig7(tmp_path, config)
    assert result.data["inferred_clauses"] == {"20": [["G !OB"]]}
    stat = result.data["results"][INFERRED]["20"]
    assert stat["values"] == [stat["mean"]]  # one repetition: the mean is its value
    saved = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert saved["config"]["inferred"] is True and INFERRED in saved["results"]
    assert f"| {INFERRED} |" in result.markdown and "`G !OB` × 1" in result.markdown


@pytest.mark.slow
def test_without_the_row_fig7_has_its_three_rows_only(tmp_path) -> None:
    """``inferred=False`` runs Fig. 7 as before the row (tests/gridworld/test_experiments.py)."""
    config = Fig7Config.make(
        seeds=1, demo_counts=(4,), test_grids=1, iterations=1, progress=False, inferred=False
    )
    result = run_fig7(tmp_path, config)
    assert INFERRED not in result.data["results"] and "inferred_clauses" not in result.data


@pytest.mark.slow
def test_the_inferred_task_is_the_lenient_reading_with_success_absorbing() -> None:
    """Not the complete task on this grid (O2 before O1 is allowed), so the row is trained."""
    import spec
    from automata.ops import equivalent_on
    from gridworld.experiments import Setting, World
    from gridworld.tasks import TASK_FILE

    world = World(Setting(progress=False), 0)
    mdp = world.product("train").mdp
    task, clauses = inferred_task(mdp, world.tasks["incomplete"], world.demos(20, 0))
    assert clauses == ["G !OB"]
    assert equivalent_on(mdp, task, spec.load(TASK_FILE)["complete_lenient"]) is None
    assert equivalent_on(mdp, task, world.tasks["complete"]) is not None


def test_success_absorbs_keeps_the_task_on_the_grid_and_forgets_what_follows() -> None:
    import spec
    from automata.ops import equivalent, equivalent_on
    from gridworld.fig7_inferred import _success_absorbs
    from gridworld.layouts import training_grid

    task = spec.compile("F(O1 & F(O2 & F O3)) & G !OB", atoms="O1 O2 O3 OB", exclusive=True)
    sink = _success_absorbs(task)
    assert equivalent_on(training_grid().to_mdp(3), task, sink) is None
    assert equivalent(task.dfa, sink.dfa) == [{"O1"}, {"O2"}, {"O3"}, {"OB"}]
    (done,) = sink.dfa.accepting
    assert sink.dfa.step(done, {"OB"}) == done  # after acceptance OB no longer fails


def test_the_documented_row_is_the_results_file() -> None:
    """docs/inference.md's Fig. 7 table is docs/results/fig7-inferred/results.json's, to 3
    decimals, and the gaps to the complete DFA it states are the file's."""
    from pathlib import Path

    from gridworld.experiments import _fmt

    root = Path(__file__).resolve().parents[2]
    data = json.loads((root / "docs/results/fig7-inferred/results.json").read_text("utf-8"))
    page = (root / "docs/inference.md").read_text(encoding="utf-8")
    section = page.split("## Fig. 7 with inferred clauses")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    rows = rows[1:]  # the header
    results, counts = data["results"], [str(n) for n in data["config"]["demo_counts"]]
    assert [row.split("|")[1].strip() for row in rows] == counts
    for row, n in zip(rows, counts, strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        expected = [_fmt(results[v][n]) for v in ("complete DFA", "incomplete DFA", INFERRED)]
        assert cells[1:4] == expected, row
        found = [" & ".join(c) for c in data["inferred_clauses"][n]]
        assert cells[4] == f"`{found[0]}` × {len(found)}" and len(set(found)) == 1, row
    gaps = [results["complete DFA"][n]["mean"] - results[INFERRED][n]["mean"] for n in counts]
    assert "(gaps " + ", ".join(f"{g:.3f}" for g in gaps) + ")" in " ".join(section.split())
