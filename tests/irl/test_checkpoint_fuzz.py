"""Every field of a checkpoint's configuration replaced by garbage (with a valid checksum,
so only the loader's checks stand between the file and the engine): a CheckpointError or a
working engine, never another exception."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

from irl import TODIRL
from irl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from irl.models import LayoutError

from ._grid import task_product

GARBAGE = [None, -1, 10**12, 2.5, float("nan"), "x", [], {"a": 1}, True, [10**9]]


def _paths(node, prefix=()):
    """The path of every entry in nested dicts and lists."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        yield (*prefix, key)
        if isinstance(value, dict | list):
            yield from _paths(value, (*prefix, key))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    prod = task_product(4, gamma=0.9)
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, size=(prod.num_states, prod.num_actions)).astype(float)
    counts[prod.absorbing] = 0
    model = TODIRL("seed", gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path_factory.mktemp("ckpt") / "m.pt")
    return prod, load_checkpoint(path, kind="TODIRL")


@pytest.mark.slow
def test_garbage_in_any_configuration_field_is_a_checkpoint_error(tmp_path, saved):
    prod, (config, state) = saved
    target = tmp_path / "garbage.pt"
    outcomes = {"refused": 0, "loaded": 0}
    for where in _paths(config):
        for value in GARBAGE:
            edited = copy.deepcopy(config)
            node = edited
            for key in where[:-1]:
                node = node[key]
            node[where[-1]] = value
            save_checkpoint(target, kind="TODIRL", config=edited, state_dict=state, overwrite=True)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    engine = TODIRL.load(target)
            except CheckpointError:
                outcomes["refused"] += 1
                continue
            outcomes["loaded"] += 1  # a field the engine does not need (a task name, ...)
            try:  # or one it checks against every product (the layout)
                reward = engine.reward(prod)
            except LayoutError:
                continue
            assert np.isfinite(reward).all(), (where, value)
    assert outcomes["refused"] > 3 * outcomes["loaded"] > 0
