"""Moving policies and demonstrations between products of one grid with two task DFAs,
and the statistics the experiments report.

The incomplete-DFA agent of Fig. 7b learns on the product with the incomplete
DFA, but its task performance is judged against the *complete* task (an
obstacle is a failure): its policy is carried over state by state, through the
DFA states that the two automata reach together on the same trace.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np


def _letters(dfa: Any) -> list[frozenset[str]]:
    if dfa.exclusive:
        return [frozenset()] + [frozenset({a}) for a in dfa.atoms]
    atoms = list(dfa.atoms)
    return [
        frozenset(a for i, a in enumerate(atoms) if mask >> i & 1)
        for mask in range(1 << len(atoms))
    ]


def dfa_state_map(dst: Any, src: Any) -> dict[int, int]:
    """For each state of ``dst`` outside its traps, the one ``src`` state it pairs with.

    Runs both DFAs together over every letter from their initial states.

    Args:
        dst: an ``automata.dfa.DFA``.
        src: an ``automata.dfa.DFA`` over the same atoms.

    Returns:
        ``{q_dst: q_src}`` for every reachable non-trap state of ``dst``.

    Raises:
        ValueError: the atoms differ, or some ``dst`` state pairs with two ``src``
            states (then no policy of ``src`` can be carried over state by state).
    """
    if tuple(dst.atoms) != tuple(src.atoms):
        raise ValueError(f"the DFAs have different atoms: {dst.atoms} and {src.atoms}")
    letters = _letters(dst)
    start = (dst.initial, src.initial)
    seen = {start}
    queue = deque([start])
    mapping: dict[int, int] = {}
    traps = dst.traps
    while queue:
        qd, qs = queue.popleft()
        if qd not in traps and mapping.setdefault(qd, qs) != qs:
            raise ValueError(
                f"state {qd} of the first DFA pairs with states "
                f"{mapping[qd]} and {qs} of the second"
            )
        for letter in letters:
            pair = (dst.step(qd, letter), src.step(qs, letter))
            if pair not in seen:
                seen.add(pair)
                queue.append(pair)
    return mapping


def transfer_policy(policy: np.ndarray, src: Any, dst: Any) -> np.ndarray:
    """Carry a policy on product ``src`` over to product ``dst`` (same MDP states).

    Args:
        policy: (N_src, A) action probabilities on ``src``.
        src: a product of an MDP with a task DFA.
        dst: a product of the same MDP with another task DFA.

    Returns:
        (N_dst, A): on each non-absorbing ``dst`` state (s, q) the ``src`` policy at
        (s, q_src) with q_src from :func:`dfa_state_map`; uniform elsewhere.

    Raises:
        ValueError: a ``dst`` state whose counterpart is not in ``src``.
    """
    mapping = dfa_state_map(dst.dfa, src.dfa)
    out = np.full((dst.num_states, dst.num_actions), 1.0 / dst.num_actions)
    states = np.asarray(dst.states)
    for x in np.flatnonzero(~np.asarray(dst.absorbing)):
        s, q = int(states[x, 0]), int(states[x, 1])
        y = src.index_of(s, mapping[q])
        if y is None:
            raise ValueError(
                f"product state (s={s}, q={q}) has no counterpart "
                f"(s={s}, q={mapping[q]}) in the source product"
            )
        out[x] = policy[y]
    return out


def relabel_demonstrations(demos: Any, mdp: Any, task: Any) -> Any:
    """The same MDP trajectories with the DFA states of another task.

    q_0 = δ(q_init, L(s_0)), q_{t+1} = δ(q_t, L(s_{t+1})) (docs/semantics.md, Semantics 1).

    Args:
        demos: ``irl.Demonstrations``.
        mdp: the ``FiniteMDP`` whose labels the states carry.
        task: a Task (``.dfa``, ``.letter``) or a bare DFA.
    """
    from irl.demos import Demonstrations

    dfa = getattr(task, "dfa", task)
    letter = task.letter
    letters = [letter(label) for label in mdp.labels]
    dfa_states = []
    for states in demos.mdp_states:
        q = dfa.initial
        run = []
        for s in states:
            q = dfa.step(q, letters[int(s)])
            run.append(q)
        dfa_states.append(np.asarray(run, dtype=np.int64))
    return Demonstrations(tuple(demos.mdp_states), tuple(dfa_states), tuple(demos.actions))


def mean_ci95(values: Any) -> tuple[float, float | None]:
    """Mean and the half-width of a 95 % Student-t confidence interval (None for one value)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        raise ValueError("no values to average")
    mean = float(values.mean())
    if values.size < 2:
        return mean, None
    from scipy import stats

    half = float(stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size))
    return mean, half
