"""automata.wrappers: the task DFA beside a Gymnasium env, checked against automata.product."""

from __future__ import annotations

import functools
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

gym = pytest.importorskip("gymnasium")

import spec  # noqa: E402
from automata import FiniteMDP, product  # noqa: E402
from automata.envs import from_gymnasium  # noqa: E402
from automata.errors import LabelError  # noqa: E402
from automata.wrappers import DFATable, RewardMode, TaskWrapper, counterfactual  # noqa: E402
from tests._lake import LAKE, lake_labels, lake_task  # noqa: E402

from ._random_dfas import all_letters  # noqa: E402


def make_lake(desc: list[str] = LAKE, key: int = 1, slippery: bool = True, **kwargs):
    """A FrozenLake wrapped in the task; the label of a cell is its map letter (+ the key)."""
    env = gym.make("FrozenLake-v1", desc=desc, is_slippery=slippery)
    labels = lake_labels(desc, key)
    return TaskWrapper(env, lake_task(), labels=lambda u: labels[u.s], **kwargs)


def lake_product(desc: list[str] = LAKE, key: int = 1, slippery: bool = True):
    env = gym.make("FrozenLake-v1", desc=desc, is_slippery=slippery)
    labels = lake_labels(desc, key)
    return product(from_gymnasium(env, labels=lambda s: labels[s]), lake_task())


def test_runs_are_paths_of_the_product() -> None:
    """Every (s, q) the wrapper visits is a product state, reached by a product transition
    of positive probability, with the same success/failure flags and episode ends."""
    prod = lake_product()
    env = make_lake()
    rng = np.random.default_rng(0)
    A = prod.num_actions
    seen_success = seen_failure = 0
    for episode in range(300):
        obs, info = env.reset(seed=episode)
        x = prod.index_of(int(obs["observation"]), int(obs["task_state"]))
        assert x is not None and prod.initial[x] > 0
        assert info["task_state"] == obs["task_state"]
        done = False
        while not done:
            a = int(rng.integers(A))
            obs, reward, terminated, truncated, info = env.step(a)
            x2 = prod.index_of(int(obs["observation"]), int(obs["task_state"]))
            assert x2 is not None
            assert prod.transitions[x * A + a, x2] > 0
            assert info["accepted"] == prod.success[x2]
            assert info["failed"] == prod.failure[x2]
            # the lake ends at holes and the goal; the task ends at success or failure
            s2 = int(obs["observation"])
            assert terminated == (bool(prod.absorbing[x2]) or "".join(LAKE)[s2] in "HG")
            assert reward == (1.0 if prod.success[x2] else 0.0)
            x, done = x2, terminated or truncated
        seen_success += bool(info["accepted"])
        seen_failure += bool(info["failed"])
    assert seen_success and seen_failure  # both ends were exercised


def test_reset_state_label_is_read() -> None:
    """Semantics 1: a key on the start cell is picked up on entering it."""
    task = lake_task()
    env = make_lake(key=0)
    obs, info = env.reset(seed=0)
    q_key = task.dfa.step(task.dfa.initial, {"key"})
    assert q_key != task.dfa.initial
    assert obs["task_state"] == q_key == info["task_state"]
    assert info["letter"] == frozenset({"key"})
    prod = lake_product(key=0)
    assert prod.initial[prod.index_of(0, q_key)] == 1.0


def test_absorbing_reset_state_pays_on_the_first_step() -> None:
    """An accepting reset state: the first step ends the episode and pays the reward once."""
    dfa = spec.compile("F start").dfa
    env = TaskWrapper(
        gym.make("FrozenLake-v1", desc=LAKE), dfa, labels=lambda u: "start" if u.s == 0 else None
    )
    _, info = env.reset(seed=0)
    assert info["accepted"]
    _, reward, terminated, _, info = env.step(0)
    assert terminated and reward == 1.0 and info["accepted"]


