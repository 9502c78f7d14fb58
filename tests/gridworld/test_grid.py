"""TemporalGridWorld: colour parsing, the seed's category rule, moves, features, the MDP."""

from __future__ import annotations

import numpy as np
import pytest

from gridworld.grid import (
    ACTION_NAMES,
    COLOUR_NAMES,
    Category,
    Colour,
    TemporalGridWorld,
    derive_categories,
)

P, K, R, Y, W = "purple", "black", "red", "yellow", "white"


def embed(block: list[list[str]], size: int = 5) -> list[list[str]]:
    """A size×size purple grid with the 3×3 ``block`` around the centre cell."""
    rows = [[P] * size for _ in range(size)]
    mid = size // 2
    for dr in range(3):
        for dc in range(3):
            rows[mid - 1 + dr][mid - 1 + dc] = block[dr][dc]
    return rows


def brute_force_categories(colours: np.ndarray) -> np.ndarray:
    """The seed's rule written cell by cell, as a reference for the vectorised code."""
    height, width = colours.shape
    out = np.full((height, width), int(Category.DISTRACTOR))
    for r in range(1, height - 1):
        for c in range(1, width - 1):
            cells = [int(colours[r + i, c + j]) for i in (-1, 0, 1) for j in (-1, 0, 1)]
            black = cells.count(Colour.BLACK)
            if black == 9:
                out[r, c] = Category.OB
            for cat, col in (
                (Category.O1, Colour.RED),
                (Category.O2, Colour.YELLOW),
                (Category.O3, Colour.WHITE),
            ):
                if black == 4 and cells.count(col) == 5:
                    out[r, c] = cat
    return out


class TestFromColors:
    def test_names_round_trip(self) -> None:
        rows = [[R, Y, W], [P, K, "RED"]]
        grid = TemporalGridWorld.from_colors(rows)
        assert grid.shape == (2, 3)
        assert grid.colour_names() == [[R, Y, W], [P, K, R]]

    @pytest.mark.parametrize(
        ("rows", "message"),
        [
            ([], "no rows"),
            ([[]], "row 0 is empty"),
            ([[R, Y], [R]], "ragged grid: row 0 has 2 cells, row 1 has 1"),
            ([[R, "green"]], "unknown colour 'green' at \\(row 0, column 1\\)"),
            (["red"], "row 0 is the string"),
        ],
        ids=["no-rows", "empty-row", "ragged", "unknown-colour", "string-row"],
    )
    def test_bad_input_names_the_problem(self, rows: list, message: str) -> None:
        with pytest.raises(ValueError, match=message):
            TemporalGridWorld.from_colors(rows)

    def test_arrays_are_read_only(self) -> None:
        grid = TemporalGridWorld.from_colors([[K] * 3] * 3)
        with pytest.raises(ValueError):
            grid.colours[0, 0] = 0
        with pytest.raises(ValueError):
            grid.categories[1, 1] = 0


class TestCategories:
    @pytest.mark.parametrize(
        ("block", "expected"),
        [
            ([[K, R, K], [R, R, R], [K, R, K]], Category.O1),  # plus of red, black corners
            ([[R, K, R], [K, R, K], [R, K, R]], Category.O1),  # any 5 red + 4 black
            ([[K, Y, K], [Y, Y, Y], [K, Y, K]], Category.O2),
            ([[K, W, K], [W, W, W], [K, W, K]], Category.O3),
            ([[K, K, K], [K, K, K], [K, K, K]], Category.OB),
            ([[K, R, K], [R, R, R], [K, R, P]], Category.DISTRACTOR),  # 5 red, 3 black
            ([[K, R, R], [R, R, R], [K, R, K]], Category.DISTRACTOR),  # 6 red, 3 black
            ([[K, R, K], [R, Y, R], [K, R, K]], Category.DISTRACTOR),  # 4 red + yellow
            ([[K, K, K], [K, P, K], [K, K, K]], Category.DISTRACTOR),  # 8 black
        ],
        ids=["plus", "cross", "O2", "O3", "OB", "3-black", "6-red", "4-red", "8-black"],
    )
    def test_seed_rule_on_the_centre(self, block: list, expected: Category) -> None:
        grid = TemporalGridWorld.from_colors(embed(block))
        assert grid.category((2, 2)) is expected
        # the purple frame makes every other cell a distractor
        others = [c for c in np.ndindex(5, 5) if c != (2, 2)]
        assert all(grid.category(c) is Category.DISTRACTOR for c in others)

    def test_border_cells_are_distractors(self) -> None:
        # a 3×3 all-black grid: only the centre has 9 cells in its neighbourhood
        grid = TemporalGridWorld.from_colors([[K] * 3] * 3)
        assert grid.cells(Category.OB) == [(1, 1)]
        assert len(grid.cells(Category.DISTRACTOR)) == 8
        # grids too thin for any full neighbourhood
        assert TemporalGridWorld.from_colors([[K] * 4] * 2).cells(Category.OB) == []

    def test_vectorised_rule_matches_brute_force(self) -> None:
        rng = np.random.default_rng(7)
        for trial in range(40):
            shape = (int(rng.integers(1, 9)), int(rng.integers(1, 9)))
            # bias towards black so objects and obstacles actually occur
            colours = rng.choice(5, size=shape, p=[0.3, 0.05, 0.05, 0.05, 0.55])
            np.testing.assert_array_equal(
                derive_categories(colours), brute_force_categories(colours), err_msg=str(trial)
            )


