"""What the transfer suite runs on: families of layouts of one environment and task.

A :class:`Family` is an environment with a task, a ground truth and many layouts:
the learners see demonstrations on a *training* layout and are scored on
*held-out* layouts they never saw. Every family's products share one task DFA and
one feature layout, so a reward learned on one layout applies to all of them.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from irl.ground_truth import StageCostReward

__all__ = ["Family"]


@dataclass
class Family:
    """An environment family of the transfer suite.

    Attributes:
        name: a short identifier (``results.json`` keys, ``--family``).
        description: one line for the report: environment, task, what moves between layouts.
        task_text: the task in the task language (shown in the report).
        make_train: ``make_train(i)`` the product of training layout ``i``.
        make_test: ``make_test(k)`` the product of the ``k``-th held-out draw (from seeds
            the training layouts do not use); :meth:`test` skips draws that repeat a
            layout already seen, so held-out layouts are distinct and never a training one.
        truth: the ground truth whose soft-optimal policy is the expert.
        horizon: the demonstrations' horizon, also the horizon of "success within".
        test_horizon: the horizon of "success within" on the held-out layouts, when they
            need another (larger layouts); None: ``horizon``.
        demos: the number of demonstrations per training run.
        gamma: the discount of the products and the learners.
        size_transfer: the held-out layouts are larger than the training ones (reported,
            not held to the transfer target).
        training: families with the same ``training`` name train on the same layouts
            with the same demonstrations, truth and discount (the suite fits each
            learner once for all of them and scores it on each one's held-out
            layouts); None: this family trains alone.
    """

    name: str
    description: str
    task_text: str
    make_train: Callable[[int], Any]
    make_test: Callable[[int], Any]
    truth: StageCostReward
    horizon: int
    test_horizon: int | None = None
    demos: int = 20
    gamma: float = 0.95
    size_transfer: bool = False
    training: str | None = None
    _trains: dict[int, Any] = field(default_factory=dict, repr=False)
    _tests: list[Any] = field(default_factory=list, repr=False)
    _draws: int = field(default=0, repr=False)

    @property
    def score_horizon(self) -> int:
        """The horizon "success within" is scored at on the held-out layouts."""
        return self.horizon if self.test_horizon is None else self.test_horizon

    def test(self, j: int) -> Any:
        """The product of held-out layout ``j``: the ``j``-th draw whose layout differs from
        every training layout built so far and every earlier held-out one (built once);
        build the training layouts first.

        Raises:
            ValueError: when 20 draws in a row repeat layouts (the family is too small).
        """
        seen = {_fingerprint(p) for p in [*self._trains.values(), *self._tests]}
        while len(self._tests) <= j:
            for _ in range(20):
                product = self.make_test(self._draws)
                self._draws += 1
                mark = _fingerprint(product)
                if mark not in seen:
                    break
            else:
                raise ValueError(f"{self.name}: 20 draws in a row repeated a layout")
            seen.add(mark)
            self._tests.append(product)
        return self._tests[j]

    def train(self, i: int) -> Any:
        """The product of training layout ``i`` (built once)."""
        if i not in self._trains:
            self._trains[i] = self.make_train(i)
        return self._trains[i]


def _fingerprint(product: Any) -> str:
    """A hash of a product's MDP: its transitions, labels and features (one per layout)."""
    mdp = product.mdp
    digest = hashlib.sha256()
    for array in (mdp.transitions.indptr, mdp.transitions.indices, mdp.transitions.data):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(repr(mdp.labels).encode())
    if mdp.features is not None:
        digest.update(np.ascontiguousarray(mdp.features).tobytes())
    return digest.hexdigest()
