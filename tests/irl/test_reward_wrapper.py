"""irl.reward_wrapper: a fitted TODIRL reward paid by a Gymnasium env, checked against
TODIRL.reward / terminal_reward on the enumerated product of the same lake."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import torch

gym = pytest.importorskip("gymnasium")

import spec  # noqa: E402
from automata import product  # noqa: E402
from automata.envs import from_gymnasium  # noqa: E402
from automata.wrappers import TaskWrapper  # noqa: E402
from irl import TODIRL, hard_value_iteration, sample_demonstrations  # noqa: E402
from irl.models import LayoutError  # noqa: E402
from irl.reward_wrapper import (  # noqa: E402
    LearnedReward,
    RewardWrapper,
    VectorRewardWrapper,
    export_reward,
    relabel,
)
from irl.shaping import (  # noqa: E402
    FeaturePotential,
    StagePotential,
    feature_potential,
    stage_potential,
)
from tests._lake import LAKE, LAKE_TASK, lake_labels, lake_task  # noqa: E402

OPEN_TASK = LAKE_TASK + "task key_then_goal_anyhow = (!goal U key) & F goal\n"
KEY = 1
CELLS = "".join(LAKE)
LABELS = lake_labels(key=KEY)
EYE = np.eye(len(CELLS))


def lake_features(u) -> np.ndarray:
    """obs(s): the one-hot cell, as in the enumerated MDP below."""
    return EYE[u.s]


def task():
    return lake_task()


def lake_env() -> TaskWrapper:
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
    return TaskWrapper(env, task(), labels=lambda u: LABELS[u.s])


@pytest.fixture(scope="module")
def fitted():
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
    mdp = from_gymnasium(env, labels=lambda s: LABELS[s], features=EYE, gamma=0.9)
    prod = product(mdp, task())
    N, A = prod.num_states, prod.num_actions
    _, _, expert = hard_value_iteration(
        prod, np.zeros((N, A)), 0.9, terminal=prod.success.astype(float)
    )
    demos = sample_demonstrations(prod, expert, 20, horizon=30, seed=0)
    engine = TODIRL(gamma=0.9, seed=0, lr=0.02)
    engine.fit(prod, demos, iterations=15, progress=False)
    return engine, prod, (engine.reward(prod), engine.terminal_reward(prod))


def fitted_demos(fitted):
    """The fixture's demonstrations again (the same seed on the same product)."""
    _, prod, _ = fitted
    N, A = prod.num_states, prod.num_actions
    _, _, expert = hard_value_iteration(
        prod, np.zeros((N, A)), 0.9, terminal=prod.success.astype(float)
    )
    return sample_demonstrations(prod, expert, 20, horizon=30, seed=0)


def expected_reward(fitted, s, q, a, s2, q2) -> float:
    """r_t from TODIRL's own arrays: R(x, a) + γ R_term(x') on entering an absorbing x'."""
    engine, prod, (reward, terminal) = fitted
    x, x2 = prod.index_of(s, q), prod.index_of(s2, q2)
    r = reward[x, a]
    if prod.absorbing[x2]:
        r += engine.gamma * terminal[x2]
    return float(r)


def test_single_env_pays_the_product_reward(fitted) -> None:
    engine, prod, _ = fitted
    env = RewardWrapper(lake_env(), engine, features=lake_features)
    steps, last = _play_and_check(env, fitted, episodes=30, seed=0)
    ends = sum(bool(prod.absorbing[prod.index_of(s, q)]) for s, q in last)
    assert steps > 50 and ends > 10


def _play_and_check(env, fitted, *, episodes: int, seed: int) -> tuple[int, list[tuple[int, int]]]:
    """Random play; every step's reward (and ``info["learned_reward"]``) must be TODIRL's
    r_t of that transition. Returns the steps taken and each episode's last (s, q)."""
    rng = np.random.default_rng(seed)
    steps, last = 0, []
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        done = False
        while not done:
            a = int(rng.integers(4))
            s, q = int(obs["observation"]), int(obs["task_state"])
            obs, reward, terminated, truncated, info = env.step(a)
            s2, q2 = int(obs["observation"]), int(obs["task_state"])
            assert reward == pytest.approx(expected_reward(fitted, s, q, a, s2, q2), abs=1e-5)
            assert info["learned_reward"] == reward
            steps += 1
            done = terminated or truncated
        last.append((s2, q2))
    return steps, last


def test_sum_mode_adds_the_task_reward(fitted) -> None:
    engine, _, _ = fitted
    env = RewardWrapper(lake_env(), engine, features=lake_features, reward="sum")
    env.reset(seed=0)
    total_gap = []
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(int(env.action_space.sample()))
        task_part = 1.0 if info["accepted"] and terminated else 0.0
        total_gap.append(reward - info["learned_reward"] - task_part)
        if terminated or truncated:
            env.reset()
    assert np.allclose(total_gap, 0.0)


