"""PPO (stable-baselines3) on MiniGrid DoorKey with a reward TODIRL learned on another layout.

The loop of docs/runtime.md end to end:

1. one DoorKey layout (``--train_size``, ``--train_seed``) is enumerated into a
   finite MDP (``automata.minigrid.enumerate_minigrid``; the agent may start
   anywhere in its room), composed with the task "key, then door open, then
   goal", and TODIRL learns a reward R_θ(obs(s), q, a) from expert
   demonstrations on it; obs(s) is the one-hot egocentric 7×7 view, so the
   reward reads what the agent sees, not where the layout put things;
2. PPO trains on DoorKey of ``--size`` with layouts drawn afresh at every reset
   (none of them the enumerated one, except by chance), observing the view
   and one-hot q (``TaskWrapper(observation="onehot")``), once with the
   learned reward (``irl.RewardWrapper``) and once with MiniGrid's own sparse
   reward, for the same number of environment steps and ``--seeds`` seeds. The
   learned reward is paid in its progress form by default (``--form progress``:
   γ(Φ(x') − Φ(x)), the same discounted return as R_θ, paid when the stage's
   value changes; ``--form reward`` pays R_θ itself) and divided by what the
   whole task is worth in it (``--scale -1``), so that success is worth about 1
   as in MiniGrid's own reward; ``--potential stage`` (default) adds
   potential-based shaping γΨ(q') − Ψ(q) by each DFA state's mean soft value on
   the training layout (``irl.shaping.stage_potential``), which rises with the
   task's progress whatever the fitted stage levels are and keeps the optimal
   policies (docs/runtime.md, "stable-baselines3"); ``--potential feature``
   shapes by Φ(obs(s), q) instead, a regression of the fit's exact soft value
   on the training layout read from the view (``irl.shaping.feature_potential``),
   which also varies within a stage;
3. it prints how well R_θ transfers when the dynamics are known (its soft
   policy's success within the episode limit on held-out enumerated layouts;
   with ``--potential feature``, how well Φ predicts the exact soft value there),
   the success rate (the task accepted) against environment steps,
   and the greedy policy's success on ``--eval_episodes`` held-out layouts, and
   writes ``results.json`` and ``success.png`` to ``--out``.

The defaults are a small run (minutes on one core) that shows the plumbing;
the comparison of docs/results/sb3_doorkey is ``--steps 8192 --seeds 5``, and
for a layout too large to enumerate ``--size 16 --train_size 8``.

Needs ``pip install "todirl[rl]"`` (stable-baselines3, MiniGrid, Gymnasium).
Run: ``python examples/sb3_doorkey.py [--size 5 --steps 1024 --seeds 2]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np


@dataclass(frozen=True)
class Options:
    size: int = 5  # DoorKey size PPO trains and is evaluated on (5, 6, 8, 16)
    train_size: int = 5  # DoorKey size of the enumerated layout TODIRL learns on
    train_seed: int = 0  # that layout's seed (PPO's layouts are drawn at every reset)
    demos: int = 60  # expert demonstrations on the enumerated layout
    irl_iterations: int = 60
    steps: int = 1024  # PPO environment steps per run
    seeds: int = 2  # PPO seeds per reward
    first_seed: int = 0  # PPO seeds are first_seed .. first_seed + seeds - 1
    eval_episodes: int = 10  # greedy-policy episodes on held-out layouts after training
    max_steps: int = 100  # episode limit (MiniGrid's own is 10 * size^2)
    gamma: float = 0.95  # discount of TODIRL and of PPO (the return R_θ was learned for)
    rewards: str = "learned,sparse"  # PPO's rewards, comma-separated: learned, sparse, task
    plan_layouts: int = 3  # held-out layouts of train_size on which R_θ is planned with
    normalize: int = 0  # 1: PPO sees rewards scaled by a running std (SB3's VecNormalize)
    form: str = "progress"  # how the learned reward is paid: "progress" or "reward" (see below)
    scale: float = -1.0  # learned reward x scale; -1: 1 / (spread of Φ on the training layout)
    potential: str = "stage"  # shaping of the learned reward: "stage", "feature" or "none"
    potential_layouts: int = 0  # feature: more train_size layouts Φ is also fitted on
    potential_decay: float = 1e-4  # feature: AdamW's weight decay in Φ's regression
    compare: str = ""  # results.json files, comma-separated: plot them together, train nothing
    out: str = "out/sb3_doorkey"


ATOMS = ("carrying_key", "door_open", "at_goal")
FORMULA = "F (carrying_key & F (door_open & F at_goal))"


def parse_options() -> Options:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    choices = {"form": ("progress", "reward"), "potential": ("stage", "feature", "none")}
    for f in dataclasses.fields(Options):
        parser.add_argument(
            f"--{f.name}", type=type(f.default), default=f.default, choices=choices.get(f.name)
        )
    return Options(**vars(parser.parse_args()))


def import_rl() -> None:
    try:
        import gymnasium  # noqa: F401
        import minigrid  # noqa: F401  (registers the MiniGrid envs)
        import stable_baselines3  # noqa: F401
    except ImportError as err:
        raise SystemExit(
            f"this example needs the rl extra: pip install 'todirl[rl]' ({err})"
        ) from None


def view_features(env: Any) -> np.ndarray:
    """obs(s): MiniGrid's egocentric view, one-hot per cell (the enumerated MDP's features)."""
    return image_features(env.unwrapped.gen_obs()["image"])


def image_features(image: np.ndarray) -> np.ndarray:
    """The one-hot features of a view image ((columns, rows, 3), MiniGrid's encoding)."""
    from automata.minigrid import onehot

    return np.asarray(onehot(image[None])[0], dtype=np.float32).reshape(-1)


def learn_reward(opts: Options, task: Any) -> tuple[Any, float, Any]:
    """TODIRL on one enumerated DoorKey layout, from the ground truth's expert demonstrations.

    Returns the engine, the spread of Φ (max − min over the training product's
    states; Φ(x) = R_θ(x) / (1 − γ) live, R_θ^term(x) absorbing, the value of
    receiving x's reward forever): what the whole task is worth in R_θ's units,
    which ``--scale -1`` divides by so that it is worth about 1, as MiniGrid's
    sparse reward is — and the shaping potential (None with ``--potential none``):
    each DFA state's mean soft value over the states the demonstrations visit
    (``stage``), or Φ(obs(s), q) regressed on the soft values (``feature``)."""
    import gymnasium as gym

    from automata import product
    from automata.minigrid import enumerate_minigrid, state_index
    from irl import TODIRL
    from irl.ground_truth import expert_demonstrations
    from irl.shaping import Potential, feature_potential, stage_potential

    env = gym.make(f"MiniGrid-DoorKey-{opts.train_size}x{opts.train_size}-v0")
    mdp = enumerate_minigrid(env, labels=ATOMS, view=7, start="room", seed=opts.train_seed)
    env.reset(seed=opts.train_seed)  # run-time features must be the enumerated ones
    assert mdp.features is not None  # enumerate_minigrid always gives the views' features
    if not np.array_equal(view_features(env), mdp.features[state_index(mdp, env)]):
        raise SystemExit("view_features(env) differs from the enumerated MDP's features")
    prod = product(mdp, task)
    demos = expert_demonstrations(prod, opts.demos, seed=0, horizon=opts.max_steps)
    engine = TODIRL(gamma=opts.gamma, seed=0, lr=0.01)
    engine.fit(prod, demos, opts.irl_iterations, progress=False)
    reward, terminal = engine.reward(prod), engine.terminal_reward(prod)
    phi = np.where(prod.absorbing, terminal, reward.max(axis=1) / (1.0 - opts.gamma))
    stage = prod.dfa_onehot().argmax(axis=1)
    by_stage = ", ".join(f"{phi[stage == q].mean():.1f}" for q in np.unique(stage))
    print(f"TODIRL: {prod.num_states} product states on DoorKey-{opts.train_size} "
          f"layout {opts.train_seed}, {len(demos)} demonstrations, "
          f"{opts.irl_iterations} steps; mean Φ by DFA state {by_stage}")  # fmt: skip
    potential: Potential | None = None
    if opts.potential == "stage":
        potential = stage_potential(engine, prod, demos)
        shown = ", ".join(f"{v:.1f} ({s})" for v, s in zip(potential.values, potential.sources,
                                                             strict=True))  # fmt: skip
        print(f"stage potential Ψ by DFA state: {shown}")
    elif opts.potential == "feature":  # more layouts: V_θ is R_θ's, exact on each
        more = [product(enumerate_minigrid(env, labels=ATOMS, view=7, start="room",
                                           seed=20_000 + k), task)
                for k in range(opts.potential_layouts)]  # fmt: skip
        potential = feature_potential(engine, [prod, *more], weight_decay=opts.potential_decay)
        print(f"feature potential Φ(obs(s), q) on {1 + len(more)} layouts: RMS error "
              f"{potential.training_rmse:.2f} against V_θ on their live states")  # fmt: skip
    return engine, float(phi.max() - phi.min()), potential


def planning_check(
    opts: Options, task: Any, engine: Any, potential: Any = None
) -> list[dict[str, float]]:
    """Does R_θ transfer with the dynamics known? Its soft policy on held-out enumerated
    layouts: the probability of success within ``max_steps`` beside the uniform policy's.
    With a feature potential, also how Φ compares with R_θ's exact soft value V_θ on each
    layout's live states: the correlation over all of them and, weighted by size, within
    each DFA state (what a potential of q alone cannot give)."""
    import gymnasium as gym

    from automata import product
    from automata.minigrid import enumerate_minigrid
    from irl.evaluation import success_within
    from irl.shaping import FeaturePotential, soft_values

    rows = []
    for k in range(opts.plan_layouts):
        seed = 10_000 + k
        env = gym.make(f"MiniGrid-DoorKey-{opts.train_size}x{opts.train_size}-v0")
        prod = product(enumerate_minigrid(env, labels=ATOMS, view=7, seed=seed), task)
        soft = engine.policy(prod)
        uniform = np.full_like(soft, 1.0 / soft.shape[1])
        learned = success_within(prod, soft, opts.max_steps)
        chance = success_within(prod, uniform, opts.max_steps)
        row = {"layout": seed, "learned": learned, "uniform": chance}
        print(f"planning with R_θ on held-out layout {seed}: success within "
              f"{opts.max_steps} steps {learned:.3f} (uniform policy {chance:.3f})")  # fmt: skip
        if isinstance(potential, FeaturePotential):
            row.update(potential_fit(prod, soft_values(engine, prod), potential))
            print(f"  Φ against V_θ there: correlation {row['phi_r']:.3f} over live states, "
                  f"{row['phi_r_within']:.3f} within a DFA state; RMS error "
                  f"{row['phi_rmse']:.2f} (V_θ's std {row['value_std']:.2f})")  # fmt: skip
        rows.append(row)
    return rows


def potential_fit(prod: Any, value: np.ndarray, potential: Any) -> dict[str, float]:
    """Φ against the exact V_θ on a product's live states: Pearson's r over all of them,
    r within each DFA state averaged by the states' counts, the RMS error, V_θ's std."""
    live = ~np.asarray(prod.absorbing)
    q = prod.states[:, 1]
    phi = potential.values_at(prod.features, q)
    within, sizes = [], []
    for stage in np.unique(q[live]):
        on = live & (q == stage)
        if on.sum() > 2 and np.ptp(value[on]) > 0 and np.ptp(phi[on]) > 0:
            within.append(np.corrcoef(phi[on], value[on])[0, 1])
            sizes.append(on.sum())
    return {
        "phi_r": float(np.corrcoef(phi[live], value[live])[0, 1]),
        "phi_r_within": float(np.average(within, weights=sizes)) if within else float("nan"),
        "phi_rmse": float(np.sqrt(np.mean((phi[live] - value[live]) ** 2))),
        "value_std": float(value[live].std()),
    }


def feature_observation(env: Any) -> Any:
    """The env with obs(s) as its observation (a float Box): the policy reads what R_θ reads.

    The features are those of the view MiniGrid's step already drew; ``last`` keeps
    them for the reward's ``features`` (drawing the view costs more than the rest of
    a step)."""
    import gymnasium as gym

    from automata.minigrid import NUM_CHANNELS

    class FeatureObservation(gym.ObservationWrapper):
        def __init__(self, inner: Any) -> None:
            super().__init__(inner)
            d = NUM_CHANNELS * 7 * 7  # MiniGrid's 7 x 7 egocentric view
            self.observation_space = gym.spaces.Box(0.0, 1.0, (d,), dtype=np.float32)
            self.last = np.zeros(d, dtype=np.float32)

        def observation(self, observation: Any) -> np.ndarray:
            self.last = image_features(observation["image"])
            return self.last

    return FeatureObservation(env)


def mdp_actions(env: Any) -> Any:
    """The env with the enumerated MDP's actions: action i is MiniGrid's DEFAULT_ACTIONS[i]."""
    import gymnasium as gym

    from automata.minigrid import DEFAULT_ACTIONS

    class MDPActions(gym.ActionWrapper):
        def __init__(self, inner: Any) -> None:
            super().__init__(inner)
            self.action_space = gym.spaces.Discrete(len(DEFAULT_ACTIONS))

        def action(self, action: Any) -> int:
            return DEFAULT_ACTIONS[int(action)]

    return MDPActions(env)


def make_env(opts: Options, task: Any, reward: str, engine: Any, potential: Any = None) -> Any:
    """DoorKey of ``opts.size``, task-wrapped, paying the learned reward, MiniGrid's sparse
    reward (``1 − 0.9 · steps / max_steps`` at the goal) or the task's (1 on success)."""
    import gymnasium as gym

    from automata.minigrid import label_function
    from automata.wrappers import TaskWrapper
    from irl.reward_wrapper import RewardForm, RewardWrapper

    env = gym.make(f"MiniGrid-DoorKey-{opts.size}x{opts.size}-v0", max_steps=opts.max_steps)
    viewed = feature_observation(mdp_actions(env))
    env = TaskWrapper(
        viewed,
        task,
        labels=label_function(ATOMS),
        observation="onehot",
        reward="env" if reward == "sparse" else "task",
    )
    if reward == "learned":
        env = RewardWrapper(
            env,
            engine,
            features=lambda _: viewed.last,
            form=cast(RewardForm, opts.form),  # parse_options allows only the two forms
            potential=potential,
        )
        if opts.scale:
            env = gym.wrappers.TransformReward(env, lambda r: opts.scale * float(r))
    return env


def train(
    opts: Options, task: Any, reward: str, engine: Any, seed: int, potential: Any = None
) -> dict[str, Any]:
    """One PPO run; returns (step, accepted) per finished episode and the greedy evaluation."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

    episodes: list[tuple[int, bool, int]] = []

    class Successes(BaseCallback):
        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    stage = int(info["task_state"])
                    episodes.append((self.num_timesteps, bool(info["accepted"]), stage))
            return True

    env: VecEnv = DummyVecEnv([lambda: make_env(opts, task, reward, engine, potential)])
    if opts.normalize:
        env = VecNormalize(env, norm_obs=False, norm_reward=True, gamma=opts.gamma)
    model = PPO(
        "MlpPolicy",
        env,
        gamma=opts.gamma,
        n_steps=256,
        batch_size=64,
        seed=seed,
        verbose=0,
        device="cpu",
    )
    model.learn(total_timesteps=opts.steps, callback=Successes())
    held_out = make_env(opts, task, "sparse", None)
    wins = 0
    for k in range(opts.eval_episodes):
        obs, info = held_out.reset(seed=10_000 + k)  # layouts PPO is unlikely to have seen
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = held_out.step(int(action))
            done = terminated or truncated
        wins += bool(info["accepted"])
    return {"episodes": episodes, "held_out_success": wins / max(opts.eval_episodes, 1)}


def success_curve(episodes: list[tuple[int, bool, int]], steps: int, bins: int = 8) -> list[float]:
    """Success rate of the episodes that ended in each of ``bins`` equal step ranges."""
    edges = np.linspace(0, steps, bins + 1)
    ends = np.array([e[0] for e in episodes], dtype=float)
    won = np.array([e[1] for e in episodes], dtype=float)
    out = []
    for lo, hi in itertools.pairwise(edges):
        inside = (ends > lo) & (ends <= hi)
        out.append(float(won[inside].mean()) if inside.any() else float("nan"))
    return out


def task_order(task: Any) -> list[int]:
    """The DFA states in the task's order: no key, key, door open, success."""
    dfa = task.dfa
    q_key = dfa.step(dfa.initial, frozenset({"carrying_key"}))
    q_door = dfa.step(q_key, frozenset({"carrying_key", "door_open"}))
    return [dfa.initial, q_key, q_door, dfa.step(q_door, frozenset({"at_goal"}))]


def stages_reached(
    episodes: list[tuple[int, bool, int]], steps: int, order: list[int]
) -> list[float]:
    """Of the episodes that ended in the last eighth of the run, the share that had reached
    at least the key, the door and success (by the DFA state they ended in)."""
    last = [e for e in episodes if e[0] > steps * 7 / 8]
    rank = [order.index(e[2]) for e in last]
    return [float(np.mean([r >= k for r in rank])) if rank else float("nan") for k in (1, 2, 3)]


def arm_name(reward: str, options: dict[str, Any]) -> str:
    """A PPO arm's name in plots, from a run's options (files written before the stage
    potential existed have no ``potential``: they ran without one)."""
    if reward != "learned":
        return f"{reward} reward"
    kind = options.get("potential", "none")
    shaped = f", {kind} potential" if kind != "none" else ""
    return f"learned reward, {options['form']} form{shaped}"


def plot(results: dict[str, Any], opts: Options, path: Path) -> None:
    """success.png: each arm's mean success against steps, every seed thin."""
    arms = {arm_name(r, dataclasses.asdict(opts)): runs for r, runs in results["runs"].items()}
    title = (f"PPO on DoorKey-{opts.size} (reward learned on DoorKey-{opts.train_size}, "
             f"layout {opts.train_seed})")  # fmt: skip
    draw(arms, opts.steps, title, path)


def compare(paths: list[str], out: Path) -> None:
    """comparison.png in ``out``: the arms of several ``results.json`` files in one plot
    (``--compare a/results.json,b/results.json``; all must have run the same ``--steps``).
    Files joined by ``+`` (``a/results.json+a-seeds3-4/results.json``) are one arm's seeds
    run in parts: their runs of each reward are pooled."""
    arms: dict[str, list[dict[str, Any]]] = {}
    steps, sizes = set(), set()
    for entry in paths:
        names = [n.strip() for n in entry.split("+")]
        for name in names:
            data = json.loads(Path(name).read_text(encoding="utf-8"))
            options = data["options"]
            steps.add(int(options["steps"]))
            sizes.add((int(options["size"]), int(options["train_size"])))
            for reward, runs in data["runs"].items():
                key = f"{arm_name(reward, options)} [{Path(names[0]).parent.name}]"
                arms.setdefault(key, []).extend(runs)
    if len(steps) != 1 or len(sizes) != 1:
        raise SystemExit(f"--compare needs runs of one --steps and size; got {steps}, {sizes}")
    ((size, train_size),) = sizes
    title = f"PPO on DoorKey-{size} (rewards learned on DoorKey-{train_size})"
    draw(arms, steps.pop(), title, out / "comparison.png")
    print(f"wrote {out / 'comparison.png'}")


def draw(arms: dict[str, list[dict[str, Any]]], steps: int, title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from automata.atomic import atomic_writer

    fig, ax = plt.subplots(figsize=(6, 4))
    centres = (np.arange(8) + 0.5) * steps / 8
    for name, runs in arms.items():
        curves = np.array([run["curve"] for run in runs])
        with warnings.catch_warnings():  # a step range where no run finished an episode
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(curves, axis=0)
        (line,) = ax.plot(centres, mean, marker="o", label=f"{name} ({len(runs)} seeds)")
        for curve in curves:  # each seed, thin
            ax.plot(centres, curve, color=line.get_color(), alpha=0.25, linewidth=0.8)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate of finished episodes")
    ax.set_title(title, fontsize=9)
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    with atomic_writer(path) as handle:
        fig.savefig(handle, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(opts: Options) -> dict[str, Any]:
    if opts.compare:
        compare([p.strip() for p in opts.compare.split(",")], Path(opts.out))
        return {}
    import_rl()
    import torch

    import spec
    from automata.atomic import write_atomic
    from automata.provenance import source_commit

    torch.set_num_threads(1)
    commit = source_commit()  # before the fit: the code that runs, not what lands meanwhile
    task = spec.compile(FORMULA, atoms=ATOMS)
    t0 = time.perf_counter()
    chosen = [r.strip() for r in opts.rewards.split(",")]
    unknown = sorted(set(chosen) - {"learned", "sparse", "task"})
    if unknown:
        raise SystemExit(f"unknown rewards {unknown}; choose from learned, sparse, task")
    if opts.potential not in ("stage", "feature", "none"):
        raise SystemExit(
            f"--potential must be 'stage', 'feature' or 'none', got {opts.potential!r}"
        )
    engine = potential = None
    if "learned" in chosen:
        engine, spread, potential = learn_reward(opts, task)
        if opts.scale < 0:
            opts = dataclasses.replace(opts, scale=1.0 / spread)
            print(f"the learned reward is scaled by 1/{spread:.1f} (the spread of Φ)")
    results: dict[str, Any] = {
        "command": " ".join(["python", "examples/sb3_doorkey.py", *sys.argv[1:]]),
        "commit": commit,
        "options": dataclasses.asdict(opts),
        "runs": {},
    }
    if engine is not None:
        results["planning"] = planning_check(opts, task, engine, potential)
    if potential is not None and hasattr(potential, "to_json"):
        results["potential"] = potential.to_json()
    for reward in chosen:
        runs = []
        for seed in range(opts.first_seed, opts.first_seed + opts.seeds):
            run = train(opts, task, reward, engine, seed, potential)
            run["curve"] = success_curve(run["episodes"], opts.steps)
            run["reached"] = stages_reached(run["episodes"], opts.steps, task_order(task))
            runs.append(run)
            curve = " ".join("  -  " if np.isnan(v) else f"{v:5.2f}" for v in run["curve"])
            print(f"{reward:>7s} seed {seed}: success by eighth of {opts.steps} steps: {curve};"
                  f" greedy on held-out layouts {run['held_out_success']:.2f}; last eighth's"
                  " episodes reached key, door, goal: "
                  + " ".join(f"{v:.2f}" for v in run["reached"]))  # fmt: skip
        results["runs"][reward] = runs
    out = Path(opts.out)
    for run in (r for runs in results["runs"].values() for r in runs):
        run["episodes"] = [[int(s), bool(w), int(q)] for s, w, q in run["episodes"]]
    write_atomic(out / "results.json", json.dumps(results, indent=1))
    plot(results, opts, out / "success.png")
    print(f"wrote {out / 'results.json'} and {out / 'success.png'} "
          f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip
    return results


if __name__ == "__main__":
    main(parse_options())
    sys.exit(0)
