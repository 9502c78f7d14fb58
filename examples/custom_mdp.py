"""Plug your own MDP into a task: a coffee-fetching robot in a five-room house.

Rooms: hall (0), kitchen (1, has coffee), office (2), lab (3, off limits), garden (4).
The hall connects to every room, and the kitchen also to the lab. Action j means
"go to room j": it succeeds with probability ``success`` when room j is next door,
and otherwise the robot stays where it is.

Task: fetch coffee, then bring it to the office, and never enter the lab:
``F(coffee & F office) & G !lab``.

The script builds the MDP with ``FiniteMDP.from_successors``, composes it with the
compiled task, and prints the exact task performance L_phi of three policies:
uniformly random, a hand-written one that uses the DFA state (memory), and the
optimal one from hard value iteration on the product.

Run: ``python examples/custom_mdp.py [--success 0.8] [--gamma 0.99]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Options:
    success: float = 0.8  # probability that a move to a neighbouring room succeeds
    gamma: float = 0.99  # discount used by value iteration for the optimal policy
    formula: str = "F(coffee & F office) & G !lab"


ROOMS = ("hall", "kitchen", "office", "lab", "garden")
DOORS = {(0, 1), (0, 2), (0, 3), (0, 4), (1, 3)}  # undirected
LABELS = [None, "coffee", "office", "lab", None]


def parse_options() -> Options:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Options):
        parser.add_argument(f"--{f.name}", type=type(f.default), default=f.default)
    return Options(**vars(parser.parse_args()))


def house_mdp(success: float):
    """The five-room house as a FiniteMDP (5 states, 5 actions)."""
    from automata import FiniteMDP

    def neighbours(s: int, t: int) -> bool:
        return (s, t) in DOORS or (t, s) in DOORS

    def successors(s: int, a: int) -> list[tuple[float, int]]:
        if a != s and neighbours(s, a):
            return [(success, a), (1.0 - success, s)]
        return [(1.0, s)]

    rho = np.zeros(len(ROOMS))
    rho[[0, 4]] = 0.5  # the robot starts in the hall or in the garden
    return FiniteMDP.from_successors(
        len(ROOMS), len(ROOMS), successors, rho, LABELS, state_names=ROOMS, action_names=ROOMS
    )


def memory_policy(prod, task) -> np.ndarray:
    """Towards the kitchen until the coffee is fetched, then towards the office."""
    q_start = task.dfa.initial
    q_coffee = task.step(q_start, {"coffee"})
    to_kitchen = {0: 1, 2: 0, 4: 0, 1: 1, 3: 1}
    to_office = {0: 2, 1: 0, 4: 0, 2: 2, 3: 1}
    pi = np.full((prod.num_states, prod.num_actions), 1.0 / prod.num_actions)
    for x in range(prod.num_states):
        s, q = prod.state_of(x)
        route = to_office if q != q_start and q == q_coffee else to_kitchen
        pi[x] = np.eye(prod.num_actions)[route[s]]
    return pi


def main(opts: Options) -> dict[str, float]:
    import spec
    from automata import product
    from irl import hard_value_iteration, task_performance

    mdp = house_mdp(opts.success)
    task = spec.compile(opts.formula)
    prod = product(mdp, task)
    print(f"task: {opts.formula}  ({task.dfa.num_states} DFA states)")
    print(f"MDP: {mdp.num_states} states x {mdp.num_actions} actions; product: "
          f"{prod.num_states} reachable states, {int(prod.success.sum())} success, "
          f"{int(prod.failure.sum())} failure")  # fmt: skip

    uniform = np.full((prod.num_states, prod.num_actions), 1.0 / prod.num_actions)
    _, _, optimal = hard_value_iteration(
        prod, np.zeros((prod.num_states, prod.num_actions)), opts.gamma,
        terminal=prod.success.astype(float),
    )  # fmt: skip
    results = {}
    for name, pi in (("uniform random", uniform), ("hand-written, with memory",
                     memory_policy(prod, task)), ("optimal (hard VI)", optimal)):  # fmt: skip
        _, l_phi = task_performance(prod, pi)
        results[name] = l_phi
        print(f"  L_phi({name}) = {l_phi:.4f}")
    return results


if __name__ == "__main__":
    main(parse_options())
