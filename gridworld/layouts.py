"""The seed's training grid (Fig. 5a) and random test grids with the same objects.

Every layout is drawn by placing 3×3 *patterns* on a random background and then
checked: the categories that :func:`gridworld.grid.derive_categories` derives
from the colours must be exactly the placed ones (no accidental object or
obstacle), and the task must be doable from every start cell.

Patterns (``docs/gridworld.md`` says why):

* important object ``Oi`` at (r, c): a plus of its colour — the cell and its four
  orthogonal neighbours — with the four diagonal cells black (5 + 4);
* obstacle ``OB`` at (r, c): the 3×3 block around it black (9).

The background (everything else) is drawn i.i.d. from ``BACKGROUND`` (seeded).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from functools import cache

import numpy as np

from automata.errors import TodirlError
from gridworld.grid import OBJECT_COLOUR, Category, Cell, Colour, TemporalGridWorld

GRID_SIZE: tuple[int, int] = (12, 12)
"""The seed's product has 720 states = 12·12 cells × 5 DFA states."""

TRAINING_OBJECTS: Mapping[Category, Cell] = {
    Category.O1: (1, 7),
    Category.O2: (7, 1),
    Category.O3: (10, 10),
}
TRAINING_OBSTACLES: tuple[Cell, ...] = ((4, 4), (4, 5), (4, 6), (4, 7), (10, 7))
"""The seed's Fig. 5a, (row, column) = (vertical index, horizontal index)."""

BACKGROUND: Mapping[Colour, float] = {
    Colour.RED: 0.2,
    Colour.YELLOW: 0.2,
    Colour.WHITE: 0.2,
    Colour.PURPLE: 0.34,
    Colour.BLACK: 0.06,
}
"""Colour probabilities of distractor (background) cells."""

TRAINING_BACKGROUND_SEED = 0
"""The training grid's background is the first seed from this one that passes the checks."""

_PLUS = ((-1, 0), (0, -1), (0, 0), (0, 1), (1, 0))
_DIAGONALS = ((-1, -1), (-1, 1), (1, -1), (1, 1))


class GridLayoutError(TodirlError, ValueError):
    """Placed objects and obstacles that do not give the intended categories.

    (A product that does not fit a trained model's feature layout is another mistake:
    :class:`irl.models.LayoutError`.)
    """


