"""Demonstrations recorded in a Gymnasium environment, for an enumerated MDP of its layout.

:func:`record` runs a policy (or a person at the keyboard: any function from
observation to action) in an environment wrapped in
:class:`automata.wrappers.TaskWrapper`, and writes each episode as a
trajectory of :class:`irl.demos.Demonstrations`: the MDP state of every visited
state (``state_index(env)``: e.g. :func:`automata.envs.state_index` or
:func:`automata.minigrid.state_index` for an MDP made by the enumerators), the
task state the wrapper tracked, and the actions. TODIRL then learns from
trajectories that were never sampled from the product.

When a product is given, every recorded step is checked to be one of its
transitions — ``(s_t, q_t) --a_t--> (s_{t+1}, q_{t+1})`` with positive
probability — so an environment whose layout, labels or dynamics differ from
the enumerated MDP's is caught at the step where they part.

A person is :func:`keyboard_policy`: where a display is present it reads key
presses from a pygame window, as MiniGrid's own manual control does (arrow
keys, space, page up/down; escape or closing the window ends the recording);
without one it falls back to a line prompt. A policy ends a recording early by
raising :class:`StopRecording`: :func:`record` keeps the episodes finished so far.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import numpy as np

from irl.demos import Demonstrations, DemonstrationsError

Policy = Callable[[Any], Any]
"""Maps an observation (the wrapped env's) to an action."""

__all__ = [
    "MINIGRID_KEYS",
    "MINIGRID_PYGAME_KEYS",
    "Policy",
    "StopRecording",
    "has_display",
    "keyboard_policy",
    "record",
]

MINIGRID_KEYS = {"a": 0, "d": 1, "w": 2, "p": 3, "o": 4, "t": 5}
"""Line-prompt keys for MiniGrid's actions (env numbers): turn left, turn right,
forward, pick up, drop (``o``), toggle; :func:`keyboard_policy` maps them onto the
MDP's actions."""

MINIGRID_PYGAME_KEYS = {
    "left": 0,
    "right": 1,
    "up": 2,
    "page up": 3,
    "pageup": 3,
    "tab": 3,
    "page down": 4,
    "pagedown": 4,
    "left shift": 4,
    "space": 5,
    "return": 6,
    "enter": 6,
}
"""MiniGrid's manual-control keys (pygame key names) for its actions: arrows turn
and go forward, page up / tab pick up, page down / left shift drop, space toggles,
return is "done". SDL 2 names the keys "page up", "page down" and "return"; MiniGrid's
own spellings ("pageup", "pagedown", "enter") are kept beside them."""

KeyMode = Literal["auto", "keys", "line"]


class StopRecording(Exception):
    """Raised by a policy to end a recording; :func:`record` keeps the finished episodes."""


def has_display() -> bool:
    """Whether a window can take key presses here: on Linux and the BSDs an X or Wayland
    display (``DISPLAY`` / ``WAYLAND_DISPLAY``), unless SDL is told to draw nowhere
    (``SDL_VIDEODRIVER`` dummy or offscreen); macOS and Windows always have one."""
    if os.environ.get("SDL_VIDEODRIVER", "") in ("dummy", "offscreen"):
        return False
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _usable(keys: Mapping[str, int], actions: Sequence[int] | None) -> dict[str, int]:
    """key -> MDP action, for the keys whose environment action the MDP has."""
    to_mdp = {a: i for i, a in enumerate(actions)} if actions is not None else None
    return {k: (a if to_mdp is None else to_mdp[a]) for k, a in keys.items()
            if to_mdp is None or a in to_mdp}  # fmt: skip


def _pygame() -> Any:
    try:
        import pygame
    except ImportError as err:
        raise ImportError(
            'key presses are read with pygame: pip install "todirl[minigrid]" (MiniGrid '
            "brings pygame-ce), or use keyboard_policy(mode='line')"
        ) from err
    return pygame


def keyboard_policy(
    keys: Mapping[str, int] | None = None,
    *,
    actions: Sequence[int] | None = None,
    mode: KeyMode = "auto",
    env: Any = None,
    read: Callable[[str], str] = input,
    wait: Callable[[], Any] | None = None,
) -> Policy:
    """A person as a policy: each step waits for a key and returns its action.

    Args:
        keys: key -> environment action. Default: :data:`MINIGRID_PYGAME_KEYS` for key
            presses, :data:`MINIGRID_KEYS` for the line prompt.
        actions: the MDP's actions as environment actions (MDP action i is
            ``actions[i]``, e.g. ``automata.minigrid.DEFAULT_ACTIONS``); None when
            they are the same numbers. Keys whose action the MDP lacks are refused.
        mode: ``"keys"`` reads key presses from a pygame window (MiniGrid's manual
            control; an env made with ``render_mode="human"`` draws its own, else a
            small one opens); ``"line"`` reads a line per step from ``read``;
            ``"auto"`` (default) is ``"keys"`` where :func:`has_display` and pygame
            imports, ``"line"`` otherwise (a headless machine, a notebook on a server).
        env: with ``"keys"``, rendered before each wait, so the person sees the state.
        read: reads one line given a prompt (``input`` by default; tests pass their own).
        wait: with ``"keys"``, returns the next pygame event (``pygame.event.wait`` by
            default; tests pass their own).

    Returns:
        ``policy(obs) -> action``. An unknown key is ignored (asks again). Escape,
        closing the window, or the end of the line input raises :class:`StopRecording`.

    Raises:
        ValueError: an unknown mode, or ``"keys"`` where there is no display.
        ImportError: ``"keys"`` without pygame.
    """
    if mode not in ("auto", "keys", "line"):
        raise ValueError(f"mode must be 'auto', 'keys' or 'line', got {mode!r}")
    if mode == "auto":
        mode = "keys" if has_display() and _pygame_importable() else "line"
    if mode == "keys":
        if wait is None and not has_display():
            raise ValueError(
                "mode='keys' needs a display (DISPLAY or WAYLAND_DISPLAY is unset, or "
                "SDL_VIDEODRIVER draws nowhere); use mode='line' for a line prompt"
            )
        usable = _usable(MINIGRID_PYGAME_KEYS if keys is None else keys, actions)
        return _key_policy(usable, env, wait)
    usable = _usable(MINIGRID_KEYS if keys is None else keys, actions)
    prompt = "action [" + " ".join(sorted(usable)) + "]> "

    def policy(obs: Any) -> int:
        while True:
            try:
                key = read(prompt).strip()
            except EOFError:  # ^D: the person is done
                raise StopRecording from None
            if key in usable:
                return usable[key]

    return policy


def _pygame_importable() -> bool:
    import importlib.util

    return importlib.util.find_spec("pygame") is not None


def _key_policy(usable: dict[str, int], env: Any, wait: Callable[[], Any] | None) -> Policy:
    """The ``"keys"`` mode of :func:`keyboard_policy`: pygame key names -> MDP actions."""
    pygame = _pygame()
    next_event = pygame.event.wait if wait is None else wait

    def window() -> None:
        """A window for the key presses, when the env did not open one."""
        if not pygame.display.get_init():
            pygame.display.init()
        if pygame.display.get_surface() is None:
            pygame.display.set_mode((420, 40))
        pygame.display.set_caption("todirl recording: " + " ".join(sorted(usable)) + ", esc")

    def policy(obs: Any) -> int:
        if env is not None:
            env.render()
        window()
        while True:
            event = next_event()
            if event.type == pygame.QUIT:
                raise StopRecording
            if event.type != pygame.KEYDOWN:
                continue
            name = pygame.key.name(event.key)
            if name == "escape":
                raise StopRecording
            if name in usable:
                return usable[name]

    return policy


def _task_state(env: Any) -> int:
    """The task state of the TaskWrapper in ``env``'s stack."""
    try:
        return int(env.get_wrapper_attr("task_state"))
    except AttributeError:
        raise TypeError(
            f"{type(env).__name__} has no automata.wrappers.TaskWrapper in its stack; "
            "wrap the environment in TaskWrapper(env, task, labels=...) first"
        ) from None


def _check_step(product: Any, episode: int, t: int, x: int, a: int, x2: int) -> None:
    A = product.num_actions
    row = product.transitions[x * A + a]
    if x2 not in row.indices[row.data > 0]:
        (s, q), (s2, q2) = product.state_of(x), product.state_of(x2)
        raise DemonstrationsError(
            f"episode {episode}, step {t}: the environment went from (s={s}, q={q}) by action "
            f"{a} to (s={s2}, q={q2}), which is not a transition of the product; the "
            "environment and the enumerated MDP disagree (another layout, labels or dynamics)"
        )


def record(
    env: Any,
    policy: Policy,
    *,
    state_index: Callable[[Any], int],
    episodes: int,
    seed: int | Sequence[int] | None = None,
    max_steps: int | None = None,
    product: Any = None,
) -> Demonstrations:
    """Records ``episodes`` rollouts of ``policy`` as demonstrations.

    An episode ends on entering success or failure (as a product trajectory does,
    docs/semantics.md, Semantics 5: an absorbing reset state gives ``T = 0``), when the
    environment ends it (``terminated`` or ``truncated``), or after ``max_steps`` actions.

    Args:
        env: an environment with a :class:`~automata.wrappers.TaskWrapper` in its stack
            (which supplies q; its observations go to ``policy``).
        policy: ``policy(obs) -> action`` (an integer action of the MDP).
        state_index: ``state_index(env) -> s``, the MDP state of the env's current state.
        episodes: how many episodes.
        seed: an int seeds the first reset (the following resets continue its
            generator); a sequence gives each episode's reset seed (e.g. the same seed
            for every episode, to stay on the enumerated layout of a MiniGrid env).
        max_steps: the most actions per episode (None: until the episode ends).
        product: the product the demonstrations are for; when given, each recorded
            step must be one of its transitions.

    Returns:
        The demonstrations: per episode, ``s_0..s_T``, ``q_0..q_T`` and ``a_0..a_{T-1}``;
        fewer than ``episodes`` when the policy raised :class:`StopRecording` (the
        episode it stopped in is dropped).

    Raises:
        TypeError: no TaskWrapper in ``env``.
        DemonstrationsError: (with ``product``) a visited pair that is not a product
            state, or a step that is not a product transition, naming episode and step.
        MDPError: from ``state_index``, for a state the enumerated MDP does not have.
    """
    if episodes < 0:
        raise ValueError(f"episodes must be non-negative, got {episodes}")
    if seed is None or isinstance(seed, int):
        seeds: list[int | None] = [seed] + [None] * max(episodes - 1, 0)
    else:
        seeds = [int(k) for k in seed]
        if len(seeds) != episodes:
            raise ValueError(f"{len(seeds)} seeds for {episodes} episodes")
    _task_state(env)
    absorbing = env.get_wrapper_attr("table").absorbing
    mdp_states, dfa_states, actions = [], [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seeds[episode])
        s_list, q_list = [state_index(env)], [_task_state(env)]
        a_list: list[int] = []
        done = bool(absorbing[q_list[0]])  # an absorbing start takes no action (T = 0)
        try:
            while not done and (max_steps is None or len(a_list) < max_steps):
                action = policy(obs)
                obs, _, terminated, truncated, _ = env.step(action)
                a_list.append(int(action))
                s_list.append(state_index(env))
                q_list.append(_task_state(env))
                done = terminated or truncated or bool(absorbing[q_list[-1]])
        except StopRecording:
            break  # this episode is unfinished: dropped
        mdp_states.append(np.asarray(s_list, dtype=np.int64))
        dfa_states.append(np.asarray(q_list, dtype=np.int64))
        actions.append(np.asarray(a_list, dtype=np.int64))
    demos = Demonstrations(tuple(mdp_states), tuple(dfa_states), tuple(actions))
    if product is not None:
        for episode, xs in enumerate(demos.product_states(product)):
            for t, a in enumerate(demos.actions[episode]):
                _check_step(product, episode, t, int(xs[t]), int(a), int(xs[t + 1]))
    return demos
