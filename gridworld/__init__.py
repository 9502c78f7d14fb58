"""The seed's temporal grid-world and the experiments that reproduce its Figs. 6 and 7.

Heavy pieces (torch via ``irl``, matplotlib) are imported inside the functions
that need them, so ``import gridworld`` stays light.
"""

from gridworld.grid import ACTION_NAMES, COLOUR_NAMES, Category, Colour, TemporalGridWorld
from gridworld.layouts import GridLayoutError, is_solvable, random_test_grid, training_grid
from gridworld.tasks import gridworld_tasks, load_tasks, reference_dfa

__all__ = [
    "ACTION_NAMES",
    "COLOUR_NAMES",
    "Category",
    "Colour",
    "GridLayoutError",
    "TemporalGridWorld",
    "gridworld_tasks",
    "is_solvable",
    "load_tasks",
    "random_test_grid",
    "reference_dfa",
    "training_grid",
]
