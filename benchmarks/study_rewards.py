"""Which reward network transfers: train on one layout, test on new ones (docs/reward-models.md).

Usage: ``python benchmarks/study_rewards.py [--families grid,slippery] [--candidates a,b]
[--reps 3] [--tests 10] [--iterations 150] [--quick]``. Seeded; prints one table row
per (family, candidate): test success within the family's horizon and exact L_φ, the
mean over repetitions and the worst repetition, and the expert's scores on the same
test layouts, and the regret: the expert's discounted ground-truth return minus
the learner's. The table of docs/reward-models.md is
``--families grid,slippery,slippery-cells,slippery-mud,slippery-mud3,doorkey
--candidates seed,state,stagewise,levels,levels30+0.1stagewise,levels30-cost0.3shared,level-cost``
and, for the suite, ``--families suite:gridworld,suite:labelled,suite:slippery,suite:doorkey
--candidates levels,level-cost,stagewise --reps 2 --tests 6``.

Families (each: a training layout, held-out test layouts, the stage-cost expert
``irl.ground_truth.StageCostReward``, a horizon):

* ``grid``: the seed's grid-world (``gridworld.experiments.World``), 100 demonstrations,
  test grids ``random_test_grid(10_000 + i)``, horizon 200.
* ``doorkey``: MiniGrid DoorKey-8x8 (``minigrid``), task key → door → goal, train
  layout seed 0, test layouts seeds 100 + i, the β = 5 expert, 50 demonstrations,
  horizon 200; ``doorkey-8to16`` tests on DoorKey-16x16 layouts.
* ``slippery`` / ``slippery-cells``: a 7×7 grid whose moves slip (probability 0.1) to
  a random other direction, task "reach a, then b, never c", the cells of a, b and
  four c's moved between layouts; features the 3×3 window of labels (one-hot a, b, c,
  outside), or (``-cells``) the one-hot cell index, which cannot transfer a position:
  only the DFA state can. 40 demonstrations, horizon 100. ``slippery-mud`` and
  ``slippery-mud3``: six more cells of mud, which the task ignores and the truth
  charges β (3β) per step. Scratch families of this study, not part of the library.
* ``suite:NAME``: family NAME of the transfer suite (``transfer.families``: gridworld,
  labelled, slippery, doorkey, colours, doorkey-size) on its training layout 0, with
  its demonstrations, horizon and expert.

Candidates are the networks of ``irl.models.REWARD_MODELS`` by name, plus the variants
defined below (planning greedily, weight decay, other networks).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch
from torch import nn

import irl
from automata.dfa import DFA
from automata.mdp import FiniteMDP
from automata.product_mdp import product as make_product
from irl.evaluation import policy_chain, success_within, task_performance
from irl.ground_truth import StageCostReward, expert_demonstrations
from irl.models import FeatureLayout, build_reward_model

torch.set_num_threads(1)

# ------------------------------------------------------------------------------ families


@dataclass
class Family:
    """Train product, test products, demonstrations per repetition, horizon."""

    name: str
    train: Any
    tests: list[Any]
    demos: Callable[[int], Any]  # repetition -> Demonstrations
    horizon: int
    gamma: float
    beta: float
    #: the ground truth's (reward (N, A), terminal (N,)) on a product of the family
    truth: Callable[[Any], tuple[np.ndarray, np.ndarray]] | None = None

    def truth_arrays(self, product: Any) -> tuple[np.ndarray, np.ndarray]:
        if self.truth is not None:
            return self.truth(product)
        return StageCostReward(beta=self.beta).arrays(product, self.gamma)

    def expert(self, product: Any) -> np.ndarray:
        r, terminal = self.truth_arrays(product)
        return irl.soft_value_iteration(product, r, self.gamma, terminal=terminal)[2]


def grid_family(tests: int) -> Family:
    from gridworld.experiments import Setting, World

    setting = Setting(progress=False)
    world = World(setting, tests)
    return Family(
        "grid",
        world.product("train"),
        world.tests(),
        lambda r: world.demos(100, r),
        setting.horizon,
        setting.gamma,
        setting.beta,
    )


MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))  # up, down, left, right


def slippery_mdp(
    side: int,
    seed: int,
    *,
    slip: float = 0.1,
    cells: bool = False,
    mud: int = 0,
    gamma: float = 0.95,
) -> FiniteMDP:
    """A side×side grid, moves slip to each other direction with probability slip/3;
    one cell a, one b, four c and ``mud`` cells m (a label the task ignores), placed at
    random (seeded); ρ uniform over unlabelled cells."""
    rng = np.random.default_rng(seed)
    n = side * side
    names = ("a", "b", "c", "c", "c", "c") + ("m",) * mud
    placed = rng.choice(n, size=len(names), replace=False)
    labels: list[frozenset[str]] = [frozenset()] * n
    for name, cell in zip(names, placed, strict=True):
        labels[int(cell)] = frozenset((name,))
    rows, cols = np.divmod(np.arange(n), side)
    p = np.zeros((n * 4, n))
    for a in range(4):
        for b, (dr, dc) in enumerate(MOVES):
            prob = 1 - slip if a == b else slip / 3
            target = np.clip(rows + dr, 0, side - 1) * side + np.clip(cols + dc, 0, side - 1)
            np.add.at(p, (np.arange(n) * 4 + a, target), prob)
    if cells:
        features = np.eye(n)
        shape = None
    else:
        channel = {"a": 0, "b": 1, "c": 2, "m": 4}
        grid = np.full((side + 2, side + 2), 3)  # 3 = outside
        grid[1:-1, 1:-1] = -1
        for s, lab in enumerate(labels):
            if lab:
                grid[rows[s] + 1, cols[s] + 1] = channel[next(iter(lab))]
        depth = 5 if mud else 4
        feats = np.zeros((n, depth, 3, 3))
        for i in range(3):
            for j in range(3):
                window = grid[rows + i, cols + j]
                on = window >= 0
                feats[np.flatnonzero(on), window[on], i, j] = 1.0
        features, shape = feats.reshape(n, -1), (depth, 3, 3)
    initial = np.array([0.0 if lab and lab != {"m"} else 1.0 for lab in labels])
    return FiniteMDP(
        num_states=n,
        num_actions=4,
        transitions=sp.csr_matrix(p),
        initial=initial / initial.sum(),
        labels=tuple(labels),
        gamma=gamma,
        features=features,
        feature_shape=shape,
    )


def a_then_b_never_c() -> DFA:
    """q0 -a-> q1 -b-> q2 (accepting); c before acceptance -> q3 (trap)."""
    return DFA.from_table(
        [{"a": 1, "c": 3, "else": 0}, {"b": 2, "c": 3, "else": 1}, {"else": 2}, {"else": 3}],
        accepting=[2],
        atoms=["a", "b", "c"],
        exclusive=True,
    )


def slippery_family(tests: int, *, cells: bool, mud: int = 0, mud_cost: float = 1.0) -> Family:
    """``mud > 0``: the truth also costs ``mud_cost`` · β per step on a mud cell (a local
    feature the task does not see), so a reward of the DFA state alone cannot match
    the expert."""
    dfa, beta, horizon = a_then_b_never_c(), 3.0, 100

    def make(seed: int) -> Any:
        mdp = slippery_mdp(7, seed, cells=cells, mud=mud)
        return make_product(mdp, dfa, unknown_labels="ignore")

    def truth(p: Any) -> tuple[np.ndarray, np.ndarray]:
        r, terminal = StageCostReward(beta=beta).arrays(p, 0.95)
        on_mud = np.array([lab == {"m"} for lab in p.mdp.labels])[p.states[:, 0]]
        return r - mud_cost * beta * (on_mud & ~p.absorbing)[:, None], terminal

    train = make(0)
    family = Family(
        (f"slippery-mud×{mud_cost:g}" if mud else ("slippery-cells" if cells else "slippery")),
        train,
        [make(100 + i) for i in range(tests)],
        lambda r: None,
        horizon,
        0.95,
        beta,
        truth if mud else None,
    )
    expert = family.expert(train)
    family.demos = lambda r: irl.sample_demonstrations(
        train, expert, 40, horizon=horizon, seed=1000 + r
    )
    return family


def doorkey_mdp(size: int, seed: int, *, gamma: float = 0.95) -> FiniteMDP:
    """MiniGrid DoorKey-{size}x{size} layout ``seed``, enumerated (``automata.envs``):
    actions left, right, forward, pickup, toggle (no drop: the key is on its cell or
    carried); labels ``key`` (carrying it), ``door`` (open), ``goal`` (on it), the
    latest that holds; features the one-hot egocentric 7×7 view (object, colour,
    state: 20 channels); ρ uniform over the left room's free cells and directions."""
    import gymnasium as gym
    import minigrid  # noqa: F401  (registers the envs)
    from minigrid.core.world_object import Key
    from minigrid.minigrid_env import MiniGridEnv

    from automata.envs import enumerate_env

    env = gym.make(f"MiniGrid-DoorKey-{size}x{size}-v0")
    env.reset(seed=seed)
    u = env.unwrapped
    assert isinstance(u, MiniGridEnv)
    where = {}
    for i in range(u.width):
        for j in range(u.height):
            cell = u.grid.get(i, j)
            if cell is not None and cell.type in ("key", "door", "goal"):
                where[cell.type] = (i, j)
    key_cell = u.grid.get(*where["key"])
    assert key_cell is not None  # found above
    colour = key_cell.color

    def key(e: Any) -> tuple:
        door = e.grid.get(*where["door"])
        x, y = (int(v) for v in e.agent_pos)
        return (x, y, int(e.agent_dir), e.carrying is not None, door.is_open, door.is_locked)

    def restore(e: Any, k: tuple) -> None:
        x, y, d, carrying, is_open, is_locked = k
        e.agent_pos, e.agent_dir = (x, y), d
        held = e.carrying if e.carrying is not None else e.grid.get(*where["key"])
        held = held if held is not None else Key(colour)
        e.carrying = held if carrying else None
        e.grid.set(*where["key"], None if carrying else held)
        door = e.grid.get(*where["door"])
        door.is_open, door.is_locked = is_open, is_locked

    def labels(e: Any) -> str | None:
        if tuple(int(v) for v in e.agent_pos) == where["goal"]:
            return "goal"
        if e.grid.get(*where["door"]).is_open:
            return "door"
        return "key" if e.carrying is not None else None

    def features(e: Any) -> np.ndarray:
        img = e.gen_obs()["image"]  # (7, 7, 3): object, colour, state indices
        out = np.zeros((20, 7, 7))
        i, j = np.indices((7, 7))
        out[img[..., 0], i, j] = 1
        out[11 + img[..., 1], i, j] = 1
        out[17 + img[..., 2], i, j] = 1
        return out

    starts = [
        (x, y, d, False, False, True)
        for x in range(1, where["door"][0])
        for y in range(1, u.height - 1)
        if u.grid.get(x, y) is None
        for d in range(4)
    ]
    return enumerate_env(
        env,
        key=key,
        restore=restore,
        labels=labels,
        features=features,
        feature_shape=(20, 7, 7),
        actions=[0, 1, 2, 3, 5],
        initial={s: 1 / len(starts) for s in starts},
        seed=seed,
        gamma=gamma,
        state_name=None,
    )


