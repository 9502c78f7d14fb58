"""Environment adapters: toy-text ``P`` tables (:func:`automata.envs.from_gymnasium`)."""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata.envs import enumerate_env, from_gymnasium, state_index
from automata.errors import MDPError
from automata.mdp import FiniteMDP

# --- Gymnasium -----------------------------------------------------------------

# A toy-text P with a duplicated next state and a terminal state with moves:
#   P[0][0]: 0.5 -> 1, 0.25 -> 1 again, 0.25 -> 0       (summed: 0.25 / 0.75)
#   P[0][1]: 1.0 -> 2, terminated                       (2 is terminal)
#   P[1][*]: 1.0 -> 0
#   P[2][*]: 1.0 -> 0  (Gymnasium lists moves from a terminal state, e.g. CliffWalking)
TOY_P = {
    0: {0: [(0.5, 1, 0.0, False), (0.25, 1, 0.0, False), (0.25, 0, 0.0, False)],
        1: [(1.0, 2, 1.0, True)]},
    1: {0: [(1.0, 0, 0.0, False)], 1: [(1.0, 0, 0.0, False)]},
    2: {0: [(1.0, 0, 0.0, False)], 1: [(1.0, 0, 0.0, False)]},
}  # fmt: skip


def test_from_gymnasium_dict_absorbs_terminal_states() -> None:
    mdp = from_gymnasium(TOY_P, initial=[1, 0, 0], labels=lambda s: f"c{s}")
    P = mdp.to_dense()
    np.testing.assert_array_equal(P[0, 0], [0.25, 0.75, 0.0])  # duplicates summed
    np.testing.assert_array_equal(P[2], [[0, 0, 1], [0, 0, 1]])  # terminal -> self-loops
    assert mdp.labels[2] == frozenset({"c2"})
    kept = from_gymnasium(TOY_P, initial=[1, 0, 0], terminal="keep")
    np.testing.assert_array_equal(kept.to_dense()[2], [[1, 0, 0], [1, 0, 0]])


def test_from_gymnasium_errors() -> None:
    with pytest.raises(MDPError, match="initial is required"):
        from_gymnasium(TOY_P)
    with pytest.raises(MDPError, match="no toy-text transition dictionary"):
        from_gymnasium(object())
    broken = {0: {0: [(1.0, 0, 0.0)]}}
    with pytest.raises(MDPError, match=r"\(probability, next_state, reward, terminated\)"):
        from_gymnasium(broken, initial=[1])
    with pytest.raises(MDPError, match="terminal must be"):
        from_gymnasium(TOY_P, initial=[1, 0, 0], terminal="drop")  # type: ignore[arg-type]


def test_from_gymnasium_frozenlake() -> None:
    gym = pytest.importorskip("gymnasium")
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True)
    desc = env.unwrapped.desc
    mdp = from_gymnasium(env, labels=lambda s: desc.flat[s].decode())
    assert (mdp.num_states, mdp.num_actions) == (64, 4)
    assert mdp.initial[0] == 1.0 and mdp.labels[63] == frozenset({"G"})
    # slippery: from s0 moving down (a=1) goes down/left/right w.p. 1/3 each;
    # left and "stay" are the same cell, so the duplicate entries are summed
    nxt, prob = mdp.successors(0, 0)  # left: up/left/down -> stay, stay, down
    np.testing.assert_array_equal(nxt, [0, 8])
    np.testing.assert_allclose(prob, [2 / 3, 1 / 3])
    holes = [s for s in range(64) if desc.flat[s] == b"H"]
    for s in [*holes, 63]:
        np.testing.assert_array_equal(mdp.to_dense()[s, :, s], np.ones(4))


