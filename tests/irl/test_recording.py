"""irl.recording: rollouts in a Gymnasium env become Demonstrations of the enumerated product."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pytest

if TYPE_CHECKING:
    import gymnasium as gym
else:
    gym = pytest.importorskip("gymnasium")

import spec
from automata import product
from automata.envs import enumerate_env, from_gymnasium
from automata.envs import state_index as env_state_index
from automata.wrappers import TaskWrapper
from irl import hard_value_iteration
from irl.demos import DemonstrationsError
from irl.recording import record
from tests._lake import LAKE, lake_labels, lake_task


def wrapped(desc: list[str] = LAKE, slippery: bool = True) -> TaskWrapper:
    labels = lake_labels(desc)
    env = gym.make("FrozenLake-v1", desc=desc, is_slippery=slippery)
    return TaskWrapper(env, lake_task(), labels=lambda u: labels[u.s])


def greedy(prod, state_of_cell=lambda cell: cell):
    """The task-optimal greedy policy of the product, as a function of the Dict observation
    (the lake's observation is its cell; ``state_of_cell`` maps it to the MDP state)."""
    N, A = prod.num_states, prod.num_actions
    _, _, pi = hard_value_iteration(prod, np.zeros((N, A)), 0.95, terminal=prod.success * 1.0)

    def policy(obs) -> int:
        x = prod.index_of(state_of_cell(int(obs["observation"])), int(obs["task_state"]))
        return int(np.argmax(pi[x]))

    return policy


@pytest.mark.slow
def test_recorded_q_is_the_dfa_run_on_the_trace() -> None:
    labels = lake_labels(LAKE)
    mdp = from_gymnasium(gym.make("FrozenLake-v1", desc=LAKE), labels=lambda s: labels[s])
    prod = product(mdp, lake_task())
    demos = record(
        wrapped(),
        greedy(prod),
        state_index=lambda env: int(env.unwrapped.s),
        episodes=40,
        seed=0,
        max_steps=60,
        product=prod,
    )
    assert len(demos) == 40
    dfa = lake_task().dfa
    successes = 0
    for s, q, a in zip(demos.mdp_states, demos.dfa_states, demos.actions, strict=True):
        trace = [lake_task().letter(labels[k]) for k in s]
        assert q.tolist() == dfa.run(trace)[1:]  # q_t = delta*(q0, L(s_0) .. L(s_t))
        assert a.size == s.size - 1
        successes += int(q[-1]) in dfa.accepting
    assert successes >= 10  # the greedy task policy mostly succeeds on the slippery lake
    counts = demos.counts(prod)
    assert counts.sum() == demos.lengths.sum()
    assert counts[prod.absorbing].sum() == 0  # no action is recorded in an absorbing state


def test_with_enumerate_env_and_its_state_index() -> None:
    """The deterministic lake enumerated by BFS; states found by the enumerator's own key."""
    labels = lake_labels(LAKE)
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=False)

    def key(u):
        return int(u.s)

    def restore(u, s):
        u.s = s

    # the lake draws its (here certain) successor from np_random: one sample is exact
    mdp = enumerate_env(
        env, key=key, restore=restore, labels=lambda u: labels[u.s], stochastic="sample"
    )
    prod = product(mdp, lake_task())
    assert mdp.state_names is not None
    demos = record(
        wrapped(slippery=False),
        greedy(prod, {int(name): s for s, name in enumerate(mdp.state_names)}.__getitem__),
        state_index=lambda e: env_state_index(mdp, e, key=key),
        episodes=3,
        seed=1,
        product=prod,
    )
    for q in demos.dfa_states:
        assert int(q[-1]) in lake_task().dfa.accepting  # deterministic: the optimal policy succeeds