@pytest.mark.parametrize("device", ["cpu", "cuda"])
def test_vector_env_batched(fitted, device: str) -> None:
    if device == "cuda" and not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    engine = fitted[0]
    n = 5
    venv = gym.vector.SyncVectorEnv([lake_env for _ in range(n)])
    env = VectorRewardWrapper(venv, engine, features=lake_features, device=device)
    assert env.learned.device.type == device
    obs, _ = env.reset(seed=7)
    rng = np.random.default_rng(1)
    was_done = np.zeros(n, dtype=bool)
    checked = 0
    for _ in range(60):
        a = rng.integers(4, size=n)
        s, q = obs["observation"].copy(), obs["task_state"].copy()
        obs, reward, terminated, truncated, _ = env.step(a)
        for i in range(n):
            if was_done[i]:
                assert reward[i] == 0.0  # autoreset: this sub-env was reset, not stepped
                continue
            s2, q2 = int(obs["observation"][i]), int(obs["task_state"][i])
            expected = expected_reward(fitted, int(s[i]), int(q[i]), int(a[i]), s2, q2)
            assert reward[i] == pytest.approx(expected, abs=1e-5)
            checked += 1
        was_done = terminated | truncated
    assert checked > 100
    venv.close()


def test_vector_reward_on_task_vector_env_is_the_same(fitted) -> None:
    from automata.wrappers import TaskVectorEnv

    engine = fitted[0]
    n = 4

    def lake():
        return gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)

    batched = VectorRewardWrapper(
        TaskVectorEnv([lake] * n, task(), labels=lambda u: LABELS[u.s]),
        engine,
        features=lake_features,
    )
    reference = VectorRewardWrapper(
        gym.vector.SyncVectorEnv([lake_env] * n), engine, features=lake_features
    )
    batched.reset(seed=2)
    reference.reset(seed=2)
    rng = np.random.default_rng(3)
    for _ in range(80):
        a = rng.integers(4, size=n)
        _, r_b, t_b, _, _ = batched.step(a)
        _, r_r, t_r, _, _ = reference.step(a)
        assert np.array_equal(t_b, t_r)
        assert np.allclose(r_b, r_r, atol=1e-6)


def test_vector_wrapper_needs_sync_and_task_wrappers(fitted) -> None:
    engine, _, _ = fitted
    venv = gym.vector.AsyncVectorEnv([lake_env, lake_env])
    try:
        with pytest.raises(TypeError, match="SyncVectorEnv"):
            VectorRewardWrapper(venv, engine, features=lake_features)
    finally:
        venv.close()
    bare = gym.vector.SyncVectorEnv([lambda: gym.make("FrozenLake-v1", desc=LAKE)])
    with pytest.raises(TypeError, match=r"no automata\.wrappers\.TaskWrapper"):
        VectorRewardWrapper(bare, engine, features=lake_features)


def test_model_that_does_not_fit_is_refused(fitted) -> None:
    engine, _, _ = fitted
    with pytest.raises(LayoutError, match="features have dimension 3"):
        RewardWrapper(lake_env(), engine, features=lambda u: np.zeros(3))
    other = spec.compile("F goal & G !hole", atoms=("key", "goal", "hole"), exclusive=True)
    env = TaskWrapper(gym.make("FrozenLake-v1", desc=LAKE), other, labels=lambda u: None)
    with pytest.raises(LayoutError, match="DFA"):
        RewardWrapper(env, engine, features=lake_features)
    cart = TaskWrapper(gym.make("CartPole-v1"), task(), labels=lambda u: None)
    with pytest.raises(LayoutError, match="actions"):
        RewardWrapper(cart, engine, features=lambda u: np.zeros(9))
    with pytest.raises(RuntimeError, match="not fitted"):
        RewardWrapper(lake_env(), TODIRL(), features=lake_features)


