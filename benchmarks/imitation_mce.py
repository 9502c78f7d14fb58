"""Baseline (b) of ``bench_irl.py``: seconds per step of imitation's MCE IRL on the same
grid products, run in a separate environment that has ``imitation`` (its own torch).

Two halves, because the project's environment does not hold ``imitation``:

1. ``python benchmarks/imitation_mce.py export OUT.npz --sizes 720,2880,5000`` (project
   venv) writes each product's dense transitions (S, A, S), observation matrix,
   initial distribution and a demonstration state-occupancy vector;
2. ``/tmp/imit/bin/python benchmarks/imitation_mce.py run OUT.npz --horizon 50``
   (a venv with ``pip install torch==2.13.0 imitation``) times ``MCEIRL.train``
   (finite horizon, state-only ``BasicRewardNet`` 80×80) per step.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def export(path: str, sizes: list[int]) -> None:
    from benchmarks.bench_irl import _counts, grid_product, side_for

    arrays = {}
    for target in sizes:
        side = side_for(target)
        prod = grid_product(side, side)
        n, a = prod.num_states, prod.num_actions
        dense = prod.transitions.toarray().reshape(n, a, n)
        obs = np.concatenate([prod.features, prod.dfa_onehot()], axis=1)
        counts = _counts(prod)
        arrays[f"T{target}"] = dense.astype(np.float32)
        arrays[f"O{target}"] = obs.astype(np.float32)
        arrays[f"I{target}"] = np.asarray(prod.initial)
        arrays[f"D{target}"] = counts.sum(1) / counts.sum()
        print(f"{target}: {n} states", flush=True)
    np.savez(path, sizes=np.array(sizes), **arrays)


def run(path: str, horizon: int, steps: int) -> None:
    import torch
    from imitation.algorithms.mce_irl import MCEIRL
    from imitation.rewards.reward_nets import BasicRewardNet
    from seals.base_envs import TabularModelPOMDP

    data = np.load(path)
    print(
        f"imitation MCE IRL, torch {torch.__version__}, threads {torch.get_num_threads()}, "
        f"horizon {horizon}, discount 0.95"
    )
    for target in data["sizes"]:
        t, o = data[f"T{target}"].astype(np.float64), data[f"O{target}"]
        n, a, _ = t.shape
        env = TabularModelPOMDP(
            transition_matrix=t,
            observation_matrix=o,
            reward_matrix=np.zeros((n, a, n)),
            horizon=horizon,
            initial_state_dist=data[f"I{target}"],
        )
        net = BasicRewardNet(
            env.observation_space,
            env.action_space,
            use_action=False,
            use_next_state=False,
            use_done=False,
            hid_sizes=(80, 80),
        )
        demo = data[f"D{target}"] * horizon
        mce = MCEIRL(
            demo,
            env,
            net,
            rng=np.random.default_rng(0),
            discount=0.95,
            linf_eps=0.0,
            grad_l2_eps=0.0,
            log_interval=None,
        )
        mce.train(max_iter=1)  # warm-up
        start = time.perf_counter()
        mce.train(max_iter=steps)
        per_step = (time.perf_counter() - start) / steps
        print(f"{int(target):>8} {n:>8} {per_step:>10.4f} s/step", flush=True)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["export", "run"])
    parser.add_argument("path")
    parser.add_argument("--sizes", default="720,2880,5000")
    parser.add_argument("--horizon", type=int, default=50)
    parser.add_argument("--steps", type=int, default=3)
    args = parser.parse_args(argv)
    if args.mode == "export":
        export(args.path, [int(x) for x in args.sizes.split(",")])
    else:
        run(args.path, args.horizon, args.steps)


if __name__ == "__main__":
    main(sys.argv[1:])
