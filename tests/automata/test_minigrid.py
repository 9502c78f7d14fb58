"""MiniGrid as finite MDPs: snapshots, state counts, predicates, features, product states."""

from __future__ import annotations

import copy
import re
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pytest

minigrid = pytest.importorskip("minigrid")
gym = pytest.importorskip("gymnasium")

from minigrid.core.world_object import Door, Key  # noqa: E402
from minigrid.envs import DoorKeyEnv  # noqa: E402
from minigrid.wrappers import FullyObsWrapper  # noqa: E402

import automata  # noqa: E402
import spec  # noqa: E402
from automata.errors import MDPError  # noqa: E402
from automata.minigrid import (  # noqa: E402
    DEFAULT_ACTIONS,
    NUM_CHANNELS,
    Layout,
    Snapshot,
    egocentric,
    enumerate_minigrid,
    full_view,
    label_function,
    layout_of,
    onehot,
    product_state,
    state_index,
)

DOORKEY_LABELS = ["carrying_key", "door_open", "door_locked", "at_goal", "facing_key"]
TASK = "F(carrying_key & F(door_open & F at_goal))"


def doorkey(size: int = 8, **kwargs) -> DoorKeyEnv:
    return DoorKeyEnv(size=size, **kwargs)


def reference_labels(env) -> frozenset[str]:
    """DOORKEY_LABELS read off MiniGrid's own objects (independent of automata.minigrid)."""
    doors = [o for o in env.grid.grid if isinstance(o, Door)]
    here = env.grid.get(*env.agent_pos)
    front = env.grid.get(*env.front_pos)
    truth = {
        "carrying_key": isinstance(env.carrying, Key),
        "door_open": any(d.is_open for d in doors),
        "door_locked": any(d.is_locked for d in doors),
        "at_goal": here is not None and here.type == "goal",
        "facing_key": isinstance(front, Key),
    }
    return frozenset(name for name, holds in truth.items() if holds)


def random_rollout(env, rng: np.random.Generator, steps: int, actions=(0, 1, 2, 2, 3, 4, 5)):
    """Yields after each of ``steps`` random actions (forward twice as likely); resets on ends."""
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(int(rng.choice(actions)))
        if terminated or truncated:
            env.reset(seed=int(rng.integers(1000)))
        yield


# --- state counts ----------------------------------------------------------------