def window(cell: Cell) -> list[Cell]:
    """The 9 cells of the 3×3 neighbourhood of ``cell``."""
    r, c = cell
    return [(r + dr, c + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]


def paint(
    background: np.ndarray,
    objects: Mapping[Category, Cell],
    obstacles: Iterable[Cell],
) -> TemporalGridWorld:
    """Paint object and obstacle patterns over a background and check the result.

    Args:
        background: int array (H, W) of ``Colour`` values; not modified.
        objects: the centre cell of O1, O2 and O3.
        obstacles: the OB cells; their 3×3 blocks are painted black.

    Returns:
        The grid, whose derived categories are exactly the placed ones.

    Raises:
        GridLayoutError: a pattern off the interior, object patterns overlapping each
            other or an obstacle block, or a derived category set that differs
            from the placed one (an accidental object or obstacle), naming the cells.
    """
    colours = np.array(background, dtype=np.int8, copy=True)
    height, width = colours.shape
    obstacles = tuple(obstacles)
    for cell in (*objects.values(), *obstacles):
        if not (1 <= cell[0] < height - 1 and 1 <= cell[1] < width - 1):
            raise GridLayoutError(
                f"cell {cell} is not an interior cell of the {height}×{width} grid"
            )
    used: set[Cell] = {c for ob in obstacles for c in window(ob)}
    for category, centre in objects.items():
        cells = set(window(centre))
        if cells & used:
            raise GridLayoutError(
                f"the pattern of {category.name} at {centre} overlaps another one"
            )
        used |= cells
    for ob in obstacles:
        for r, c in window(ob):
            colours[r, c] = Colour.BLACK
    for category, (r, c) in objects.items():
        for dr, dc in _PLUS:
            colours[r + dr, c + dc] = OBJECT_COLOUR[category]
        for dr, dc in _DIAGONALS:
            colours[r + dr, c + dc] = Colour.BLACK
    grid = TemporalGridWorld(colours)
    placed = {(cell, category) for category, cell in objects.items()}
    placed |= {(cell, Category.OB) for cell in obstacles}
    derived = {
        (cell, category)
        for category in (Category.O1, Category.O2, Category.O3, Category.OB)
        for cell in grid.cells(category)
    }
    if placed != derived:
        extra = sorted((c, k.name) for c, k in derived - placed)
        missing = sorted((c, k.name) for c, k in placed - derived)
        raise GridLayoutError(
            f"derived categories differ from the placed ones: extra {extra}, missing {missing}"
        )
    return grid


def _reach(grid: TemporalGridWorld, sources: Iterable[Cell], blocked: set[Cell]) -> set[Cell]:
    """Cells reachable from ``sources`` by moves that never enter ``blocked``."""
    seen = set(sources)
    queue = deque(seen)
    while queue:
        cell = queue.popleft()
        for a in range(4):
            nxt = grid.step(cell, a)
            if nxt not in seen and nxt not in blocked:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def is_solvable(grid: TemporalGridWorld) -> bool:
    """Whether the task "O1, O2, O3 in order, never OB" can be done from every start cell.

    A conservative check, independent of the task compiler: from every distractor
    cell there must be a path to O1, then from O1 to O2, then from O2 to O3, each
    avoiding every obstacle and every object other than the one it goes to. Under
    any reading of "in order" (an early visit of O2 ignored or fatal) such paths
    do the task, so the optimal L_φ of the product is 1.
    """
    targets = [grid.cells(k) for k in (Category.O1, Category.O2, Category.O3)]
    if any(len(t) != 1 for t in targets):
        return False
    special = {c for t in targets for c in t} | set(grid.cells(Category.OB))
    starts = grid.cells(Category.DISTRACTOR)
    stage_sources = [starts, targets[0], targets[1]]
    for sources, target in zip(stage_sources, targets, strict=True):
        blocked = special - set(target)
        for source in sources:
            if target[0] not in _reach(grid, [source], blocked - {source}):
                return False
    return True


def _background(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    colours = np.array([int(c) for c in BACKGROUND], dtype=np.int8)
    probs = np.array(list(BACKGROUND.values()))
    return rng.choice(colours, size=shape, p=probs / probs.sum()).astype(np.int8)


@cache
def training_grid() -> TemporalGridWorld:
    """The seed's training grid-world (Fig. 5a), 12×12.

    O1 = (1, 7), O2 = (7, 1), O3 = (10, 10), OB = {(4, 4), (4, 5), (4, 6), (4, 7),
    (10, 7)}; every other cell is a distractor. Deterministic: the background is
    drawn from the first seed ≥ ``TRAINING_BACKGROUND_SEED`` that passes the checks.
    """
    for seed in range(TRAINING_BACKGROUND_SEED, TRAINING_BACKGROUND_SEED + 1000):
        background = _background(np.random.default_rng(seed), GRID_SIZE)
        try:
            grid = paint(background, TRAINING_OBJECTS, TRAINING_OBSTACLES)
        except GridLayoutError:
            continue
        if is_solvable(grid):
            return grid
    raise GridLayoutError("no background seed gives a valid training grid")  # pragma: no cover


def _random_layout(
    rng: np.random.Generator, shape: tuple[int, int]
) -> tuple[dict[Category, Cell], list[Cell]]:
    """Random centres: an obstacle wall of 4 cells (either orientation), one single
    obstacle, and the three objects, all interior."""
    height, width = shape
    horizontal = bool(rng.integers(2))
    if horizontal:
        r, c = int(rng.integers(1, height - 1)), int(rng.integers(1, width - 4))
        wall = [(r, c + i) for i in range(4)]
    else:
        r, c = int(rng.integers(1, height - 4)), int(rng.integers(1, width - 1))
        wall = [(r + i, c) for i in range(4)]
    single = wall[0]
    while single in wall:
        single = (int(rng.integers(1, height - 1)), int(rng.integers(1, width - 1)))
    objects = {
        k: (int(rng.integers(1, height - 1)), int(rng.integers(1, width - 1)))
        for k in (Category.O1, Category.O2, Category.O3)
    }
    return objects, [*wall, single]


def random_test_grid(
    seed: int, *, shape: tuple[int, int] = GRID_SIZE, max_tries: int = 10_000
) -> TemporalGridWorld:
    """A random test grid-world: the training grid's objects and obstacles, placed anew.

    Same counts as the training grid (O1, O2, O3 once each; five OB cells: a wall
    of four in a row or column and one single), a fresh random background, and
    the same checks: derived categories equal the placed ones, and the task is
    doable from every distractor cell (:func:`is_solvable`). Layouts that fail are
    redrawn from the same generator, so the result depends on ``seed`` only.

    Args:
        seed: the random seed.
        shape: (height, width), at least 5×8.
        max_tries: layouts to try before giving up.

    Raises:
        GridLayoutError: no valid layout within ``max_tries``.
    """
    height, width = shape
    if height < 5 or width < 5:
        raise ValueError(f"a test grid needs at least 5×5 cells; got {height}×{width}")
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        objects, obstacles = _random_layout(rng, shape)
        background = _background(rng, shape)
        try:
            grid = paint(background, objects, obstacles)
        except GridLayoutError:
            continue
        if is_solvable(grid):
            return grid
    raise GridLayoutError(f"no valid random grid within {max_tries} tries (seed {seed})")
