"""Fig. 7's row "incomplete DFA + inferred clauses" (issue 13), beside :func:`run_fig7`.

For each demonstration count and repetition it takes the same demonstrations
as :func:`gridworld.experiments.run_fig7` (``World.demos(n, r)``), infers the
clauses the incomplete task leaves out from them (:func:`irl.infer_clauses` on
the training grid), trains TODIRL on the top refinement (the incomplete task
itself when nothing is proposed) and scores its policy on the test grids with
the complete task, exactly as Fig. 7's incomplete-DFA row is scored.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gridworld.evaluation import mean_ci95, relabel_demonstrations, transfer_policy
from gridworld.experiments import Fig7Config, World
from irl.evaluation import task_performance

__all__ = ["run_fig7_inferred"]


def _success_absorbs(task: Any) -> Any:
    """The task with every accepting DFA state made an accepting sink.

    Its products are the task's own (success absorbs, docs/semantics.md, Semantics 5),
    but the DFA forgets what follows acceptance (``G !OB`` after the last object), so
    that the complete task's states map onto it one to one (``transfer_policy``).
    """
    import dataclasses

    from automata.dfa import DFA
    from automata.minimize import minimize

    dfa = task.dfa
    edges = tuple(
        ((dfa.care, q),) if q in dfa.accepting else dfa.edges[q] for q in range(dfa.num_states)
    )
    sink = DFA(dfa.atoms, dfa.exclusive, edges, dfa.accepting, dfa.initial)
    return dataclasses.replace(task, dfa=minimize(sink))


def run_fig7_inferred(config: Fig7Config | None = None, *, max_clauses: int = 3) -> dict[str, Any]:
    """Test L_φ of TODIRL on the incomplete task refined by inferred clauses.

    Args:
        config: Fig. 7's settings (seeds, demonstration counts, test grids, learner).
        max_clauses: the most clauses :func:`irl.infer_clauses` adds.

    Returns:
        ``{"results": {n: {"mean", "ci95", "values"}}, "clauses": {n: [clauses per
        repetition]}}`` with n the demonstration count as text (as ``run_fig7``'s JSON).
    """
    import automata
    import irl
    from irl.infer import infer_clauses

    config = config or Fig7Config()
    s = config.setting
    world = World(s, config.test_grids)
    incomplete = world.tasks["incomplete"]
    train_mdp = world.product("train").mdp
    results: dict[str, Any] = {}
    clauses: dict[str, list[list[str]]] = {}
    for n in config.demo_counts:
        scores = []
        for r in range(config.seeds):
            demos = world.demos(n, r)
            found = infer_clauses(train_mdp, incomplete, demos, max_clauses=max_clauses)
            task = _success_absorbs(found[0].task) if found else incomplete
            clauses.setdefault(str(n), []).append(list(found[0].clauses) if found else [])
            train = automata.product(train_mdp, task)
            model = irl.TODIRL("stagewise", gamma=s.gamma, seed=r, **s.irl_options())
            model.fit(
                train, relabel_demonstrations(demos, train_mdp, task), iterations=s.iterations
            )
            test = []
            for judge in world.tests(3, "complete"):
                learner = automata.product(judge.mdp, task)
                policy = transfer_policy(model.policy(learner), learner, judge)
                test.append(task_performance(judge, policy)[1])
            scores.append(float(np.mean(test)))
        mean, half = mean_ci95(scores)
        results[str(n)] = {"mean": mean, "ci95": half, "values": scores}
    return {"results": results, "clauses": clauses}