def doorkey_count(env) -> int:
    """States of DoorKey without "drop", by phase, counted from the layout by hand.

    With nL free cells left of the wall (the key's included), nR right of it
    (the goal's included) and g cells from which the goal is entered:
    key on the floor 4(nL - 1); carrying it, door locked 4 nL; door open
    4(nL + 1 + nR - 1) + g (the doorway, the goal entered from g sides, terminal);
    door closed again 4(nL + nR - 1) + g.
    """
    grid = env.grid
    door_x = next(i % grid.width for i, o in enumerate(grid.grid) if isinstance(o, Door))
    free = [(x, y) for x in range(1, grid.width - 1) for y in range(1, grid.height - 1)
            if x != door_x]  # fmt: skip
    n_left = sum(1 for x, _ in free if x < door_x)
    n_right = len(free) - n_left
    gx, gy = next((i % grid.width, i // grid.width) for i, o in enumerate(grid.grid)
                  if o is not None and o.type == "goal")  # fmt: skip
    g = sum(1 for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if grid.get(gx + dx, gy + dy) is None)  # fmt: skip
    return (
        4 * (n_left - 1) + 4 * n_left + 4 * (n_left + n_right) + g + 4 * (n_left + n_right - 1) + g
    )


@pytest.mark.parametrize(("size", "seed"), [(5, 3), (8, 0), (8, 7), (16, 1)])
def test_doorkey_state_count_matches_the_phases(size: int, seed: int) -> None:
    env = doorkey(size)
    mdp = enumerate_minigrid(env, labels=DOORKEY_LABELS, seed=seed, view=None)
    assert mdp.num_states == doorkey_count(env)
    assert mdp.action_names == ("left", "right", "forward", "pickup", "toggle")
    # terminal states are the goal states: self-loops under every action
    goal = [s for s in range(mdp.num_states) if "at_goal" in mdp.labels[s]]
    P = mdp.transitions
    for s in goal:
        assert all(mdp.successors(s, a)[0].tolist() == [s] for a in range(mdp.num_actions))
    assert P.nnz == mdp.num_states * mdp.num_actions  # deterministic: one successor each


def test_fields_and_deepcopy_snapshots_enumerate_the_same_mdp() -> None:
    # with "drop", keys move around the room: the snapshot has to follow them
    options: dict[str, Any] = dict(
        labels=DOORKEY_LABELS, seed=2, view=5, actions=(0, 1, 2, 3, 4, 5)
    )
    fast = enumerate_minigrid(doorkey(5), **options)
    slow = enumerate_minigrid(doorkey(5), snapshot="deepcopy", **options)
    assert fast.num_states == slow.num_states > 62
    assert fast.state_names == slow.state_names and fast.labels == slow.labels
    assert (fast.transitions != slow.transitions).nnz == 0
    np.testing.assert_array_equal(fast.features, slow.features)


# --- snapshots ----------------------------------------------------------------


def test_key_and_restore_agree_with_scans_and_deep_copies_on_random_rollouts() -> None:
    rng = np.random.default_rng(0)
    env = doorkey(6)
    env.reset(seed=4)
    layout = Layout(env)
    saved: list[tuple[Snapshot, DoorKeyEnv, object]] = []
    for _ in random_rollout(env, rng, 400):
        if env.grid is not layout._grid and env.step_count == 0:
            layout = Layout(env)  # a new episode: a new layout
            saved.clear()
        snap = layout.key(env)
        assert snap == layout.scan_key(env)
        if rng.random() < 0.1:
            saved.append((snap, copy.deepcopy(env), env.grid))
    checked = 0
    for snap, twin, grid in saved:
        if grid is not env.grid:
            continue  # taken in an earlier episode
        layout.restore(env, snap)
        for _ in range(15):  # the same actions on the restored env and on a deep copy
            action = int(rng.integers(6))
            ours, theirs = env.step(action), twin.step(action)
            assert ours[2] == theirs[2]
            np.testing.assert_array_equal(env.grid.encode(), twin.grid.encode())
            assert tuple(env.agent_pos) == tuple(twin.agent_pos)
            assert env.agent_dir == twin.agent_dir
            assert (env.carrying is None) == (twin.carrying is None)
            assert layout.key(env) == layout.scan_key(twin)
        checked += 1
    assert checked >= 3


# --- a scripted rollout in the real env --------------------------------------


def shortest_actions(mdp, start: int, goal: set[int]) -> list[int]:
    """Breadth-first search over the MDP's (deterministic) transitions."""
    parent: dict[int, tuple[int, int] | None] = {start: None}
    todo = deque([start])
    while todo:
        s = todo.popleft()
        if s in goal:
            path = []
            step = parent[s]
            while step is not None:
                s, a = step
                path.append(a)
                step = parent[s]
            return path[::-1]
        for a in range(mdp.num_actions):
            (nxt,), _ = mdp.successors(s, a)
            if int(nxt) not in parent:
                parent[int(nxt)] = (s, a)
                todo.append(int(nxt))
    raise AssertionError("goal unreachable")


@pytest.mark.parametrize(("size", "seed"), [(8, 0), (16, 5)])
def test_key_door_goal_rollout_follows_the_mdp_step_by_step(size: int, seed: int) -> None:
    env = doorkey(size)
    mdp = enumerate_minigrid(env, labels=DOORKEY_LABELS, seed=seed)
    assert mdp.features is not None
    task = spec.compile(TASK, atoms=["carrying_key", "door_open", "at_goal"])
    prod = automata.product(mdp, task, unknown_labels="ignore")
    goal = {s for s in range(mdp.num_states) if "at_goal" in mdp.labels[s]}
    plan = shortest_actions(mdp, 0, goal)

    live = doorkey(size)  # a separate env, reset with the layout's seed
    live.reset(seed=seed)
    s, x = state_index(mdp, live), product_state(prod, live)
    assert s == 0 and prod.state_of(x)[0] == 0
    seen = []
    for a in plan:
        _, reward, terminated, _, _ = live.step(DEFAULT_ACTIONS[a])
        (nxt,), _ = mdp.successors(s, a)
        s = state_index(mdp, live)
        assert s == nxt
        assert mdp.labels[s] == reference_labels(live)
        np.testing.assert_array_equal(
            mdp.features[s].reshape(mdp.feature_shape), onehot(live.gen_obs()["image"][None])[0]
        )
        (x_next,) = prod.transitions[x * prod.num_actions + a].indices  # deterministic
        x = product_state(prod, live, prod.state_of(int(x_next))[1])
        assert x == x_next
        seen.append(mdp.labels[s])
    assert terminated and float(reward) > 0
    assert prod.success[x]
    first = {n: next(i for i, lab in enumerate(seen) if n in lab) for n in task.dfa.atoms}
    assert first["carrying_key"] < first["door_open"] < first["at_goal"] == len(plan) - 1


# --- features ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "view", "objects"),
    [
        (lambda: doorkey(8), 7, True),
        (lambda: doorkey(8, agent_view_size=5), 5, True),
        (lambda: gym.make("MiniGrid-LavaGapS7-v0").unwrapped, 7, False),
        (lambda: gym.make("MiniGrid-KeyCorridorS3R2-v0").unwrapped, 7, True),
    ],
    ids=["doorkey", "doorkey-view5", "lavagap", "keycorridor"],
)
def test_egocentric_and_full_views_equal_minigrids_own(make, view: int, objects: bool) -> None:
    env = make()
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    checked = 0
    for _ in random_rollout(env, rng, 200):
        layout = layout_of(env)
        snap = [layout.scan_key(env)]
        x, y, d = np.array([s[:3] for s in snap]).T
        carried = np.array([(-1, -1) if s[3] is None else s[3][:2] for s in snap])
        grids = layout.encodings(snap)
        ours = egocentric(grids, x, y, d, view, carried, env.see_through_walls)
        obs = env.gen_obs()
        np.testing.assert_array_equal(ours[0], obs["image"])
        full = FullyObsWrapper(env).observation(obs)["image"]
        np.testing.assert_array_equal(full_view(grids, x, y, d)[0], full)
        checked += snap[0][3] is not None or any(s[2] == 0 for s in snap[0][4])
    assert (checked > 0) == objects  # states that carry an object or have a door open