def key_door_goal() -> DFA:
    """q0 -key-> q1 -door-> q2 -goal-> q3 (accepting); no trap."""
    return DFA.from_table(
        [
            {"key": 1, "door": 2, "goal": 3, "else": 0},
            {"door": 2, "goal": 3, "else": 1},
            {"goal": 3, "else": 2},
            {"else": 3},
        ],
        accepting=[3],
        atoms=["key", "door", "goal"],
        exclusive=True,
    )


def doorkey_family(tests: int, *, test_size: int = 8) -> Family:
    dfa, beta, horizon = key_door_goal(), 5.0, 200
    train = make_product(doorkey_mdp(8, 0), dfa)
    test_products = [make_product(doorkey_mdp(test_size, 100 + i), dfa) for i in range(tests)]
    reward = StageCostReward(beta=beta)

    def demos(r: int) -> Any:
        return expert_demonstrations(train, 50, seed=1000 + r, reward=reward, horizon=horizon)

    name = "doorkey" if test_size == 8 else f"doorkey-8to{test_size}"
    return Family(name, train, test_products, demos, horizon, 0.95, beta)


def suite_family(name: str, tests: int) -> Family:
    """Family ``name`` of the transfer suite (``transfer.families``, docs/transfer.md), on
    its training layout 0 and its first ``tests`` held-out layouts, demonstrations drawn
    as the suite draws them (seed 1000 · 0 + r)."""
    from transfer.families import families

    (fam,) = families([name])
    train = fam.train(0)
    test_products = [fam.test(j) for j in range(tests)]

    def demos(r: int) -> Any:
        return expert_demonstrations(
            train, fam.demos, seed=r, reward=fam.truth, horizon=fam.horizon, gamma=fam.gamma
        )

    return Family(
        f"suite:{name}", train, test_products, demos, fam.score_horizon, fam.gamma, fam.truth.beta
    )


