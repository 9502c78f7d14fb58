"""Tiny hand-made products (raw arrays) for the engine's tests, independent of automata."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass
class TinyProduct:
    """The ProductMDP fields the engine reads, built directly from arrays."""

    transitions: sp.csr_matrix  # (N*A, N), row x*A + a
    num_actions: int
    absorbing: np.ndarray  # (N,) bool
    success: np.ndarray  # (N,) bool
    features: np.ndarray  # (N, d)
    states: np.ndarray  # (N, 2) = (s, q)
    num_dfa_states: int
    initial: np.ndarray | None = None  # None: all mass on state 0 (set in __post_init__)
    gamma: float = 0.9

    def __post_init__(self) -> None:
        if self.initial is None:
            self.initial = np.zeros(self.num_states)
            self.initial[0] = 1.0
        self.failure = self.absorbing & ~self.success

    @property
    def num_states(self) -> int:
        return self.transitions.shape[1]

    def dfa_onehot(self) -> np.ndarray:
        return np.eye(self.num_dfa_states)[self.states[:, 1]]


def chain(n: int = 6, *, slip: float = 0.1, seed: int = 0) -> TinyProduct:
    """A chain 0..n-1 with two actions (left, right) and slip; the last state is success
    (absorbing), state 0's left action falls into a failure state n (absorbing).

    The DFA has 3 states: 0 = running, 1 = success, 2 = failure.
    """
    rng = np.random.default_rng(seed)
    num = n + 1
    a = 2
    p = np.zeros((num * a, num))
    for x in range(n):
        left = n if x == 0 else x - 1
        right = x + 1
        p[x * a + 0, left] += 1 - slip
        p[x * a + 0, right if right < n else x] += slip
        p[x * a + 1, right] += 1 - slip
        p[x * a + 1, left] += slip
    for x in (n - 1, n):  # absorbing: self loops
        p[x * a : x * a + a] = 0
        p[x * a : x * a + a, x] = 1
    absorbing = np.zeros(num, bool)
    absorbing[[n - 1, n]] = True
    success = np.zeros(num, bool)
    success[n - 1] = True
    q = np.zeros(num, np.int64)
    q[n - 1] = 1
    q[n] = 2
    features = rng.normal(size=(num, 3))
    return TinyProduct(
        transitions=sp.csr_matrix(p),
        num_actions=a,
        absorbing=absorbing,
        success=success,
        features=features,
        states=np.stack([np.arange(num), q], axis=1),
        num_dfa_states=3,
    )


def random_product(n: int = 12, a: int = 3, *, seed: int = 0) -> TinyProduct:
    """A random sparse product with 2 absorbing states (one success, one failure)."""
    rng = np.random.default_rng(seed)
    p = np.zeros((n * a, n))
    for row in range(n * a):
        targets = rng.choice(n, size=3, replace=False)
        p[row, targets] = rng.dirichlet(np.ones(3))
    absorbing = np.zeros(n, bool)
    absorbing[[n - 2, n - 1]] = True
    for x in (n - 2, n - 1):
        p[x * a : x * a + a] = 0
        p[x * a : x * a + a, x] = 1
    success = np.zeros(n, bool)
    success[n - 2] = True
    q = rng.integers(0, 2, size=n)
    q[n - 2] = 2
    q[n - 1] = 3
    return TinyProduct(
        transitions=sp.csr_matrix(p),
        num_actions=a,
        absorbing=absorbing,
        success=success,
        features=rng.normal(size=(n, 4)),
        states=np.stack([np.arange(n), q], axis=1),
        num_dfa_states=4,
    )


def layered_product(layers: int = 3, width: int = 6, a: int = 3, *, seed: int = 0) -> TinyProduct:
    """A random product whose DFA only moves forward, as most tasks' do: ``layers``
    stages of ``width`` states each (every stage strongly connected: each action
    stays in it, mostly, or moves on to the next), then a success and a failure
    state (absorbing). The states are shuffled, so the stages are not contiguous.
    """
    rng = np.random.default_rng(seed)
    live = layers * width
    n = live + 2
    success, failure = live, live + 1
    p = np.zeros((n * a, n))
    for x in range(live):
        stage = x // width
        here = stage * width + rng.choice(width, size=2, replace=False)
        onward = success if stage == layers - 1 else (stage + 1) * width + rng.integers(width)
        for act in range(a):
            w = rng.dirichlet(np.ones(4))
            for target, weight in zip((*here, onward, failure), w, strict=True):
                p[x * a + act, target] += weight
        p[x * a, stage * width + (x + 1) % width] += 1.0  # a cycle through the stage
        p[x * a] /= p[x * a].sum()
    for x in (success, failure):
        p[x * a : x * a + a, x] = 1
    shuffle = rng.permutation(n)  # state x of the construction is state shuffle[x]
    rows = (shuffle[:, None] * a + np.arange(a)).reshape(-1)
    shuffled = np.zeros_like(p)
    shuffled[rows] = p @ np.eye(n)[shuffle]  # column y moves to shuffle[y]
    absorbing = np.zeros(n, bool)
    absorbing[shuffle[[success, failure]]] = True
    is_success = np.zeros(n, bool)
    is_success[shuffle[success]] = True
    q = np.empty(n, np.int64)
    q[shuffle] = np.concatenate([np.repeat(np.arange(layers), width), [layers, layers + 1]])
    return TinyProduct(
        transitions=sp.csr_matrix(shuffled),
        num_actions=a,
        absorbing=absorbing,
        success=is_success,
        features=rng.normal(size=(n, 4)),
        states=np.stack([np.arange(n), q], axis=1),
        num_dfa_states=layers + 2,
    )
