"""Hand-solved MDPs and tasks shared by the product, evaluation and demonstration tests."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from automata.dfa import DFA
from automata.guards import Guard
from automata.mdp import FiniteMDP


def a_then_b() -> DFA:
    """``a`` before ``b``; ``b`` first is a failure.

    q0 --a--> q1 --b--> q2 (accepting), q0 --b & !a--> q3 (trap); otherwise stay.
    """
    a, b = Guard.atom("a"), Guard.atom("b")
    return DFA.from_table(
        [{a: 1, b & ~a: 3, "else": 0}, {b: 2, "else": 1}, {"else": 2}, {"else": 3}],
        accepting=[2],
        atoms=["a", "b"],
    )


def three_state_mdp(initial: tuple[float, float, float] = (1.0, 0.0, 0.0)) -> FiniteMDP:
    """Deterministic, 3 states, 2 actions; labels s0 {}, s1 {a}, s2 {b}.

    s0: a0 -> s1, a1 -> s2
    s1: a0 -> s0, a1 -> s2
    s2: a0 -> s2, a1 -> s0
    """
    P = np.zeros((3, 2, 3))
    P[0, 0, 1] = P[0, 1, 2] = 1.0
    P[1, 0, 0] = P[1, 1, 2] = 1.0
    P[2, 0, 2] = P[2, 1, 0] = 1.0
    return FiniteMDP.from_dense(P, initial, [None, "a", "b"], gamma=0.9)


def four_state_mdp() -> FiniteMDP:
    """One action, stochastic; labels s0 {}, s1 {a}, s2 {}, s3 {b}; rho = s0.

    s0 -> s1 (0.5) | s2 (0.5)
    s1 -> s3 (1)
    s2 -> s3 (0.3) | s0 (0.7)
    s3 -> s3 (1)
    With a_then_b: y(s0, q0) = 0.5 * 1 + 0.5 * 0.7 * y(s0, q0)  =>  10/13.
    """
    P = np.zeros((4, 1, 4))
    P[0, 0, [1, 2]] = 0.5
    P[1, 0, 3] = 1.0
    P[2, 0, [3, 0]] = [0.3, 0.7]
    P[3, 0, 3] = 1.0
    return FiniteMDP.from_dense(P, [1, 0, 0, 0], [None, "a", None, "b"], gamma=0.9)


@dataclass(frozen=True)
class EventTask:
    """A task-like object: MDP event names mapped to atoms through a labeling table."""

    dfa: DFA
    labeling: dict[str, frozenset[str]]

    def letter(self, mdp_label: frozenset[str]) -> frozenset[str]:
        atoms: set[str] = set()
        for name in mdp_label:
            atoms |= self.labeling.get(name, {name})
        return self.dfa.letter(atoms)


def random_mdp(rng: np.random.Generator, S: int, A: int, atoms: list[str]) -> FiniteMDP:
    """A random sparse MDP: each (s, a) has 1-3 successors; random labels over ``atoms``."""
    rows, cols, probs = [], [], []
    for r in range(S * A):
        k = int(rng.integers(1, min(4, S + 1)))
        nxt = rng.choice(S, size=k, replace=False)
        p = rng.dirichlet(np.ones(k))
        rows += [r] * k
        cols += nxt.tolist()
        probs += p.tolist()
    matrix = sp.csr_matrix((probs, (rows, cols)), shape=(S * A, S))
    labels = [frozenset(a for a in atoms if rng.random() < 0.2) for _ in range(S)]
    rho = np.zeros(S)
    support = rng.choice(S, size=min(2, S), replace=False)
    rho[support] = rng.dirichlet(np.ones(support.size))
    return FiniteMDP(S, A, matrix, rho, tuple(labels), 0.9)


def random_dfa(rng: np.random.Generator, Q: int, atoms: list[str]) -> DFA:
    """A random complete DFA over 2^atoms with random accepting states (state Q-1 a sink)."""
    letters = [
        frozenset(a for i, a in enumerate(atoms) if m >> i & 1) for m in range(2 ** len(atoms))
    ]
    table: list[dict[frozenset[str] | str, int]] = [
        {letter: int(rng.integers(Q)) for letter in letters} for _ in range(Q - 1)
    ]
    table.append({"else": Q - 1})
    accepting = [q for q in range(Q - 1) if rng.random() < 0.3] or [Q - 2]
    return DFA.from_table(table, accepting=accepting, atoms=atoms)


def naive_product(mdp: FiniteMDP, dfa: DFA) -> dict[tuple[int, int], dict[int, dict]]:
    """Reference product by plain Python BFS: ``{(s, q): {a: {(s', q'): p}}}``."""
    dense = mdp.to_dense()
    stop = set(dfa.accepting) | set(dfa.traps)
    start = {
        (int(s), dfa.step(dfa.initial, mdp.labels[s])) for s in np.flatnonzero(mdp.initial > 0)
    }
    out: dict[tuple[int, int], dict[int, dict]] = {}
    queue = deque(sorted(start))
    seen = set(start)
    while queue:
        s, q = queue.popleft()
        rows: dict[int, dict] = {}
        for a in range(mdp.num_actions):
            if q in stop:
                rows[a] = {(s, q): 1.0}
                continue
            row = {}
            for s2 in np.flatnonzero(dense[s, a] > 0):
                x2 = (int(s2), dfa.step(q, mdp.labels[s2]))
                row[x2] = float(dense[s, a, s2])
                if x2 not in seen:
                    seen.add(x2)
                    queue.append(x2)
            rows[a] = row
        out[(int(s), int(q))] = rows
    return out