def test_relabel_under_every_dfa_state(fitted) -> None:
    """relabel's rewards equal the network on explicit obs ⊕ onehot(q) ⊕ onehot(a) rows."""
    engine, _, _ = fitted
    learned = LearnedReward(engine)
    table = lake_env().table
    rng = np.random.default_rng(2)
    B = 6
    s, s2 = rng.integers(9, size=B), rng.integers(9, size=B)
    a = rng.integers(4, size=B)
    cols = np.array([table.column(task().letter(LABELS[k])) for k in s2])
    q, next_q, rewards, terminated = relabel(learned, table, EYE[s], a, EYE[s2], cols)
    live = np.flatnonzero(~table.absorbing)
    assert q.size == B * live.size
    Q = table.num_states
    net = copy.deepcopy(engine.model).double()
    k = 0
    for b in range(B):
        for j in live.tolist():
            assert q[k] == j
            target = table.step(j, cols[b])
            assert next_q[k] == target and terminated[k] == table.absorbing[target]
            row = np.concatenate([EYE[s[b]], np.eye(Q)[j], np.eye(4)[a[b]]])
            with torch.no_grad():
                expected = float(net(torch.from_numpy(row[None]))[0])
                if table.absorbing[target]:
                    end = np.concatenate([EYE[s2[b]], np.eye(Q)[target], np.zeros(4)])
                    expected += engine.gamma * float(net(torch.from_numpy(end[None]))[0])
            assert rewards[k] == pytest.approx(expected, abs=1e-5)
            k += 1


def make_potential(kind: str, fitted) -> StagePotential | FeaturePotential:
    """The stage potential, or the feature potential (Φ of the one-hot cell and q)."""
    engine, prod, _ = fitted
    if kind == "stage":
        return stage_potential(engine, prod, fitted_demos(fitted))
    return feature_potential(engine, prod, steps=500)


def potential_at(psi, s: int, q: int) -> float:
    """Ψ(x) of the lake state s in DFA state q, through the potential's own values_at."""
    return float(psi.values_at(EYE[s][None], [q])[0])


def torch_potential(psi, s: int, q: int) -> float:
    """Ψ(x) through the potential's torch module (what export_reward stores), not the
    numpy path of values_at that the wrapper runs."""
    onehot = torch.from_numpy(np.eye(psi.num_dfa_states)[[q]])
    with torch.no_grad():
        return float(psi.module()(torch.from_numpy(EYE[s][None]), onehot)[0])


@pytest.mark.parametrize("kind", ["stage", "feature"])
def test_the_kept_potential_never_crosses_a_reset(fitted_models, kind: str) -> None:
    """RewardWrapper evaluates Ψ once a step and keeps Ψ(x') for the next; every step —
    the first after a reset at an absorbed end or in mid-episode included — still pays
    γ Ψ(x') − Ψ(x) of its own episode, Ψ from the potential's torch module. (Carried over
    a reset, the kept Ψ would be the last episode's: 0 after an absorbed end, Ψ of a
    live cell after a reset in mid-episode, not Ψ of the start cell.)"""
    fitted = fitted_models["seed"]
    engine = fitted[0]
    psi = make_potential(kind, fitted)
    plain = RewardWrapper(lake_env(), engine, features=lake_features)
    shaped = RewardWrapper(lake_env(), engine, features=lake_features, potential=psi)
    rng = np.random.default_rng(11)
    resets = {"absorbed": 0, "mid-episode": 0}
    obs, _ = plain.reset(seed=0)
    shaped.reset(seed=0)
    for _ in range(600):
        a = int(rng.integers(4))
        s, q = int(obs["observation"]), int(obs["task_state"])
        obs, r, terminated, truncated, _ = plain.step(a)
        _, r_shaped, *_ = shaped.step(a)
        s2, q2 = int(obs["observation"]), int(obs["task_state"])
        expected = engine.gamma * torch_potential(psi, s2, q2) - torch_potential(psi, s, q)
        assert float(r_shaped) - float(r) == pytest.approx(expected, abs=1e-9)
        if terminated or truncated or rng.random() < 0.1:
            resets["absorbed" if terminated else "mid-episode"] += 1
            seed = int(rng.integers(1000))
            obs, _ = plain.reset(seed=seed)
            shaped.reset(seed=seed)
    assert min(resets.values()) > 5


@pytest.mark.parametrize("model", ["levels", "state"])
def test_the_kept_progress_value_never_crosses_a_reset(fitted_models, model: str) -> None:
    """The progress form keeps Φ(x') for the next step too; after a reset (absorbed or in
    mid-episode) each step still pays γ (Φ(x') − Φ(x)) of its own episode, Φ from
    TODIRL's arrays, and nothing on leaving an absorbing state."""
    fitted = fitted_models[model]
    env = RewardWrapper(lake_env(), fitted[0], features=lake_features, form="progress")
    rng = np.random.default_rng(12)
    resets = {"absorbed": 0, "mid-episode": 0}
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        s, q = int(obs["observation"]), int(obs["task_state"])
        obs, r, terminated, truncated, _ = env.step(int(rng.integers(4)))
        s2, q2 = int(obs["observation"]), int(obs["task_state"])
        expected = 0.9 * (potential(fitted, s2, q2) - potential(fitted, s, q))
        absorbed = fitted[1].absorbing[fitted[1].index_of(s, q)]
        # float32 networks: R_θ to a few float32 ulps, Φ = R_θ / (1 − γ) ten times that
        assert r == pytest.approx(0.0 if absorbed else expected, rel=1e-6, abs=1e-4)
        if terminated or truncated or rng.random() < 0.1:
            resets["absorbed" if terminated else "mid-episode"] += 1
            obs, _ = env.reset(seed=int(rng.integers(1000)))
    assert min(resets.values()) > 5