FAMILIES: dict[str, Callable[[int], Family]] = {
    "grid": grid_family,
    "slippery": lambda t: slippery_family(t, cells=False),
    "slippery-cells": lambda t: slippery_family(t, cells=True),
    "slippery-mud": lambda t: slippery_family(t, cells=False, mud=6),
    "slippery-mud3": lambda t: slippery_family(t, cells=False, mud=6, mud_cost=3.0),
    "doorkey": doorkey_family,
    "doorkey-8to16": lambda t: doorkey_family(t, test_size=16),
    **{
        f"suite:{name}": partial(suite_family, name)
        for name in ("gridworld", "labelled", "slippery", "doorkey", "colours", "doorkey-size")
    },
}

# ---------------------------------------------------------------------------- candidates


class StageLevels(nn.Module):
    """R(s, q) = c · ℓ_q + α · f(obs(s), q): a free level per DFA state (scaled by c so
    that Adam moves it as fast as a network's output grows) plus a network ``body``
    scaled by α (α < 1: the body's output moves α times slower; None: levels alone)."""

    reads_action = False

    def __init__(
        self, body: nn.Module | None, layout: FeatureLayout, scale: float, alpha: float = 1.0
    ) -> None:
        super().__init__()
        self.body = body
        self.q_lo = layout.feature_dim
        self.q_hi = layout.feature_dim + layout.num_dfa_states
        self.levels = nn.Parameter(torch.zeros(layout.num_dfa_states, dtype=torch.float64))
        self.scale, self.alpha = scale, alpha

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.scale * (x[..., self.q_lo : self.q_hi] @ self.levels)
        return out if self.body is None else out + self.alpha * self.body(x)