@pytest.mark.parametrize(
    ("desc", "slippery", "error"),
    [
        (["SFF", "FFH", "FFG"], False, "is not a state of the product"),  # the hole moved
        (LAKE, True, "is not a transition of the product"),  # the ice slips, the MDP's not
    ],
    ids=["moved-hole", "other-dynamics"],
)
def test_another_layout_is_caught_at_the_step(desc, slippery, error) -> None:
    labels = lake_labels(LAKE)
    env = gym.make("FrozenLake-v1", desc=LAKE, is_slippery=False)
    mdp = from_gymnasium(env, labels=lambda s: labels[s])
    prod = product(mdp, lake_task())
    rng = np.random.default_rng(0)
    with pytest.raises(DemonstrationsError, match=error):
        record(
            wrapped(desc, slippery=slippery),
            lambda obs: int(rng.integers(4)),
            state_index=lambda env: int(env.unwrapped.s),
            episodes=30,
            seed=0,
            max_steps=30,
            product=prod,
        )


def test_needs_a_task_wrapper() -> None:
    with pytest.raises(TypeError, match="TaskWrapper"):
        record(gym.make("FrozenLake-v1"), lambda obs: 0, state_index=lambda e: 0, episodes=1)


def test_minigrid_doorkey_recording() -> None:
    minigrid = pytest.importorskip("automata.minigrid")
    pytest.importorskip("minigrid")
    names = ("carrying_key", "door_open", "at_goal")
    door_task = spec.compile(
        "F (carrying_key & F (door_open & F at_goal))", atoms=names, exclusive=False
    )
    env = gym.make("MiniGrid-DoorKey-5x5-v0")
    mdp = minigrid.enumerate_minigrid(env, labels=names, view=None, seed=3)
    prod = product(mdp, door_task)

    class MDPActions(gym.ActionWrapper):  # MDP action i is MiniGrid's DEFAULT_ACTIONS[i]
        def __init__(self, inner):
            super().__init__(inner)
            self.action_space = gym.spaces.Discrete(len(minigrid.DEFAULT_ACTIONS))

        def action(self, action):
            return minigrid.DEFAULT_ACTIONS[int(action)]

    wrapped_env = TaskWrapper(
        MDPActions(gym.make("MiniGrid-DoorKey-5x5-v0")),
        door_task,
        labels=minigrid.label_function(names),
    )
    rng = np.random.default_rng(0)
    demos = record(
        wrapped_env,
        lambda obs: int(rng.integers(mdp.num_actions)),
        state_index=lambda e: minigrid.state_index(mdp, e),
        episodes=4,
        seed=[3] * 4,  # every episode on the enumerated layout
        max_steps=40,
        product=prod,
    )
    assert demos.lengths.sum() > 0
    demos.counts(prod)


def test_keyboard_policy_records_a_person() -> None:
    """Scripted key presses stand for a person: unknown keys are asked again."""
    from irl.recording import keyboard_policy

    presses = iter(["x", "d", "s", "s", "d", "d"])  # s: unknown here; d: right, s below
    keys = {"w": 3, "s": 1, "a": 0, "d": 2}  # FrozenLake: up, down, left, right
    prompts: list[str] = []

    def read(prompt: str) -> str:
        prompts.append(prompt)
        return next(presses)

    policy = keyboard_policy(keys, actions=(0, 2, 3), mode="line", read=read)  # no "down"
    assert prompts == [] and policy(None) == 1  # "x" asked again, then "d": right = 1
    assert prompts[0] == "action [a d w]> "
    labels = lake_labels(LAKE)
    mdp = from_gymnasium(gym.make("FrozenLake-v1", desc=LAKE), labels=lambda s: labels[s])
    person = keyboard_policy({"d": 2, "s": 1}, mode="line", read=lambda prompt: next(moves))
    moves = iter(["d", "d", "s", "s"])  # right, right, down, down: key, then the goal
    demos = record(wrapped(slippery=False), person, state_index=lambda e: int(e.unwrapped.s),
                   episodes=1, seed=0, product=product(mdp, lake_task()))  # fmt: skip
    assert demos.actions[0].tolist() == [2, 2, 1, 1]
    assert int(demos.dfa_states[0][-1]) in lake_task().dfa.accepting


def test_has_display_reads_the_environment(monkeypatch) -> None:
    from irl.recording import has_display

    monkeypatch.setattr("sys.platform", "linux")
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    assert not has_display()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert has_display()
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # SDL draws nowhere: no window to type in
    assert not has_display()
    monkeypatch.setattr("sys.platform", "darwin")
    monkeypatch.delenv("SDL_VIDEODRIVER")
    monkeypatch.delenv("WAYLAND_DISPLAY")
    assert has_display()


