"""Gymnasium's Taxi with a task that needs memory: pick up, pass the checkpoint, drop off.

Taxi's 500 states encode (taxi row, taxi column, passenger location, destination).
Each state is labelled ``carrying`` (the passenger is in the taxi), ``checkpoint``
(the taxi is on the checkpoint cell) and ``delivered`` (the passenger is at the
destination, the episode's end). The task ``examples/tasks/taxi.task``:
pick the passenger up, drive them over the checkpoint, and only then drop them off.

Whether the taxi has already crossed the checkpoint with the passenger is not
part of Taxi's state, so no memoryless policy can be sure to do the task; the
product adds that bit. The script prints the exact L_phi of:

* uniformly random;
* optimal for Gymnasium's reward (deliver fast) — memoryless, it takes the
  shortest route, through the checkpoint or not;
* optimal for the task (hard value iteration on the product, terminal reward 1
  on success).

Needs Gymnasium: ``pip install 'todirl[gym]'``.
Run: ``python examples/taxi.py [--checkpoint_row 2 --checkpoint_col 2]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Options:
    checkpoint_row: int = 2  # the checkpoint cell of the 5 x 5 map
    checkpoint_col: int = 2
    gamma: float = 0.99  # discount for the value iterations
    task_file: str = str(Path(__file__).with_name("tasks") / "taxi.task")
    task: str = "via_checkpoint"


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


def taxi_mdp(opts: Options):
    """Taxi as a FiniteMDP with event labels, and Gymnasium's expected reward (S, A)."""
    from automata.envs import from_gymnasium

    gym = import_gymnasium()
    env_id = "Taxi-v4" if "Taxi-v4" in gym.registry else "Taxi-v3"
    env = gym.make(env_id).unwrapped
    checkpoint = (opts.checkpoint_row, opts.checkpoint_col)

    def label(s: int) -> set[str]:
        row, col, passenger, destination = env.decode(s)
        names = set()
        if passenger == 4:  # 4 = in the taxi
            names.add("carrying")
        if passenger == destination:  # only reachable by a successful drop-off
            names.add("delivered")
        if (row, col) == checkpoint:
            names.add("checkpoint")
        return names

    mdp = from_gymnasium(env, labels=label, gamma=opts.gamma)
    reward = np.zeros((mdp.num_states, mdp.num_actions))
    for s, row in env.P.items():
        if "delivered" in mdp.labels[s]:
            continue  # the episode is over: absorbing, no more reward
        for a, entries in row.items():
            reward[s, a] = sum(p * r for p, _, r, _ in entries)
    return mdp, reward, env_id


def main(opts: Options) -> dict[str, float]:
    import spec
    from automata import product
    from irl import hard_value_iteration, task_performance

    mdp, env_reward, env_id = taxi_mdp(opts)
    task = spec.load(opts.task_file)[opts.task]
    prod = product(mdp, task)
    N, A = prod.num_states, prod.num_actions
    print(f"task {opts.task}: {task.source}  ({task.dfa.num_states} DFA states)")
    print(f"{env_id}, checkpoint at ({opts.checkpoint_row}, {opts.checkpoint_col}): "
          f"{mdp.num_states} states -> {N} product states "
          f"({int(prod.success.sum())} success, {int(prod.failure.sum())} failure)")  # fmt: skip

    uniform = np.full((N, A), 1.0 / A)
    flat = prod.memoryless()
    _, _, fastest = hard_value_iteration(flat, env_reward, opts.gamma)
    _, _, task_opt = hard_value_iteration(
        prod, np.zeros((N, A)), opts.gamma, terminal=prod.success.astype(float)
    )
    results = {}
    for name, pi in (
        ("uniform random", uniform),
        ("optimal for Gymnasium's reward (memoryless)", flat.lift_policy(fastest)),
        ("optimal for the task (hard VI on the product)", task_opt),
    ):
        _, l_phi = task_performance(prod, pi)
        results[name] = l_phi
        print(f"  L_phi = {l_phi:.6f}   {name}")
    return results


if __name__ == "__main__":
    main(parse_options())