@pytest.mark.parametrize("model", ["levels", "state", "seed"])
def test_one_step_reward_is_the_batch_reward(fitted_models, model: str) -> None:
    """LearnedReward.step_reward (the wrapper's per-step path) is step_rewards of one row
    on every (s, q, a, s', q') from a live q, entering an absorbing q' included; the
    potentials' value(features, q) is values_at of one row."""
    engine = fitted_models[model][0]
    learned = LearnedReward(engine)
    table = lake_env().table
    live = np.flatnonzero(~table.absorbing)
    assert table.absorbing.any()
    for s in range(len(CELLS)):
        for q in live.tolist():
            for a in range(4):
                for s2 in (0, 4, 8):
                    for q2 in range(table.num_states):
                        one = learned.step_reward(table, EYE[s], q, a, EYE[s2], q2)
                        batch = learned.step_rewards(
                            table, EYE[s][None], np.array([q]), np.array([a]), EYE[s2][None],
                            np.array([q2]),
                        )  # fmt: skip
                        assert one == pytest.approx(float(batch[0]), rel=1e-12, abs=1e-12)
    if learned.state_only:
        for s in range(len(CELLS)):
            for q_all in range(table.num_states):
                one = learned.progress_value(table, EYE[s], q_all)
                batch = learned.progress_potential(table, EYE[s][None], np.array([q_all]))
                assert one == pytest.approx(float(batch[0]), rel=1e-12, abs=1e-12)
    with pytest.raises(ValueError, match="action 4 is not one of the 4"):
        learned.step_reward(table, EYE[0], int(live[0]), 4, EYE[1], int(live[0]))
    for kind in ("stage", "feature"):
        psi = make_potential(kind, fitted_models[model])
        for s in range(len(CELLS)):
            for q_all in range(table.num_states):
                expected = float(psi.values_at(EYE[s][None], [q_all])[0])
                assert psi.value(EYE[s], q_all) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_numpy_forward_is_the_torch_forward(dtype: torch.dtype) -> None:
    """The networks the wrappers run as numpy matrix products give torch's outputs; a
    module of another structure is left to torch (None)."""
    from irl._numpy_forward import numpy_forward
    from irl.models import RewardMLP, StageLevelReward, StateOnlyRewardMLP

    torch.manual_seed(0)
    known = [
        RewardMLP(10, (7, 5)),
        StateOnlyRewardMLP(5, 3, 2, (6,)),  # reads the first 8 of 10 columns
        torch.nn.Sequential(
            torch.nn.Linear(10, 4), torch.nn.ReLU(), torch.nn.Linear(4, 1, bias=False)
        ),
    ]
    x = np.random.default_rng(0).normal(size=(13, 10))
    for net in known:
        net = net.to(dtype)
        forward = numpy_forward(net)
        assert forward is not None
        with torch.no_grad():
            expected = net(torch.from_numpy(x).to(dtype)).reshape(-1).double().numpy()
        out = forward(x)
        assert out.dtype == np.float64 and out.shape == (13,)
        tol = 1e-6 if dtype == torch.float32 else 1e-12
        assert np.allclose(out, expected, rtol=tol, atol=tol)
    tanh = torch.nn.Sequential(torch.nn.Linear(10, 1), torch.nn.Tanh())
    assert numpy_forward(tanh) is None
    assert numpy_forward(StageLevelReward(5, 3, 2)) is None


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["stage", "feature"])
def test_exported_reward_loads_without_todirl(fitted, tmp_path, kind: str) -> None:
    """The TorchScript file is evaluated in a fresh process that never imports irl; it
    carries the shaping potential (potential_of: Ψ_q, or Φ of the features) and γ."""
    import json
    import subprocess
    import sys

    engine, prod, (reward, terminal) = fitted
    shaping = make_potential(kind, fitted)
    path = export_reward(engine, tmp_path / "reward.pt", potential=shaping)
    s, q = prod.states[:, 0], prod.states[:, 1]
    A = prod.num_actions
    code = f"""
import json, sys, torch
f = torch.jit.load({str(path)!r})
obs = torch.eye(9)[torch.tensor({s.tolist()})]
q = torch.tensor({q.tolist()})
rows = [f(obs, q, torch.full_like(q, a)).tolist() for a in range({A})]
rows.append(f(obs, q, torch.full_like(q, -1)).tolist())
loaded = sorted(m.split(".")[0] for m in sys.modules)
print(json.dumps({{"rows": rows, "irl": "irl" in loaded, "automata": "automata" in loaded,
                  "potential": f.potential_of(obs, q).tolist(), "gamma": float(f.gamma)}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    got = json.loads(out.stdout)
    assert not got["irl"] and not got["automata"]
    assert got["gamma"] == engine.gamma
    assert np.allclose(got["potential"], shaping.values_at(EYE[s], q), atol=1e-12)
    assert np.array_equal(
        np.array(got["potential"])[prod.absorbing], np.zeros(prod.absorbing.sum())
    )
    if kind == "feature":  # a potential that varies within a stage, exported as such
        assert np.ptp(np.array(got["potential"])[(q == 0) & ~prod.absorbing]) > 0.1
    rows = np.array(got["rows"])
    assert np.allclose(rows[:A].T, reward, atol=1e-5)
    absorbing = prod.absorbing
    assert np.allclose(rows[A][absorbing], terminal[absorbing], atol=1e-5)


def test_docs_runtime_code_blocks_run() -> None:
    """Every ```python block of docs/runtime.md runs, in order, in one namespace."""
    import re
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "runtime.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert len(blocks) >= 5
    namespace: dict = {}
    for k, block in enumerate(blocks):
        exec(compile(block, f"docs/runtime.md block {k}", "exec"), namespace)


def fit(model: str):
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
    mdp = from_gymnasium(env, labels=lambda s: LABELS[s], features=EYE, gamma=0.9)
    prod = product(mdp, task())
    N, A = prod.num_states, prod.num_actions
    _, _, expert = hard_value_iteration(
        prod, np.zeros((N, A)), 0.9, terminal=prod.success.astype(float)
    )
    demos = sample_demonstrations(prod, expert, 20, horizon=30, seed=0)
    engine = TODIRL(model, gamma=0.9, seed=0, lr=0.02)
    engine.fit(prod, demos, iterations=15, progress=False)
    return engine, prod, (engine.reward(prod), engine.terminal_reward(prod))


@pytest.fixture(scope="module")
def fitted_models(fitted):
    """The default (a level per stage: the wrapper's table path) and two networks that
    read obs(s) (the forward path): one of the state alone, one of the action too."""
    return {"levels": fitted, "state": fit("state"), "seed": fit("seed")}


def potential(fitted, s: int, q: int) -> float:
    """Φ(x) from TODIRL's own arrays: R(x)/(1 − γ) live, R_term(x) absorbing."""
    engine, prod, (reward, terminal) = fitted
    x = prod.index_of(s, q)
    if prod.absorbing[x]:
        return float(terminal[x])
    assert np.ptp(reward[x]) < 1e-9  # a reward of the state alone
    return float(reward[x, 0]) / (1.0 - engine.gamma)


@pytest.mark.parametrize("model", ["levels", "state", "seed"])
def test_both_paths_pay_the_product_reward(fitted_models, model: str) -> None:
    """The stage table (levels) and the forward pass (the networks) pay TODIRL's r_t."""
    fitted = fitted_models[model]
    env = RewardWrapper(lake_env(), fitted[0], features=lake_features)
    assert (env.learned.by_stage is not None) == (model == "levels")
    steps, _ = _play_and_check(env, fitted, episodes=10, seed=4)
    assert steps > 20


@pytest.mark.parametrize("model", ["levels", "state"])
def test_progress_form_has_the_same_return(fitted_models, model: str) -> None:
    """form='progress': r'_t = γ(Φ(x') − Φ(x)) from TODIRL's arrays, and along every episode
    that ends absorbed Σ γ^t r'_t = Σ γ^t r_t − Φ(x_0) (the two forms in lockstep)."""
    fitted = fitted_models[model]
    engine = fitted[0]
    gamma = engine.gamma
    plain = RewardWrapper(lake_env(), engine, features=lake_features)
    progress = RewardWrapper(lake_env(), engine, features=lake_features, form="progress")
    rng = np.random.default_rng(5)
    ended = 0
    for episode in range(40):
        obs, _ = plain.reset(seed=episode)
        obs_p, _ = progress.reset(seed=episode)
        x0 = (int(obs["observation"]), int(obs["task_state"]))
        ret = ret_p = 0.0
        for t in range(100):
            a = int(rng.integers(4))
            s, q = int(obs["observation"]), int(obs["task_state"])
            obs, r, terminated, truncated, _ = plain.step(a)
            obs_p, r_p, term_p, trunc_p, _ = progress.step(a)
            assert obs_p == obs and (term_p, trunc_p) == (terminated, truncated)
            s2, q2 = int(obs["observation"]), int(obs["task_state"])
            phi = gamma * (potential(fitted, s2, q2) - potential(fitted, s, q))
            assert r_p == pytest.approx(phi, rel=1e-6, abs=1e-4)  # float32 nets; Φ = R / (1 - γ)
            ret, ret_p = ret + gamma**t * r, ret_p + gamma**t * r_p
            if terminated or truncated:
                break
        if terminated:
            ended += 1
            assert ret_p == pytest.approx(ret - potential(fitted, *x0), abs=1e-3)
    assert ended > 10


def test_progress_form_on_vectors_and_its_refusals(fitted_models) -> None:
    engine = fitted_models["levels"][0]
    n = 4
    batched = VectorRewardWrapper(
        gym.vector.SyncVectorEnv([lake_env] * n), engine, features=lake_features, form="progress"
    )
    singles = [RewardWrapper(lake_env(), engine, features=lake_features, form="progress")
               for _ in range(n)]  # fmt: skip
    batched.reset(seed=[10 + i for i in range(n)])
    for i, env in enumerate(singles):
        env.reset(seed=10 + i)
    rng = np.random.default_rng(6)
    finished = just_done = np.zeros(n, dtype=bool)
    compared = 0
    for _ in range(40):
        a = rng.integers(4, size=n)
        _, r_b, term, trunc, _ = batched.step(a)
        assert (r_b[just_done] == 0.0).all()  # autoreset: reset, not stepped
        for i, env in enumerate(singles):
            if not finished[i]:  # the first episode of each, in lockstep
                _, r, _, _, _ = env.step(int(a[i]))
                assert r_b[i] == pytest.approx(r, abs=1e-9)
                compared += 1
        just_done = term | trunc
        finished = finished | just_done
    assert compared > 20 and finished.any()
    with pytest.raises(ValueError, match="reads the action"):
        RewardWrapper(lake_env(), fitted_models["seed"][0], features=lake_features,
                      form="progress")  # fmt: skip
    with pytest.raises(ValueError, match="form must be"):
        RewardWrapper(lake_env(), engine, features=lake_features, form="shaped")  # type: ignore[arg-type]  # not a form, on purpose


@dataclasses.dataclass
class _Episode:
    """One episode of :func:`_lockstep_episodes`: (cell, q) at the reset and after the last
    step, whether it terminated, and each wrapper's discounted return."""

    start: tuple[int, int]
    end: tuple[int, int]
    terminated: bool
    returns: dict[str, float]


def _lockstep_episodes(
    envs: dict[str, RewardWrapper],
    episodes: int,
    *,
    seed: int,
    on_step: Callable[[tuple[int, int], dict[str, Any]], None] | None = None,
) -> list[_Episode]:
    """Random play with the same actions through every wrapper of ``envs`` (``"plain"``
    leads), reset seeds 0, 1, ...; ``on_step((cell, q) before, steps)`` sees each step's
    results, one per wrapper. Episodes end when terminated or truncated, or at 100 steps."""
    gamma = envs["plain"].learned.gamma
    rng = np.random.default_rng(seed)
    played = []
    for episode in range(episodes):
        obs = {k: env.reset(seed=episode)[0] for k, env in envs.items()}["plain"]
        start = (int(obs["observation"]), int(obs["task_state"]))
        returns = dict.fromkeys(envs, 0.0)
        terminated = False
        for t in range(100):
            a = int(rng.integers(4))
            before = (int(obs["observation"]), int(obs["task_state"]))
            steps = {k: env.step(a) for k, env in envs.items()}
            if on_step is not None:
                on_step(before, steps)
            obs, _, terminated, truncated, _ = steps["plain"]
            for k, (_, r_k, _, _, _) in steps.items():
                returns[k] += gamma**t * float(r_k)
            if terminated or truncated:
                break
        end = (int(obs["observation"]), int(obs["task_state"]))
        played.append(_Episode(start, end, bool(terminated), returns))
    return played


@pytest.mark.parametrize("kind", ["stage", "feature"])
@pytest.mark.parametrize("model", ["levels", "seed"])
def test_potential_shapes_either_form_and_keeps_the_return(
    fitted_models, model: str, kind: str
) -> None:
    """potential=Ψ adds γΨ(x') − Ψ(x) to every step (of r_t, and of r'_t where the model
    allows the progress form), and an episode that ends absorbed gains exactly −Ψ(x_0) —
    for the stage potential and for one of the features that varies within a stage."""
    fitted = fitted_models[model]
    engine, _, _ = fitted
    psi = make_potential(kind, fitted)
    assert potential_at(psi, 0, 0) != potential_at(psi, 0, 1)  # live stages, own values
    if kind == "feature":
        assert potential_at(psi, 0, 0) != potential_at(psi, 3, 0)  # and within a stage
    gamma = engine.gamma
    envs = {"plain": RewardWrapper(lake_env(), engine, features=lake_features)}
    envs["shaped"] = RewardWrapper(lake_env(), engine, features=lake_features, potential=psi)
    if model == "levels":
        envs["progress"] = RewardWrapper(
            lake_env(), engine, features=lake_features, form="progress", potential=psi
        )

    def check_step(before: tuple[int, int], steps: dict[str, Any]) -> None:
        obs, r, terminated, _, _ = steps["plain"]
        (s, q), s2, q2 = before, int(obs["observation"]), int(obs["task_state"])
        shaping = gamma * potential_at(psi, s2, q2) - potential_at(psi, s, q)
        expected = {"plain": r, "shaped": r + shaping}
        if "progress" in envs:
            expected["progress"] = (
                gamma * (potential(fitted, s2, q2) - potential(fitted, s, q)) + shaping
            )
        for k, (_, r_k, term_k, _, info) in steps.items():
            assert term_k == terminated and info["learned_reward"] == r_k
            assert r_k == pytest.approx(expected[k], rel=1e-6, abs=1e-4)

    ended = 0
    for ep in _lockstep_episodes(envs, 40, seed=8, on_step=check_step):
        if ep.terminated:
            ended += 1
            gap = ep.returns["plain"] - potential_at(psi, *ep.start)
            assert ep.returns["shaped"] == pytest.approx(gap, abs=1e-3)
            if "progress" in envs:
                progress_gap = gap - potential(fitted, *ep.start)
                assert ep.returns["progress"] == pytest.approx(progress_gap, abs=1e-3)
    assert ended > 10


@pytest.mark.parametrize("kind", ["stage", "feature"])
def test_vector_wrapper_adds_the_same_shaping(fitted, kind: str) -> None:
    engine, _, _ = fitted
    psi = make_potential(kind, fitted)
    n = 4
    plain = VectorRewardWrapper(
        gym.vector.SyncVectorEnv([lake_env] * n), engine, features=lake_features
    )
    shaped = VectorRewardWrapper(
        gym.vector.SyncVectorEnv([lake_env] * n), engine, features=lake_features, potential=psi
    )
    obs, _ = plain.reset(seed=3)
    shaped.reset(seed=3)
    rng = np.random.default_rng(9)
    just_done = np.zeros(n, dtype=bool)
    ends = 0
    for _ in range(60):
        a = rng.integers(4, size=n)
        s, q = obs["observation"].copy(), obs["task_state"].copy()
        obs, r, term, trunc, _ = plain.step(a)
        _, r_s, term_s, _, _ = shaped.step(a)
        assert np.array_equal(term, term_s)
        after = psi.values_at(EYE[obs["observation"]], obs["task_state"])
        extra = engine.gamma * after - psi.values_at(EYE[s], q)
        assert np.allclose(r_s, np.where(just_done, 0.0, r + extra), atol=1e-9)
        just_done = term | trunc
        ends += int(just_done.sum())
    assert ends > 3  # autoresets were crossed


def test_a_potential_that_does_not_fit_is_refused(fitted, tmp_path) -> None:
    engine, prod, _ = fitted
    psi = stage_potential(engine, prod, fitted_demos(fitted))
    other = StagePotential(np.zeros(3), ("absorbing",) * 3, np.ones(3, dtype=bool), 0.9)
    with pytest.raises(LayoutError, match="DFA of 3 states"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=other)
    moved = StagePotential(psi.values[[0, 2, 1, 3]], psi.sources, psi.absorbing[[0, 2, 1, 3]], 0.9)
    with pytest.raises(LayoutError, match="absorbing at"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=moved)
    assert psi.dfa_fingerprint == engine.layout.dfa_fingerprint is not None
    same_shape = dataclasses.replace(psi, dfa_fingerprint="y")  # another DFA, same size
    with pytest.raises(LayoutError, match="fingerprint y"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=same_shape)
    assert StagePotential.from_json(psi.to_json()).dfa_fingerprint == psi.dfa_fingerprint
    with pytest.raises(LayoutError, match="DFA state -1 is not one"):
        psi.values_at(None, [0, -1])
    discounted = StagePotential(psi.values, psi.sources, psi.absorbing, 0.5)
    with pytest.raises(ValueError, match="one γ"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=discounted)
    phi = feature_potential(engine, prod, steps=500)
    narrow = FeaturePotential(
        torch.nn.Identity(), dataclasses.replace(phi.layout, feature_dim=8), phi.absorbing, 0.9
    )
    with pytest.raises(LayoutError, match=r"potential reads obs\(s\) of dimension 8"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=narrow)
    foreign = FeaturePotential(
        torch.nn.Identity(), dataclasses.replace(phi.layout, dfa_fingerprint="x"), phi.absorbing,
        0.9,
    )  # fmt: skip
    with pytest.raises(LayoutError, match="fingerprint x"):
        VectorRewardWrapper(
            gym.vector.SyncVectorEnv([lake_env]), engine, features=lake_features, potential=foreign
        )
    with pytest.raises(LayoutError, match=r"potential reads obs\(s\) of dimension 8"):
        export_reward(engine, tmp_path / "refused.pt", potential=narrow)
    with pytest.raises(TypeError, match="StagePotential or FeaturePotential"):
        RewardWrapper(lake_env(), engine, features=lake_features, potential=psi.values)  # type: ignore[arg-type]  # bare values, on purpose


@pytest.fixture(scope="module")
def fitted_open():
    """TODIRL's default on the lake under a task that does not name the holes: the lake
    itself ends an episode in a hole while the DFA is still live."""
    open_task = lake_task(OPEN_TASK, "key_then_goal_anyhow")
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
    mdp = from_gymnasium(env, labels=lambda s: LABELS[s], features=EYE, gamma=0.9)
    prod = product(mdp, open_task)
    _, _, expert = hard_value_iteration(
        prod, np.zeros((prod.num_states, prod.num_actions)), 0.9,
        terminal=prod.success.astype(float),
    )  # fmt: skip
    demos = sample_demonstrations(prod, expert, 20, horizon=30, seed=0)
    engine = TODIRL(gamma=0.9, seed=0, lr=0.02)
    engine.fit(prod, demos, iterations=15, progress=False)

    def make_env() -> TaskWrapper:
        lake = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=True)
        return TaskWrapper(lake, open_task, labels=lambda u: LABELS[u.s])

    return engine, prod, demos, make_env


@pytest.mark.parametrize("kind", ["stage", "feature"])
def test_an_episode_the_env_ends_in_a_live_dfa_state_keeps_both_identities(
    fitted_open, kind: str
) -> None:
    """A hole the task does not name ends the episode with the DFA live: Φ and Ψ of that
    last state count as 0, so the shaped return is still the plain one less Ψ(x_0), and
    the progress form's less Φ(x_0) too (with γ Ψ(x_T) paid on the last step they were
    off by γ^T Ψ(x_T)); the vector wrapper pays the single wrapper's rewards step by step."""
    engine, prod, demos, make_env = fitted_open
    if kind == "stage":
        psi: StagePotential | FeaturePotential = stage_potential(engine, prod, demos)
    else:
        psi = feature_potential(engine, prod, steps=500)
    envs = {
        "plain": RewardWrapper(make_env(), engine, features=lake_features),
        "shaped": RewardWrapper(make_env(), engine, features=lake_features, potential=psi),
        "progress": RewardWrapper(
            make_env(), engine, features=lake_features, form="progress", potential=psi
        ),
    }
    table = envs["plain"].task_wrapper.table
    ended_live = 0
    for ep in _lockstep_episodes(envs, 60, seed=11):
        if ep.terminated and not table.absorbing[ep.end[1]]:
            ended_live += 1
            psi0 = potential_at(psi, *ep.start)
            phi0 = envs["plain"].learned.progress_value(table, EYE[ep.start[0]], ep.start[1])
            plain = ep.returns["plain"]
            assert ep.returns["shaped"] == pytest.approx(plain - psi0, abs=1e-9)
            assert ep.returns["progress"] == pytest.approx(plain - psi0 - phi0, abs=1e-9)
    assert ended_live > 10  # the holes end many random walks

    n = 4
    batched = VectorRewardWrapper(
        gym.vector.SyncVectorEnv([make_env] * n),
        engine,
        features=lake_features,
        form="progress",
        potential=psi,
    )
    singles = [
        RewardWrapper(make_env(), engine, features=lake_features, form="progress", potential=psi)
        for _ in range(n)
    ]
    batched.reset(seed=[20 + i for i in range(n)])
    for i, env in enumerate(singles):
        env.reset(seed=20 + i)
    rng = np.random.default_rng(12)
    finished = np.zeros(n, dtype=bool)
    live_ends = 0
    for _ in range(40):
        actions = rng.integers(4, size=n)
        obs_b, r_b, term, trunc, _ = batched.step(actions)
        for i, env in enumerate(singles):
            if not finished[i]:  # the first episode of each, in lockstep
                _, r, _, _, _ = env.step(int(actions[i]))
                assert r_b[i] == pytest.approx(r, abs=1e-9)
                live_ends += int(term[i] and not table.absorbing[obs_b["task_state"][i]])
        finished = finished | term | trunc
    assert finished.all() and live_ends >= 1
