"""Checkpoints: round trips give identical rewards/policies; mismatches fail clearly."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from irl import TODIRL, BehaviourCloning, MaxEntIRL
from irl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from irl.models import LayoutError

from ._grid import task_product
from ._tiny import chain


@pytest.fixture(scope="module")
def prod_and_counts():
    prod = task_product(4, gamma=0.9)
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, size=(prod.num_states, prod.num_actions)).astype(float)
    counts[prod.absorbing] = 0
    return prod, counts


@pytest.mark.parametrize("cls", [TODIRL, MaxEntIRL], ids=["todirl", "maxent"])
def test_round_trip_gives_identical_rewards_and_policies(tmp_path, prod_and_counts, cls):
    prod, counts = prod_and_counts
    model = cls(gamma=0.9, seed=3, lr=0.02, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=3)
    path = model.save(tmp_path / "model.pt")
    loaded = cls.load(path)
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))
    np.testing.assert_allclose(loaded.policy(prod), model.policy(prod), atol=1e-9)
    assert loaded.gamma == 0.9 and loaded.layout == model.layout
    assert loaded.options == model.options
    assert [p.name for p in tmp_path.iterdir()] == ["model.pt"]  # no temporary left behind


def test_bc_round_trip(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    bc = BehaviourCloning(seed=0, eval_every=0, progress=False)
    bc.fit(prod, counts, epochs=2)
    loaded = BehaviourCloning.load(bc.save(tmp_path / "bc.pt"))
    np.testing.assert_array_equal(loaded.policy(prod), bc.policy(prod))


def test_loading_another_kind_or_a_damaged_file_fails(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "t.pt")
    with pytest.raises(CheckpointError, match="a TODIRL checkpoint, not a MaxEntIRL one"):
        MaxEntIRL.load(path)
    with pytest.raises(CheckpointError, match="no such checkpoint file"):
        TODIRL.load(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        TODIRL.load(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(CheckpointError, match="not a todirl checkpoint"):
        TODIRL.load(other)


def test_weights_that_do_not_fit_the_network_fail(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    config, state = load_checkpoint(model.save(tmp_path / "a.pt"), kind="TODIRL")
    config["model"]["hidden"] = [7, 7]
    save_checkpoint(tmp_path / "b.pt", kind="TODIRL", config=config, state_dict=state)
    with pytest.raises(CheckpointError, match="weights do not fit the reward model"):
        TODIRL.load(tmp_path / "b.pt")


def test_a_loaded_model_refuses_a_product_of_another_layout(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    loaded = TODIRL.load(model.save(tmp_path / "m.pt"))
    with pytest.raises(LayoutError, match="features have dimension 3"):
        loaded.policy(chain(4))


def test_a_custom_reward_model_needs_its_module_to_load(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    net = torch.nn.Linear(45 + 4 + 4, 1).double()
    model = TODIRL(reward_model=net, gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "c.pt")
    with pytest.raises(CheckpointError, match="pass reward_model="):
        TODIRL.load(path)
    fresh = torch.nn.Linear(53, 1).double()
    loaded = TODIRL.load(path, reward_model=fresh)
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))


class ScaledLinear(torch.nn.Module):
    """A custom reward model that says how to rebuild itself (``checkpoint_args``)."""

    def __init__(self, width: int, scale: float) -> None:
        super().__init__()
        self.width, self.scale = width, scale
        self.linear = torch.nn.Linear(width, 1, dtype=torch.float64)

    def checkpoint_args(self) -> dict:
        return {"width": self.width, "scale": self.scale}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.scale * self.linear(x).squeeze(-1)


def test_a_custom_reward_model_with_checkpoint_args_loads_alone(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(reward_model=ScaledLinear(53, 2.5), gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=2)
    loaded = TODIRL.load(model.save(tmp_path / "s.pt"))
    assert isinstance(loaded.model, ScaledLinear) and loaded.model.scale == 2.5
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))
    config, _ = load_checkpoint(tmp_path / "s.pt", kind=TODIRL.kind)
    config["model"]["qualname"] = "NoSuchModel"
    save_checkpoint(
        tmp_path / "bad.pt", kind=TODIRL.kind, config=config, state_dict=loaded.model.state_dict()
    )
    with pytest.raises(CheckpointError, match="cannot import its reward model"):
        TODIRL.load(tmp_path / "bad.pt")


def test_a_failed_write_leaves_the_old_file(tmp_path, prod_and_counts, monkeypatch):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "m.pt")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        model.save(path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["m.pt"]


def test_a_checkpoint_from_before_model_dtype_loads_its_float64_network(tmp_path, prod_and_counts):
    # checkpoints written before the network got its own dtype held a float64 network
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False, model_dtype="float64")
    model.fit(prod, counts, iterations=2)
    config, state = load_checkpoint(model.save(tmp_path / "new.pt"), kind="TODIRL")
    del config["options"]["model_dtype"]
    old = save_checkpoint(tmp_path / "old.pt", kind="TODIRL", config=config, state_dict=state)
    loaded = TODIRL.load(old)
    assert loaded.options.model_dtype == "float64"
    assert next(loaded.model.parameters()).dtype == torch.float64
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))