def test_from_gymnasium_cliffwalking_goal_becomes_absorbing() -> None:
    gym = pytest.importorskip("gymnasium")
    env_id = "CliffWalking-v1" if "CliffWalking-v1" in gym.registry else "CliffWalking-v0"
    mdp = from_gymnasium(gym.make(env_id))
    assert (mdp.num_states, mdp.num_actions) == (48, 4)
    assert mdp.initial[36] == 1.0  # start: bottom-left of the 4 x 12 grid
    P = mdp.to_dense()
    np.testing.assert_array_equal(P[47, :, 47], np.ones(4))  # the goal, moves in P: absorbed
    # actions: 0 up, 1 right, 2 down, 3 left
    assert P[36, 1, 36] == 1.0  # right from the start steps onto the cliff: back to the start
    assert P[36, 0, 24] == 1.0  # up from the start: (2, 0)
    assert P[24, 2, 36] == 1.0  # down from (2, 0): the start
    assert P[35, 2, 47] == 1.0  # down from (2, 11): the goal


def test_from_gymnasium_taxi() -> None:
    gym = pytest.importorskip("gymnasium")
    env_id = "Taxi-v4" if "Taxi-v4" in gym.registry else "Taxi-v3"
    env = gym.make(env_id).unwrapped
    mdp = from_gymnasium(env)
    assert (mdp.num_states, mdp.num_actions) == (500, 6)
    # the only terminal states: passenger delivered, taxi at the destination (4 of them)
    delivered = [s for s in range(500) if env.decode(s)[2] == env.decode(s)[3]]
    absorbing = [s for s in range(500) if np.all(mdp.to_dense()[s, :, s] == 1.0)]
    assert len(absorbing) == 4 and set(absorbing) <= set(delivered)
    assert mdp.initial.sum() == pytest.approx(1.0) and (mdp.initial > 0).sum() == 300


def _toy(entry: object, *, row: object = None) -> dict:
    """TOY_P with P[1][0] replaced by ``[entry]`` (or P[1] by ``row``)."""
    P: dict[int, object] = {s: dict(actions) for s, actions in TOY_P.items()}
    P[1] = row if row is not None else {0: [entry], 1: TOY_P[1][1]}
    return P


@pytest.mark.parametrize(
    ("P", "message"),
    [
        (_toy(None, row=[[(1.0, 0, 0.0, False)], [(1.0, 0, 0.0, False)]]),
         r"P\[1\] must be a dict \{action: \[\(probability, next_state, reward, terminated\)"),
        (_toy((1.0, 1.7, 0.0, False)), r"P\[1\]\[0\] names next state 1\.7; expected an integer"),
        (_toy((1.0, True, 0.0, False)), r"P\[1\]\[0\] names next state True; expected an integer"),
        (_toy((1.0, 3, 0.0, False)), r"P\[1\]\[0\] names next state 3, not in \[0, 3\)"),
        (_toy((1.0, 0, 0.0, "False")), r"P\[1\]\[0\] has terminated='False'; expected True or"),
        (_toy((1 + 0j, 0, 0.0, False)), r"P\[1\]\[0\] has probability \(1\+0j\); expected a real"),
        (_toy(("1", 0, 0.0, False)), r"P\[1\]\[0\] has probability '1'; expected a real"),
        (_toy((1.0, 0, 0.0)), r"P\[1\]\[0\] entries must be \(probability, next_state"),
        (_toy(None, row={0: (1.0, 0, 0.0, False), 1: TOY_P[1][1]}), r"P\[1\]\[0\] entries must"),
        (_toy(None, row={0: TOY_P[1][0]}), r"P\[1\] must have the actions 0\.\.1"),
    ],
    ids=["row-list", "float-next", "bool-next", "next-out-of-range", "string-done",
         "complex-prob", "string-prob", "3-tuple", "entries-not-list", "missing-action"],
)  # fmt: skip
def test_from_gymnasium_bad_entries_name_state_and_action(P: dict, message: str) -> None:
    with pytest.raises(MDPError, match=message):
        from_gymnasium(P, initial=[1, 0, 0])


def test_from_gymnasium_accepts_numpy_scalars() -> None:
    # numpy integers, floats and bools are what some toy-text tables hold
    P = {0: {0: [(np.float32(1.0), np.int64(1), 0.0, np.bool_(True))]},
         1: {0: [(1, 0, 0.0, False)]}}  # fmt: skip
    mdp = from_gymnasium(P, initial=[1, 0])
    np.testing.assert_array_equal(mdp.to_dense()[:, 0], [[0, 1], [0, 1]])


