"""The project's reward networks: values and gradients against direct formulas, the one
factory, the registry checkpoints rebuild from, and round trips through TODIRL."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import pytest
import torch

from irl import TODIRL, MaxEntIRL
from irl.models import (
    MODEL_CLASSES,
    REWARD_MODELS,
    FeatureLayout,
    LevelCostRewardMLP,
    RewardMLP,
    StageLevelReward,
    StagewiseRewardMLP,
    StateOnlyRewardMLP,
    build_reward_model,
    rebuild_reward_model,
)

from ._grid import task_product

LAYOUT = FeatureLayout(feature_dim=3, num_dfa_states=3, num_actions=4)


@runtime_checkable
class _Rebuildable(Protocol):
    """What every network of the registry defines (:func:`rebuild_reward_model` reads it)."""

    def checkpoint_args(self) -> dict[str, Any]: ...


def _rows(layout: FeatureLayout, n: int, seed: int = 0) -> torch.Tensor:
    """n rows obs ⊕ onehot(q) ⊕ onehot(a) of ``layout``, random obs, q and a."""
    gen = torch.Generator().manual_seed(seed)
    obs = torch.rand(n, layout.feature_dim, dtype=torch.float64, generator=gen)
    parts = [obs]
    if layout.num_dfa_states:
        q = torch.randint(layout.num_dfa_states, (n,), generator=gen)
        parts.append(torch.eye(layout.num_dfa_states, dtype=torch.float64)[q])
    a = torch.randint(layout.num_actions, (n,), generator=gen)
    parts.append(torch.eye(layout.num_actions, dtype=torch.float64)[a])
    return torch.cat(parts, dim=1)


def _relu_mlp(layers: torch.nn.Module, x: torch.Tensor) -> torch.Tensor:
    """relu(W_k … relu(W_1 x + b_1) …) + b, written out from the Linear weights."""
    linears = [m for m in layers.children() if isinstance(m, torch.nn.Linear)]
    for i, lin in enumerate(linears):
        x = x @ lin.weight.T + lin.bias
        if i < len(linears) - 1:
            x = torch.clamp(x, min=0.0)
    return x.squeeze(-1)


def _grads(model: torch.nn.Module, f, x: torch.Tensor, upstream: torch.Tensor):
    model.zero_grad()
    r = f(x)
    (upstream * r).sum().backward()
    grads = []
    for p in model.parameters():
        assert p.grad is not None
        grads.append(p.grad.clone())
    return r.detach(), grads


def _assert_same_values_and_grads(model: torch.nn.Module, reference, x: torch.Tensor) -> None:
    upstream = torch.rand(
        x.shape[0], dtype=torch.float64, generator=torch.Generator().manual_seed(9)
    )
    ours, theirs = _grads(model, model, x, upstream), _grads(model, reference, x, upstream)
    torch.testing.assert_close(ours[0], theirs[0])
    for a, b in zip(ours[1], theirs[1], strict=True):
        torch.testing.assert_close(a, b)


def test_seed_network_is_one_mlp_on_the_whole_input() -> None:
    model = build_reward_model("seed", LAYOUT, hidden=(5, 4), seed=1).double()
    assert isinstance(model, RewardMLP) and model.input_dim == LAYOUT.input_dim
    x = _rows(LAYOUT, 8)
    _assert_same_values_and_grads(model, lambda x: _relu_mlp(model.net, x), x)
    flipped = x.clone()
    flipped[:, -4:] = flipped[:, -4:].roll(1, dims=1)  # another action
    assert not torch.allclose(model(x), model(flipped))


def test_state_only_network_reads_obs_and_q_only() -> None:
    model = build_reward_model("state", LAYOUT, hidden=(6,), seed=1).double()
    assert isinstance(model, StateOnlyRewardMLP) and model.reads_action is False
    x = _rows(LAYOUT, 7)
    _assert_same_values_and_grads(model, lambda x: _relu_mlp(model.net, x[:, :6]), x)
    y = x.clone()
    y[:, 6:] = torch.rand(7, 4, dtype=torch.float64)  # any action part, zeroed too
    torch.testing.assert_close(model(x), model(y))
    z = x.clone()
    z[:, 0] += 1.0
    assert not torch.allclose(model(x), model(z))
    with pytest.raises(ValueError, match="feature and action widths"):
        StateOnlyRewardMLP(0, 2, 4)


def test_memoryless_state_only_network_reads_obs_alone() -> None:
    layout = FeatureLayout(feature_dim=3, num_dfa_states=0, num_actions=4)
    model = build_reward_model("state", layout, hidden=(6,), seed=1).double()
    assert isinstance(model, StateOnlyRewardMLP)
    x = _rows(layout, 5)
    _assert_same_values_and_grads(model, lambda x: _relu_mlp(model.net, x[:, :3]), x)
    with pytest.raises(ValueError, match="positive number of DFA states"):
        build_reward_model("stagewise", layout)


def test_stagewise_reward_uses_the_head_of_the_dfa_state() -> None:
    layout = FeatureLayout(feature_dim=3, num_dfa_states=2, num_actions=4)
    model = build_reward_model("stagewise", layout, hidden=(5,), seed=0)
    assert isinstance(model, StagewiseRewardMLP) and model.reads_action is False
    obs = torch.rand(6, 3, dtype=torch.float64)
    q0 = torch.tensor([[1.0, 0.0]], dtype=torch.float64).expand(6, 2)
    q1 = torch.tensor([[0.0, 1.0]], dtype=torch.float64).expand(6, 2)
    act = torch.zeros(6, 4, dtype=torch.float64)
    act[:, 2] = 1
    r0 = model(torch.cat([obs, q0, act], dim=1))
    r1 = model(torch.cat([obs, q1, act], dim=1))
    torch.testing.assert_close(r0, _relu_mlp(model.heads[0], obs))
    torch.testing.assert_close(r1, _relu_mlp(model.heads[1], obs))
    # the action part is ignored (terminal rows have it zeroed)
    torch.testing.assert_close(r0, model(torch.cat([obs, q0, torch.zeros_like(act)], dim=1)))


def test_stagewise_reward_equals_every_head_weighted_by_the_dfa_part() -> None:
    # rows of several DFA states at once, fractional and zero weights included, and the
    # gradient: the same as evaluating every head on every row and weighting
    model = StagewiseRewardMLP(3, 3, 4, hidden=(5, 4), seed=2).double()
    gen = torch.Generator().manual_seed(0)
    obs = torch.rand(9, 3, dtype=torch.float64, generator=gen)
    weights = torch.eye(3, dtype=torch.float64)[torch.tensor([0, 2, 2, 1, 0, 2, 1, 1, 0])]
    weights[4] = torch.tensor([0.25, 0.0, 0.75], dtype=torch.float64)
    weights[7] = 0.0
    x = torch.cat([obs, weights, torch.rand(9, 4, dtype=torch.float64, generator=gen)], dim=1)

    def dense(x: torch.Tensor) -> torch.Tensor:
        heads = torch.stack([_relu_mlp(h, x[:, :3]) for h in model.heads], dim=-1)
        return (heads * x[:, 3:6]).sum(-1)

    _assert_same_values_and_grads(model, dense, x)
    assert model(x[2]).shape == ()  # one row without a batch dimension


@pytest.mark.parametrize("name", sorted(REWARD_MODELS))
def test_factory_is_seeded_and_the_registry_rebuilds_every_network(name: str) -> None:
    model = build_reward_model(name, LAYOUT, hidden=(7,), seed=4).double()
    again = build_reward_model(name, LAYOUT, hidden=(7,), seed=4).double()
    other = build_reward_model(name, LAYOUT, hidden=(7,), seed=5).double()
    x = _rows(LAYOUT, 10)
    torch.testing.assert_close(model(x), again(x))
    if name != "levels":  # the levels start at zero whatever the seed
        assert not torch.allclose(model(x), other(x))
    with torch.no_grad():  # weights no initialisation gives, so the rebuild must load them
        for p in model.parameters():
            p.add_(torch.randn(p.shape, dtype=p.dtype, generator=torch.Generator().manual_seed(1)))
    # a checkpoint's class name and checkpoint_args() rebuild the same network
    cls = type(model).__name__
    assert MODEL_CLASSES[cls] is REWARD_MODELS[name]
    assert isinstance(model, _Rebuildable)
    rebuilt = rebuild_reward_model(cls, model.checkpoint_args()).double()
    rebuilt.load_state_dict(model.state_dict())
    torch.testing.assert_close(rebuilt(x), model(x))


def test_registry_rejects_unknown_classes_and_bad_arguments() -> None:
    with pytest.raises(ValueError, match="not one of the project's reward models"):
        rebuild_reward_model("os.system", {})
    with pytest.raises(ValueError, match="cannot rebuild StagewiseRewardMLP"):
        rebuild_reward_model("StagewiseRewardMLP", {"feature_dim": 3})
    with pytest.raises(ValueError, match="unknown reward model"):
        build_reward_model("nope", LAYOUT)


@pytest.fixture(scope="module")
def prod_and_counts():
    prod = task_product(4, gamma=0.9)
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, size=(prod.num_states, prod.num_actions)).astype(float)
    counts[prod.absorbing] = 0
    return prod, counts


@pytest.mark.parametrize("name", sorted(REWARD_MODELS))
def test_every_named_network_round_trips_through_a_checkpoint(tmp_path, prod_and_counts, name):
    prod, counts = prod_and_counts
    model = TODIRL(name, gamma=0.9, seed=2, lr=0.02, hidden=(8,), eval_every=0, progress=False)
    model.fit(prod, counts, iterations=2)
    assert isinstance(model.model, REWARD_MODELS[name])
    loaded = TODIRL.load(model.save(tmp_path / f"{name}.pt"))
    assert type(loaded.model) is type(model.model)
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))


def test_a_named_network_is_built_from_the_engines_layout(prod_and_counts) -> None:
    prod, counts = prod_and_counts
    memoryless = MaxEntIRL("state", gamma=0.9, hidden=(8,), eval_every=0, progress=False)
    memoryless.fit(prod, counts, iterations=1)
    assert memoryless.model is not None
    assert memoryless.model.num_dfa_states == 0  # the memoryless input has no DFA part
    with pytest.raises(ValueError, match="unknown reward model 'mlp'"):
        TODIRL("mlp")
    with pytest.raises(TypeError, match=r"torch\.nn\.Module or the name"):
        TODIRL(3)  # type: ignore[arg-type]  # neither a module nor a name, on purpose


def test_level_cost_network_is_its_stage_level_minus_a_softplus_cost() -> None:
    layout = FeatureLayout(feature_dim=3, num_dfa_states=3, num_actions=4)
    model = build_reward_model("level-cost", layout, hidden=(5, 4), seed=3).double()
    assert isinstance(model, LevelCostRewardMLP) and model.reads_action is False
    with torch.no_grad():  # levels start at zero: give them distinct values
        model.levels.copy_(torch.tensor([-1.0, 0.5, 2.0], dtype=torch.float64))
    x = _rows(layout, 11)

    def direct(x: torch.Tensor) -> torch.Tensor:
        level = x[:, 3:6] @ model.levels
        cost = torch.log1p(torch.exp(_relu_mlp(model.cost, x[:, :6])))
        return model.level_scale * level - model.cost_scale * cost

    _assert_same_values_and_grads(model, direct, x)
    # the action part is ignored; no observation is worth more than its stage's level
    y = x.clone()
    y[:, 6:] = 0.0
    torch.testing.assert_close(model(x), model(y))
    big = torch.cat([100 * torch.randn(200, 3, dtype=torch.float64), x[:1, 3:].expand(200, 7)], 1)
    assert (model(big) < model.level_scale * (x[:1, 3:6] @ model.levels)).all()
    with pytest.raises(ValueError, match="level_scale and cost_scale must be positive"):
        LevelCostRewardMLP(3, 3, 4, cost_scale=0.0)


def test_stage_levels_are_the_level_of_each_rows_dfa_state() -> None:
    layout = FeatureLayout(feature_dim=3, num_dfa_states=3, num_actions=4)
    model = build_reward_model("levels", layout).double()
    assert isinstance(model, StageLevelReward) and model.reads_action is False
    with torch.no_grad():
        model.levels.copy_(torch.tensor([-1.0, 0.5, 2.0], dtype=torch.float64))
    x = _rows(layout, 9)
    unused = 0.0 * model.absorbing_levels.sum()  # no absorbing stage: never read

    def written_out(x):
        return 30.0 * (x[:, 3:6] @ (model.shared + model.levels)) + unused

    _assert_same_values_and_grads(model, written_out, x)
    y = x.clone()
    y[:, :3] = torch.rand(9, 3, dtype=torch.float64)  # other features, other actions
    y[:, 6:] = 0.0
    torch.testing.assert_close(model(x), model(y))
    with pytest.raises(ValueError, match="positive number of DFA states"):
        StageLevelReward(3, 0, 4)


def test_todirls_default_network_and_training_defaults() -> None:
    import inspect

    assert TODIRL().model_name == "levels" and MaxEntIRL().model_name == "seed"
    fit = inspect.signature(TODIRL.fit).parameters["iterations"].default
    assert (fit, TODIRL().options.lr) == (150, 0.03)  # the experiments' settings


def _moved(seed: int):
    from automata.product_mdp import product

    from ._grid import task_grid, two_object_dfa

    rng = np.random.default_rng(seed)
    cells = rng.choice(np.arange(1, 36), size=3, replace=False)  # cell 0 is the start
    objects = {"O1": [int(cells[0])], "O2": [int(cells[1])], "OB": [int(cells[2])]}
    return product(task_grid(6, seed=seed, objects=objects, gamma=0.9), two_object_dfa())


@pytest.mark.slow
def test_the_default_transfers_to_layouts_with_moved_objects() -> None:
    """Train with defaults only on one 6×6 layout, test on three with the objects moved
    (and other random colours): success within the horizon at least 0.9 × the expert's
    own on average and 0.7 × on each (issue 11's bar), which the seed's network, trained
    alike, misses."""
    from irl.evaluation import success_within
    from irl.ground_truth import expert_demonstrations, expert_policy

    train, tests, horizon = _moved(0), [_moved(s) for s in (1, 2, 3)], 40
    demos = expert_demonstrations(train, 40, seed=5, horizon=horizon)
    scores = {}
    for name in ("levels", "seed"):
        model = TODIRL(name, gamma=0.9, eval_every=0, progress=False)
        model.fit(train, demos)
        scores[name] = [success_within(p, model.policy(p), horizon) for p in tests]
    expert = [success_within(p, expert_policy(p), horizon) for p in tests]
    assert min(expert) > 0.95
    ours = scores["levels"]
    assert np.mean(ours) >= 0.9 * np.mean(expert), scores
    assert all(s >= 0.7 * e for s, e in zip(ours, expert, strict=True)), scores
    assert min(scores["seed"]) < 0.7 * min(expert), scores


def test_absorbing_stages_weigh_their_level_forever() -> None:
    """The default's accepting and trap stages weigh 1/(1 − γ): their terminal reward is
    the value of their level at every step from then on (irl.models.StageLevelReward)."""
    from irl.models import absorbing_stage_weights

    from ._grid import task_grid, two_object_dfa

    dfa = two_object_dfa()
    weights = absorbing_stage_weights(dfa, 0.9)
    absorbing = set(dfa.accepting) | set(dfa.traps)
    assert absorbing and len(absorbing) < dfa.num_states
    assert weights == pytest.approx(
        [10.0 if q in absorbing else 1.0 for q in range(dfa.num_states)]
    )
    from automata.product_mdp import product

    prod = product(task_grid(5, seed=0, gamma=0.9), dfa)
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.log_likelihood_and_gradient(prod, _demos_of(prod))
    assert isinstance(model.model, StageLevelReward)
    np.testing.assert_allclose(model.model.stage_weights.numpy(), weights)
    assert model.model.checkpoint_args()["stage_weights"] == pytest.approx(weights)
    with pytest.raises(ValueError, match="positive finite"):
        StageLevelReward(3, 2, 4, stage_weights=[1.0, 0.0])


def _demos_of(prod):
    from irl.ground_truth import expert_demonstrations

    return expert_demonstrations(prod, 5, seed=0, horizon=30)


@pytest.mark.slow
def test_the_default_stays_off_hazards_on_new_layouts() -> None:
    """The suite's 10×10 labelled grid (a, b, c in order, twelve hazards the expert never
    steps on), eight held-out layouts: the default meets issue 11's bar against the
    expert's own success within the horizon (its weighed absorbing stages are what get
    it there: as plain terminal rewards the levels reached 0.86–0.88 × the expert,
    docs/reward-models.md)."""
    from irl.evaluation import success_within
    from irl.ground_truth import expert_demonstrations, expert_policy
    from transfer import families

    (family,) = families(["labelled"], quick=False)
    train = family.train(0)
    tests = [family.test(j) for j in range(8)]
    demos = expert_demonstrations(train, 20, seed=0, reward=family.truth, horizon=family.horizon)
    expert = [success_within(p, expert_policy(p, family.truth), family.horizon) for p in tests]
    learner = TODIRL(gamma=family.gamma, eval_every=0, progress=False)
    learner.fit(train, demos)
    ours = [success_within(p, learner.policy(p), family.horizon) for p in tests]
    assert np.mean(ours) >= 0.9 * np.mean(expert), (ours, expert)
    assert all(s >= 0.7 * e for s, e in zip(ours, expert, strict=True)), (ours, expert)


def test_live_levels_are_a_shared_level_plus_decayed_deviations() -> None:
    """ℓ_q = s + δ_q on live stages, the absorbing stages' own level elsewhere, each weighed
    by w_q; the optimiser decays the deviations only (irl.models.StageLevelReward)."""
    layout = FeatureLayout(feature_dim=3, num_dfa_states=4, num_actions=4)
    weights = [1.0, 1.0, 20.0, 20.0]
    model = StageLevelReward(3, 4, 4, stage_weights=weights, absorbing=(2, 3), level_decay=0.5)
    model = model.double()
    with torch.no_grad():
        model.levels.copy_(torch.tensor([-1.0, 0.5, 7.0, 9.0], dtype=torch.float64))
        model.shared.fill_(-2.0)
        model.absorbing_levels.copy_(torch.tensor([5.0, 6.0, 0.25, -3.0], dtype=torch.float64))
    x = _rows(layout, 12)

    def written_out(x):
        q = x[:, 3:7]
        live = model.shared + model.levels[:2]
        per_stage = torch.cat([live, model.absorbing_levels[2:]])
        return 30.0 * (q @ (torch.tensor(weights, dtype=torch.float64) * per_stage))

    _assert_same_values_and_grads(model, written_out, x)
    decayed, free = model.parameter_groups()
    assert decayed["params"] == [model.levels] and decayed["weight_decay"] == 0.5
    assert free["params"] == [model.shared, model.absorbing_levels] and free["weight_decay"] == 0
    assert model.checkpoint_args()["absorbing"] == [2, 3]
    with pytest.raises(ValueError, match="absorbing stages must lie"):
        StageLevelReward(3, 4, 4, absorbing=(4,))
    with pytest.raises(ValueError, match="level_decay"):
        StageLevelReward(3, 4, 4, level_decay=-1.0)


def test_the_engine_uses_a_models_parameter_groups() -> None:
    from automata.product_mdp import product
    from irl.models import build_reward_model

    from ._grid import task_grid, two_object_dfa

    prod = product(task_grid(5, seed=0, gamma=0.9), two_object_dfa())
    engine = TODIRL(gamma=0.9, eval_every=0, progress=False, weight_decay=0.125)
    engine.model = build_reward_model("levels", FeatureLayout.of(prod), dfa=prod.dfa, gamma=0.9)
    optimizer = engine._make_optimizer(engine.model)
    decays = [g["weight_decay"] for g in optimizer.param_groups]
    assert decays == [engine.model.level_decay, 0.0]
    plain = engine._make_optimizer(torch.nn.Linear(2, 1))
    assert [g["weight_decay"] for g in plain.param_groups] == [0.125]


@pytest.mark.slow
def test_a_stage_the_demonstrations_leave_free_does_not_drift() -> None:
    """DoorKey-8x8, training layout 0, demonstrations of seed 4: they leave the last
    stage's level free (without the decayed deviations it drifted to −13 a step against
    −3 for the others, and no held-out layout was done within 200 steps); the default
    must reach 0.9 × the expert's success there on five held-out layouts."""
    pytest.importorskip("minigrid")
    from irl.evaluation import success_within
    from irl.ground_truth import expert_demonstrations, expert_policy
    from transfer import families

    (family,) = families(["doorkey"], quick=False)
    train = family.train(0)
    tests = [family.test(j) for j in range(5)]
    demos = expert_demonstrations(
        train, family.demos, seed=4, reward=family.truth, horizon=family.horizon
    )
    learner = TODIRL(gamma=family.gamma, seed=4, eval_every=0, progress=False)
    learner.fit(train, demos)
    ours = np.mean([success_within(p, learner.policy(p), family.horizon) for p in tests])
    expert = np.mean(
        [success_within(p, expert_policy(p, family.truth), family.horizon) for p in tests]
    )
    assert ours >= 0.9 * expert, (ours, expert)
