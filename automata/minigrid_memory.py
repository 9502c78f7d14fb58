"""A MiniGrid environment whose task needs memory: visit red, then green, then blue.

:class:`VisitColoursEnv` is a ``MiniGridEnv``: a square grid split into rooms by
walls with one opening each, and coloured floor tiles the agent can walk on.
Nothing in the env changes when a tile is visited — the tiles all stay where
they are and stay visible — so the MiniGrid state is the agent's pose alone,
and whether red has been visited yet is no part of it: the task's DFA state
is not a function of the MiniGrid state. Only a policy with memory (one on
the product with the task, :func:`automata.product`) can do the task.

The layout comes from the reset's seed: the openings, the tiles' cells and
the agent's start differ from seed to seed (held-out layouts for transfer).

Description:
    ``size x size`` cells with an outer wall; ``rooms`` rooms side by side.
Action Space:
    MiniGrid's ``Discrete(7)``; only turning and moving forward do anything here.
Observation Space:
    MiniGrid's: the 7x7 egocentric image, the direction and the mission.
Rewards:
    Always 0: the task supplies the objective (e.g. through
    :class:`automata.wrappers.TaskWrapper`).
Episode End:
    Never terminated; truncated after ``max_steps`` (default ``10 * size**2``).

Use it with :func:`automata.minigrid.enumerate_minigrid` and the names below::

    env = VisitColoursEnv(size=9)
    mdp = enumerate_minigrid(env, labels=LABELS, seed=3)
    prod = automata.product(mdp, spec.compile(TASK))

Needs MiniGrid: ``pip install "todirl[minigrid]"``.
"""

from __future__ import annotations

from typing import Any

try:
    from minigrid.core.grid import Grid
    from minigrid.core.mission import MissionSpace
    from minigrid.core.world_object import Floor
    from minigrid.minigrid_env import MiniGridEnv
except ImportError as err:  # pragma: no cover - the minigrid extra is part of the dev install
    raise ImportError(
        'automata.minigrid_memory needs MiniGrid: pip install "todirl[minigrid]"'
    ) from err

ENV_ID = "TODIRL-VisitColours-v0"
"""The Gymnasium id :func:`register` gives :class:`VisitColoursEnv`."""

COLOURS = ("red", "green", "blue")
"""The tiles to visit, in order."""

DISTRACTOR_COLOURS = ("purple", "yellow", "grey")
"""Colours of the extra tiles (``distractors``), which no task names."""

LABELS = {colour: f"on_{colour}_floor" for colour in COLOURS}
"""Label names for :func:`~automata.minigrid.enumerate_minigrid`: ``red`` = on the red tile, ..."""

TASK = "F(red & F(green & F blue))"
"""The task over :data:`LABELS`: visit red, then green, then blue."""

MISSION = "visit red, then green, then blue"


class VisitColoursEnv(MiniGridEnv):
    """Rooms with coloured floor tiles; the task: visit red, then green, then blue.

    Args:
        size: the grid's side, walls included (``>= 5``).
        rooms: rooms side by side, split by walls with one opening each (at a
            row drawn from the seed); every room is at least 2 cells wide.
        distractors: extra tiles of other colours (0 to 3).
        max_steps: the step limit (default ``10 * size**2``).
        **kwargs: passed to ``MiniGridEnv`` (``render_mode``, ``agent_view_size``, ...).

    Raises:
        ValueError: for a size, room count or distractor count out of range.
    """

    def __init__(
        self,
        size: int = 9,
        rooms: int = 2,
        distractors: int = 0,
        max_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        if size < 5 or rooms < 1 or (size - 1) // rooms < 3:
            raise ValueError(f"size {size} with {rooms} rooms leaves a room under 2 cells wide")
        if not 0 <= distractors <= len(DISTRACTOR_COLOURS):
            raise ValueError(f"distractors must be 0..{len(DISTRACTOR_COLOURS)}, got {distractors}")
        self.rooms, self.distractors = rooms, distractors
        super().__init__(
            mission_space=MissionSpace(mission_func=lambda: MISSION),
            grid_size=size,
            max_steps=10 * size * size if max_steps is None else max_steps,
            **kwargs,
        )

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        self.grid.wall_rect(0, 0, width, height)
        step = (width - 1) // self.rooms
        for r in range(1, self.rooms):
            self.grid.vert_wall(r * step, 1, height - 2)
            self.grid.set(r * step, self._rand_int(1, height - 1), None)  # the opening
        for colour in (*COLOURS, *DISTRACTOR_COLOURS[: self.distractors]):
            self.place_obj(Floor(colour))  # tiles can be walked over: they block nothing
        self.place_agent()
        self.mission = MISSION


def register() -> str:
    """Registers :data:`ENV_ID` with Gymnasium (once) and returns it, for ``gym.make(ENV_ID)``."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=f"{__name__}:VisitColoursEnv")
    return ENV_ID


__all__ = [
    "COLOURS",
    "DISTRACTOR_COLOURS",
    "ENV_ID",
    "LABELS",
    "MISSION",
    "TASK",
    "VisitColoursEnv",
    "register",
]
