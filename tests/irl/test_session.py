"""One session per product in the engines: fit, policy, reward and task_performance share
the product's torch arrays, its LU of I − γP_π and its warm starts, found by identity."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch

from irl import TODIRL, MaxEntIRL, sample_demonstrations, soft_value_iteration

from ._grid import expert_reward, task_product

GAMMA = 0.9


@pytest.fixture(scope="module")
def setting():
    prod = task_product(5, gamma=GAMMA)
    r, terminal = expert_reward(prod, step=-1.0, success=10.0, failure=-10.0)
    _, _, pi = soft_value_iteration(prod, r, GAMMA, terminal=terminal)
    return prod, sample_demonstrations(prod, pi, 100, horizon=60, seed=0).counts(prod)


@pytest.fixture
def spies(monkeypatch):
    """Counts LU factorisations (FactorPlan.factor), factorisation plans (the symbolic
    analysis of a product's pattern) and ChainSystems built."""
    from irl import block_lu, solvers

    seen = {"factorisations": 0, "plans": 0, "systems": []}
    factor, plan, init = (
        block_lu.FactorPlan.factor,
        block_lu.FactorPlan.__init__,
        solvers.ChainSystem.__init__,
    )

    def counting_factor(self, data):
        seen["factorisations"] += 1
        return factor(self, data)

    def counting_plan(self, *args, **kwargs):
        seen["plans"] += 1
        plan(self, *args, **kwargs)

    def counting_init(self, *args, **kwargs):
        seen["systems"].append(self)
        init(self, *args, **kwargs)

    monkeypatch.setattr(block_lu.FactorPlan, "factor", counting_factor)
    monkeypatch.setattr(block_lu.FactorPlan, "__init__", counting_plan)
    monkeypatch.setattr(solvers.ChainSystem, "__init__", counting_init)
    return seen


def test_fit_with_evaluations_keeps_one_lu_for_the_whole_run(setting, spies):
    prod, counts = setting
    model = TODIRL(gamma=GAMMA, seed=0, eval_every=10, progress=False)
    history = model.fit(prod, counts, iterations=30)
    assert [s for s, _ in history.l_phi] == [10, 20, 30]
    # the evaluations solve their soft VI from the training LU: one ChainSystem and one
    # factorisation plan for the whole run (before: a new system and plan for every
    # evaluation and another for the step after it)
    assert len(spies["systems"]) == 1 and spies["plans"] == 1
    assert spies["systems"][0].factorizations > 0
    # a policy is the same however often it is asked for: each solve starts from the
    # session's LU and leaves it as it was
    counts_before = spies["factorisations"]
    first = model.policy(prod)
    made = spies["factorisations"] - counts_before
    again = model.policy(prod)
    assert spies["factorisations"] - counts_before == 2 * made
    np.testing.assert_array_equal(again, first)
    # and reward / task_performance on the training product build nothing new either
    model.reward(prod)
    model.task_performance(prod)
    assert len(spies["systems"]) == 1 and spies["plans"] == 1


def test_a_transfer_target_is_analysed_once_and_solved_repeatably(setting, spies):
    prod, counts = setting
    model = TODIRL(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=3)
    other = task_product(6, seed=3, gamma=GAMMA)
    spies["systems"].clear()
    spies["plans"] = 0
    policies = [model.policy(other) for _ in range(3)]
    assert len(spies["systems"]) == 1 and spies["plans"] == 1
    np.testing.assert_array_equal(policies[1], policies[0])
    np.testing.assert_array_equal(policies[2], policies[0])


def test_evaluations_do_not_change_the_training(setting):
    prod, counts = setting
    runs = []
    for every in (0, 5):
        model = TODIRL(gamma=GAMMA, seed=0, eval_every=every, progress=False)
        history = model.fit(prod, counts, iterations=15)
        runs.append((history.log_likelihood, history.vi_iterations))
    assert runs[1] == runs[0]  # bitwise: the evaluations leave the session as it was


@pytest.mark.parametrize("engine", [TODIRL, MaxEntIRL])
def test_a_new_product_never_inherits_another_products_warm_start(setting, engine):
    """The old key id(view.transitions) matched any product whose transitions object had
    that id: this one shares p1's very object (a certain collision), and a product whose
    object took a freed one's id collides the same way. Continuing on it must be exactly
    a cold start from the same weights."""
    p1, counts = setting
    initial = np.zeros(p1.num_states)
    initial[-3] = 1.0
    p2 = dataclasses.replace(p1, initial=initial)  # another product, the same matrices
    assert p2 is not p1 and p2.transitions is p1.transitions
    trained = engine(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    trained.fit(p1, counts, iterations=5)
    cold = engine(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    cold.model, cold.layout = copy.deepcopy(trained.model), trained.layout
    assert not cold._training and cold._other is None
    continued = trained.fit(p2, counts, iterations=4)
    fresh = cold.fit(p2, counts, iterations=4)
    assert continued.log_likelihood == fresh.log_likelihood  # bitwise: nothing carried over
    assert continued.vi_iterations == fresh.vi_iterations
    # while the same product again does continue from its warm start
    warm = trained.fit(p2, counts, iterations=1)
    assert warm.vi_iterations[0] < fresh.vi_iterations[0]
    assert trained._training[0].product is p2 and len(trained._training) == 1


def test_sessions_are_bounded_and_found_by_identity(setting):
    prod, counts = setting
    model = TODIRL(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=2)
    others = [task_product(5, seed=s, gamma=GAMMA) for s in (3, 4)]
    for other in others:
        model.policy(other)
        model.task_performance(other)  # the same session as the policy's
        assert model._other is not None and model._other.product is other
    # the training product's session stays; only the last other product's is kept
    assert [s.product for s in model._training] == [prod]
    assert model._session(others[1]) is model._other
    assert model._session(others[0]).product is others[0]  # a new one, replacing it


# ------------------------------------------------------- several products in one fit


@pytest.fixture(scope="module")
def two_layouts():
    """Two grids of one task and feature layout (other colours, sizes and objects),
    each with its expert's demonstrations."""
    out = []
    for side, seed in ((5, 0), (6, 3)):
        prod = task_product(side, seed=seed, gamma=GAMMA)
        r, terminal = expert_reward(prod, step=-1.0, success=10.0, failure=-10.0)
        _, _, pi = soft_value_iteration(prod, r, GAMMA, terminal=terminal)
        out.append((prod, sample_demonstrations(prod, pi, 60, horizon=60, seed=seed).counts(prod)))
    return out


def _flat(engine) -> np.ndarray:
    return np.concatenate([p.detach().numpy().ravel() for p in engine.model.parameters()])


@pytest.mark.parametrize("engine", [TODIRL, MaxEntIRL])
def test_a_step_on_two_products_follows_the_sum_of_their_gradients(two_layouts, engine):
    (p1, c1), (p2, c2) = two_layouts
    lr = 1e-3
    model = engine(
        "seed",
        gamma=GAMMA,
        seed=0,
        optimizer="sgd",
        lr=lr,
        model_dtype="float64",
        eval_every=0,
        progress=False,
    )
    l1, g1 = model.log_likelihood_and_gradient(p1, c1)
    l2, g2 = model.log_likelihood_and_gradient(p2, c2)
    # the sum's gradient, checked by central differences along a random direction
    theta = _flat(model)
    direction = np.random.default_rng(0).normal(size=theta.size)
    direction /= np.linalg.norm(direction)

    def total(at: np.ndarray) -> float:
        """L_1 + L_2 at the weights ``at``, on an engine of its own."""
        clone = engine("seed", gamma=GAMMA, model_dtype="float64", progress=False)
        clone.model, clone.layout = copy.deepcopy(model.model), model.layout
        offset = 0
        for p in clone.model.parameters():
            size = p.numel()
            p.data.copy_(torch.from_numpy(at[offset : offset + size].reshape(p.shape)))
            offset += size
        return sum(clone.log_likelihood_and_gradient(p, c)[0] for p, c in two_layouts)

    h = 1e-5
    slope = (total(theta + h * direction) - total(theta - h * direction)) / (2 * h)
    assert slope == pytest.approx((g1 + g2) @ direction, rel=1e-6)
    # one SGD step of the two-product fit: θ ← θ + lr (∇L_1 + ∇L_2) / (n_1 + n_2)
    history = model.fit([(p1, c1), (p2, c2)], iterations=1)
    assert history.log_likelihood[0] == pytest.approx(l1 + l2, rel=1e-10)
    expected = theta + lr * (g1 + g2) / (c1.sum() + c2.sum())
    np.testing.assert_allclose(_flat(model), expected, rtol=1e-9, atol=1e-12)
    assert not np.allclose(_flat(model), theta + lr * g1 / c1.sum(), rtol=1e-9, atol=1e-12)


def test_two_layouts_train_together_each_on_its_own_session(two_layouts, spies):
    (p1, c1), (p2, c2) = two_layouts
    fresh = TODIRL(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    before = [fresh.log_likelihood_and_gradient(p, c)[0] for p, c in two_layouts]
    spies["systems"].clear()
    model = TODIRL(gamma=GAMMA, seed=0, eval_every=20, progress=False)
    history = model.fit([(p1, c1), (p2, c2)], iterations=40)
    # one LU per product for the whole run, evaluations included
    assert len(spies["systems"]) == 2
    systems, sessions = spies["systems"], model._training
    assert all(s.mdp is t.mdps[True] for s, t in zip(systems, sessions, strict=True))
    assert [s.product for s in model._training] == [p1, p2]
    after = [model.log_likelihood_and_gradient(p, c)[0] for p, c in two_layouts]
    assert after[0] > before[0] + 100 and after[1] > before[1] + 100  # both learned
    assert history.log_likelihood[0] == pytest.approx(sum(before), rel=1e-9)
    # the recorded L_φ is the mean over the training products
    steps = [s for s, _ in history.l_phi]
    assert steps == [20, 40]
    mean = np.mean([model.task_performance(p)[1] for p in (p1, p2)])
    assert history.l_phi[-1][1] == pytest.approx(mean, abs=1e-9)


def test_a_list_of_pairs_is_checked(two_layouts):
    from irl.models import LayoutError

    from ._tiny import chain

    (p1, c1), (p2, c2) = two_layouts
    model = TODIRL(gamma=GAMMA, seed=0, eval_every=0, progress=False)
    with pytest.raises(TypeError, match="pass iterations= by keyword"):
        model.fit([(p1, c1), (p2, c2)], 5)
    with pytest.raises(ValueError, match="entries 0 and 1 are the same product"):
        model.fit([(p1, c1), (p1, c1)], iterations=1)
    with pytest.raises(ValueError, match="empty list"):
        model.fit([], iterations=1)
    with pytest.raises(TypeError, match="entry 1 of the list is not a"):
        model.fit([(p1, c1), p2], iterations=1)
    tiny = chain(4)
    with pytest.raises(LayoutError):
        model.fit([(p1, c1), (tiny, np.ones((tiny.num_states, 2)))], iterations=1)
    with pytest.raises(ValueError, match=r"demonstration counts have shape"):
        model.fit([(p1, c1), (p2, c1)], iterations=1)