class SharedObs(nn.Module):
    """g(obs(s)): one MLP on the observation, the same for every DFA state."""

    reads_action = False

    def __init__(self, layout: FeatureLayout, seed: int) -> None:
        super().__init__()
        self.d = layout.feature_dim
        self.num_actions = layout.num_actions
        self.net = build_reward_model(
            "state", FeatureLayout(layout.feature_dim, 0, layout.num_actions), seed=seed
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([x[..., : self.d], x[..., -self.num_actions :]], -1))


class Cost(nn.Module):
    """−softplus(f(x)): a network that can only cost, never reward (≤ 0)."""

    reads_action = False

    def __init__(self, body: nn.Module) -> None:
        super().__init__()
        self.body = body

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return -nn.functional.softplus(self.body(x))


class Sum(nn.Module):
    """The sum of two reward networks' outputs."""

    reads_action = False

    def __init__(self, first: nn.Module, second: nn.Module) -> None:
        super().__init__()
        self.first, self.second = first, second

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.first(x) + self.second(x)


class TrunkHeads(nn.Module):
    """A shared trunk φ(obs) (80, 80, ReLU) and a linear head per DFA state: w_q·φ + b_q."""

    reads_action = False

    def __init__(self, layout: FeatureLayout, seed: int) -> None:
        super().__init__()
        gen = torch.Generator().manual_seed(seed)
        self.d, self.k = layout.feature_dim, layout.num_dfa_states
        dims = [self.d, 80, 80]
        layers: list[nn.Module] = []
        for i in range(2):
            lin = nn.Linear(dims[i], dims[i + 1], dtype=torch.float64)
            bound = 1 / dims[i] ** 0.5
            with torch.no_grad():
                lin.weight.uniform_(-bound, bound, generator=gen)
                lin.bias.uniform_(-bound, bound, generator=gen)
            layers += [lin, nn.ReLU()]
        self.trunk = nn.Sequential(*layers)
        bound = 1 / 80**0.5
        self.w = nn.Parameter(
            torch.empty(80, self.k, dtype=torch.float64).uniform_(-bound, bound, generator=gen)
        )
        self.b = nn.Parameter(
            torch.empty(self.k, dtype=torch.float64).uniform_(-bound, bound, generator=gen)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q = x[..., self.d : self.d + self.k]
        heads = self.trunk(x[..., : self.d]) @ self.w + self.b
        return (heads * q).sum(-1)


@dataclass(frozen=True)
class Candidate:
    """How a learner is built and how its policy is planned on a test layout."""

    build: Callable[[FeatureLayout, int], nn.Module | str]
    plan: str = "soft"
    options: tuple[tuple[str, Any], ...] = ()


def _named(name: str) -> Callable[[FeatureLayout, int], str]:
    return lambda layout, seed: name


CANDIDATES: dict[str, Candidate] = {
    "seed": Candidate(_named("seed")),
    "state": Candidate(_named("state")),
    "stagewise": Candidate(_named("stagewise")),
    "stagewise-greedy": Candidate(_named("stagewise"), plan="greedy"),
    "stagewise-wd": Candidate(_named("stagewise"), options=(("weight_decay", 1e-3),)),
    "trunk-heads": Candidate(lambda layout, seed: TrunkHeads(layout, seed)),
    "levels+shared": Candidate(
        lambda layout, seed: StageLevels(SharedObs(layout, seed), layout, 10.0)
    ),
    "levels+state": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("state", layout, seed=seed), layout, 10.0
        )
    ),
    # TODIRL's default (irl.models.StageLevelReward): 30 · l_q
    "levels": Candidate(_named("levels")),
    "levels-greedy": Candidate(_named("levels"), plan="greedy"),
    "levels30+0.1stagewise": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 30.0, 0.1
        )
    ),
    "levels30+0.03stagewise": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 30.0, 0.03
        )
    ),
    "levels30+0.3stagewise": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 30.0, 0.3
        )
    ),
    "levels10+0.1stagewise": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 10.0, 0.1
        )
    ),
    "levels30+0.1stagewise-greedy": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 30.0, 0.1
        ),
        plan="greedy",
    ),
    "levels30-cost0.3shared": Candidate(
        lambda layout, seed: StageLevels(Cost(SharedObs(layout, seed)), layout, 30.0, 0.3)
    ),
    "levels30-cost1shared": Candidate(
        lambda layout, seed: StageLevels(Cost(SharedObs(layout, seed)), layout, 30.0, 1.0)
    ),
    "levels30-cost0.3stagewise": Candidate(
        lambda layout, seed: StageLevels(
            Cost(build_reward_model("stagewise", layout, seed=seed)), layout, 30.0, 0.3
        )
    ),
    # TODIRL's default (irl.models.LevelCostRewardMLP): c = 30, α = 0.3, cost of obs ⊕ q
    "level-cost": Candidate(_named("level-cost")),
    "levels100": Candidate(lambda layout, seed: StageLevels(None, layout, 100.0)),
    "levels100-cost0.3state": Candidate(
        lambda layout, seed: StageLevels(
            Cost(build_reward_model("state", layout, seed=seed)), layout, 100.0, 0.3
        )
    ),
    "levels30-cost0.1state": Candidate(
        lambda layout, seed: StageLevels(
            Cost(build_reward_model("state", layout, seed=seed)), layout, 30.0, 0.1
        )
    ),
    "levels30-cost0.03state": Candidate(
        lambda layout, seed: StageLevels(
            Cost(build_reward_model("state", layout, seed=seed)), layout, 30.0, 0.03
        )
    ),
    "levels30+0.1shared": Candidate(
        lambda layout, seed: StageLevels(SharedObs(layout, seed), layout, 30.0, 0.1)
    ),
    "levels30+0.1state": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("state", layout, seed=seed), layout, 30.0, 0.1
        )
    ),
    "levels30+0.03shared": Candidate(
        lambda layout, seed: StageLevels(SharedObs(layout, seed), layout, 30.0, 0.03)
    ),
    "levels30+0.3shared": Candidate(
        lambda layout, seed: StageLevels(SharedObs(layout, seed), layout, 30.0, 0.3)
    ),
    "levels10+0.1shared": Candidate(
        lambda layout, seed: StageLevels(SharedObs(layout, seed), layout, 10.0, 0.1)
    ),
    "levels30+0.1(shared+stagewise)": Candidate(
        lambda layout, seed: StageLevels(
            Sum(SharedObs(layout, seed), build_reward_model("stagewise", layout, seed=seed)),
            layout,
            30.0,
            0.1,
        )
    ),
    "levels+stagewise": Candidate(
        lambda layout, seed: StageLevels(
            build_reward_model("stagewise", layout, seed=seed), layout, 10.0
        )
    ),
}

