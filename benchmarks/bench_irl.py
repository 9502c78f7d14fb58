"""Speed of one TODIRL training step (soft VI + adjoint + backward) on grid task products.

Usage: ``python -m benchmarks irl`` (720 to 50 000 states) or
``python benchmarks/bench_irl.py [--sizes 500000,1000000] [--steps 3] [--device cuda]
[--dtype float32] [--model-dtype float64] [--network state] [--gamma 0.95]
[--eval-every 10]``.

For each product size it reports seconds per training step of

* the engine (``TODIRL``: warm-started soft VI, one adjoint solve, one backward
  pass): the first (cold) step, then the mean of steps 2..k (a second ``fit``
  that continues on the same product) in seconds and in the process's CPU
  seconds (on a busy host the steadier measure for comparing two engines);
  with ``--eval-every k`` the steps include the evaluation of L_φ on the
  training product every k steps, as ``fit`` does by default (k = 10);
* baseline (a): autograd through an unrolled soft value iteration to the same
  tolerance (:func:`irl.adjoint.unrolled_log_likelihood`), one cold step, only
  up to the size where its graph fits comfortably in memory;
* baseline (b): imitation's MCE IRL runs in its own environment (it pulls
  stable-baselines3, gymnasium, seals) on exported dense arrays:
  ``benchmarks/imitation_mce.py`` (export here, run there).

Peak memory is the process's peak RSS growth over the run of that size
(``resource.getrusage``, CPU) or ``torch.cuda.max_memory_allocated`` (CUDA).
"""

from __future__ import annotations

import argparse
import gc
import resource
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

from automata.mdp import FiniteMDP
from automata.product_mdp import product as make_product
from benchmarks.bench_product import seed_task

ACTIONS = ((-1, 0), (1, 0), (0, -1), (0, 1))  # up, down, left, right
COLOURS = 5
OBJECTS = ("O1", "O2", "O3", "OB")


def grid_mdp(
    height: int,
    width: int,
    *,
    seed: int = 0,
    k: int = 3,
    gamma: float = 0.95,
    object_density: float = 0.02,
) -> FiniteMDP:
    """A deterministic 4-action grid with random colours and random object labels.

    Features are the one-hot colours of the k×k neighbourhood (zero outside the
    grid), shape (S, 5·k·k), ``feature_shape = (5, k, k)``; each of O1, O2, O3
    labels ``object_density`` of the cells, OB as many; ρ is uniform on unlabelled cells.
    """
    rng = np.random.default_rng(seed)
    s = height * width
    rows, cols = np.divmod(np.arange(s), width)
    targets = []
    for dr, dc in ACTIONS:
        r2 = np.clip(rows + dr, 0, height - 1)
        c2 = np.clip(cols + dc, 0, width - 1)
        targets.append(r2 * width + c2)
    succ = np.stack(targets, axis=1).reshape(-1)  # row s*A + a
    transitions = sp.csr_matrix((np.ones(s * 4), succ, np.arange(s * 4 + 1)), shape=(s * 4, s))
    colour = rng.integers(0, COLOURS, size=(height, width))
    half = k // 2
    padded = np.full((height + 2 * half, width + 2 * half), -1)
    padded[half : half + height, half : half + width] = colour
    feats = np.zeros((s, COLOURS, k, k))
    for i in range(k):
        for j in range(k):
            patch = padded[i : i + height, j : j + width].reshape(-1)
            inside = patch >= 0
            feats[np.flatnonzero(inside), patch[inside], i, j] = 1.0
    labels: list[frozenset[str]] = [frozenset()] * s
    n_obj = max(1, int(object_density * s))
    cells = rng.permutation(s)[: n_obj * len(OBJECTS)]
    for m, name in enumerate(OBJECTS):
        for c in cells[m * n_obj : (m + 1) * n_obj]:
            labels[int(c)] = frozenset((name,))
    free = np.array([not lab for lab in labels], dtype=float)
    return FiniteMDP(
        num_states=s,
        num_actions=4,
        transitions=transitions,
        initial=free / free.sum(),
        labels=tuple(labels),
        gamma=gamma,
        features=feats.reshape(s, -1),
        feature_shape=(COLOURS, k, k),
    )