def test_egocentric_views_see_through_walls_when_asked() -> None:
    env = doorkey(8, see_through_walls=True)
    env.reset(seed=0)
    layout = Layout(env)
    snap = layout.key(env)
    x, y, d = np.array([snap[:3]]).T
    image = egocentric(layout.encodings([snap]), x, y, d, 7, np.array([[-1, -1]]), True)
    np.testing.assert_array_equal(image[0], env.gen_obs()["image"])
    assert (image[0, :, :, 0] != 0).all()  # nothing unseen


def test_onehot_channels_decode_back_to_the_encoding() -> None:
    rng = np.random.default_rng(0)
    images = np.stack([rng.integers(0, 11, (3, 5)), rng.integers(0, 6, (3, 5)),
                       rng.integers(0, 4, (3, 5))], axis=-1)[None]  # fmt: skip
    out = onehot(images)
    assert out.shape == (1, NUM_CHANNELS, 5, 3)  # (S, channels, rows, columns)
    types, colours, states = out[0, :11], out[0, 11:17], out[0, 17:]
    np.testing.assert_array_equal(types.sum(axis=0), 1)
    np.testing.assert_array_equal(types.argmax(axis=0), images[0, :, :, 0].T)
    thing = images[0, :, :, 0].T > 1  # not unseen, not empty
    np.testing.assert_array_equal(colours.sum(axis=0), thing)
    np.testing.assert_array_equal(states.sum(axis=0), thing)
    np.testing.assert_array_equal(colours.argmax(axis=0)[thing], images[0, :, :, 1].T[thing])
    np.testing.assert_array_equal(states.argmax(axis=0)[thing], images[0, :, :, 2].T[thing])


def test_full_grid_features_have_the_grid_shape() -> None:
    env = doorkey(6)
    mdp = enumerate_minigrid(env, labels=["at_goal"], seed=0, view="full")
    assert mdp.feature_shape == (NUM_CHANNELS, 6, 6)
    assert mdp.features is not None
    assert mdp.features.shape == (mdp.num_states, NUM_CHANNELS * 36)
    env.reset(seed=0)
    obs = FullyObsWrapper(env).observation(env.gen_obs())["image"]
    np.testing.assert_array_equal(mdp.features[0].reshape(mdp.feature_shape), onehot(obs[None])[0])


# --- predicates, start states, errors -------------------------------------------


