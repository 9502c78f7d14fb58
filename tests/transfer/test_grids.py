"""The labelled grid: slippery moves by hand, window features by hand, layouts that connect."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transfer.grids import LabelledGrid, _reachable, random_layout


def corner_grid(slip: float) -> LabelledGrid:
    return LabelledGrid(((None, "a", None), (None, None, "h")), ("a", "h"), slip=slip)


def test_slippery_moves_by_hand() -> None:
    """From (0,0) "right": (0,1) w.p. 0.8; slips up (a wall: stays) or down, 0.1 each."""
    P = corner_grid(0.2).transitions()
    right = P[0, 3]
    assert right[1] == pytest.approx(0.8)
    assert right[0] == pytest.approx(0.1)  # slipped up into the border: stays
    assert right[3] == pytest.approx(0.1)  # slipped down to (1,0)
    assert right.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(P.sum(axis=2), 1.0)


def test_deterministic_when_slip_is_zero() -> None:
    P = corner_grid(0.0).transitions()
    assert set(np.unique(P)) == {0.0, 1.0}
    assert P[4, 1, 4] == 1.0  # (1,1) down: the border, stays
    assert P[4, 0, 1] == 1.0  # (1,1) up: (0,1)


def test_window_features_by_hand() -> None:
    grid = corner_grid(0.0)
    feats = grid.window_features(3).reshape(6, 3, 3, 3)  # channels a, h, outside
    centre = feats[4]  # cell (1,1): a above, h to the right, the row below outside
    assert centre[0, 0, 1] == 1.0 and centre[0].sum() == 1.0
    assert centre[1, 1, 2] == 1.0 and centre[1].sum() == 1.0
    np.testing.assert_array_equal(centre[2, 2], [1, 1, 1])
    assert centre[2].sum() == 3.0
    corner = feats[0]  # (0,0): the top row and left column are outside
    assert corner[2].sum() == 5.0


def test_mdp_starts_on_empty_cells_and_carries_labels() -> None:
    mdp = corner_grid(0.1).to_mdp(features="window")
    assert mdp.labels[1] == frozenset({"a"}) and mdp.labels[5] == frozenset({"h"})
    np.testing.assert_allclose(mdp.initial, [0.25, 0, 0.25, 0.25, 0.25, 0])
    assert mdp.feature_shape == (3, 3, 3)
    cell_features = corner_grid(0.1).to_mdp(features="cell").features
    assert cell_features is not None and cell_features.shape == (6, 6)
    with pytest.raises(ValueError, match="'window' or 'cell'"):
        corner_grid(0.1).to_mdp(features="pixels")


def test_bad_grids_are_refused() -> None:
    with pytest.raises(ValueError, match="not atoms"):
        LabelledGrid(((None, "b"),), ("a",))
    with pytest.raises(ValueError, match="rectangle"):
        LabelledGrid(((None, "a"), (None,)), ("a",))
    with pytest.raises(ValueError, match="slip"):
        LabelledGrid(((None, "a"),), ("a",), slip=1.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, 8), st.integers(0, 8))
def test_random_layouts_keep_free_cells_connected(seed: int, size: int, hazards: int) -> None:
    rng = np.random.default_rng(seed)
    grid = random_layout(rng, (size, size), ("a", "b"), "h", hazards)
    cells = np.array(grid.cells, dtype=object)
    assert (cells == "a").sum() == 1 and (cells == "b").sum() == 1
    assert (cells == "h").sum() == hazards
    free = cells != "h"
    row, col = np.argwhere(cells == "a")[0]
    start = (int(row), int(col))
    assert _reachable(free, start)[free].all()