def test_from_gymnasium_refuses_a_list_for_p() -> None:
    with pytest.raises(MDPError, match=r"P must be a dict \{state: \{action:.*got a list"):
        from_gymnasium([{0: [(1.0, 0, 0.0, False)]}], initial=[1])


def test_docstring_examples() -> None:
    import doctest

    import automata.envs

    result = doctest.testmod(automata.envs, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# --- enumerate_env ---------------------------------------------------------------

if TYPE_CHECKING:
    import gymnasium as gym
else:
    gym = pytest.importorskip("gymnasium")


class KeyCorridor(gym.Env):
    """Cells 0..3 in a row; a key to pick up in cell 1; entering cell 3 ends the episode.

    Actions: 0 left, 1 right, 2 pick up (only in cell 1). The state is
    ``(cell, has_key)``. Its step keeps moving after the end (as many envs do):
    the enumerator must absorb cell 3 instead. ``render`` counts its calls.
    """

    action_space: gym.spaces.Space[Any] = gym.spaces.Discrete(3)
    observation_space = gym.spaces.Discrete(8)

    def __init__(self, render_mode: str | None = None) -> None:
        self.metadata = {"render_modes": ["human"]}
        self.render_mode = render_mode
        self.renders = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cell, self.key = 0, False
        return self.obs(), {}

    def obs(self) -> int:
        return self.cell + 4 * self.key

    def step(self, action):
        if action == 0:
            self.cell = max(0, self.cell - 1)
        elif action == 1:
            self.cell = min(3, self.cell + 1)
        elif self.cell == 1:
            self.key = True
        if self.render_mode == "human":
            self.render()
        return self.obs(), 0.0, self.cell == 3, False, {}

    def render(self) -> None:
        self.renders += 1


def corridor_key(env: KeyCorridor) -> tuple[int, bool]:
    return (env.cell, env.key)


def corridor_restore(env: KeyCorridor, snapshot: tuple[int, bool]) -> None:
    env.cell, env.key = snapshot


def corridor_names(cell: int, key: bool) -> set[str]:
    return ({"key"} if key else set()) | ({"goal"} if cell == 3 else set())


def corridor_label(env: KeyCorridor) -> set[str]:
    return corridor_names(env.cell, env.key)


# Breadth-first from (0, F), actions in order left, right, pick up:
#   0 (0,F): left 0, right 1 (new), pick 0
#   1 (1,F): left 0, right 2 (new), pick 3 (new)
#   2 (2,F): left 1, right 4 (new, terminated), pick 2
#   3 (1,T): left 5 (new), right 6 (new), pick 3
#   4 (3,F): terminal -> self-loops
#   5 (0,T): left 5, right 3, pick 5
#   6 (2,T): left 3, right 7 (new, terminated), pick 6
#   7 (3,T): terminal -> self-loops
CORRIDOR_STATES = [(0, False), (1, False), (2, False), (1, True),
                   (3, False), (0, True), (2, True), (3, True)]  # fmt: skip
CORRIDOR_NEXT = [[0, 1, 0], [0, 2, 3], [1, 4, 2], [5, 6, 3],
                 [4, 4, 4], [5, 3, 5], [3, 7, 6], [7, 7, 7]]  # fmt: skip


def corridor_expected() -> FiniteMDP:
    P = np.zeros((8, 3, 8))
    for s, row in enumerate(CORRIDOR_NEXT):
        P[s, np.arange(3), row] = 1.0
    labels = [corridor_names(c, k) for c, k in CORRIDOR_STATES]
    features = [[c, k] for c, k in CORRIDOR_STATES]
    return FiniteMDP.from_dense(
        P, np.eye(8)[0], labels, 0.9, features,
        state_names=[repr(s) for s in CORRIDOR_STATES], action_names=["left", "right", "pick"],
    )  # fmt: skip


def assert_same_mdp(got: FiniteMDP, want: FiniteMDP) -> None:
    assert (got.num_states, got.num_actions, got.gamma) == (
        want.num_states,
        want.num_actions,
        want.gamma,
    )
    np.testing.assert_array_equal(got.to_dense(), want.to_dense())
    np.testing.assert_array_equal(got.initial, want.initial)
    assert got.labels == want.labels
    assert got.state_names == want.state_names and got.action_names == want.action_names
    assert got.feature_shape == want.feature_shape
    if want.features is None:
        assert got.features is None
    else:
        np.testing.assert_array_equal(got.features, want.features)


def enumerate_corridor(env: gym.Env, **options: Any) -> FiniteMDP:
    defaults: dict[str, Any] = dict(
        key=corridor_key,
        restore=corridor_restore,
        labels=corridor_label,
        features=lambda env: [env.cell, env.key],
        action_names=["left", "right", "pick"],
        gamma=0.9,
    )
    return enumerate_env(env, **(defaults | options))


def test_enumerate_env_matches_the_hand_solved_corridor() -> None:
    assert_same_mdp(enumerate_corridor(KeyCorridor()), corridor_expected())


def test_enumerate_env_deep_copy_path_gives_the_same_mdp() -> None:
    assert_same_mdp(enumerate_corridor(KeyCorridor(), restore=None), corridor_expected())


def test_enumerate_env_removes_the_time_limit_and_keeps_rendering_off() -> None:
    # with a limit of one step, an episode never reaches the key: the search must ignore it
    env = gym.wrappers.TimeLimit(KeyCorridor(render_mode="human"), max_episode_steps=1)
    assert_same_mdp(enumerate_corridor(env), corridor_expected())
    corridor = env.unwrapped
    assert isinstance(corridor, KeyCorridor)
    assert corridor.renders == 0 and corridor.render_mode == "human"
    env.reset()
    env.step(1)
    assert corridor.renders == 1  # rendering is back on after the search


def test_enumerate_env_ignores_truncation_reported_by_the_env() -> None:
    class AlwaysTruncated(KeyCorridor):
        def step(self, action):
            obs, reward, terminated, _, info = super().step(action)
            return obs, reward, terminated, True, info

    assert_same_mdp(enumerate_corridor(AlwaysTruncated()), corridor_expected())


def test_enumerate_env_initial_snapshots() -> None:
    mdp = enumerate_corridor(KeyCorridor(), initial={(2, True): 0.25, (0, False): 0.75})
    # states are found from both starts: (2,T) first, then (0,F)
    assert mdp.state_names is not None
    assert mdp.state_names[:2] == ("(2, True)", "(0, False)")
    np.testing.assert_array_equal(mdp.initial[:2], [0.25, 0.75])
    assert mdp.initial[2:].sum() == 0 and mdp.num_states == 8
    with pytest.raises(MDPError, match="initial snapshots need restore"):
        enumerate_corridor(KeyCorridor(), restore=None, initial={(0, False): 1.0})
    with pytest.raises(MDPError, match="initial distribution must sum to 1"):
        enumerate_corridor(KeyCorridor(), initial={(0, False): 0.5})
    with pytest.raises(MDPError, match=r"left the env in \(0, False\)"):
        enumerate_corridor(KeyCorridor(), restore=lambda env, s: None, initial={(1, True): 1.0})


def test_enumerate_env_max_states() -> None:
    with pytest.raises(MDPError, match=r"max_states=5 states with 2 of them still to expand"):
        enumerate_corridor(KeyCorridor(), max_states=5)
    assert enumerate_corridor(KeyCorridor(), max_states=8).num_states == 8


def test_enumerate_env_progress_callback_sees_every_state() -> None:
    seen: list[tuple[int, int]] = []
    enumerate_corridor(KeyCorridor(), progress=lambda done, found: seen.append((done, found)))
    assert seen == [(8, 8)]  # fewer states than PROGRESS_EVERY: one report at the end
    assert enumerate_corridor(KeyCorridor(), progress=True).num_states == 8  # a tqdm bar


def test_enumerate_env_key_that_merges_terminal_and_not_is_an_error() -> None:
    # the key merges cells 2 and 3: (2, F) is found first, then (3, F) ends the episode
    with pytest.raises(
        MDPError,
        match=r"state 2 \(2\) was entered with terminated=True from "
        r"state 2 under action 1, and before with terminated=False",
    ):
        enumerate_corridor(KeyCorridor(), key=lambda env: min(env.cell, 2), restore=None)


def test_enumerate_env_features_of_different_sizes() -> None:
    with pytest.raises(MDPError, match=r"features of state 1 \(\(1, False\)\) have 2 entries"):
        enumerate_corridor(KeyCorridor(), features=lambda env: [0] * (1 + (env.cell > 0)))


def test_enumerate_env_action_subset_and_feature_shape() -> None:
    mdp = enumerate_corridor(
        KeyCorridor(), actions=[1, 0], action_names=["right", "left"], feature_shape=(2, 1)
    )
    # without "pick up" the key is never found: cells 0..3, 3 absorbing
    assert mdp.state_names == ("(0, False)", "(1, False)", "(2, False)", "(3, False)")
    np.testing.assert_array_equal(mdp.to_dense()[:, 0].argmax(axis=1), [1, 2, 3, 3])
    np.testing.assert_array_equal(mdp.to_dense()[:, 1].argmax(axis=1), [0, 0, 1, 3])
    assert mdp.feature_shape == (2, 1)


class CoinFlip(gym.Env):
    """One cell and a coin: action 0 tosses it with the env's generator (state 0 or 1)."""

    action_space = gym.spaces.Discrete(1)
    observation_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.side = 0
        return 0, {}

    def step(self, action):
        self.side = int(self.np_random.integers(2))
        return self.side, 0.0, False, False, {}


def coin_options() -> dict:
    return dict(
        key=lambda env: env.side,
        restore=lambda env, side: setattr(env, "side", side),
        labels=lambda env: None,
        seed=0,
    )


def test_enumerate_env_refuses_a_step_that_draws_random_numbers() -> None:
    with pytest.raises(MDPError, match=r"step\(0\) in state 0 \(0\) draws from env.np_random"):
        enumerate_env(CoinFlip(), **coin_options())
    # the deep-copy path keeps the live generator, so it sees the draws too
    with pytest.raises(MDPError, match=r"draws from env\.np_random"):
        enumerate_env(CoinFlip(), **(coin_options() | {"restore": None}))


def test_enumerate_env_samples_a_stochastic_step_when_asked() -> None:
    mdp = enumerate_env(CoinFlip(), **coin_options(), stochastic="sample", samples=4000)
    P = mdp.to_dense()[:, 0]
    np.testing.assert_allclose(P, 0.5, atol=0.03)  # 4.7 standard deviations at n = 4000
    np.testing.assert_allclose(P.sum(axis=1), 1.0)


def test_enumerate_env_samples_catch_randomness_from_elsewhere() -> None:
    import random

    class OwnCoin(CoinFlip):
        coin = random.Random(0)

        def step(self, action):
            self.side = self.coin.randrange(2)
            return self.side, 0.0, False, False, {}

    with pytest.raises(MDPError, match=r"action 0 in state \d \(\d\) led to \d and to \d"):
        enumerate_env(OwnCoin(), **coin_options(), samples=20)


def test_enumerate_env_needs_a_discrete_action_space() -> None:
    class Boxed(KeyCorridor):
        action_space = gym.spaces.Box(0, 1, (2,))

    with pytest.raises(MDPError, match="needs a Discrete action space"):
        enumerate_corridor(Boxed())


def test_state_index_follows_a_rollout() -> None:
    env = KeyCorridor()
    mdp = enumerate_corridor(env)
    env.reset()
    s = state_index(mdp, env, key=corridor_key)
    assert s == 0
    for action in [1, 2, 0, 1, 1, 1]:  # right, pick up, left, right x3: the goal with the key
        env.step(action)
        nxt, _ = mdp.successors(s, action)
        s = state_index(mdp, env, key=corridor_key)
        assert [s] == nxt.tolist()
    assert mdp.state_names is not None
    assert mdp.state_names[s] == "(3, True)" and mdp.labels[s] == {"key", "goal"}
    env.cell = 7
    with pytest.raises(MDPError, match=r"the env's state '\(7, True\)' is not a state"):
        state_index(mdp, env, key=corridor_key)


def test_enumerate_env_reads_labels_once_per_state_in_state_order() -> None:
    seen: list[tuple[int, bool]] = []

    def label(env: KeyCorridor) -> set[str]:
        seen.append(corridor_key(env))
        return corridor_label(env)

    enumerate_corridor(KeyCorridor(), labels=label)
    assert seen == CORRIDOR_STATES


def test_enumerate_env_can_start_where_the_env_is() -> None:
    env = KeyCorridor()
    env.reset()
    env.cell, env.key = 2, True
    mdp = enumerate_corridor(env, reset=False)
    # from (2, T): left (1, T), right (3, T) (the end); from (1, T): left (0, T)
    assert mdp.state_names == ("(2, True)", "(1, True)", "(3, True)", "(0, True)")


# --- two methods agreeing ----------------------------------------------------------


class TableEnv(gym.Env):
    """A deterministic env from a table: ``step`` goes to ``table[s][a]``; ``ends`` terminate."""

    def __init__(self, table: list[list[int]], ends: set[int]) -> None:
        self.table, self.ends = table, ends
        self.action_space = gym.spaces.Discrete(len(table[0]))
        self.observation_space = gym.spaces.Discrete(len(table))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 0
        return 0, {}

    def step(self, action):
        self.s = self.table[self.s][action]
        return self.s, 0.0, self.s in self.ends, False, {}


@st.composite
def tables(draw):
    n = draw(st.integers(1, 12))
    a = draw(st.integers(1, 3))
    table = [[draw(st.integers(0, n - 1)) for _ in range(a)] for _ in range(n)]
    ends = draw(st.sets(st.integers(1, n - 1), max_size=n - 1)) if n > 1 else set()
    return table, ends


@settings(max_examples=60, deadline=None)
@given(tables())
def test_enumerate_env_finds_the_reachable_part_of_any_table(case) -> None:
    table, ends = case
    # reference: breadth-first from 0 by hand, in the same action order
    order, todo = [0], deque([0])
    while todo:
        s = todo.popleft()
        if s in ends:
            continue
        for nxt in table[s]:
            if nxt not in order:
                order.append(nxt)
                todo.append(nxt)
    mdp = enumerate_env(
        TableEnv(table, ends), key=lambda e: e.s, restore=lambda e, s: setattr(e, "s", s),
        labels=lambda e: f"s{e.s}",
    )  # fmt: skip
    assert mdp.state_names == tuple(repr(s) for s in order)
    assert mdp.labels == tuple(frozenset({f"s{s}"}) for s in order)
    P = mdp.to_dense()
    for i, s in enumerate(order):
        for a, nxt in enumerate(table[s]):
            want = i if s in ends else order.index(nxt)
            assert P[i, a, want] == 1.0


@pytest.mark.slow
def test_enumerate_env_agrees_with_the_p_table_on_frozenlake() -> None:
    # FrozenLake's step samples from P with env.np_random even when P is deterministic:
    # refused by default, exact with one sample per (s, a) when it is deterministic
    lake = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=False)
    options: dict[str, Any] = dict(key=lambda e: int(e.s), restore=lambda e, s: setattr(e, "s", s),
                   labels=lambda e: None, seed=0)  # fmt: skip
    with pytest.raises(MDPError, match=r"draws from env\.np_random"):
        enumerate_env(lake, **options)
    walked = enumerate_env(lake, **options, stochastic="sample")
    table = from_gymnasium(lake)
    assert walked.state_names is not None
    order = [int(name) for name in walked.state_names]
    want = table.to_dense()[np.ix_(order, range(4), order)]
    np.testing.assert_array_equal(walked.to_dense(), want)
    # slippery: 1500 samples per (s, a) (seeded) estimate P within 0.05 (4 standard deviations)
    slippery = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    estimate = enumerate_env(slippery, **options, stochastic="sample", samples=1500)
    exact = from_gymnasium(slippery).to_dense()
    assert estimate.state_names is not None
    order = [int(name) for name in estimate.state_names]
    np.testing.assert_allclose(
        estimate.to_dense(), exact[np.ix_(order, range(4), order)], atol=0.04
    )
