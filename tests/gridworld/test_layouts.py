"""The training grid of Fig. 5a and the random test grids: placed == derived, solvable."""

from __future__ import annotations

import numpy as np
import pytest

from gridworld.grid import Category, Colour
from gridworld.layouts import (
    GridLayoutError,
    is_solvable,
    paint,
    random_test_grid,
    training_grid,
)
from gridworld.tasks import reference_dfa
from irl.ground_truth import distance_to_acceptance


def test_training_grid_has_the_seeds_cells() -> None:
    grid = training_grid()
    assert grid.shape == (12, 12)
    assert grid.cells(Category.O1) == [(1, 7)]
    assert grid.cells(Category.O2) == [(7, 1)]
    assert grid.cells(Category.O3) == [(10, 10)]
    assert grid.cells(Category.OB) == [(4, 4), (4, 5), (4, 6), (4, 7), (10, 7)]
    assert len(grid.cells(Category.DISTRACTOR)) == 144 - 8
    assert is_solvable(grid)
    # the object patterns: 5 of the colour, 4 black
    window = grid.colours[0:3, 6:9]
    assert (window == Colour.RED).sum() == 5 and (window == Colour.BLACK).sum() == 4


def test_training_grid_is_deterministic() -> None:
    training_grid.cache_clear()
    first = training_grid().colours.copy()
    training_grid.cache_clear()
    np.testing.assert_array_equal(first, training_grid().colours)


@pytest.mark.parametrize("seed", range(8))
def test_random_test_grids(seed: int) -> None:
    grid = random_test_grid(seed)
    for k in (Category.O1, Category.O2, Category.O3):
        assert len(grid.cells(k)) == 1
    assert len(grid.cells(Category.OB)) == 5
    assert is_solvable(grid)
    np.testing.assert_array_equal(grid.colours, random_test_grid(seed).colours)


@pytest.mark.slow
def test_random_grids_differ_between_seeds() -> None:
    layouts = {
        tuple(random_test_grid(s).cells(Category.O1))
        + tuple(random_test_grid(s).cells(Category.O3))
        for s in range(6)
    }
    assert len(layouts) > 3


def test_paint_rejects_an_accidental_obstacle() -> None:
    background = np.full((8, 8), int(Colour.PURPLE))
    # OB at (3,2) and (3,4): their blocks leave (3,3) with 9 black as well
    with pytest.raises(GridLayoutError, match=r"extra \[\(\(3, 3\), 'OB'\)\]"):
        paint(background, {}, [(3, 2), (3, 4)])


def test_paint_rejects_an_accidental_object() -> None:
    background = np.full((8, 8), int(Colour.PURPLE))
    # the obstacle block at (3, 5) is black on columns 4..6 of rows 2..4; with one more
    # black cell and five red ones, (3, 3) sees 5 red + 4 black: an accidental O1
    background[2, 2] = Colour.BLACK
    for cell in [(2, 3), (3, 2), (3, 3), (4, 2), (4, 3)]:
        background[cell] = Colour.RED
    with pytest.raises(GridLayoutError, match=r"extra \[\(\(3, 3\), 'O1'\)\]"):
        paint(background, {}, [(3, 5)])


def test_paint_rejects_overlap_and_border() -> None:
    background = np.full((8, 8), int(Colour.PURPLE))
    with pytest.raises(GridLayoutError, match="overlaps"):
        paint(background, {Category.O1: (2, 2), Category.O2: (3, 3)}, [])
    with pytest.raises(GridLayoutError, match="not an interior cell"):
        paint(background, {Category.O1: (0, 2)}, [])


def test_is_solvable_detects_an_enclosure() -> None:
    background = np.full((14, 14), int(Colour.PURPLE))
    # a ring of obstacles at Chebyshev distance 4 around O3 shuts it in (border cells are
    # never obstacles, so a straight wall cannot do it: the agent walks round on the border)
    ring = [(r, c) for r in range(1, 10) for c in range(1, 10) if max(abs(r - 5), abs(c - 5)) == 4]
    objects = {Category.O1: (12, 12), Category.O2: (12, 2), Category.O3: (5, 5)}
    grid = paint(background, objects, ring)
    assert len(grid.cells(Category.OB)) == 32
    assert not is_solvable(grid)
    # the same objects with a gap in the ring: solvable
    gap = {(4, 9), (5, 9), (6, 9)}
    assert is_solvable(paint(background, objects, [c for c in ring if c not in gap]))


def test_reference_dfa_distances() -> None:
    dfa = reference_dfa(complete=True)
    np.testing.assert_array_equal(distance_to_acceptance(dfa), [3, 2, 1, 0, np.inf])
    dfa = reference_dfa(complete=False)
    assert dfa.num_states == 4
    np.testing.assert_array_equal(distance_to_acceptance(dfa), [3, 2, 1, 0])
    assert dfa.run(["O2", "O1", "OB", "O3", "O2", "O3"]) == [0, 0, 1, 1, 1, 2, 3]
    assert reference_dfa().run(["O1", "OB", "O2"]) == [0, 1, 4, 4]


def optimal_success(grid) -> float:
    """max over policies of L_φ on the compiled task's product, by value iteration on
    y(x) = max_a Σ P(x'|x, a) y(x') from y = 1[success] (independent of is_solvable)."""
    from automata import product
    from gridworld.tasks import load_tasks

    p = product(grid.to_mdp(), load_tasks()["complete"])
    y = p.success.astype(float)
    live = ~p.absorbing
    for _ in range(400):
        y = np.where(live, (p.transitions @ y).reshape(p.num_states, 4).max(axis=1), y)
    return float(p.initial @ y)


def test_is_solvable_agrees_with_the_optimal_task_performance() -> None:
    for seed in (10_000, 10_001, 10_002):
        assert optimal_success(random_test_grid(seed)) == pytest.approx(1.0)
    assert optimal_success(training_grid()) == pytest.approx(1.0)
    background = np.full((14, 14), int(Colour.PURPLE))
    ring = [(r, c) for r in range(1, 10) for c in range(1, 10) if max(abs(r - 5), abs(c - 5)) == 4]
    objects = {Category.O1: (12, 12), Category.O2: (12, 2), Category.O3: (5, 5)}
    enclosed = paint(background, objects, ring)
    assert not is_solvable(enclosed)
    assert optimal_success(enclosed) == pytest.approx(0.0)
