"""Fig. 7's row "incomplete DFA + inferred clauses" (issue 13): which task the row learns on.

For each demonstration count and repetition :func:`gridworld.experiments.run_fig7`
takes the same demonstrations as its other rows (``World.demos(n, r)``), asks
:func:`inferred_task` for the incomplete task refined by the clauses
:func:`irl.infer_clauses` infers from them on the training grid (the incomplete
task itself when nothing is proposed), trains TODIRL on it and scores its policy
on the test grids with the complete task, exactly as the incomplete-DFA row is
scored.
"""

from __future__ import annotations

from typing import Any

__all__ = ["INFERRED", "inferred_task"]

INFERRED = "incomplete DFA + inferred clauses"
"""The row's name in Fig. 7's results."""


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


def inferred_task(
    mdp: Any, incomplete: Any, demos: Any, *, max_clauses: int = 3
) -> tuple[Any, list[str]]:
    """The incomplete task refined by the top clauses inferred from the demonstrations.

    Args:
        mdp: the training grid's ``FiniteMDP`` (the demonstrations' MDP).
        incomplete: the incomplete ``spec.Task``.
        demos: the training demonstrations (``irl.Demonstrations``).
        max_clauses: the most clauses :func:`irl.infer_clauses` adds.

    Returns:
        ``(task, clauses)``: the top refinement with success absorbing
        (:func:`_success_absorbs`) and its clauses' texts, or the incomplete task and
        ``[]`` when nothing scores above the threshold.
    """
    from irl.infer import infer_clauses

    found = infer_clauses(mdp, incomplete, demos, max_clauses=max_clauses)
    if not found:
        return incomplete, []
    return _success_absorbs(found[0].task), list(found[0].clauses)
