"""Enumerating MiniGrid layouts into finite MDPs: transitions per second, and two baselines.

For DoorKey 8x8 and 16x16 (seed 0, the five actions without drop and done) and
the memory env VisitColours 9x9 and 15x15 it times
:func:`automata.minigrid.enumerate_minigrid` with labels and 7x7 view features
(best of ``--repeats``), and without features, in CPU seconds of one process
(one thread), which a shared machine's load distorts less than wall time. The
baselines, in the same run:

* ``deepcopy``: the same enumeration with ``snapshot="deepcopy"`` (deep-copying
  the env for every state and restoring from the copy) on DoorKey-8x8;
* ``gym step``: MiniGrid's own ``env.step`` with its observation, the rate a
  search that steps the env as an agent does could reach at best.

Targets from issue 11: at least 20 000 transitions per second with rendering
off, DoorKey-16x16 with labels and features in under 2 s on one core.

Run: ``python -m benchmarks envs`` or ``python benchmarks/bench_envs.py --repeats 5``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import TypeVar

os.environ.setdefault("OMP_NUM_THREADS", "1")

DOORKEY_LABELS = ("carrying_key", "door_open", "at_goal")


T = TypeVar("T")


def best_time(run: Callable[[], T], repeats: int) -> tuple[float, T]:
    """The least CPU time of this process over ``repeats`` (>= 1) calls of ``run()``, and
    the last result.

    CPU time rather than wall time: on a shared machine it is what one core spends.
    """
    times = []
    for _ in range(max(repeats, 1)):
        start = time.process_time()
        out = run()
        times.append(time.process_time() - start)
    return min(times), out


def enumerate_case(name: str, make, labels, repeats: int) -> dict:
    from automata.minigrid import enumerate_minigrid

    env = make()
    with_features, mdp = best_time(
        lambda: enumerate_minigrid(env, labels=labels, seed=0, view=7), repeats
    )
    without, _ = best_time(
        lambda: enumerate_minigrid(env, labels=labels, seed=0, view=None), repeats
    )
    transitions = mdp.num_states * mdp.num_actions
    return {
        "env": name,
        "states": mdp.num_states,
        "transitions": transitions,
        "seconds": with_features,
        "seconds_no_features": without,
        "transitions_per_s": transitions / without,
    }


def gym_step_rate(steps: int = 3000) -> float:
    """Steps per second of MiniGrid's own ``step`` (observation included) on DoorKey-8x8."""
    from minigrid.envs import DoorKeyEnv

    env = DoorKeyEnv(size=8)
    env.reset(seed=0)
    start = time.process_time()
    for i in range(steps):
        env.step((0, 2, 1, 2)[i % 4])
    return steps / (time.process_time() - start)


def main(repeats: int = 3) -> list[dict]:
    """Prints one line per case, then the baselines and the targets."""
    from minigrid.envs import DoorKeyEnv

    from automata.minigrid import enumerate_minigrid
    from automata.minigrid_memory import LABELS, VisitColoursEnv

    cases = [
        ("DoorKey-8x8", lambda: DoorKeyEnv(size=8), DOORKEY_LABELS),
        ("DoorKey-16x16", lambda: DoorKeyEnv(size=16), DOORKEY_LABELS),
        ("VisitColours-9x9", lambda: VisitColoursEnv(size=9), LABELS),
        ("VisitColours-15x15", lambda: VisitColoursEnv(size=15, rooms=3), LABELS),
    ]
    results = []
    for name, make, labels in cases:
        res = enumerate_case(name, make, labels, repeats)
        results.append(res)
        print(
            f"{name:>19}: {res['states']:6d} states, {res['transitions']:6d} transitions, "
            f"{res['seconds']:.3f} s with labels + 7x7 features, "
            f"{res['seconds_no_features']:.3f} s without "
            f"({res['transitions_per_s']:,.0f} transitions/s)",
            flush=True,
        )
    small = results[0]
    slow, _ = best_time(
        lambda: enumerate_minigrid(
            DoorKeyEnv(size=8), labels=DOORKEY_LABELS, seed=0, view=None, snapshot="deepcopy"
        ),
        1,
    )
    rate = small["transitions"] / slow
    print(
        f"baseline deepcopy snapshots, DoorKey-8x8: {slow:.3f} s ({rate:,.0f} transitions/s); "
        f"in-place snapshots are {slow / small['seconds_no_features']:.0f}x faster",
        flush=True,
    )
    steps = gym_step_rate()
    print(
        f"baseline MiniGrid env.step with its observation: {steps:,.0f} steps/s; "
        f"the enumeration takes {small['transitions_per_s'] / steps:.1f}x as many per second",
        flush=True,
    )
    large = results[1]
    print(
        f"targets: >= 20,000 transitions/s: {min(r['transitions_per_s'] for r in results):,.0f}; "
        f"DoorKey-16x16 with labels and features < 2 s: {large['seconds']:.2f} s",
        flush=True,
    )
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    main(parser.parse_args().repeats)