# ------------------------------------------------------------------------------- running


def run(
    family: Family, candidate: Candidate, rep: int, iterations: int, lr: float
) -> dict[str, Any]:
    layout = FeatureLayout.of(family.train)
    model = candidate.build(layout, rep)
    learner = irl.TODIRL(
        model,
        gamma=family.gamma,
        seed=rep,
        lr=lr,
        eval_every=0,
        progress=False,
        **dict(candidate.options),
    )
    t0 = time.perf_counter()
    learner.fit(family.train, family.demos(rep), iterations=iterations)
    fit_s = time.perf_counter() - t0
    within, l_phi, value = [], [], []
    for p in family.tests:
        pi = learner.policy(p, candidate.plan)
        within.append(success_within(p, pi, family.horizon))
        l_phi.append(task_performance(p, pi)[1])
        value.append(true_return(family, p, pi))
    train_pi = learner.policy(family.train, candidate.plan)
    return {
        "within": float(np.mean(within)),
        "l_phi": float(np.mean(l_phi)),
        "value": value,
        "train_within": success_within(family.train, train_pi, family.horizon),
        "fit_s": fit_s,
    }


def true_return(family: Family, product: Any, policy: np.ndarray) -> float:
    """ρ · v, the expected discounted ground-truth reward of ``policy``: v = r_π + γ P_π v
    on live states, v = the terminal reward on absorbing ones."""
    r, terminal = family.truth_arrays(product)
    live = ~np.asarray(product.absorbing)
    chain = policy_chain(product, policy)
    lhs = (
        sp.identity(product.num_states, format="csr")
        - family.gamma * sp.diags(live.astype(float)) @ chain
    )
    rhs = np.where(live, (policy * r).sum(axis=1), terminal)
    return float(np.asarray(product.initial) @ spla.spsolve(lhs.tocsc(), rhs))


