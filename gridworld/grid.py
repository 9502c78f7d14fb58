"""The temporal grid-world of the seed (§3.5): coloured cells, derived categories, moves.

Description:
    A rectangular grid of coloured cells. Each cell has one of five colours
    (red, yellow, white, purple, black) and belongs to a *category* derived from
    the colours of its 3×3 neighbourhood, exactly as the seed defines them:

    * ``O1`` (important object 1): 5 red cells and 4 black cells,
    * ``O2``: 5 yellow and 4 black, ``O3``: 5 white and 4 black,
    * ``OB`` (obstacle): 9 black cells,
    * distractor: any other cell.

    A cell on the border of the grid has fewer than 9 cells in its 3×3
    neighbourhood, so it can never have "5 + 4" or "9" of anything: it is a
    distractor (we read the seed's counts literally; no padding is counted).

Action Space:
    ``Discrete(4)``: 0 = up (row − 1), 1 = down (row + 1), 2 = left (column − 1),
    3 = right (column + 1). Moves are deterministic; a move off the grid leaves
    the agent where it is.

Observation Space:
    The one-hot colours of the k×k neighbourhood centred on the agent
    (k = 3 by default, odd), as an array of shape ``(5, k, k)`` (colour channel,
    row offset, column offset) flattened in C order. A position outside the grid
    is encoded as all five channels zero.

Rewards:
    None here: the grid-world is a reward-free MDP. The ground-truth reward of the
    experiments is :class:`irl.ground_truth.StageCostReward`.

Episode End:
    Not defined by the grid itself: the task DFA's accepting state (success) and
    trap state (failure) are absorbing in the product MDP (see ``automata.product``).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from automata.mdp import FiniteMDP

Cell = tuple[int, int]
"""A cell as (row, column), 0-based — the seed's (vertical index, horizontal index)."""


class Colour(enum.IntEnum):
    """The five cell colours; the value is the colour's one-hot channel."""

    RED = 0
    YELLOW = 1
    WHITE = 2
    PURPLE = 3
    BLACK = 4


class Category(enum.IntEnum):
    """The category of a cell, derived from its 3×3 neighbourhood."""

    O1 = 0
    O2 = 1
    O3 = 2
    OB = 3
    DISTRACTOR = 4

    @property
    def atom(self) -> str | None:
        """The task atom this category emits (``None`` for a distractor)."""
        return None if self is Category.DISTRACTOR else self.name


COLOUR_NAMES: tuple[str, ...] = tuple(c.name.lower() for c in Colour)
"""``("red", "yellow", "white", "purple", "black")``, in channel order."""

