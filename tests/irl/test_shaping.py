"""irl.shaping: the stage potential against a reference computed here (dense soft value
iteration, occupancy by power series, weighted means by loops over the demonstrations),
every fallback rule, and potential-based shaping keeping the optimal policies exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

gym = pytest.importorskip("gymnasium")

import spec  # noqa: E402
from automata import product  # noqa: E402
from automata.envs import from_gymnasium  # noqa: E402
from irl import (  # noqa: E402
    TODIRL,
    Demonstrations,
    hard_value_iteration,
    sample_demonstrations,
    soft_value_iteration,
)
from irl.models import LayoutError  # noqa: E402
from irl.shaping import (  # noqa: E402
    FeaturePotential,
    StagePotential,
    feature_potential,
    soft_values,
    stage_potential,
)
from tests._lake import LAKE, LAKE_TASK, lake_labels, lake_task  # noqa: E402

torch.set_num_threads(1)

GAMMA = 0.9
CELLS = "".join(LAKE)


def lake_product(key: int | None = 1, features: np.ndarray | None = None):
    """The 3×3 slippery lake × "key, then goal, never a hole": DFA states 0 (no key yet),
    1 (key), 2 (success), 3 (hole); ``key=None`` puts no key on the layout; obs(s) is the
    one-hot cell unless ``features`` says otherwise."""
    task = lake_task()
    labels = lake_labels(key=key)
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
    features = np.eye(9) if features is None else features
    mdp = from_gymnasium(env, labels=lambda s: labels[s], features=features, gamma=GAMMA)
    return product(mdp, task)


@pytest.fixture(scope="module")
def fitted():
    prod = lake_product()
    n, a = prod.num_states, prod.num_actions
    _, _, expert = hard_value_iteration(prod, np.zeros((n, a)), GAMMA, terminal=prod.success * 1.0)
    demos = sample_demonstrations(prod, expert, 20, horizon=30, seed=0)
    engine = TODIRL(gamma=GAMMA, seed=0, lr=0.02)
    engine.fit(prod, demos, iterations=15, progress=False)
    return engine, prod, demos


def dense(prod) -> np.ndarray:
    """P as a dense (N, A, N) array."""
    return prod.transitions.toarray().reshape(prod.num_states, prod.num_actions, -1)


def reference_soft(engine, prod) -> tuple[np.ndarray, np.ndarray]:
    """V and π by plain soft value iteration (3.4)–(3.5), 3 000 dense sweeps."""
    r, term = engine.reward(prod), engine.terminal_reward(prod)
    p, live = dense(prod), ~prod.absorbing
    v = np.where(live, 0.0, term)
    for _ in range(3000):
        q = r + GAMMA * p @ v
        v = np.where(live, np.log(np.exp(q).sum(axis=1)), term)
    q = r + GAMMA * p @ v
    return v, np.exp(q - v[:, None])


def reference_occupancy(prod, pi: np.ndarray) -> np.ndarray:
    """Σ_t γ^t μ_t from prod.initial, the chain stopped on absorbing states (power series)."""
    chain = np.einsum("xa,xay->xy", pi, dense(prod))
    chain[prod.absorbing] = 0.0
    mu, total = prod.initial.astype(float), np.zeros(prod.num_states)
    for t in range(3000):
        total += GAMMA**t * mu
        mu = mu @ chain
    return total


def weighted_stage_means(prod, v, weights) -> dict[int, float]:
    out = {}
    for q in np.unique(prod.states[:, 1]):
        on = (prod.states[:, 1] == q) & ~prod.absorbing
        if on.any() and weights[on].sum() > 0:
            out[int(q)] = float((weights[on] * v[on]).sum() / weights[on].sum())
    return out


def test_potential_is_the_demonstrations_mean_soft_value(fitted) -> None:
    engine, prod, demos = fitted
    v, _ = reference_soft(engine, prod)
    visits = np.zeros(prod.num_states)
    for s_row, q_row in zip(demos.mdp_states, demos.dfa_states, strict=True):
        for s, q in zip(s_row[:-1], q_row[:-1], strict=True):  # the states acted in
            visits[prod.index_of(int(s), int(q))] += 1
    expected = weighted_stage_means(prod, v, visits)
    potential = stage_potential(engine, prod, demos)
    assert potential.sources == ("demonstrations", "demonstrations", "absorbing", "absorbing")
    assert potential.values[[2, 3]].tolist() == [0.0, 0.0]
    assert potential.values[:2] == pytest.approx([expected[0], expected[1]], abs=1e-6)
    assert potential.gamma == GAMMA and potential.absorbing.tolist() == [0, 0, 1, 1]


def test_policy_weights_are_the_soft_policys_occupancy(fitted) -> None:
    engine, prod, _ = fitted
    v, pi = reference_soft(engine, prod)
    expected = weighted_stage_means(prod, v, reference_occupancy(prod, pi))
    potential = stage_potential(engine, prod, weights="policy")
    assert potential.sources[:2] == ("policy", "policy")
    assert potential.values[:2] == pytest.approx([expected[0], expected[1]], abs=1e-6)


def test_each_fallback_rule(fitted) -> None:
    engine, prod, _ = fitted
    v, pi = reference_soft(engine, prod)
    # demonstrations that never pick the key up: stage 1 falls back to the policy
    stay = Demonstrations((np.array([0, 3, 6]),), (np.array([0, 0, 0]),), (np.array([1, 1]),))
    mixed = stage_potential(engine, prod, stay)
    assert mixed.sources[:2] == ("demonstrations", "policy")
    x = [prod.index_of(0, 0), prod.index_of(3, 0)]
    assert mixed.values[0] == pytest.approx(v[x].mean(), abs=1e-6)
    by_policy = weighted_stage_means(prod, v, reference_occupancy(prod, pi))
    assert mixed.values[1] == pytest.approx(by_policy[1], abs=1e-6)
    # starting with the key: no policy reaches stage 0, its states' plain mean is used
    start = prod.index_of(1, 1)
    keyed = dataclasses.replace(prod, initial=np.eye(prod.num_states)[start])
    plain = stage_potential(engine, keyed, weights="policy")
    assert plain.sources[:2] == ("states", "policy")
    on0 = prod.states[:, 1] == 0
    assert plain.values[0] == pytest.approx(v[on0].mean(), abs=1e-6)
    # a layout without a key: stage 1 is in no training product, it gets the lowest
    bare = lake_product(key=None)
    unseen = stage_potential(engine, bare, weights="policy")
    assert unseen.sources == ("policy", "unseen", "absorbing", "absorbing")
    assert unseen.values[1] == unseen.values[0]


KEY_DOOR_GOAL = """
exclusive atoms key door goal hole
label "H" -> hole
label "G" -> goal
ignore "S", "F"
task key_door_goal = (!door U key) & (!goal U door) & F goal & G !hole
"""


def test_an_unseen_stage_gets_the_lowest_of_two_seen_ones() -> None:
    """Three live stages (no key, key, door): on a layout without the door the door's stage
    is in no product; of the two seen stages, whose values differ, it takes the lower (with
    a single seen stage, as in test_each_fallback_rule, the lowest is also the highest)."""
    task = spec.loads(KEY_DOOR_GOAL)["key_door_goal"]

    def lake(door: int | None):
        marks = {1: "key"} | ({} if door is None else {door: "door"})
        labels = [frozenset({c, marks[s]} if s in marks else {c}) for s, c in enumerate(CELLS)]
        env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
        mdp = from_gymnasium(env, labels=lambda s: labels[s], features=np.eye(9), gamma=GAMMA)
        return product(mdp, task)

    prod = lake(door=2)
    n, a = prod.num_states, prod.num_actions
    _, _, expert = hard_value_iteration(prod, np.zeros((n, a)), GAMMA, terminal=prod.success * 1.0)
    engine = TODIRL(gamma=GAMMA, seed=0, lr=0.02)
    demos = sample_demonstrations(prod, expert, 20, horizon=40, seed=0)
    engine.fit(prod, demos, iterations=15, progress=False)
    psi = stage_potential(engine, lake(door=None), weights="policy")
    seen = [q for q, source in enumerate(psi.sources) if source == "policy"]
    (unseen,) = [q for q, source in enumerate(psi.sources) if source == "unseen"]
    assert len(seen) == 2 and abs(psi.values[seen[0]] - psi.values[seen[1]]) > 0.1
    assert psi.values[unseen] == min(psi.values[q] for q in seen)


def test_several_products_pool_their_weights(fitted) -> None:
    engine, prod, demos = fitted
    bare = lake_product(key=None)
    bare_demos = Demonstrations((np.array([0, 1, 2]),), (np.array([0, 0, 0]),), (np.array([2, 2]),))
    pooled = stage_potential(engine, [(prod, demos), (bare, bare_demos)])
    v, _ = reference_soft(engine, prod)
    v_bare, _ = reference_soft(engine, bare)
    sums = counts = 0.0
    for p, d, val in ((prod, demos, v), (bare, bare_demos, v_bare)):
        n = d.counts(p).sum(axis=1)
        on = p.states[:, 1] == 0
        sums, counts = sums + (n[on] * val[on]).sum(), counts + n[on].sum()
    assert pooled.values[0] == pytest.approx(sums / counts, abs=1e-6)
    assert pooled.values[1] == stage_potential(engine, prod, demos).values[1]  # prod's alone


def on_states(prod, psi: np.ndarray) -> np.ndarray:
    """Ψ(x) = ψ_q on live x and 0 on absorbing x, (N,)."""
    return np.where(prod.absorbing, 0.0, psi[prod.states[:, 1]])


def shaped_reward(prod, r: np.ndarray, on_state: np.ndarray) -> np.ndarray:
    """R(x, a) + γ E[Ψ(x')] − Ψ(x) for a potential of the product state, (N,)."""
    return r + GAMMA * dense(prod) @ on_state - on_state[:, None]


def potential_on(which: str, engine, prod, demos) -> np.ndarray:
    """Ψ(x) per product state: the stage potential, the feature potential (read through
    its own values_at from the product's features), or random values per state."""
    if which == "stage":
        return on_states(prod, np.asarray(stage_potential(engine, prod, demos).values))
    if which == "feature":
        return feature_potential(engine, prod, steps=300).values_at(
            prod.features, prod.states[:, 1]
        )
    values = np.random.default_rng(3).normal(scale=20.0, size=prod.num_states)
    return np.where(prod.absorbing, 0.0, values)


@pytest.mark.parametrize("which", ["stage", "feature", "random"])
def test_shaping_keeps_the_optimal_policies(fitted, which: str) -> None:
    """With the product's own dynamics: Q^Ψ = Q − Ψ(x) (hard and soft), the greedy and the
    soft policies are the same, for the stage potential, the feature potential (which varies
    within a stage) and arbitrary values per product state."""
    engine, prod, demos = fitted
    r, term = engine.reward(prod), engine.terminal_reward(prod)
    on_state = potential_on(which, engine, prod, demos)
    live = ~prod.absorbing
    if which != "stage":  # a potential that is not one of q alone
        assert np.ptp(on_state[live & (prod.states[:, 1] == 0)]) > 0.1
    shaped = shaped_reward(prod, r, on_state)
    for solve in (hard_value_iteration, soft_value_iteration):
        q, v, pi = solve(prod, r, GAMMA, terminal=term, tol=1e-12)
        q_s, v_s, pi_s = solve(prod, shaped, GAMMA, terminal=term, tol=1e-12)
        assert np.allclose(q_s[live], (q - on_state[:, None])[live], atol=1e-8)
        assert np.allclose(v_s, v - on_state, atol=1e-8)
        assert np.allclose(pi_s, pi, atol=1e-8)


def test_shaped_return_of_every_path_telescopes(fitted) -> None:
    """Every path of up to 4 steps from the start: Σ γ^t F_t = γ^T Ψ(q_T) − Ψ(q_0), with F
    from StagePotential.shaping and the path enumerated over the product's transitions."""
    engine, prod, demos = fitted
    potential = stage_potential(engine, prod, demos)
    p = prod.transitions
    a_count = prod.num_actions
    start = prod.index_of(0, 0)
    assert start is not None
    paths = [[start]]
    checked = ended = 0
    for _ in range(4):
        longer: list[list[int]] = []
        for path in paths:
            x = path[-1]
            if prod.absorbing[x]:
                continue
            for a in range(a_count):
                row = p[x * a_count + a]
                longer.extend([*path, int(y)] for y in row.indices)
        paths = longer
        for path in paths:
            q = prod.states[path, 1]
            f = potential.shaping(q[:-1], q[1:])
            total = sum(GAMMA**t * f[t] for t in range(len(f)))
            psi = potential.values
            assert abs(total - (GAMMA ** (len(path) - 1) * psi[q[-1]] - psi[q[0]])) < 1e-9
            checked += 1
            ended += bool(prod.absorbing[path[-1]])  # there the sum is −Ψ(q_0)
    assert checked > 1000 and ended > 100


def test_potential_values_are_checked_and_round_trip(fitted) -> None:
    engine, prod, demos = fitted
    potential = stage_potential(engine, prod, demos)
    again = StagePotential.from_json(potential.to_json())
    assert np.array_equal(again.values, potential.values)
    assert again.sources == potential.sources and again.gamma == potential.gamma
    with pytest.raises(ValueError, match="absorbing DFA state 2"):
        StagePotential(np.array([1.0, 2.0, 3.0, 0.0]), ("policy",) * 4, potential.absorbing, 0.9)
    with pytest.raises(ValueError, match="one value, one source"):
        StagePotential(np.zeros(3), ("policy",) * 4, potential.absorbing, 0.9)
    with pytest.raises(ValueError, match="finite"):
        StagePotential(np.array([np.nan, 0, 0, 0]), ("policy",) * 4, potential.absorbing, 0.9)
    with pytest.raises(ValueError, match="keys"):
        StagePotential.from_json({"values": [0.0]})
    with pytest.raises(ValueError, match="weights must be"):
        stage_potential(engine, prod, demos, weights="expert")  # type: ignore[arg-type]  # on purpose
    with pytest.raises(ValueError, match="no demonstrations"):
        stage_potential(engine, prod)
    with pytest.raises(ValueError, match="read-only"):
        potential.values[0] = 1.0


DOORKEY_ATOMS = ("carrying_key", "door_open", "at_goal")


@pytest.fixture(scope="module")
def doorkey():
    """The fit of examples/sb3_doorkey.py: DoorKey-5, layout 0, 60 expert demonstrations,
    60 TODIRL steps, the one-hot 7×7 view as obs(s)."""
    pytest.importorskip("minigrid")
    from automata.minigrid import enumerate_minigrid
    from irl.ground_truth import expert_demonstrations

    task = spec.compile("F (carrying_key & F (door_open & F at_goal))", atoms=DOORKEY_ATOMS)
    env = gym.make("MiniGrid-DoorKey-5x5-v0")
    mdp = enumerate_minigrid(env, labels=DOORKEY_ATOMS, view=7, start="room", seed=0)
    prod = product(mdp, task)
    demos = expert_demonstrations(prod, 60, seed=0, horizon=100)
    engine = TODIRL(gamma=0.95, seed=0, lr=0.01)
    engine.fit(prod, demos, 60, progress=False)
    return task, prod, demos, engine


@pytest.mark.slow
def test_doorkey_potential_rises_with_progress_where_the_levels_do_not(doorkey) -> None:
    """TODIRL's default puts the live stages' levels within a few percent of each other,
    the stage potential rises from no key to key to door open."""
    task, prod, demos, engine = doorkey
    dfa = task.dfa
    q0 = dfa.initial
    q_key = dfa.step(q0, frozenset({"carrying_key"}))
    q_door = dfa.step(q_key, frozenset({"carrying_key", "door_open"}))
    order = [q0, q_key, q_door]
    assert len(set(order)) == 3 and not any(q in dfa.accepting for q in order)
    levels = engine.reward(prod).max(axis=1)
    by_stage = [levels[prod.states[:, 1] == q].mean() for q in order]
    assert np.ptp(by_stage) < 0.1 * abs(np.mean(by_stage))  # nearly one level
    psi = stage_potential(engine, prod, demos).values[order]
    assert psi[0] < psi[1] < psi[2]
    assert min(np.diff(psi)) > 1.0  # steps a learner can see, in reward units


@pytest.mark.parametrize("which", ["stage", "feature"])
def test_shaping_leaves_every_policys_advantages_alone(fitted, which: str) -> None:
    """For any policy π (here a random one), Q^π_Ψ = Q^π − Ψ(x) and V^π_Ψ = V^π − Ψ(x):
    the advantages a policy-gradient learner estimates are the unshaped ones once its
    critic has learnt the offset −Ψ(q) (docs/runtime.md, "stable-baselines3")."""
    engine, prod, demos = fitted
    r, term = engine.reward(prod), engine.terminal_reward(prod)
    on_state = potential_on(which, engine, prod, demos)
    pi = np.random.default_rng(4).dirichlet(np.ones(prod.num_actions), size=prod.num_states)
    p, live = dense(prod), ~prod.absorbing

    def evaluate(reward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        chain = np.einsum("xa,xay->xy", pi, p)
        chain[~live] = 0.0  # absorbing: worth their terminal reward, no further steps
        rhs = np.where(live, (pi * reward).sum(axis=1), term)
        v = np.linalg.solve(np.eye(prod.num_states) - GAMMA * chain, rhs)
        return reward + GAMMA * p @ v, v

    q, v = evaluate(r)
    q_s, v_s = evaluate(shaped_reward(prod, r, on_state))
    assert np.allclose(v_s, v - on_state, atol=1e-9)
    advantage, advantage_s = q - v[:, None], q_s - v_s[:, None]
    assert np.allclose(advantage_s[live], advantage[live], atol=1e-9)
    assert not np.allclose(shaped_reward(prod, r, on_state)[live], r[live])  # rewards differ


@pytest.fixture(scope="module")
def feature(fitted) -> FeaturePotential:
    engine, prod, _ = fitted
    return feature_potential(engine, prod)


def test_feature_potential_regresses_the_soft_value(fitted, feature) -> None:
    """Φ is close to the reference V_θ on every live state (within a stage too, where a
    potential of q is constant), 0 on absorbing ones; its reported error is its error."""
    engine, prod, _ = fitted
    v, _ = reference_soft(engine, prod)
    q, live = prod.states[:, 1], ~prod.absorbing
    phi = feature.values_at(prod.features, q)
    assert np.array_equal(phi[~live], np.zeros((~live).sum()))
    error = np.sqrt(np.mean((phi[live] - v[live]) ** 2))
    assert error == pytest.approx(feature.training_rmse, abs=1e-5)  # v: the reference's V_θ
    assert error < 0.05 * v[live].std()
    for stage in (0, 1):
        on = live & (q == stage)
        assert np.corrcoef(phi[on], v[on])[0, 1] > 0.99
    assert np.allclose(soft_values(engine, prod), v, atol=1e-6)
    assert feature.gamma == GAMMA and feature.absorbing.tolist() == [0, 0, 1, 1]
    one = feature.values_at(prod.features[3], [int(q[3])])  # one row as (d,)
    assert one[0] == pytest.approx(phi[3], abs=1e-12)


def test_feature_potential_values_are_its_torch_modules(fitted, feature) -> None:
    """values_at runs f_φ as numpy matrix products; the torch module (what export_reward
    stores) gives the same Φ on every product state, absorbing ones included, and a
    potential built from a network is not changed by training that network on."""
    _, prod, _ = fitted
    q = np.asarray(prod.states[:, 1], dtype=np.int64)
    onehot = np.eye(feature.num_dfa_states)[q]
    with torch.no_grad():
        by_torch = feature.module()(torch.from_numpy(prod.features), torch.from_numpy(onehot))
    assert feature._numpy is not None  # the numpy path is the one under test
    assert np.allclose(feature.values_at(prod.features, q), by_torch.numpy(), rtol=0, atol=1e-12)
    layer = torch.nn.Linear(prod.features.shape[1] + 4, 1, dtype=torch.float64)
    own = FeaturePotential(torch.nn.Sequential(layer), feature.layout, feature.absorbing, GAMMA)
    before = own.values_at(prod.features, q)
    with torch.no_grad():
        layer.bias.add_(1.0)
    assert np.array_equal(own.values_at(prod.features, q), before)


def test_feature_shaping_telescopes_on_every_path(fitted, feature) -> None:
    """Every path of up to 4 steps from the start: Σ γ^t F_t = γ^T Φ(x_T) − Φ(x_0), with F
    from FeaturePotential.shaping_rewards on the states' features; on paths that end
    absorbed that is −Φ(x_0), whatever the path."""
    _, prod, _ = fitted
    phi = feature.values_at(prod.features, prod.states[:, 1])
    start = prod.index_of(0, 0)
    assert start is not None
    p, a_count = prod.transitions, prod.num_actions
    paths: list[list[int]] = [[start]]
    checked = ended = 0
    for _ in range(4):
        paths = [
            [*path, int(y)]
            for path in paths
            if not prod.absorbing[path[-1]]
            for a in range(a_count)
            for y in p[path[-1] * a_count + a].indices
        ]
        for path in paths:
            x = np.array(path)
            f = feature.shaping_rewards(
                prod.features[x[:-1]], prod.states[x[:-1], 1], prod.features[x[1:]],
                prod.states[x[1:], 1],
            )  # fmt: skip
            total = sum(GAMMA**t * f[t] for t in range(len(f)))
            assert total == pytest.approx(GAMMA ** (len(x) - 1) * phi[x[-1]] - phi[x[0]], abs=1e-9)
            if prod.absorbing[x[-1]]:
                assert total == pytest.approx(-phi[x[0]], abs=1e-9)
                ended += 1
            checked += 1
    assert checked > 1000 and ended > 100


def test_feature_potential_refuses_what_does_not_fit(fitted, feature) -> None:
    engine, prod, _ = fitted
    with pytest.raises(LayoutError, match="dimension 9"):
        feature.values_at(np.zeros((2, 10)), [0, 1])
    with pytest.raises(LayoutError, match="DFA state 4"):
        feature.values_at(np.zeros((1, 9)), [4])
    with pytest.raises(LayoutError, match="dimension 10"):
        feature_potential(engine, lake_product(features=np.eye(9, 10)))
    with pytest.raises(ValueError, match="steps must be positive"):
        feature_potential(engine, prod, steps=0)
    with pytest.raises(RuntimeError, match="not fitted"):
        feature_potential(TODIRL(gamma=GAMMA), prod)
    other = lake_task(LAKE_TASK + "task goal = F goal\n", "goal")
    with pytest.raises(ValueError, match="another DFA"):
        feature_potential(engine, [prod, product(prod.mdp, other)])
    with pytest.raises(ValueError, match="one absorbing flag"):
        FeaturePotential(torch.nn.Identity(), feature.layout, [True], GAMMA)


@pytest.mark.slow
def test_doorkey_feature_potential_carries_to_a_held_out_layout(doorkey) -> None:
    """Φ fitted on the training layout alone predicts the exact V_θ of the same reward on a
    held-out DoorKey-5 layout, most of whose views the regression never saw: ordered within
    the DFA states (where the stage potential is constant), on the new views too, and closer
    overall than the stage potential (measured: r 0.78 within, 0.82 on the new views; RMS
    error 3.3 against the stage potential's 5.2)."""
    from automata.minigrid import enumerate_minigrid

    task, prod, demos, engine = doorkey
    phi = feature_potential(engine, prod)
    psi = stage_potential(engine, prod, demos)
    env = gym.make("MiniGrid-DoorKey-5x5-v0")
    held = product(enumerate_minigrid(env, labels=DOORKEY_ATOMS, view=7, seed=10_005), task)
    seen = {row.tobytes() for row in prod.features}
    new = np.array([row.tobytes() not in seen for row in held.features])
    assert new.mean() > 0.5  # views the regression never saw
    v, q, live = soft_values(engine, held), held.states[:, 1], ~held.absorbing
    pred = phi.values_at(held.features, q)
    within, sizes = [], []
    for stage in np.unique(q[live]):
        on = live & (q == stage)
        if on.sum() > 5:
            within.append(np.corrcoef(pred[on], v[on])[0, 1])
            sizes.append(on.sum())
    assert np.average(within, weights=sizes) > 0.6
    assert np.corrcoef(pred[live & new], v[live & new])[0, 1] > 0.6
    error = np.sqrt(np.mean((pred[live] - v[live]) ** 2))
    stage_error = np.sqrt(np.mean((psi.values_at(None, q)[live] - v[live]) ** 2))
    assert error < 0.8 * stage_error
