"""Gymnasium's FrozenLake 8x8 with a task of its own: fetch a key, then reach the goal.

The lake comes from Gymnasium (``env.unwrapped.P``) through
``automata.envs.from_gymnasium``; each cell is labelled with its map letter
(S, F, H, G) and one chosen frozen cell also with ``key``. The task file
``examples/tasks/frozenlake.task`` says: key first, then the goal, never a hole.

It prints the exact task performance L_phi of three policies:

* uniformly random;
* optimal for Gymnasium's own reward (reach G) — memoryless, it ignores the key;
* optimal for the task: hard value iteration on the product with terminal
  reward 1 on success, so it maximises the (discounted) probability of success.

Needs Gymnasium: ``pip install 'todirl[gym]'``.
Run: ``python examples/frozenlake.py [--key_row 2 --key_col 0] [--slippery 1]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Options:
    key_row: int = 2  # the key's cell (must be frozen, "F")
    key_col: int = 0
    slippery: int = 1  # 1: Gymnasium's slippery ice (intended move w.p. 1/3), 0: deterministic
    gamma: float = 0.999  # discount for the value iterations
    task_file: str = str(Path(__file__).with_name("tasks") / "frozenlake.task")
    task: str = "key_then_goal"


def parse_options() -> Options:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Options):
        parser.add_argument(f"--{f.name}", type=type(f.default), default=f.default)
    return Options(**vars(parser.parse_args()))


def import_gymnasium():
    try:
        import gymnasium
    except ImportError:
        raise SystemExit("this example needs Gymnasium: pip install 'todirl[gym]'") from None
    return gymnasium


def lake_mdp(opts: Options):
    """FrozenLake 8x8 as a FiniteMDP, cells labelled by their map letter (+ the key)."""
    from automata.envs import from_gymnasium

    gym = import_gymnasium()
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=bool(opts.slippery))
    desc = env.unwrapped.desc  # (8, 8) bytes: b"S", b"F", b"H", b"G"
    ncol = desc.shape[1]
    key = opts.key_row * ncol + opts.key_col
    if desc.flat[key] != b"F":
        raise SystemExit(f"the key must be on a frozen cell; ({opts.key_row}, {opts.key_col}) "
                         f"is {desc.flat[key].decode()!r}")  # fmt: skip

    def label(s: int) -> set[str]:
        return {desc.flat[s].decode(), "key"} if s == key else {desc.flat[s].decode()}

    mdp = from_gymnasium(env, labels=label, gamma=opts.gamma)
    # Gymnasium's reward: 1 on entering G. Expected reward of (s, a):
    reward = np.zeros((mdp.num_states, mdp.num_actions))
    for s, row in env.unwrapped.P.items():
        for a, entries in row.items():
            reward[s, a] = sum(p * r for p, _, r, _ in entries)
    return mdp, reward


def main(opts: Options) -> dict[str, float]:
    import spec
    from automata import product
    from irl import hard_value_iteration, task_performance

    mdp, env_reward = lake_mdp(opts)
    task = spec.load(opts.task_file)[opts.task]
    prod = product(mdp, task)
    N, A = prod.num_states, prod.num_actions
    print(f"task {opts.task}: {task.source}  ({task.dfa.num_states} DFA states)")
    print(f"FrozenLake 8x8 ({'slippery' if opts.slippery else 'deterministic'}), key at "
          f"({opts.key_row}, {opts.key_col}): {mdp.num_states} cells -> {N} product states "
          f"({int(prod.success.sum())} success, {int(prod.failure.sum())} failure)")  # fmt: skip

    uniform = np.full((N, A), 1.0 / A)
    flat = prod.memoryless()
    _, _, goal_only = hard_value_iteration(flat, env_reward, opts.gamma)
    _, _, task_opt = hard_value_iteration(
        prod, np.zeros((N, A)), opts.gamma, terminal=prod.success.astype(float)
    )
    results = {}
    for name, pi in (
        ("uniform random", uniform),
        ("optimal for Gymnasium's reward (ignores the key)", flat.lift_policy(goal_only)),
        ("optimal for the task (hard VI on the product)", task_opt),
    ):
        _, l_phi = task_performance(prod, pi)
        results[name] = l_phi
        print(f"  L_phi = {l_phi:.6f}   {name}")
    return results


if __name__ == "__main__":
    main(parse_options())
