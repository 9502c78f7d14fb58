"""Fig. 7's row "incomplete DFA + inferred clauses", on a tiny configuration."""

from __future__ import annotations

import torch

from gridworld.experiments import Fig7Config
from gridworld.fig7_inferred import run_fig7_inferred

torch.set_num_threads(1)


def test_the_row_infers_never_ob_and_scores_its_policy() -> None:
    config = Fig7Config.make(seeds=1, demo_counts=(20,), test_grids=1, iterations=2, progress=False)
    out = run_fig7_inferred(config, max_clauses=1)
    assert out["clauses"] == {"20": [["G !OB"]]}
    stat = out["results"]["20"]
    assert 0 <= stat["mean"] <= 1 and stat["values"] == [stat["mean"]]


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