def test_headless_falls_back_to_the_line_prompt(monkeypatch) -> None:
    """No display: mode='auto' reads lines (MiniGrid's letters by default), ^D stops;
    mode='keys' says to use mode='line'."""
    from irl.recording import StopRecording, keyboard_policy

    monkeypatch.setattr("sys.platform", "linux")
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    lines = iter(["w", "left", "t"])
    prompts: list[str] = []

    def read(prompt: str) -> str:
        prompts.append(prompt)
        try:
            return next(lines)
        except StopIteration:
            raise EOFError from None

    policy = keyboard_policy(read=read)
    assert policy(None) == 2  # w: forward
    assert policy(None) == 5  # "left" is a key name, not a line key: asked again; t: toggle
    assert prompts[0] == "action [a d o p t w]> " and len(prompts) == 3
    with pytest.raises(StopRecording):
        policy(None)
    with pytest.raises(ValueError, match="mode='line'"):
        keyboard_policy(mode="keys")
    with pytest.raises(ValueError, match="mode must be"):
        keyboard_policy(mode="mouse")  # type: ignore[arg-type]  # not a mode, on purpose


@pytest.fixture
def pygame_events(monkeypatch):
    """pygame with SDL drawing nowhere: real key events, posted by the test."""
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pygame.display.init()
    yield pygame
    pygame.display.quit()


def test_key_presses_map_to_the_mdp_actions(pygame_events) -> None:
    """MiniGrid's manual-control keys, read from pygame's event queue: arrows, page up,
    space; a key the MDP lacks (drop) and other events are skipped; escape and closing
    the window stop the recording. The env is rendered before each wait."""
    from automata.minigrid import DEFAULT_ACTIONS
    from irl.recording import MINIGRID_PYGAME_KEYS, StopRecording, keyboard_policy

    pygame = pygame_events
    renders: list[int] = []

    class Shown:
        def render(self) -> None:
            renders.append(1)

    def wait():
        event = pygame.event.wait(2000)
        assert event.type != pygame.NOEVENT, "the policy waited for a key that was pressed"
        return event

    policy = keyboard_policy(actions=DEFAULT_ACTIONS, mode="keys", env=Shown(), wait=wait)
    to_mdp = {a: i for i, a in enumerate(DEFAULT_ACTIONS)}
    assert 4 not in to_mdp  # the MDP has no drop
    skipped = [
        pygame.K_PAGEDOWN,  # drop: not an MDP action, skipped
        pygame.K_x,  # not a key of MiniGrid's
    ]
    presses = [
        (pygame.K_UP, "up"),
        (pygame.K_LEFT, "left"),
        (pygame.K_RIGHT, "right"),
        (pygame.K_PAGEUP, "page up"),
        (pygame.K_TAB, "tab"),
        (pygame.K_SPACE, "space"),
    ]
    for key in [*skipped, *(key for key, _ in presses)]:
        pygame.event.post(pygame.event.Event(pygame.KEYUP, key=key))  # a release: ignored
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))
    got = [policy(None) for _ in range(6)]
    assert got == [to_mdp[MINIGRID_PYGAME_KEYS[name]] for _, name in presses]
    assert len(renders) == 6
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))
    with pytest.raises(StopRecording):
        policy(None)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(StopRecording):
        policy(None)


def test_stopping_keeps_the_finished_episodes() -> None:
    """A person who stops in the second episode: the first is kept, the second dropped."""
    from irl.recording import keyboard_policy

    moves = iter(["d", "d", "s", "s", "d"])  # the first episode reaches the goal

    def read(prompt: str) -> str:
        try:
            return next(moves)
        except StopIteration:
            raise EOFError from None

    person = keyboard_policy({"d": 2, "s": 1}, mode="line", read=read)
    demos = record(wrapped(slippery=False), person, state_index=lambda e: int(e.unwrapped.s),
                   episodes=3, seed=0)  # fmt: skip
    assert [a.tolist() for a in demos.actions] == [[2, 2, 1, 1]]