def grid_product(height: int, width: int, *, seed: int = 0, gamma: float = 0.95):
    """:func:`grid_mdp` × the seed's 5-state task (the reachable part)."""
    return make_product(grid_mdp(height, width, seed=seed, gamma=gamma), seed_task())


def side_for(states: int) -> int:
    """Grid side giving a product of about ``states`` states: with these object densities
    about 2.9 of the 5 DFA layers are reachable per cell (measured)."""
    return max(3, round(float(np.sqrt(states / 2.9))))


@dataclass
class Row:
    target: int
    states: int
    engine_step: float
    engine_cold: float
    engine_cpu: float
    vi_iters: float
    engine_peak_mb: float
    unrolled_step: float | None
    unrolled_iters: int | None
    unrolled_peak_mb: float | None


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _peak(device: str, base: float) -> float:
    if device.startswith("cuda"):
        return torch.cuda.max_memory_allocated() / 2**20
    return max(0.0, _rss_mb() - base)


def _counts(prod, seed: int = 0) -> np.ndarray:
    """Demonstration-like counts: 200 random-walk visits spread over non-absorbing states."""
    rng = np.random.default_rng(seed)
    counts = np.zeros((prod.num_states, prod.num_actions))
    live = np.flatnonzero(~prod.absorbing)
    xs = rng.choice(live, size=min(20_000, 40 * live.size))
    np.add.at(counts, (xs, rng.integers(0, prod.num_actions, xs.size)), 1.0)
    return counts


NETWORKS = ("seed", "state")


def _reward_model(network: str, prod) -> torch.nn.Module | str:
    """The seed's MLP on obs ⊕ q ⊕ a (by name) or the action-free MLP on obs ⊕ q,
    which the engine evaluates once per state."""
    if network == "seed":
        return "seed"
    from irl.models import FeatureLayout, build_reward_model

    return build_reward_model("state", FeatureLayout.of(prod), seed=0)