ACTION_NAMES: tuple[str, ...] = ("up", "down", "left", "right")
MOVES: tuple[Cell, ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""Row and column offset of each action, indexed like ``ACTION_NAMES``."""

OBJECT_COLOUR: dict[Category, Colour] = {
    Category.O1: Colour.RED,
    Category.O2: Colour.YELLOW,
    Category.O3: Colour.WHITE,
}
"""The colour of the five non-black cells of each important object's pattern."""


def derive_categories(colours: np.ndarray) -> np.ndarray:
    """Derive every cell's category from the colours of its 3×3 neighbourhood.

    Args:
        colours: int array, shape (H, W), values ``Colour``.

    Returns:
        int8 array, shape (H, W), values ``Category``. Border cells are distractors.
    """
    height, width = colours.shape
    categories = np.full((height, width), int(Category.DISTRACTOR), dtype=np.int8)
    if height < 3 or width < 3:
        return categories
    onehot = np.eye(len(Colour), dtype=np.int64)[colours]  # (H, W, 5)
    # counts[r, c, colour] over the 3×3 window centred on interior cell (r+1, c+1)
    counts = sum(
        onehot[dr : height - 2 + dr, dc : width - 2 + dc] for dr in range(3) for dc in range(3)
    )
    black = counts[..., Colour.BLACK]
    interior = categories[1:-1, 1:-1]
    interior[black == 9] = Category.OB
    for category, colour in OBJECT_COLOUR.items():
        interior[(black == 4) & (counts[..., colour] == 5)] = category
    return categories


def _parse_colours(colors: Sequence[Sequence[str]] | np.ndarray) -> np.ndarray:
    """Turn rows of colour names into an int array, raising ``ValueError`` on bad input."""
    rows = list(colors)
    if not rows:
        raise ValueError("a grid needs at least one row; got no rows")
    width = None
    out: list[list[int]] = []
    for r, row in enumerate(rows):
        if isinstance(row, str):
            raise ValueError(f"row {r} is the string {row!r}; expected a list of colour names")
        names = list(row)
        if not names:
            raise ValueError(f"row {r} is empty; every row needs at least one cell")
        if width is None:
            width = len(names)
        elif len(names) != width:
            raise ValueError(f"ragged grid: row 0 has {width} cells, row {r} has {len(names)}")
        parsed = []
        for c, name in enumerate(names):
            key = str(name).strip().lower()
            if key not in COLOUR_NAMES:
                raise ValueError(
                    f"unknown colour {name!r} at (row {r}, column {c}); "
                    f"expected one of {', '.join(COLOUR_NAMES)}"
                )
            parsed.append(COLOUR_NAMES.index(key))
        out.append(parsed)
    return np.asarray(out, dtype=np.int8)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, copy=True)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class TemporalGridWorld:
    """A temporal grid-world: the colours of its cells and the categories they imply.

    Build one with :meth:`from_colors` (or the layouts in :mod:`gridworld.layouts`).
    States are numbered row-major: state ``s = row * width + column``.

    Attributes:
        colours: int8 array, shape (H, W), read-only; ``colours[r, c]`` is a ``Colour``.
        categories: int8 array, shape (H, W), read-only; derived, a ``Category`` per cell.
    """

    colours: np.ndarray
    categories: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        colours = np.asarray(self.colours)
        if colours.ndim != 2 or colours.size == 0:
            raise ValueError(f"colours must be a non-empty 2-D array; got shape {colours.shape}")
        if not np.issubdtype(colours.dtype, np.integer):
            raise ValueError(f"colours must be integer Colour values; got dtype {colours.dtype}")
        if colours.min() < 0 or colours.max() >= len(Colour):
            raise ValueError(f"colour values must lie in 0..{len(Colour) - 1}")
        colours = _readonly(colours.astype(np.int8))
        object.__setattr__(self, "colours", colours)
        object.__setattr__(self, "categories", _readonly(derive_categories(colours)))

    @classmethod
    def from_colors(cls, colors: Sequence[Sequence[str]] | np.ndarray) -> TemporalGridWorld:
        """Build a grid from rows of colour names (rows first), deriving the categories.

        Args:
            colors: a 2-D list (or array) of ``"red"``, ``"yellow"``, ``"white"``,
                ``"purple"``, ``"black"`` (case-insensitive); ``colors[row][column]``.

        Returns:
            The grid-world.

        Raises:
            ValueError: no rows, an empty or ragged row, or an unknown colour name
                (the message names the cell).

        Example:
            >>> g = TemporalGridWorld.from_colors([["black"] * 3] * 3)
            >>> g.category((1, 1)).name, g.category((0, 0)).name
            ('OB', 'DISTRACTOR')
        """
        return cls(_parse_colours(colors))

    # --- geometry -----------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width)."""
        return (int(self.colours.shape[0]), int(self.colours.shape[1]))

    @property
    def num_states(self) -> int:
        """Number of cells, H · W."""
        return int(self.colours.size)

    def state(self, cell: Cell) -> int:
        """The state index of ``cell`` (row-major), raising ``ValueError`` off the grid."""
        r, c = cell
        height, width = self.shape
        if not (0 <= r < height and 0 <= c < width):
            raise ValueError(f"cell {cell} is off the {height}×{width} grid")
        return int(r) * width + int(c)

    def cell(self, state: int) -> Cell:
        """The (row, column) of a state index."""
        if not 0 <= state < self.num_states:
            raise ValueError(f"state {state} is not in 0..{self.num_states - 1}")
        return divmod(int(state), self.shape[1])

    def step(self, cell: Cell, action: int) -> Cell:
        """The cell reached from ``cell`` by ``action`` (a move off the grid stays put)."""
        if not 0 <= action < len(MOVES):
            raise ValueError(f"action {action} is not in 0..{len(MOVES) - 1} ({ACTION_NAMES})")
        height, width = self.shape
        r, c = cell[0] + MOVES[action][0], cell[1] + MOVES[action][1]
        return (r, c) if 0 <= r < height and 0 <= c < width else (cell[0], cell[1])

    def next_states(self) -> np.ndarray:
        """Successor of every (state, action): int64 array, shape (S, 4), ``[s, a] -> s'``."""
        height, width = self.shape
        rows, cols = np.divmod(np.arange(self.num_states), width)
        out = np.empty((self.num_states, len(MOVES)), dtype=np.int64)
        for a, (dr, dc) in enumerate(MOVES):
            r, c = rows + dr, cols + dc
            inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
            out[:, a] = np.where(inside, r * width + c, rows * width + cols)
        return out

    # --- categories and labels ----------------------------------------------------------

    def category(self, cell: Cell) -> Category:
        """The category of ``cell``."""
        return Category(int(self.categories[cell[0], cell[1]]))

    def cells(self, category: Category) -> list[Cell]:
        """All cells of one category, in row-major order."""
        rows, cols = np.nonzero(self.categories == int(category))
        return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]

    def labels(self) -> tuple[frozenset[str], ...]:
        """The labeling η: each state's label, ``{"O1"}``…``{"OB"}`` or ``{}`` (row-major)."""
        names = [frozenset() if c.atom is None else frozenset({c.atom}) for c in Category]
        return tuple(names[int(k)] for k in self.categories.ravel())

    # --- observations -------------------------------------------------------------------

    def features(self, k: int = 3) -> np.ndarray:
        """One-hot colours of every state's k×k neighbourhood.

        Args:
            k: odd window size (3 for the seed's reward input, 5 for its ablation).

        Returns:
            float64 array, shape (S, 5·k·k); row s reshapes to (5, k, k) =
            (colour channel, row offset + k//2, column offset + k//2). Positions
            outside the grid have all channels zero.
        """
        if not isinstance(k, int) or k < 1 or k % 2 == 0:
            raise ValueError(f"the neighbourhood size k must be an odd positive integer; got {k!r}")
        height, width = self.shape
        half = k // 2
        onehot = np.zeros((height + 2 * half, width + 2 * half, len(Colour)))
        onehot[half : half + height, half : half + width] = np.eye(len(Colour))[self.colours]
        windows = np.empty((height, width, len(Colour), k, k))
        for dr in range(k):
            for dc in range(k):
                windows[:, :, :, dr, dc] = onehot[dr : dr + height, dc : dc + width]
        return windows.reshape(self.num_states, len(Colour) * k * k)

    # --- as an MDP ----------------------------------------------------------------------

    def initial_distribution(self) -> np.ndarray:
        """ρ: uniform over the distractor cells (shape (S,)); see ``docs/gridworld.md``."""
        mask = (self.categories == int(Category.DISTRACTOR)).ravel().astype(np.float64)
        if mask.sum() == 0:
            raise ValueError("the grid has no distractor cell to start from")
        return mask / mask.sum()

    def to_mdp(self, k: int = 3, *, gamma: float = 0.95) -> FiniteMDP:
        """This grid as a reward-free ``automata.FiniteMDP``.

        Args:
            k: the observation window (features are ``features(k)``,
                ``feature_shape = (5, k, k)``).
            gamma: the discount factor γ.

        Returns:
            A ``FiniteMDP`` with S = H·W states (row-major), 4 deterministic actions,
            ρ uniform over the distractor cells, labels from :meth:`labels`.
        """
        import scipy.sparse as sp

        from automata.mdp import FiniteMDP

        nxt = self.next_states()
        num_s, num_a = nxt.shape
        transitions = sp.csr_matrix(
            (np.ones(num_s * num_a), (np.arange(num_s * num_a), nxt.ravel())),
            shape=(num_s * num_a, num_s),
        )
        height, width = self.shape
        return FiniteMDP(
            num_states=num_s,
            num_actions=num_a,
            transitions=transitions,
            initial=self.initial_distribution(),
            labels=self.labels(),
            gamma=gamma,
            features=self.features(k),
            feature_shape=(len(Colour), k, k),
            state_names=tuple(f"({r},{c})" for r in range(height) for c in range(width)),
            action_names=ACTION_NAMES,
        )

    def colour_names(self) -> list[list[str]]:
        """The grid as rows of colour names (the inverse of :meth:`from_colors`)."""
        return [[COLOUR_NAMES[int(v)] for v in row] for row in self.colours]