def test_predicates_with_colours_places_and_renamed_labels() -> None:
    env = doorkey(5)
    env.reset(seed=3)
    labels = {"key": "carrying_yellow_key", "red_key": "carrying_red_key",
              "near": "next_to_yellow_key", "wall_ahead": "facing_wall",
              "locked": "yellow_door_locked", "closed": "door_closed"}  # fmt: skip
    mdp = enumerate_minigrid(env, labels=labels, seed=3, view=None)
    label = label_function(labels)
    live = doorkey(5)
    live.reset(seed=3)
    rng = np.random.default_rng(3)
    assert mdp.labels[0] == label(live)
    for _ in random_rollout(live, rng, 200, actions=(0, 1, 2, 3, 5)):
        if live.step_count == 0:
            continue
        s = state_index(mdp, live)
        assert mdp.labels[s] == label(live)
        front = live.grid.get(*live.front_pos)
        assert ("wall_ahead" in mdp.labels[s]) == (front is not None and front.type == "wall")
        key_cells = [(x, y) for x in range(5) for y in range(5)
                     if isinstance(live.grid.get(x, y), Key)]  # fmt: skip
        ax, ay = live.agent_pos
        near = any(abs(ax - x) + abs(ay - y) == 1 for x, y in key_cells)
        assert ("near" in mdp.labels[s]) == near
        assert "red_key" not in mdp.labels[s]
    seen = set().union(*mdp.labels)
    assert {"key", "near", "wall_ahead", "locked", "closed"} <= seen


def test_unknown_predicates_are_errors_listing_the_vocabulary() -> None:
    for bad in ["holding_key", "carrying_pink_key", "on_", "door_ajar", "agent"]:
        with pytest.raises(MDPError, match=r"unknown MiniGrid predicate .* carrying_<obj>"):
            enumerate_minigrid(doorkey(5), labels=[bad], view=None)
    with pytest.raises(MDPError, match="list of predicate names"):
        enumerate_minigrid(doorkey(5), labels="at_goal", view=None)


def test_start_in_the_agents_room_spreads_rho_over_cells_and_directions() -> None:
    env = doorkey(8)
    mdp = enumerate_minigrid(env, labels=["at_goal"], seed=0, view=None, start="room")
    env.reset(seed=0)
    door_x = next(i % 8 for i, o in enumerate(env.grid.grid) if isinstance(o, Door))
    empty_left = [
        (x, y) for x in range(1, door_x) for y in range(1, 7) if env.grid.get(x, y) is None
    ]
    support = np.flatnonzero(mdp.initial)
    assert mdp.state_names is not None
    assert support.size == 4 * len(empty_left)
    np.testing.assert_allclose(mdp.initial[support], 1 / support.size)
    poses = {tuple(int(v) for v in mdp.state_names[s].split("agent (")[1].split(")")[0].split(","))
             for s in support}  # fmt: skip
    assert poses == set(empty_left)
    explicit = enumerate_minigrid(env, labels=[], seed=0, view=None, start={(1, 1, 0): 1.0})
    assert explicit.state_names is not None
    assert explicit.state_names[0].split(": ")[1].startswith("agent (1,1) right")
    with pytest.raises(MDPError, match="not a free cell"):
        enumerate_minigrid(env, labels=[], seed=0, view=None, start={(0, 0, 0): 1.0})
    with pytest.raises(MDPError, match="start must be"):
        enumerate_minigrid(env, labels=[], seed=0, view=None, start="everywhere")  # type: ignore[arg-type]  # not a Start, on purpose
    with pytest.raises(MDPError, match="deepcopy' starts from the reset state only"):
        enumerate_minigrid(env, labels=[], seed=0, start="room", snapshot="deepcopy")


def test_bad_views_and_envs() -> None:
    for view in [4, 0, True, "ego"]:
        with pytest.raises(MDPError, match="view must be an odd number"):
            enumerate_minigrid(doorkey(5), view=view)  # type: ignore[arg-type]  # bad views, on purpose
    with pytest.raises(MDPError, match="not a MiniGrid env"):
        enumerate_minigrid(gym.make("CartPole-v1"))


def test_state_index_refuses_a_state_of_another_layout() -> None:
    mdp = enumerate_minigrid(doorkey(8), labels=[], seed=0, view=None)
    other = doorkey(8)
    other.reset(seed=1)
    with pytest.raises(MDPError, match="is not a state of this MDP"):
        state_index(mdp, other)
    other.reset(seed=0)
    assert state_index(mdp, other) == 0


def test_the_env_is_left_reset_and_observations_are_back() -> None:
    env = gym.make("MiniGrid-DoorKey-5x5-v0", render_mode="rgb_array")
    enumerate_minigrid(env, labels=[], seed=0)
    base = env.unwrapped
    assert base.step_count == 0 and "gen_obs" not in vars(base)
    assert base.render_mode == "rgb_array"
    assert env.step(0)[0]["image"].shape == (7, 7, 3)


# --- the memory env --------------------------------------------------------------


