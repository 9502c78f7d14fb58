"""What the transfer suite runs on: families of layouts of one environment and task.

A :class:`Family` is an environment with a task, a ground truth and many layouts:
the learners see demonstrations on a *training* layout and are scored on
*held-out* layouts they never saw. Every family's products share one task DFA and
one feature layout, so a reward learned on one layout applies to all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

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
        make_test: ``make_test(j)`` the product of held-out layout ``j`` (disjoint seeds).
        truth: the ground truth whose soft-optimal policy is the expert.
        horizon: the demonstrations' horizon, also the horizon of "success within".
        demos: the number of demonstrations per training run.
        gamma: the discount of the products and the learners.
        size_transfer: the held-out layouts are larger than the training ones (reported,
            not held to the transfer target).
    """

    name: str
    description: str
    task_text: str
    make_train: Callable[[int], Any]
    make_test: Callable[[int], Any]
    truth: StageCostReward
    horizon: int
    demos: int = 20
    gamma: float = 0.95
    size_transfer: bool = False
    _cache: dict[tuple[str, int], Any] = field(default_factory=dict, repr=False)

    def train(self, i: int) -> Any:
        """The product of training layout ``i`` (built once)."""
        return self._get("train", i, self.make_train)

    def test(self, j: int) -> Any:
        """The product of held-out layout ``j`` (built once)."""
        return self._get("test", j, self.make_test)

    def _get(self, kind: str, i: int, make: Callable[[int], Any]) -> Any:
        if (kind, i) not in self._cache:
            self._cache[kind, i] = make(i)
        return self._cache[kind, i]