def expert_scores(family: Family) -> dict[str, Any]:
    """The expert's mean success within the horizon and mean L_φ over the test layouts
    (floats), and its true return on each layout (a list: the regret is per layout)."""
    within, l_phi, value = [], [], []
    for p in family.tests:
        pi = family.expert(p)
        within.append(success_within(p, pi, family.horizon))
        l_phi.append(task_performance(p, pi)[1])
        value.append(true_return(family, p, pi))
    return {"within": float(np.mean(within)), "l_phi": float(np.mean(l_phi)), "value": value}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--families", default="grid,slippery,slippery-cells,doorkey")
    parser.add_argument("--candidates", default=",".join(CANDIDATES))
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--tests", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=150)
    parser.add_argument("--lr", type=float, default=0.03)
    parser.add_argument("--quick", action="store_true", help="1 repetition, 3 tests, 30 steps")
    args = parser.parse_args(argv)
    if args.quick:
        args.reps, args.tests, args.iterations = 1, 3, 30
    print(
        f"# {args.reps} repetitions × {args.tests} test layouts, {args.iterations} steps, "
        f"lr {args.lr}. Test success within the horizon: mean over repetitions, the worst "
        "repetition, ratios to the expert's; regret: the expert's discounted true return "
        "minus the learner's, mean over test layouts and repetitions (0 = as good)"
    )
    print(
        "| family | candidate | test success | worst | mean / expert | worst / expert "
        "| test L_φ | regret | train success | fit s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for fam_name in args.families.split(","):
        family = FAMILIES[fam_name](args.tests)
        expert = expert_scores(family)
        ew = expert["within"]
        print(
            f"| {fam_name} | expert | {ew:.3f} | – | 1.00 | 1.00 | {expert['l_phi']:.3f} "
            "| 0 | – | – |",
            flush=True,
        )
        for cand_name in args.candidates.split(","):
            rows = [
                run(family, CANDIDATES[cand_name], r, args.iterations, args.lr)
                for r in range(args.reps)
            ]
            w = [row["within"] for row in rows]
            regret = np.mean([np.subtract(expert["value"], row["value"]) for row in rows])
            print(
                f"| {fam_name} | {cand_name} | {np.mean(w):.3f} | {min(w):.3f} "
                f"| {np.mean(w) / ew:.2f} | {min(w) / ew:.2f} "
                f"| {np.mean([row['l_phi'] for row in rows]):.3f} | {regret:.1f} "
                f"| {np.mean([row['train_within'] for row in rows]):.3f} "
                f"| {np.mean([row['fit_s'] for row in rows]):.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
