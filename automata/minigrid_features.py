"""Features of MiniGrid states: MiniGrid's egocentric view and full grid, one-hot per cell.

Pure numpy on MiniGrid's cell encoding ``(type, colour, state)``; the
functions reproduce ``MiniGridEnv.gen_obs()["image"]`` (:func:`egocentric`)
and ``FullyObsWrapper`` (:func:`full_view`) without building MiniGrid objects,
which is what makes features of thousands of states cheap. Used by
:func:`automata.minigrid.enumerate_minigrid`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

NUM_TYPES, NUM_COLOURS, NUM_STATES = 11, 6, 4
"""MiniGrid's object types (unseen .. agent), colours, and states (door 0-2, agent 0-3)."""
NUM_CHANNELS = NUM_TYPES + NUM_COLOURS + NUM_STATES
"""Feature channels per cell: type one-hot, colour one-hot, state one-hot."""


def minigrid_constants() -> Any:
    """MiniGrid's constants module, imported on first use."""
    try:
        from minigrid.core import constants
    except ImportError:
        raise ImportError(
            'automata.minigrid needs MiniGrid: pip install "todirl[minigrid]"'
        ) from None
    return constants


def _view_offsets(size: int, direction: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid offsets from the agent of each cell of the turned view, two ``(size, size)`` arrays.

    MiniGrid slices the ``size x size`` square in front of the agent, then turns
    it left ``direction + 1`` times (``Grid.rotate_left``: ``new[j, n-1-i] = old[i, j]``,
    which is ``np.rot90(old, -1)``); turning the offsets the same way gives, for
    every cell of the final view, where it comes from.
    """
    half = size // 2
    top_x, top_y = ((0, -half), (-half, 0), (1 - size, -half), (-half, 1 - size))[direction]
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    turns = -(direction + 1)
    return np.rot90(top_x + i, turns), np.rot90(top_y + j, turns)


def egocentric(
    grids: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    direction: np.ndarray,
    size: int,
    carried: np.ndarray,
    see_through_walls: bool,
) -> np.ndarray:
    """MiniGrid's egocentric observation images (``gen_obs()["image"]``) of many states at once.

    The view is ``size x size`` cells in front of the agent, turned so that the
    agent looks up from the middle of the bottom row; cells outside the grid are
    walls; unless ``see_through_walls``, cells hidden behind walls and closed
    doors are 0 ("unseen"), by MiniGrid's own sweep (``Grid.process_vis``) run on
    all states together; the agent's cell shows what it carries.

    Args:
        grids: ``(S, width, height, 3)`` uint8, MiniGrid's ``grid.encode()`` per state.
        x: the agent's columns, ``(S,)`` integers.
        y: the agent's rows, ``(S,)`` integers.
        direction: the agent's directions, ``(S,)`` integers.
        size: the view's width (odd).
        carried: ``(S, 2)`` type and colour carried, ``-1`` where nothing is.
        see_through_walls: MiniGrid's option of the same name.

    Returns:
        ``(S, size, size, 3)`` uint8, indexed ``[state, column, row]`` as MiniGrid's image.
    """
    constants = minigrid_constants()
    types = constants.OBJECT_TO_IDX
    wall = (types["wall"], constants.COLOR_TO_IDX["grey"], 0)
    num, width, height = grids.shape[:3]
    padded = np.empty((num, width + 2 * size, height + 2 * size, 3), dtype=np.uint8)
    padded[...] = wall
    padded[:, size : size + width, size : size + height] = grids
    views = np.empty((num, size, size, 3), dtype=np.uint8)
    direction = np.asarray(direction)
    for d in range(4):
        rows = np.flatnonzero(direction == d)
        dx, dy = _view_offsets(size, d)
        gx = np.asarray(x)[rows, None, None] + dx + size
        gy = np.asarray(y)[rows, None, None] + dy + size
        views[rows] = padded[rows[:, None, None], gx, gy]
    if see_through_walls:
        visible = np.ones((num, size, size), dtype=bool)
    else:
        visible = _visible(views, types)
    ax, ay = size // 2, size - 1
    carried = np.asarray(carried).reshape(num, 2)
    holding = carried[:, 0] >= 0
    views[:, ax, ay] = (types["empty"], 0, 0)
    views[holding, ax, ay, :2] = carried[holding]
    views[~visible] = 0
    return views


def _visible(views: np.ndarray, types: Mapping[str, int]) -> np.ndarray:
    """``Grid.process_vis`` on encoded views, all states at once: which cells can be seen."""
    size = views.shape[1]
    kinds = views[..., 0]
    opaque = (kinds == types["wall"]) | ((kinds == types["door"]) & (views[..., 2] != 0))
    mask = np.zeros(views.shape[:3], dtype=bool)  # [state, i, j]
    mask[:, size // 2, size - 1] = True
    for j in reversed(range(size)):
        for i in range(size - 1):
            sees = mask[:, i, j] & ~opaque[:, i, j]
            mask[:, i + 1, j] |= sees
            if j > 0:
                mask[:, i + 1, j - 1] |= sees
                mask[:, i, j - 1] |= sees
        for i in reversed(range(1, size)):
            sees = mask[:, i, j] & ~opaque[:, i, j]
            mask[:, i - 1, j] |= sees
            if j > 0:
                mask[:, i - 1, j - 1] |= sees
                mask[:, i, j - 1] |= sees
    return mask


def full_view(grids: np.ndarray, x: np.ndarray, y: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The full grid encodings with the agent drawn in, as MiniGrid's ``FullyObsWrapper``."""
    constants = minigrid_constants()
    out = grids.copy()
    agent = (constants.OBJECT_TO_IDX["agent"], constants.COLOR_TO_IDX["red"])
    rows = np.arange(out.shape[0])
    out[rows, x, y, 0], out[rows, x, y, 1] = agent
    out[rows, x, y, 2] = direction
    return out


def onehot(images: np.ndarray) -> np.ndarray:
    """One-hot channels of encoded images: ``(S, columns, rows, 3)`` -> ``(S, 21, rows, columns)``.

    Type, colour and state one-hots (:data:`NUM_CHANNELS`), as float64; colour
    and state stay 0 on unseen (type 0) and empty (type 1) cells. Rows come
    first, as in an image: a CNN reads ``(channels, rows, columns)``.
    """
    images = np.asarray(images).transpose(0, 2, 1, 3).astype(np.int64)  # [s, row, column]
    kinds, colours, states = images[..., 0], images[..., 1], images[..., 2]
    num, rows, columns = images.shape[:3]
    out = np.zeros((num, NUM_CHANNELS, rows, columns))
    where = np.indices(kinds.shape)  # (3, S, rows, columns)
    s, r, c = where[0], where[1], where[2]
    out[s, kinds, r, c] = 1.0
    thing = kinds > 1
    ts, tr, tc = s[thing], r[thing], c[thing]
    out[ts, NUM_TYPES + colours[thing], tr, tc] = 1.0
    out[ts, NUM_TYPES + NUM_COLOURS + states[thing], tr, tc] = 1.0
    return out


__all__ = [
    "NUM_CHANNELS",
    "NUM_COLOURS",
    "NUM_STATES",
    "NUM_TYPES",
    "egocentric",
    "full_view",
    "minigrid_constants",
    "onehot",
]