class TestMoves:
    def test_steps_and_borders(self) -> None:
        grid = TemporalGridWorld.from_colors([[P] * 4] * 3)
        up, down, left, right = range(4)
        assert ACTION_NAMES == ("up", "down", "left", "right")
        assert grid.step((1, 1), up) == (0, 1)
        assert grid.step((1, 1), down) == (2, 1)
        assert grid.step((1, 1), left) == (1, 0)
        assert grid.step((1, 1), right) == (1, 2)
        assert grid.step((0, 0), up) == (0, 0)  # off the grid: stay
        assert grid.step((2, 3), down) == (2, 3)
        assert grid.step((2, 3), right) == (2, 3)
        with pytest.raises(ValueError, match="action 4"):
            grid.step((0, 0), 4)

    def test_next_states_agree_with_step(self) -> None:
        grid = TemporalGridWorld.from_colors([[P] * 4] * 3)
        nxt = grid.next_states()
        for s in range(grid.num_states):
            for a in range(4):
                assert nxt[s, a] == grid.state(grid.step(grid.cell(s), a))


class TestFeatures:
    def test_one_hot_window_with_zero_padding(self) -> None:
        rows = [[R, Y, W], [P, K, R]]
        grid = TemporalGridWorld.from_colors(rows)
        feats = grid.features(3).reshape(grid.num_states, 5, 3, 3)
        # state (0, 0): the window rows -1..1, columns -1..1
        window = feats[grid.state((0, 0))]
        assert window[:, 0, :].sum() == 0 and window[:, :, 0].sum() == 0  # outside: zeros
        assert window[Colour.RED, 1, 1] == 1  # centre is red
        assert window[Colour.YELLOW, 1, 2] == 1  # right of it: yellow
        assert window[Colour.PURPLE, 2, 1] == 1 and window[Colour.BLACK, 2, 2] == 1
        # every in-grid cell has exactly one hot channel
        assert window.sum() == 4
        np.testing.assert_array_equal(feats.sum(axis=1).max(), 1)

    def test_k5_window_size(self) -> None:
        grid = TemporalGridWorld.from_colors([[P] * 6] * 6)
        feats = grid.features(5)
        assert feats.shape == (36, 5 * 25)
        # the cell (2, 2) sees all 25 cells of a 6×6 grid window; (0, 0) sees 9
        assert feats[grid.state((2, 2))].sum() == 25
        assert feats[grid.state((0, 0))].sum() == 9

    @pytest.mark.parametrize("k", [0, 2, -3])
    def test_bad_window(self, k: int) -> None:
        with pytest.raises(ValueError, match="odd positive"):
            TemporalGridWorld.from_colors([[P] * 3] * 3).features(k)


class TestMDP:
    def test_to_mdp(self) -> None:
        rows = embed([[K, R, K], [R, R, R], [K, R, K]])
        grid = TemporalGridWorld.from_colors(rows)
        mdp = grid.to_mdp(k=3, gamma=0.9)
        assert (mdp.num_states, mdp.num_actions) == (25, 4)
        assert mdp.features is not None
        assert mdp.feature_shape == (5, 3, 3) and mdp.features.shape == (25, 45)
        assert mdp.gamma == 0.9
        dense = mdp.transitions.toarray()
        nxt = grid.next_states()
        for s in range(25):
            for a in range(4):
                assert dense[s * 4 + a, nxt[s, a]] == 1.0
        assert mdp.labels[grid.state((2, 2))] == frozenset({"O1"})
        assert sum(1 for lab in mdp.labels if lab) == 1
        # rho: uniform over the 24 distractor cells, zero on the object
        assert mdp.initial[grid.state((2, 2))] == 0
        np.testing.assert_allclose(mdp.initial[mdp.initial > 0], 1 / 24)


def test_colour_names_in_channel_order() -> None:
    assert COLOUR_NAMES == ("red", "yellow", "white", "purple", "black")
