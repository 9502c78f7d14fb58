"""One default discount (automata.mdp.DEFAULT_GAMMA) for MDPs, adapters and learners."""

from __future__ import annotations

import inspect

import numpy as np

from automata import envs, minigrid
from automata.mdp import DEFAULT_GAMMA, FiniteMDP
from irl import TODIRL, MaxEntIRL


def _default(fn: object) -> object:
    return inspect.signature(fn).parameters["gamma"].default  # type: ignore[arg-type]


def test_every_default_discount_is_the_one_constant() -> None:
    P = np.zeros((2, 1, 2))
    P[:, 0, 1] = 1.0
    assert FiniteMDP.from_dense(P, initial=[1, 0], labels=[None, "a"]).gamma == DEFAULT_GAMMA
    for fn in (
        FiniteMDP.from_dense,
        FiniteMDP.from_sparse,
        FiniteMDP.from_successors,
        envs.from_gymnasium,
        envs.enumerate_env,
        minigrid.enumerate_minigrid,
    ):
        assert _default(fn) == DEFAULT_GAMMA, fn
    assert TODIRL().gamma == MaxEntIRL().gamma == DEFAULT_GAMMA