def test_memory_env_layouts_differ_by_seed_and_repeat_with_it() -> None:
    from automata.minigrid_memory import VisitColoursEnv

    env = VisitColoursEnv(size=9, distractors=1)

    def tiles(seed: int) -> tuple:
        env.reset(seed=seed)
        cells = {o.color: (i % 9, i // 9) for i, o in enumerate(env.grid.grid)
                 if o is not None and o.type == "floor"}  # fmt: skip
        return tuple(sorted(cells.items())), tuple(int(v) for v in env.agent_pos)

    layouts = [tiles(seed) for seed in range(20)]
    assert len(set(layouts)) == 20  # 20 seeds, 20 different layouts
    assert tiles(7) == layouts[7]  # and the same seed gives the same one
    assert {c for c, _ in layouts[0][0]} == {"red", "green", "blue", "purple"}
    assert len({(env.reset(seed=s), layout_of(env).tag)[1] for s in range(5)}) == 5


def test_memory_env_needs_memory_and_runs_end_to_end() -> None:
    from automata.minigrid_memory import ENV_ID, LABELS, TASK, register

    env = gym.make(register())
    assert env.spec.id == ENV_ID
    mdp = enumerate_minigrid(env, labels=LABELS, seed=4)
    task = spec.compile(TASK)
    prod = automata.product(mdp, task)
    assert not prod.absorbing[prod.initial > 0].any()
    # same MiniGrid state, different task states: on the green tile before and after red
    green = [s for s in range(mdp.num_states) if "green" in mdp.labels[s]]
    q_of_green = {q for s, q in prod.states.tolist() if s in green}
    assert len(q_of_green) >= 2
    non_absorbing = prod.states[~prod.absorbing]
    shared = np.unique(non_absorbing[:, 0], return_counts=True)[1]
    assert (shared > 1).sum() > mdp.num_states // 2  # most cells are seen with 2+ task states

    # a shortest successful plan on the product, replayed in the env with the DFA run by hand
    start = int(np.flatnonzero(prod.initial)[0])
    parent: dict[int, tuple[int, int] | None] = {start: None}
    todo = deque([start])
    while todo:
        x = todo.popleft()
        if prod.success[x]:
            break
        for a in range(prod.num_actions):
            (y,) = prod.transitions[x * prod.num_actions + a].indices
            if int(y) not in parent:
                parent[int(y)] = (x, a)
                todo.append(int(y))
    plan = []
    step = parent[x]
    while step is not None:
        x, a = step
        plan.append(a)
        step = parent[x]
    plan.reverse()
    env.reset(seed=4)
    label = label_function(LABELS)
    q = task.dfa.step(task.dfa.initial, task.letter(label(env)))
    x = product_state(prod, env)
    assert prod.state_of(x)[1] == q
    for a in plan:
        env.step(DEFAULT_ACTIONS[a])
        q = task.dfa.step(q, task.letter(label(env)))
        (y,) = prod.transitions[x * prod.num_actions + a].indices
        x = product_state(prod, env, q)
        assert x == y
    assert prod.success[x] and q in task.dfa.accepting


def test_memory_env_bad_arguments() -> None:
    from automata.minigrid_memory import VisitColoursEnv

    with pytest.raises(ValueError, match="room under 2 cells"):
        VisitColoursEnv(size=7, rooms=3)
    with pytest.raises(ValueError, match="distractors"):
        VisitColoursEnv(distractors=4)


# --- docs/environments.md ----------------------------------------------------------

DOC = Path(__file__).resolve().parents[2] / "docs" / "environments.md"


def doc_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def test_the_environments_doc_has_code_blocks() -> None:
    assert len(doc_blocks()) == 4


@pytest.mark.parametrize("index", range(4), ids=lambda i: f"block{i}")
def test_the_environments_doc_code_blocks_run(index: int) -> None:
    exec(compile(doc_blocks()[index], f"{DOC}:block{index}", "exec"), {})


def test_without_a_seed_the_env_stays_in_the_enumerated_layout() -> None:
    env = doorkey(6)
    mdp = enumerate_minigrid(env, labels=[], view=None)  # the layout of an unseeded reset
    assert state_index(mdp, env) == 0 and env.step_count == 0
    env.step(2)
    assert state_index(mdp, env) == mdp.successors(0, 2)[0][0]


def test_moving_obstacles_are_refused_as_stochastic() -> None:
    # Dynamic-Obstacles moves its balls with env.np_random: the error says so, not something else
    env = gym.make("MiniGrid-Dynamic-Obstacles-5x5-v0")
    message = r"the env is stochastic: step\(0\) in state 0 .* draws from env\.np_random"
    with pytest.raises(MDPError, match=message):
        enumerate_minigrid(env, labels=[], seed=0, view=None)
