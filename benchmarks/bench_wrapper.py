"""The task at run time: what the wrappers add to an environment's step.

Measured in one run, each the best of ``--repeats`` rounds of ``--steps`` steps
with a fixed action sequence (short rounds, many of them: on a shared host the
best round is one that ran unpreempted):

1. ``TaskWrapper`` over a raw env (single env): a trivial counter env whose
   own step costs little, so the difference is the wrapper's (labels, table
   lookup, observation, info). Dict and one-hot observations. The label
   function is user code: "raw env + label function" is the raw env whose step
   also calls it, so the wrapper's own share is the overhead less that.
2. A ``SyncVectorEnv`` of 64 such envs, raw, raw with the label function
   called in each sub-env's step, with a TaskWrapper in each sub-env, and as a
   ``TaskVectorEnv`` (labels per sub-env, the rest batched), per sub-env per
   step; and the batched DFA step alone (``DFATable.step``).
3. The learned reward (``irl.RewardWrapper``, one forward of the seed's
   2 x 80 MLP per step, or TODIRL's default, a level per DFA state, looked up,
   alone, in the progress form with the stage potential, or with the feature
   potential, one forward of a 2 x 64 MLP per step; ``VectorRewardWrapper`` on a
   ``TaskVectorEnv``, one batched forward for 64) beside the step time of
   FrozenLake itself.

The envs compared in a section take turns within each round (the best round
of each is kept), so that a busy host slows them alike.

Targets (issue 12): wrapper overhead <= 5 us per step (single env) and
<= 1 us per sub-env per step on a vector of 64.

Run: ``python -m benchmarks wrapper`` or ``python benchmarks/bench_wrapper.py --steps 20000``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

VECTOR = 64


def _counter_env(gym: Any) -> Any:
    """A trivial env: a counter on a ring of 16 cells, moved by 2 actions; Box observation."""
    spaces = gym.spaces

    class Counter(gym.Env):
        def __init__(self) -> None:
            self.observation_space = spaces.Box(0.0, 15.0, shape=(1,), dtype=np.float32)
            self.action_space = spaces.Discrete(2)
            self.pos = 0
            self._obs = np.zeros(1, dtype=np.float32)

        def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict]:
            super().reset(seed=seed)
            self.pos = 0
            return self._obs, {}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            self.pos = (self.pos + (1 if action else -1)) % 16
            return self._obs, 0.0, False, False, {}

    return Counter


def _labels(u: Any) -> str | None:
    return "a" if u.pos == 5 else ("b" if u.pos == 11 else None)


def _labelled(env_class: Any) -> Any:
    """The counter env whose step also calls the label function (what the user's code costs)."""

    class Labelled(env_class):
        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            out = super().step(action)
            _labels(self)
            return out

    return Labelled


def _round(env: Any, actions: list[Any]) -> float:
    """Seconds per step of one round (after a reset); a single env that ends an episode is
    reset (vector envs reset their sub-envs themselves), so no wrapper idles in an
    absorbed state, where the learned reward has nothing to evaluate."""
    env.reset(seed=0)
    step, reset = env.step, env.reset
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated is True or truncated is True:
            reset()
    return (time.perf_counter() - t0) / len(actions)


def _best_interleaved(envs: dict[str, Any], actions: list[Any], repeats: int) -> dict[str, float]:
    """Best seconds per step of each env over ``repeats`` rounds, the envs taking turns
    within each round, so that a busy host slows all of them alike."""
    best = dict.fromkeys(envs, float("inf"))
    for _ in range(repeats):
        for name, env in envs.items():
            best[name] = min(best[name], _round(env, actions))
    return best


def _row(
    name: str, seconds: float, base: float | None = None, per: int = 1, user: float | None = None
) -> None:
    """One line: per step, the overhead over ``base`` and, when ``user`` (the raw env with the
    label function) is given, the wrapper's own share: the overhead less the label function's."""
    us = seconds * 1e6 / per
    extra = "" if base is None else f"   overhead {us - base * 1e6 / per:7.2f} us"
    if user is not None and base is not None:
        extra += f"   wrapper's own {us - user * 1e6 / per:6.2f} us"
    print(f"  {name:<56s} {us:8.2f} us{extra}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=200)
    opts = parser.parse_args(argv if argv is not None else [])

    import gymnasium as gym
    import torch

    import spec
    from automata.wrappers import DFATable, TaskVectorEnv, TaskWrapper

    torch.set_num_threads(1)
    task = spec.compile("F (a & F b) & G !c", atoms=("a", "b", "c"))
    Counter = _counter_env(gym)
    rng = np.random.default_rng(0)
    actions = rng.integers(2, size=opts.steps).tolist()

    print(f"1. single env, per step (best of {opts.repeats} interleaved rounds of {opts.steps})")
    Labelled = _labelled(Counter)
    single = _best_interleaved(
        {
            "raw counter env": Counter(),
            "raw counter env + label function (user code)": Labelled(),
            **{
                f"TaskWrapper(observation={mode!r})": TaskWrapper(
                    Counter(), task, labels=_labels, observation=mode, terminate=False
                )
                for mode in ("dict", "onehot")
            },
        },
        actions,
        opts.repeats,
    )
    raw = single.pop("raw counter env")
    user = single.pop("raw counter env + label function (user code)")
    _row("raw counter env", raw)
    _row("raw counter env + label function (user code)", user, raw)
    for name, seconds in single.items():
        _row(name, seconds, raw, user=user)

    print(f"\n2. SyncVectorEnv of {VECTOR}, per sub-env per step")
    vsteps = max(opts.steps // VECTOR, 20)
    vactions = [rng.integers(2, size=VECTOR) for _ in range(vsteps)]
    vector = _best_interleaved(
        {
            "raw sub-envs": gym.vector.SyncVectorEnv([Counter] * VECTOR),
            "raw sub-envs + label function (user code)": gym.vector.SyncVectorEnv(
                [Labelled] * VECTOR
            ),
            "TaskWrapper in each sub-env": gym.vector.SyncVectorEnv(
                [lambda: TaskWrapper(Counter(), task, labels=_labels, terminate=False)] * VECTOR
            ),
            "TaskVectorEnv (one batched DFA step)": TaskVectorEnv(
                [Counter] * VECTOR, task, labels=_labels, terminate=False
            ),
        },
        vactions,
        opts.repeats,
    )
    vraw = vector.pop("raw sub-envs")
    vuser = vector.pop("raw sub-envs + label function (user code)")
    _row("raw sub-envs", vraw, per=VECTOR)
    _row("raw sub-envs + label function (user code)", vuser, vraw, per=VECTOR)
    for name, seconds in vector.items():
        _row(name, seconds, vraw, per=VECTOR, user=vuser)
    table = DFATable(task)
    q = np.zeros(VECTOR, dtype=np.int64)
    cols = rng.integers(len(table.letters), size=VECTOR)
    best = float("inf")
    for _ in range(opts.repeats):
        t0 = time.perf_counter()
        for _ in range(vsteps):
            q = table.step(q, cols)
        best = min(best, (time.perf_counter() - t0) / vsteps)
    _row("DFATable.step on the batch alone", best, per=VECTOR)

    print("\n3. learned reward (seed MLP 2 x 80) beside the env's step")
    _learned_reward(gym, opts, rng)


def _learned_reward(gym: Any, opts: argparse.Namespace, rng: np.random.Generator) -> None:
    import spec
    from automata import product
    from automata.envs import from_gymnasium
    from automata.wrappers import TaskVectorEnv, TaskWrapper
    from irl import TODIRL, sample_demonstrations
    from irl.reward_wrapper import RewardWrapper, VectorRewardWrapper
    from irl.shaping import feature_potential, stage_potential

    desc = ["SFFF", "FHFH", "FFFH", "HFFG"]
    cells = "".join(desc)
    eye = np.eye(len(cells))
    task = spec.compile("F goal & G !hole", atoms=("goal", "hole"), exclusive=True)
    names = {"G": "goal", "H": "hole"}

    def labels(u: Any) -> str | None:
        return names.get(cells[u.s])

    mdp = from_gymnasium(
        gym.make("FrozenLake-v1", desc=desc),
        labels=lambda s: names.get(cells[s]),
        features=eye,
        gamma=0.9,
    )
    prod = product(mdp, task)
    uniform = np.full((prod.num_states, prod.num_actions), 0.25)
    demos = sample_demonstrations(prod, uniform, 10, horizon=20)
    engine = TODIRL("seed", gamma=0.9, seed=0)
    engine.fit(prod, demos, 2, progress=False)
    levels = TODIRL(gamma=0.9, seed=0)  # the default: a level per DFA state, looked up
    levels.fit(prod, demos, 2, progress=False)

    def lake() -> Any:
        return gym.make("FrozenLake-v1", desc=desc).unwrapped

    def task_lake() -> Any:
        return TaskWrapper(lake(), task, labels=labels)

    def features(u: Any) -> np.ndarray:
        return eye[u.s]

    steps = max(opts.steps // 4, 100)
    repeats = max(opts.repeats // 10, 5)  # a learned-reward step costs ~100 raw ones
    actions = rng.integers(4, size=steps).tolist()
    single = _best_interleaved(
        {
            "FrozenLake 4x4 step": lake(),
            "+ TaskWrapper": task_lake(),
            "+ RewardWrapper (one row per step, CPU)": RewardWrapper(
                task_lake(), engine, features=features
            ),
            "+ RewardWrapper, TODIRL's default (a level per q)": RewardWrapper(
                task_lake(), levels, features=features
            ),
            "+ RewardWrapper, the default, progress + Ψ": RewardWrapper(
                task_lake(),
                levels,
                features=features,
                form="progress",
                potential=stage_potential(levels, prod, demos),
            ),
            "+ RewardWrapper, the default + feature potential Φ": RewardWrapper(
                task_lake(),
                levels,
                features=features,
                potential=feature_potential(levels, prod, steps=300),  # speed: any fit will do
            ),
        },
        actions,
        repeats,
    )
    _row("FrozenLake 4x4 step", single["FrozenLake 4x4 step"])
    _row("+ TaskWrapper", single["+ TaskWrapper"], single["FrozenLake 4x4 step"])
    for name in ("+ RewardWrapper (one row per step, CPU)",
                 "+ RewardWrapper, TODIRL's default (a level per q)",
                 "+ RewardWrapper, the default, progress + Ψ",
                 "+ RewardWrapper, the default + feature potential Φ"):  # fmt: skip
        _row(name, single[name], single["+ TaskWrapper"])
    vsteps = max(steps // VECTOR, 10)
    vactions = [rng.integers(4, size=VECTOR) for _ in range(vsteps)]
    vector = _best_interleaved(
        {
            "lakes": TaskVectorEnv([lake] * VECTOR, task, labels=labels),
            "rewards": VectorRewardWrapper(
                TaskVectorEnv([lake] * VECTOR, task, labels=labels),
                engine,
                features=features,
            ),
        },
        vactions,
        repeats,
    )
    _row(f"TaskVectorEnv of {VECTOR} lakes, per sub-env", vector["lakes"], per=VECTOR)
    _row("+ VectorRewardWrapper (one batched forward), per sub-env", vector["rewards"],
         vector["lakes"], per=VECTOR)  # fmt: skip


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
