"""Memory-based behaviour cloning: the seed's CNN, cross-entropy, seeded."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl import BehaviourCloning, sample_demonstrations, soft_value_iteration
from irl.models import BCNet

from ._grid import expert_reward, task_product
from ._tiny import chain


@pytest.fixture(scope="module")
def data():
    prod = task_product(4, gamma=0.9)
    r, terminal = expert_reward(prod, step=-1.0, success=10.0, failure=-10.0)
    _, _, pi = soft_value_iteration(prod, r, 0.9, terminal=terminal)
    demos = sample_demonstrations(prod, pi, 60, horizon=40, seed=1)
    return prod, demos, pi


def test_network_shape_follows_the_seed():
    net = BCNet((5, 3, 3), num_dfa_states=5, num_actions=4)
    convs = [m for m in net.conv if isinstance(m, torch.nn.Conv2d)]
    assert [(c.out_channels, c.kernel_size, c.stride) for c in convs] == [
        (12, (2, 2), (1, 1)),
        (24, (2, 2), (1, 1)),
    ]
    dense = [m for m in net.head if isinstance(m, torch.nn.Linear)]
    assert [(d.in_features, d.out_features) for d in dense] == [(24 + 5, 100), (100, 100), (100, 4)]
    assert net(torch.zeros(7, 45), torch.zeros(7, 5)).shape == (7, 4)


@pytest.mark.slow
def test_fit_lowers_the_loss_and_imitates(data):
    prod, demos, expert = data
    bc = BehaviourCloning(seed=0, eval_every=5, progress=False)
    history = bc.fit(prod, demos, epochs=10)
    assert history.loss[-1] < history.loss[0]
    assert len(history.accuracy) == 10 and [e for e, _ in history.l_phi] == [5, 10]
    pi = bc.policy(prod)
    assert pi.shape == expert.shape
    np.testing.assert_allclose(pi.sum(1), 1.0, atol=1e-6)
    # on visited states its most likely action agrees with the expert's more often than chance
    visited = demos.counts(prod).sum(1) > 0
    agree = (pi[visited].argmax(1) == expert[visited].argmax(1)).mean()
    assert agree > 0.4


def test_seeded_training_is_deterministic(data):
    prod, demos, _ = data
    a = BehaviourCloning(seed=4, eval_every=0, progress=False)
    b = BehaviourCloning(seed=4, eval_every=0, progress=False)
    ha, hb = a.fit(prod, demos, epochs=2), b.fit(prod, demos, epochs=2)
    assert ha.loss == hb.loss
    np.testing.assert_array_equal(a.policy(prod), b.policy(prod))


def test_flat_features_use_one_by_one_convolutions():
    prod = chain(5)  # features (N, 3), no feature_shape: read as (3, 1, 1)
    counts = np.zeros((prod.num_states, 2))
    counts[:4, 1] = 3
    bc = BehaviourCloning(seed=0, eval_every=0, progress=False)
    bc.fit(prod, counts, epochs=30)
    assert bc.model.feature_shape == (3, 1, 1)
    assert (bc.policy(prod)[:4].argmax(1) == 1).all()


def test_non_integer_counts_are_rejected(data):
    prod, _, _ = data
    counts = np.full((prod.num_states, prod.num_actions), 0.5)
    with pytest.raises(ValueError, match="integer demonstration counts"):
        BehaviourCloning(progress=False).fit(prod, counts, epochs=1)
