"""Product build time and peak memory on n x n grids with the seed's 5-state task.

The grid has 4 moves (up, down, left, right) that succeed with probability 0.9
and slip to one of the other three with 0.1/3 each (walls: stay). Three object
cells O1, O2, O3 and a wall of OB cells are labelled; the task is the seed's
"O1, then O2, then O3, never OB" with exclusive atoms: q0 -O1-> q1 -O2-> q2
-O3-> q3 (accepting), OB anywhere -> qf (trap) — 5 DFA states.

Each size runs in a fresh Python process so that its peak RSS is its own.
For each size it prints: states of the MDP and product, nonzeros, the time to
build the MDP, the product, ``task_performance`` of the uniform policy
(sparse direct solve) and 1000 rollouts, and the process's peak RSS.

Run: ``python -m benchmarks product`` or ``python benchmarks/bench_product.py --sizes 250 1000``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

SIZES = (250, 1000)
ROOT = Path(__file__).resolve().parent.parent


def grid_mdp(n: int, slip: float = 0.1):
    """The n x n slippery grid as a FiniteMDP (built vectorised, 4 actions)."""
    import numpy as np

    from automata.mdp import FiniteMDP

    S = n * n
    r, c = np.divmod(np.arange(S), n)
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    target = np.stack(
        [np.clip(r + dr, 0, n - 1) * n + np.clip(c + dc, 0, n - 1) for dr, dc in moves], axis=1
    )  # (S, 4): where each move leads
    # action a goes to target[:, a] w.p. 1 - slip and to target[:, b != a] w.p. slip / 3
    prob = np.full((4, 4), slip / 3)
    np.fill_diagonal(prob, 1 - slip)
    s_idx = np.repeat(np.arange(S), 16)
    a_idx = np.tile(np.repeat(np.arange(4), 4), S)
    nxt = target[:, np.tile(np.arange(4), 4)].ravel()
    p = np.tile(prob.ravel(), S)
    labels: list[frozenset[str]] = [frozenset()] * S
    for name, (i, j) in {"O1": (n // 10, 7 * n // 10), "O2": (7 * n // 10, n // 10),
                         "O3": (9 * n // 10, 9 * n // 10)}.items():  # fmt: skip
        labels[i * n + j] = frozenset({name})
    for j in range(n // 3, 2 * n // 3):  # a horizontal wall of obstacles
        labels[(n // 2) * n + j] = frozenset({"OB"})
    rho = np.zeros(S)
    rho[0] = 1.0
    return FiniteMDP.from_sparse(S, 4, s_idx, a_idx, nxt, p, rho, labels, gamma=0.99)


def seed_task():
    """The seed's task as an exclusive 5-state DFA: O1 then O2 then O3, never OB."""
    from automata.dfa import DFA

    return DFA.from_table(
        [
            {"O1": 1, "OB": 4, "else": 0},
            {"O2": 2, "OB": 4, "else": 1},
            {"O3": 3, "OB": 4, "else": 2},
            {"else": 3},
            {"else": 4},
        ],
        accepting=[3],
        atoms=["O1", "O2", "O3", "OB"],
        exclusive=True,
    )


def run_one(n: int, solve: bool = True) -> dict:
    """Builds and measures one size in this process."""
    import resource
    import time

    import numpy as np

    from automata.product_mdp import product
    from irl.demos import sample_demonstrations
    from irl.evaluation import task_performance

    out: dict = {"n": n}
    t0 = time.perf_counter()
    mdp = grid_mdp(n)
    out["mdp_s"] = time.perf_counter() - t0
    out["S"] = mdp.num_states
    out["mdp_nnz"] = mdp.transitions.nnz
    t0 = time.perf_counter()
    prod = product(mdp, seed_task())
    out["product_s"] = time.perf_counter() - t0
    out["N"] = prod.num_states
    out["product_nnz"] = prod.transitions.nnz
    out["rss_after_product_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    uniform = np.full((prod.num_states, 4), 0.25)
    if solve:
        t0 = time.perf_counter()
        _, l_phi = task_performance(prod, uniform)
        out["task_performance_s"] = time.perf_counter() - t0
        out["L_phi_uniform"] = l_phi
    t0 = time.perf_counter()
    demos = sample_demonstrations(prod, uniform, 1000, horizon=200, seed=0)
    out["rollouts_1000x200_s"] = time.perf_counter() - t0
    out["rollout_steps"] = int(demos.lengths.sum())
    out["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return out


def main(sizes: tuple[int, ...] = SIZES, solve: bool = True) -> list[dict]:
    """Runs every size in its own process and prints one line per size."""
    results = []
    for n in sizes:
        code = (
            f"import json, sys; sys.path.insert(0, {str(ROOT)!r}); "
            "from benchmarks.bench_product import run_one; "
            f"print(json.dumps(run_one({n}, {solve!r})))"
        )
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=False
        )
        if proc.returncode != 0:
            print(f"n={n}: failed\n{proc.stderr[-2000:]}", flush=True)
            continue
        res = json.loads(proc.stdout.strip().splitlines()[-1])
        results.append(res)
        line = ", ".join(
            f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in res.items()
        )
        print(line, flush=True)
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--no-solve", action="store_true", help="skip task_performance")
    args = parser.parse_args()
    main(tuple(args.sizes), solve=not args.no_solve)
