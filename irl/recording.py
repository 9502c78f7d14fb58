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
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from irl.demos import Demonstrations, DemonstrationsError

Policy = Callable[[Any], Any]
"""Maps an observation (the wrapped env's) to an action."""

__all__ = ["MINIGRID_KEYS", "Policy", "keyboard_policy", "record"]

MINIGRID_KEYS = {"a": 0, "d": 1, "w": 2, "p": 3, "o": 4, "t": 5}
"""Keys for MiniGrid's actions (env numbers): turn left, turn right, forward, pick up,
drop (``o``), toggle; :func:`keyboard_policy` maps them onto the MDP's actions."""


def keyboard_policy(
    keys: Mapping[str, int] = MINIGRID_KEYS,
    *,
    actions: Sequence[int] | None = None,
    read: Callable[[str], str] = input,
) -> Policy:
    """A person as a policy: each step reads a key (a line) and returns its action.

    Args:
        keys: key -> environment action (default: :data:`MINIGRID_KEYS`).
        actions: the MDP's actions as environment actions (MDP action i is
            ``actions[i]``, e.g. ``automata.minigrid.DEFAULT_ACTIONS``); None when
            they are the same numbers. Keys whose action the MDP lacks are refused.
        read: reads one line given a prompt (``input`` by default; tests pass their own).

    Returns:
        ``policy(obs) -> action``; an unknown key asks again.
    """
    to_mdp = {a: i for i, a in enumerate(actions)} if actions is not None else None
    usable = {k: (a if to_mdp is None else to_mdp[a]) for k, a in keys.items()
              if to_mdp is None or a in to_mdp}  # fmt: skip
    prompt = "action [" + " ".join(sorted(usable)) + "]> "

    def policy(obs: Any) -> int:
        while True:
            key = read(prompt).strip()
            if key in usable:
                return usable[key]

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
        The demonstrations: per episode, ``s_0..s_T``, ``q_0..q_T`` and ``a_0..a_{T-1}``.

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
        while not done and (max_steps is None or len(a_list) < max_steps):
            action = policy(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            a_list.append(int(action))
            s_list.append(state_index(env))
            q_list.append(_task_state(env))
            done = terminated or truncated or bool(absorbing[q_list[-1]])
        mdp_states.append(np.asarray(s_list, dtype=np.int64))
        dfa_states.append(np.asarray(q_list, dtype=np.int64))
        actions.append(np.asarray(a_list, dtype=np.int64))
    demos = Demonstrations(tuple(mdp_states), tuple(dfa_states), tuple(actions))
    if product is not None:
        for episode, xs in enumerate(demos.product_states(product)):
            for t, a in enumerate(demos.actions[episode]):
                _check_step(product, episode, t, int(xs[t]), int(a), int(xs[t + 1]))
    return demos