def test_continue_after_success_keeps_q_absorbed() -> None:
    """terminate=False: q stays absorbed (Semantics 5), the reward is paid once."""
    desc = ["SFG", "FFF"]
    dfa = spec.compile("F goal").dfa
    labels = {2: "goal"}
    env = TaskWrapper(
        gym.make("FrozenLake-v1", desc=desc, is_slippery=False),
        dfa,
        labels=lambda u: labels.get(u.s),
        terminate=False,
        reward="sum",
    )
    env.reset(seed=0)
    _, r1, term1, _, info1 = env.step(2)  # right: cell 1
    assert (r1, term1, info1["accepted"]) == (0.0, False, False)
    _, r2, term2, _, info2 = env.step(2)  # right: cell 2, the lake's goal (its reward 1)
    assert info2["accepted"] and r2 == 2.0 and term2  # the lake itself ends there
    q = info2["task_state"]
    assert q in dfa.accepting


def test_failure_reward_and_env_reward_modes() -> None:
    desc = ["SH", "FG"]
    task = lake_task()
    labels = lake_labels(desc, key=2)
    modes: list[tuple[RewardMode, float]] = [("task", -1.0), ("env", 0.0), ("sum", -1.0)]
    for mode, expected in modes:
        env = TaskWrapper(
            gym.make("FrozenLake-v1", desc=desc, is_slippery=False),
            task,
            labels=lambda u: labels[u.s],
            reward=mode,
            failure_reward=-1.0,
        )
        env.reset(seed=0)
        _, reward, terminated, _, info = env.step(2)  # right: into the hole
        assert info["failed"] and terminated and reward == expected


def test_unknown_label_gets_the_error_of_product() -> None:
    task = lake_task()
    mdp = FiniteMDP.from_dense([[[1.0]]], [1.0], [frozenset({"lava"})])
    with pytest.raises(LabelError) as from_product:
        product(mdp, task)
    env = TaskWrapper(gym.make("FrozenLake-v1", desc=LAKE), task, labels=lambda u: "lava")
    with pytest.raises(LabelError) as from_wrapper:
        env.reset(seed=0)
    assert str(from_product.value).startswith("MDP state 0 has label ['lava']: ")
    assert str(from_wrapper.value).startswith("the reset state of episode 0 has label ['lava']: ")
    assert str(from_product.value).partition(": ")[2] == str(from_wrapper.value).partition(": ")[2]
    # later steps name the step
    cells = "".join(LAKE)
    env = TaskWrapper(
        gym.make("FrozenLake-v1", desc=LAKE, is_slippery=False),
        task,
        labels=lambda u: "lava" if u.s == 1 else cells[u.s],
    )
    env.reset(seed=0)
    with pytest.raises(LabelError, match="state entered by step 1 of episode 0"):
        env.step(2)