def bench_size(
    target: int,
    *,
    device: str,
    gamma: float,
    steps: int,
    unrolled_max: int,
    dtype: str = "float64",
    model_dtype: str = "float32",
    network: str = "seed",
    eval_every: int = 0,
) -> Row:
    from irl.adjoint import unrolled_log_likelihood
    from irl.models import FeatureLayout, reward_inputs
    from irl.solvers import product_to_torch, threads_for
    from irl.todirl import TODIRL

    side = side_for(target)
    prod = grid_product(side, side, gamma=gamma)
    counts = _counts(prod)
    gc.collect()
    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats()
    base = _rss_mb()
    engine = TODIRL(
        _reward_model(network, prod),
        gamma=gamma,
        seed=0,
        lr=1e-3,
        eval_every=eval_every,
        progress=False,
        device=device,
        dtype=dtype,
        model_dtype=model_dtype,
        vi_tol=1e-8 if dtype == "float64" else 1e-5,
    )
    cold = engine.fit(prod, counts, iterations=1)  # the first step (and the set-up)
    cpu = time.process_time()
    history = engine.fit(prod, counts, iterations=max(steps - 1, 1))  # warm: continues
    cpu = (time.process_time() - cpu) / history.steps
    times = np.diff([0.0, *history.wall_time])
    engine_peak = _peak(device, base)
    unrolled = unrolled_iters = unrolled_peak = None
    if prod.num_states <= unrolled_max:
        gc.collect()
        if device.startswith("cuda"):
            torch.cuda.reset_peak_memory_stats()
        base = _rss_mb()
        model = engine.model
        assert model is not None  # fitted above
        layout = FeatureLayout.of(prod)
        start = time.perf_counter()
        mdp = product_to_torch(prod, device=device, dtype=engine.options.torch_dtype)
        x_act, x_state = reward_inputs(
            prod, layout, device=device, dtype=engine.options.model_torch_dtype
        )
        # the same thread setting as the engine's step, for a fair comparison
        with threads_for(x_act.shape[0], torch.device(device)):
            solver = engine.options.torch_dtype
            r = model(x_act).reshape(prod.num_states, prod.num_actions).to(solver)
            zero = torch.zeros(prod.num_states, dtype=solver, device=device)
            terminal = torch.where(mdp.absorbing, model(x_state).to(solver), zero)
            value, unrolled_iters = unrolled_log_likelihood(
                mdp,
                r,
                torch.from_numpy(counts).to(device, r.dtype),
                gamma,
                terminal=terminal,
                tol=engine.options.vi_tol,
            )
            value.backward()
        unrolled = time.perf_counter() - start
        unrolled_peak = _peak(device, base)
        model.zero_grad(set_to_none=True)
        del value, r, terminal
    return Row(
        target=target,
        states=prod.num_states,
        engine_step=float(np.mean(times)),
        engine_cold=float(cold.wall_time[0]),
        engine_cpu=cpu,
        vi_iters=float(np.mean(history.vi_iterations)),
        engine_peak_mb=engine_peak,
        unrolled_step=unrolled,
        unrolled_iters=unrolled_iters,
        unrolled_peak_mb=unrolled_peak,
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="720,5000,11520,50000")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--gamma", type=float, default=0.95)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--unrolled-max", type=int, default=12_000)
    parser.add_argument(
        "--eval-every", type=int, default=0, help="L_φ every k steps, in the step times"
    )
    parser.add_argument("--dtype", default="float64", choices=["float64", "float32"])
    parser.add_argument("--model-dtype", default="float32", choices=["float64", "float32"])
    parser.add_argument(
        "--network",
        default="seed",
        choices=NETWORKS,
        help="reward network: the seed's MLP on obs ⊕ q ⊕ a (default) or the action-free "
        "MLP on obs ⊕ q (irl.models.StateOnlyRewardMLP)",
    )
    args = parser.parse_args(argv if argv is not None else [])
    print(
        f"torch {torch.__version__}, threads {torch.get_num_threads()}, device {args.device}, "
        f"gamma {args.gamma}, solvers {args.dtype}, network {args.network} in {args.model_dtype}, "
        f"steps per size {args.steps}, L_φ every {args.eval_every or '-'} steps"
    )
    from irl.solvers import LU_MAX_STATES

    print(
        "VI it = soft-VI sweeps per warm step (Newton iterations on CPU where the LU's "
        f"diagonal blocks have up to {LU_MAX_STATES} states)"
    )
    print(
        f"{'target':>8} {'N':>8} {'step s':>9} {'cold s':>8} {'cpu s':>8} {'VI it':>6} "
        f"{'peak MB':>8} "
        f"{'unrolled s':>11} {'unr it':>7} {'unr MB':>8} {'speed-up':>9}"
    )
    for target in (int(x) for x in args.sizes.split(",")):
        row = bench_size(
            target,
            device=args.device,
            gamma=args.gamma,
            steps=args.steps,
            unrolled_max=args.unrolled_max,
            dtype=args.dtype,
            model_dtype=args.model_dtype,
            network=args.network,
            eval_every=args.eval_every,
        )
        unr = "-" if row.unrolled_step is None else f"{row.unrolled_step:.4f}"
        unr_it = "-" if row.unrolled_iters is None else str(row.unrolled_iters)
        unr_mb = "-" if row.unrolled_peak_mb is None else f"{row.unrolled_peak_mb:.0f}"
        ratio = "-" if row.unrolled_step is None else f"{row.unrolled_step / row.engine_step:.0f}x"
        print(
            f"{row.target:>8} {row.states:>8} {row.engine_step:>9.4f} {row.engine_cold:>8.3f} "
            f"{row.engine_cpu:>8.4f} "
            f"{row.vi_iters:>6.0f} {row.engine_peak_mb:>8.0f} {unr:>11} {unr_it:>7} "
            f"{unr_mb:>8} {ratio:>9}",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
