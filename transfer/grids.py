"""A labelled grid with slippery moves: the transfer suite's stochastic family.

Description:
    A rows × cols grid whose cells carry at most one label (an atom name) each;
    the rest are empty. The agent moves up, down, left or right; with probability
    ``slip`` the move goes to one of the two perpendicular directions instead (each
    half of ``slip``). A move off the grid leaves the agent where it is.

Observation:
    ``"window"`` (default): the one-hot labels of the k×k cells centred on the
    agent, one channel per atom plus one for "outside the grid", shape
    ``(len(atoms) + 1, k, k)``; an empty cell is all zeros. This is what a reward
    can transfer with: it describes what is *around* the agent, which means the
    same on every layout. ``"cell"``: the one-hot index of the cell (a feature that
    names *where* the agent is, whose meaning changes with the layout; kept to show
    what fails to transfer).

Start:
    ρ is uniform over the empty cells.

Layouts:
    :func:`random_layout` places one cell per goal atom and ``hazards`` cells of the
    hazard atom at random, such that every empty cell has a hazard-free path to
    each goal cell (so the task is possible from every start).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from automata.mdp import FiniteMDP

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""Row and column offsets of the actions up, down, left, right."""

ACTION_NAMES = ("up", "down", "left", "right")
PERPENDICULAR = ((2, 3), (2, 3), (0, 1), (0, 1))
"""The two actions a move slips into."""


@dataclass(frozen=True)
class LabelledGrid:
    """A grid whose cells carry at most one atom each, with slippery moves.

    Attributes:
        cells: ``cells[r][c]`` the atom on that cell, or None.
        atoms: the atoms a window feature has a channel for, in order (every label
            of ``cells`` must be one of them).
        slip: the probability a move goes sideways, in [0, 1).
    """

    cells: tuple[tuple[str | None, ...], ...]
    atoms: tuple[str, ...]
    slip: float = 0.1

    def __post_init__(self) -> None:
        widths = {len(row) for row in self.cells}
        if not self.cells or len(widths) != 1 or 0 in widths:
            raise ValueError("cells must be a non-empty rectangle of rows")
        unknown = {c for row in self.cells for c in row if c is not None} - set(self.atoms)
        if unknown:
            raise ValueError(f"cells carry labels that are not atoms: {sorted(unknown)}")
        if not 0 <= self.slip < 1:
            raise ValueError(f"slip must lie in [0, 1); got {self.slip}")

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.cells), len(self.cells[0])

    def _next(self, r: int, c: int, action: int) -> int:
        rows, cols = self.shape
        dr, dc = MOVES[action]
        nr, nc = r + dr, c + dc
        if not (0 <= nr < rows and 0 <= nc < cols):
            nr, nc = r, c
        return nr * cols + nc

    def transitions(self) -> np.ndarray:
        """``P[s, a, s']``, dense, shape (S, 4, S)."""
        rows, cols = self.shape
        n = rows * cols
        P = np.zeros((n, len(MOVES), n))
        for s in range(n):
            r, c = divmod(s, cols)
            for a in range(len(MOVES)):
                P[s, a, self._next(r, c, a)] += 1.0 - self.slip
                for side in PERPENDICULAR[a]:
                    P[s, a, self._next(r, c, side)] += self.slip / 2
        return P

    def window_features(self, k: int = 3) -> np.ndarray:
        """One-hot labels of each cell's k×k window, shape (S, (len(atoms) + 1)·k·k)."""
        if k < 1 or k % 2 == 0:
            raise ValueError(f"the window size k must be an odd positive integer; got {k}")
        rows, cols = self.shape
        half = k // 2
        channels = len(self.atoms) + 1
        padded = np.zeros((rows + 2 * half, cols + 2 * half, channels))
        padded[:, :, -1] = 1.0  # outside the grid
        padded[half : half + rows, half : half + cols, -1] = 0.0
        index = {a: i for i, a in enumerate(self.atoms)}
        for r, row in enumerate(self.cells):
            for c, atom in enumerate(row):
                if atom is not None:
                    padded[half + r, half + c, index[atom]] = 1.0
        windows = np.empty((rows, cols, channels, k, k))
        for dr in range(k):
            for dc in range(k):
                windows[:, :, :, dr, dc] = padded[dr : dr + rows, dc : dc + cols]
        return windows.reshape(rows * cols, channels * k * k)

    def to_mdp(self, *, features: str = "window", k: int = 3, gamma: float = 0.95) -> FiniteMDP:
        """This grid as an ``automata.FiniteMDP`` (see the module docstring).

        Args:
            features: ``"window"`` (k×k label window) or ``"cell"`` (one-hot cell index).
            k: the window size for ``"window"``.
            gamma: the discount factor.
        """
        from automata.mdp import FiniteMDP

        rows, cols = self.shape
        labels = [set() if a is None else {a} for row in self.cells for a in row]
        empty = np.array([not lab for lab in labels], dtype=np.float64)
        if features == "window":
            feats = self.window_features(k)
            shape: tuple[int, ...] = (len(self.atoms) + 1, k, k)
        elif features == "cell":
            feats, shape = np.eye(rows * cols), (1, rows, cols)
        else:
            raise ValueError(f"features must be 'window' or 'cell', not {features!r}")
        return FiniteMDP.from_dense(
            self.transitions(),
            empty / empty.sum(),
            labels,
            gamma=gamma,
            features=feats,
            feature_shape=shape,
            state_names=[f"({r},{c})" for r in range(rows) for c in range(cols)],
            action_names=list(ACTION_NAMES),
        )


def _reachable(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Cells connected to ``source`` through ``free`` cells (4-neighbourhood)."""
    rows, cols = free.shape
    seen = np.zeros_like(free)
    seen[source] = True
    queue = deque([source])
    while queue:
        r, c = queue.popleft()
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                queue.append((nr, nc))
    return seen


def random_layout(
    rng: np.random.Generator,
    shape: tuple[int, int],
    goals: Sequence[str],
    hazard: str,
    hazards: int,
    *,
    slip: float = 0.1,
    attempts: int = 1000,
) -> LabelledGrid:
    """A random layout: one cell per goal atom, ``hazards`` hazard cells, the rest empty.

    Every non-hazard cell reaches every goal cell without crossing a hazard.

    Raises:
        ValueError: when no such layout was found in ``attempts`` draws.
    """
    rows, cols = shape
    count = len(goals) + hazards
    if count >= rows * cols:
        raise ValueError(f"{count} labelled cells do not fit a {rows}×{cols} grid")
    for _ in range(attempts):
        chosen = rng.choice(rows * cols, size=count, replace=False)
        grid: list[list[str | None]] = [[None] * cols for _ in range(rows)]
        for atom, s in zip([*goals, *[hazard] * hazards], chosen, strict=True):
            grid[s // cols][s % cols] = atom
        free = np.array([[a != hazard for a in row] for row in grid])
        first = divmod(int(chosen[0]), cols)
        if _reachable(free, first)[free].all():
            return LabelledGrid(tuple(tuple(row) for row in grid), (*goals, hazard), slip=slip)
    raise ValueError(f"no layout with connected free cells in {attempts} draws")