def test_unknown_labels_warn_and_ignore() -> None:
    task = lake_task()
    env = TaskWrapper(
        gym.make("FrozenLake-v1", desc=LAKE),
        task,
        labels=lambda u: {"lava", "key"},
        unknown_labels="warn",
    )
    with pytest.warns(UserWarning, match="lava"):
        _, info = env.reset(seed=0)
    assert info["letter"] == frozenset({"key"})
    env = TaskWrapper(
        gym.make("FrozenLake-v1", desc=LAKE),
        task,
        labels=lambda u: ["lava"],
        unknown_labels="ignore",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, info = env.reset(seed=0)
    assert info["letter"] == frozenset()


def cart_labels(u) -> str | None:
    return "right" if u.state[0] > 0.02 else None


def test_onehot_observation_on_a_box() -> None:
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv

    dfa = spec.compile("F right & F (!right)").dfa
    env = TaskWrapper(gym.make("CartPole-v1"), dfa, labels=cart_labels, observation="onehot")
    cart = env.unwrapped
    assert isinstance(cart, CartPoleEnv)
    Q = dfa.num_states
    assert env.observation_space.shape == (4 + Q,)
    obs, info = env.reset(seed=1)
    for _ in range(100):
        assert obs in env.observation_space
        onehot = obs[4:]
        assert onehot.sum() == 1.0 and onehot[info["task_state"]] == 1.0
        assert cart.state is not None
        assert np.array_equal(obs[:4], cart.state.astype(np.float32))
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, info = env.reset()


def test_onehot_on_a_discrete_space_names_the_option() -> None:
    with pytest.raises(ValueError, match="observation='dict'"):
        make_lake(observation="onehot")
    with pytest.raises(ValueError, match="observation must be"):
        make_lake(observation="flat")


@pytest.mark.parametrize("mode", ["dict", "onehot"])
def test_gymnasium_check_env(mode: str) -> None:
    from gymnasium.utils.env_checker import check_env

    if mode == "dict":
        env = make_lake()
    else:
        dfa = spec.compile("F right").dfa
        env = TaskWrapper(gym.make("CartPole-v1"), dfa, labels=cart_labels, observation="onehot")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env notes that a wrapper is not the base env
        check_env(env, skip_render_check=True)


def lake_env(key: int = 1) -> TaskWrapper:
    return make_lake(key=key)


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_envs_one_dfa_per_sub_env(vector: str) -> None:
    """Under gymnasium.vector every sub-env tracks its own q, across autoresets."""
    prod = lake_product()
    A = prod.num_actions
    fns = [functools.partial(lake_env) for _ in range(4)]
    venv = gym.vector.SyncVectorEnv(fns) if vector == "sync" else gym.vector.AsyncVectorEnv(fns)
    try:
        obs, info = venv.reset(seed=3)
        x = prod.indices_of(obs["observation"], obs["task_state"])
        assert (x >= 0).all() and (prod.initial[x] > 0).all()
        done = np.zeros(4, dtype=bool)
        rng = np.random.default_rng(1)
        ends = 0
        for _ in range(150):
            a = rng.integers(A, size=4)
            obs, _, terminated, truncated, info = venv.step(a)
            x2 = prod.indices_of(obs["observation"], obs["task_state"])
            assert (x2 >= 0).all()
            assert np.array_equal(info["task_state"], obs["task_state"])
            for i in range(4):
                if done[i]:  # autoreset step: a fresh episode's initial state
                    assert prod.initial[x2[i]] > 0
                else:
                    assert prod.transitions[x[i] * A + a[i], x2[i]] > 0
                    assert info["accepted"][i] == prod.success[x2[i]]
            done = terminated | truncated
            ends += int(done.sum())
            x = x2
        assert ends > 4
    finally:
        venv.close()


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_table_step_is_delta_with_absorption(data) -> None:
    """DFATable.step (one numpy gather) equals dfa.step, except that absorbing states stay."""
    formula = data.draw(
        st.sampled_from(["F a & G !b", "a U (b & X c)", "G (a -> X b)", "F (a & F (b & F c))"])
    )
    exclusive = data.draw(st.booleans())
    task = spec.compile(formula, atoms=("a", "b", "c"), exclusive=exclusive)
    dfa = task.dfa
    table = DFATable(task)
    letters = all_letters(dfa.atoms, dfa.exclusive)
    assert sorted(map(sorted, table.letters)) == sorted(map(sorted, letters))
    n = data.draw(st.integers(1, 40))
    q = np.array(data.draw(st.lists(st.integers(0, dfa.num_states - 1), min_size=n, max_size=n)))
    ks = data.draw(st.lists(st.integers(0, len(letters) - 1), min_size=n, max_size=n))
    cols = np.array([table.column(letters[k]) for k in ks])
    got = table.step(q, cols)
    absorbing = dfa.accepting | dfa.traps
    for i in range(n):
        expected = q[i] if q[i] in absorbing else dfa.step(int(q[i]), letters[ks[i]])
        assert got[i] == expected


def test_large_alphabet_gets_columns_lazily() -> None:
    atoms = tuple(f"p{i}" for i in range(11))  # 2048 letters: more than EAGER_LETTERS
    task = spec.compile("F (p0 & F p10) & G !p5", atoms=atoms)
    table = DFATable(task)
    assert table.next_q.shape[1] == 0
    rng = np.random.default_rng(0)
    for _ in range(50):
        letter = frozenset(a for a in atoms if rng.random() < 0.3)
        q = int(rng.integers(table.num_states))
        k = table.column(letter)
        expected = q if table.absorbing[q] else task.dfa.step(q, letter)
        assert table.step(q, k) == expected
    assert table.next_q.shape[1] == len(set(table.letters)) <= 50


def test_counterfactual_relabels_under_every_q() -> None:
    task = lake_task()
    table = DFATable(task)
    cols = np.arange(len(table.letters))
    q, next_q, accepted, failed = counterfactual(table, cols)
    Q = table.num_states
    assert q.shape == next_q.shape == (cols.size, Q)
    for b, k in enumerate(cols):
        for j in range(Q):
            assert q[b, j] == j
            expected = j if table.absorbing[j] else task.dfa.step(j, table.letters[k])
            assert next_q[b, j] == expected
            assert accepted[b, j] == (expected in task.dfa.accepting)
            assert failed[b, j] == (expected in task.dfa.traps)


def test_import_automata_does_not_load_gymnasium() -> None:
    code = (
        "import automata, sys; automata.product; automata.FiniteMDP\n"
        "print('gymnasium' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.slow
def test_sb3_ppo_sees_the_dfa_run_of_its_trace() -> None:
    """A few thousand PPO steps through the wrapper: at every step of every episode the
    wrapper's q is task.dfa's run on the labels of the states visited so far (read
    independently from the lake's cell), and episodes end exactly when that run absorbs."""
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    task = lake_task()
    dfa = task.dfa
    labels = lake_labels(LAKE, key=1)
    n_envs = 2
    venv = DummyVecEnv([lake_env] * n_envs)
    traces: list[list[frozenset[str]]] = [[] for _ in range(n_envs)]
    checked = {"steps": 0, "episodes": 0}

    def start(i: int, cell: int) -> None:
        traces[i] = [task.letter(labels[cell])]

    class Check(BaseCallback):
        def _on_training_start(self) -> None:
            obs = self.model._last_obs
            assert isinstance(obs, dict)
            for i in range(n_envs):
                start(i, int(obs["observation"][i]))

        def _on_step(self) -> bool:
            obs, dones, infos = self.locals["new_obs"], self.locals["dones"], self.locals["infos"]
            for i in range(n_envs):
                if dones[i]:
                    cell = int(infos[i]["terminal_observation"]["observation"])
                else:
                    cell = int(obs["observation"][i])
                traces[i].append(task.letter(labels[cell]))
                run = dfa.run(traces[i])
                assert infos[i]["task_state"] == run[-1]
                assert not any(q in dfa.accepting | dfa.traps for q in run[1:-1])
                absorbed = run[-1] in dfa.accepting | dfa.traps
                if absorbed or "".join(LAKE)[cell] in "HG" or infos[i].get("TimeLimit.truncated"):
                    assert dones[i]
                if dones[i]:
                    checked["episodes"] += 1
                    start(i, int(obs["observation"][i]))  # the autoreset's first state
                    assert obs["task_state"][i] == dfa.run(traces[i])[-1]
                checked["steps"] += 1
            return True

    model = sb3.PPO("MultiInputPolicy", venv, n_steps=256, batch_size=64, seed=0, device="cpu")
    model.learn(total_timesteps=2048, callback=Check())
    assert checked["steps"] >= 2048 and checked["episodes"] > 50


@pytest.mark.parametrize(
    ("make", "options"),
    [
        ("lake", {}),
        ("lake", {"reward": "sum", "failure_reward": -1.0}),
        ("lake", {"terminate": False, "reward": "env"}),
        ("cart", {"observation": "onehot"}),
        ("start", {}),
        ("start", {"terminate": False, "reward": "sum"}),
        ("tuples", {}),
    ],
    ids=["lake", "lake-sum", "lake-continue", "cart-onehot", "start", "start-continue", "tuples"],
)
def test_task_vector_env_agrees_with_wrapped_sub_envs(make: str, options: dict) -> None:
    """TaskVectorEnv (batched DFA step) and SyncVectorEnv of TaskWrappers: the same
    observations, rewards, ends and infos, step by step, across autoresets."""
    from automata.wrappers import TaskVectorEnv

    n = 6
    if make == "lake":
        task = lake_task()
        labels = lake_labels(LAKE, key=1)

        def base():
            return gym.make("FrozenLake-v1", desc=LAKE)

        def label_fn(u):
            return labels[u.s]

        A = 4
    elif make == "start":  # the reset state accepts: the first step pays, once
        task = spec.compile("F start")

        def base():
            return gym.make("FrozenLake-v1", desc=LAKE)

        def label_fn(u):
            return "start" if u.s == 0 else None

        A = 4
    elif make == "tuples":  # labels as tuples and sets, cached apart from their frozensets
        task = lake_task()
        mixed = [tuple(x) if s % 2 else set(x) for s, x in enumerate(lake_labels(LAKE, key=1))]

        def base():
            return gym.make("FrozenLake-v1", desc=LAKE)

        def label_fn(u):
            return mixed[u.s]

        A = 4
    else:
        task = spec.compile("F right & F (!right)")

        def base():
            return gym.make("CartPole-v1")

        label_fn, A = cart_labels, 2
    batched = TaskVectorEnv([base] * n, task, labels=label_fn, **options)
    reference = gym.vector.SyncVectorEnv(
        [lambda: TaskWrapper(base(), task, labels=label_fn, **options)] * n
    )
    assert batched.single_observation_space == reference.single_observation_space
    obs_b, info_b = batched.reset(seed=5)
    obs_r, info_r = reference.reset(seed=5)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(300):
        for key in ("task_state", "accepted", "failed"):
            assert np.array_equal(info_b[key], info_r[key]), key
        assert list(info_b["letter"]) == list(info_r["letter"])
        if isinstance(obs_b, dict):
            for key in obs_b:
                assert np.array_equal(obs_b[key], obs_r[key]), key
        else:
            assert np.array_equal(obs_b, obs_r)
        a = rng.integers(A, size=n)
        obs_b, rew_b, term_b, trunc_b, info_b = batched.step(a)
        obs_r, rew_r, term_r, trunc_r, info_r = reference.step(a)
        assert np.array_equal(rew_b, rew_r)
        assert np.array_equal(term_b, term_r) and np.array_equal(trunc_b, trunc_r)
        ends += int((term_b | trunc_b).sum())
    assert ends > 10
    assert obs_b in batched.observation_space


def test_task_vector_env_errors_name_the_sub_env() -> None:
    from automata.wrappers import TaskVectorEnv

    cells = "".join(LAKE)
    venv = TaskVectorEnv(
        [lambda: gym.make("FrozenLake-v1", desc=LAKE, is_slippery=False)] * 2,
        lake_task(),
        labels=lambda u: "lava" if u.s == 1 else cells[u.s],
    )
    venv.reset(seed=0)
    with pytest.raises(LabelError, match="step 1 of episode 0 of sub-environment 0"):
        venv.step(np.array([2, 2]))
    with pytest.raises(ValueError, match="observation='dict'"):
        TaskVectorEnv([lambda: gym.make("FrozenLake-v1")], lake_task(), labels=lambda u: None,
                      observation="onehot")  # fmt: skip


def test_task_vector_env_partial_reset() -> None:
    """reset(options={"reset_mask": m}) re-reads the labels of the reset sub-envs only."""
    from automata.wrappers import TaskVectorEnv

    task = lake_task()
    labels = lake_labels(LAKE, key=1)
    venv = TaskVectorEnv(
        [lambda: gym.make("FrozenLake-v1", desc=LAKE, is_slippery=False)] * 3,
        task,
        labels=lambda u: labels[u.s],
    )
    venv.reset(seed=0)
    obs, _, _, _, _ = venv.step(np.array([2, 2, 2]))  # all onto the key
    q_key = task.dfa.step(0, {"key"})
    assert obs["task_state"].tolist() == [q_key] * 3
    obs, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    assert obs["task_state"].tolist() == [q_key, 0, q_key]
    assert info["task_state"].tolist() == [q_key, 0, q_key]
    assert obs["observation"].tolist() == [1, 0, 1]
