"""Training arguments: each bad one is a ValueError naming it; divergence stops with its step."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from irl import TODIRL
from irl.todirl import VALUE_RESOLUTION, IRLOptions

from ._grid import task_product


@pytest.fixture(scope="module")
def prod_and_counts():
    prod = task_product(4, gamma=0.9)
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, size=(prod.num_states, prod.num_actions)).astype(float)
    counts[prod.absorbing] = 0
    return prod, counts


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("lr", 0.0, r"lr must be a finite number > 0, got 0.0"),
        ("lr", math.inf, r"lr must be a finite number > 0, got inf"),
        ("lr", "0.01", r"lr must be a finite number > 0, got '0.01'"),
        ("vi_tol", math.nan, r"vi_tol must be a finite number > 0, got nan"),
        ("vi_tol", -1.0, r"vi_tol must be a finite number > 0, got -1.0"),
        ("adjoint_tol", 0, r"adjoint_tol must be a finite number > 0"),
        ("weight_decay", -0.1, r"weight_decay must be a finite number >= 0"),
        ("early_stop_tol", math.nan, r"early_stop_tol must be a finite number >= 0"),
        ("vi_max_iter", 0, r"vi_max_iter must be an integer >= 1, got 0"),
        ("vi_max_iter", 2.5, r"vi_max_iter must be an integer >= 1, got 2.5"),
        ("eval_every", -1, r"eval_every must be an integer >= 0"),
        ("threads", 0, r"threads must be an integer in \[1, 4096\]"),
        ("threads", 10**12, r"threads must be an integer in \[1, 4096\], got 1000000000000"),
        ("hidden", (0,), r"hidden\[0\] must be an integer >= 1, got 0"),
        ("hidden", (80, -3), r"hidden\[1\] must be an integer >= 1, got -3"),
        ("hidden", (8.5,), r"hidden\[0\] must be an integer >= 1, got 8.5"),
        ("hidden", 80, r"hidden must be a tuple of layer widths, got 80"),
        ("progress", "no", r"progress must be True or False"),
        ("device", "warp", r"device 'warp' is not a torch device"),
        ("device", "meta", r"device 'meta': the engines run on 'cpu', 'cuda' or 'mps'"),
    ],
    ids=lambda v: repr(v)[:20],
)
def test_each_bad_option_is_a_value_error_naming_it(option, value, message):
    with pytest.raises(ValueError, match=message):
        IRLOptions(**{option: value})
    with pytest.raises(ValueError, match=message):
        TODIRL(**{option: value})


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks a machine without CUDA")
def test_cuda_on_a_machine_without_it_says_so():
    with pytest.raises(ValueError, match=r"device 'cuda': CUDA is not available .*device='cpu'"):
        TODIRL(device="cuda")
    with pytest.raises(ValueError, match=r"device 'cuda:0': CUDA is not available"):
        IRLOptions(device=torch.device("cuda:0"))


def test_good_options_are_normalised():
    options = IRLOptions(lr=np.float32(0.5), hidden=[4, np.int64(3)], vi_max_iter=np.int64(7))
    assert options.lr == 0.5 and type(options.lr) is float
    assert options.hidden == (4, 3) and options.vi_max_iter == 7
    assert IRLOptions(device=torch.device("cpu")).device == "cpu"
    assert IRLOptions(hidden=()).hidden == ()  # a linear reward


@pytest.mark.parametrize("iterations", [-5, 2.0, True, "3"])
def test_fit_refuses_iterations_that_are_not_a_count(prod_and_counts, iterations):
    prod, counts = prod_and_counts
    model = TODIRL(eval_every=0, progress=False)
    with pytest.raises(ValueError, match=r"iterations must be an integer >= 0"):
        model.fit(prod, counts, iterations=iterations)


def test_a_diverging_run_stops_with_its_step(prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL("seed", gamma=0.9, seed=0, lr=1e6, eval_every=0, progress=False)
    with pytest.raises(FloatingPointError, match=r"step 2: the training diverged: .*lr=1e\+06"):
        model.fit(prod, counts, iterations=15)


def test_a_large_but_recovering_step_is_not_divergence(prod_and_counts):
    # lr = 1 drops L_D to about −6 000 per demonstrated action at step 2 and recovers:
    # the values stay far inside float64's resolution, so training goes on
    prod, counts = prod_and_counts
    model = TODIRL("seed", gamma=0.9, seed=0, lr=1.0, eval_every=0, progress=False)
    history = model.fit(prod, counts, iterations=15)
    per_action = np.array(history.log_likelihood) / counts.sum()
    assert per_action.min() < -1000 and per_action[-1] > -20
    assert history.steps == 15


def test_the_resolution_bound_is_the_dtype_epsilon_times_the_values():
    from irl.todirl import _check_diverged

    eps = torch.finfo(torch.float64).eps
    at = VALUE_RESOLUTION / eps
    _check_diverged(torch.tensor([[0.99 * at, -1.0]], dtype=torch.float64), 3, 0.1)
    with pytest.raises(FloatingPointError, match="step 3: the training diverged"):
        _check_diverged(torch.tensor([[1.0, -1.01 * at]], dtype=torch.float64), 3, 0.1)
    small = VALUE_RESOLUTION / torch.finfo(torch.float32).eps
    with pytest.raises(FloatingPointError, match=r"torch\.float32 resolves"):
        _check_diverged(torch.tensor([1.01 * small], dtype=torch.float32), 1, 0.1)


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("lr", math.nan, "lr must be a finite number > 0, got nan"),
        ("batch_size", 0, "batch_size must be an integer >= 1, got 0"),
        ("batch_size", 12.5, "batch_size must be an integer >= 1, got 12.5"),
        ("weight_decay", -1, "weight_decay must be a finite number >= 0"),
        ("device", "warp", "device 'warp' is not a torch device"),
    ],
    ids=lambda v: repr(v)[:20],
)
def test_behaviour_cloning_options_are_checked_the_same_way(option, value, message):
    from irl import BehaviourCloning

    with pytest.raises(ValueError, match=message):
        BehaviourCloning(**{option: value})
