"""The seed's grid-world experiments: Fig. 6 (TODIRL vs the baselines) and Fig. 7 (data,
an incomplete DFA, a 5×5 reward input), with results JSON, a markdown table and plots;
both results files record the commit and the command that made them (``automata.provenance``).

Protocol (``docs/gridworld.md`` says why for each choice):

* the training grid of Fig. 5a, the complete task, γ = 0.95, the soft expert of
  :class:`~irl.ground_truth.StageCostReward` (β = 3), demonstrations from ρ
  (uniform over distractor cells), horizon 200;
* repetition r draws its demonstrations with seed ``1000 + r`` and initialises
  every learner with seed r; test grid i is ``random_test_grid(10_000 + i)``,
  the same for every repetition and method;
* L_φ (3.9) is exact (``irl.task_performance``), on the complete task's product;
* means over repetitions with a 95 % Student-t interval; a repetition's test
  score is its mean L_φ over the test grids.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from automata.atomic import write_atomic
from automata.provenance import command_line, source_commit
from gridworld.evaluation import mean_ci95, relabel_demonstrations, transfer_policy
from gridworld.layouts import random_test_grid, training_grid
from gridworld.tasks import gridworld_tasks
from irl.evaluation import success_within, task_performance
from irl.ground_truth import StageCostReward, expert_demonstrations, expert_policy

TEST_GRID_SEED = 10_000
"""Test grid i is ``random_test_grid(TEST_GRID_SEED + i)``."""
DEMO_SEED = 1000
"""Repetition r samples its demonstrations with seed ``DEMO_SEED + r``."""

TODIRL = "TODIRL"
TODIRL_ONE_MLP = "TODIRL, one MLP R(obs, q)"
TODIRL_SEED_INPUT = "TODIRL, seed's R(obs, q, a)"
MEMORYLESS = "memoryless IRL"
BC = "memory-based BC"
EXPERT = "expert"


# ---------------------------------------------------------------------------------- files


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (``automata.atomic``)."""
    return write_atomic(path, text)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def _provenance() -> dict[str, str | None]:
    """The commit and command line a results file records (``automata.provenance``)."""
    return {"commit": source_commit(), "command": command_line()}


def _provenance_line(data: dict[str, Any]) -> str:
    commit = data.get("commit") or "unknown (not a git checkout)"
    return f"Commit `{commit}`, command `{data.get('command')}`."


def _stat(values: Sequence[float]) -> dict[str, Any]:
    mean, half = mean_ci95(values)
    return {"mean": mean, "ci95": half, "values": [float(v) for v in values]}


def _fmt(stat: dict[str, Any]) -> str:
    half = stat["ci95"]
    return f"{stat['mean']:.3f}" + ("" if half is None else f" ± {half:.3f}")


def _progress(iterable: Any, show: bool, desc: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(iterable, disable=not show, desc=desc, leave=False)


# ------------------------------------------------------------------------------- setting


@dataclass(frozen=True)
class Setting:
    """What every experiment shares: discount, expert, learners' optimisation.

    Attributes:
        gamma: discount γ of the grid MDPs and of every learner.
        beta: the ground truth's inverse temperature β.
        horizon: the longest demonstration.
        iterations: TODIRL / memoryless IRL gradient steps (full batch, Adam).
        lr: their learning rate.
        bc_epochs: behaviour-cloning epochs (Adam 0.003, minibatch 128: the seed's).
        eval_every: record training L_φ every this many steps.
        progress: show tqdm progress bars.
    """

    gamma: float = 0.95
    beta: float = 3.0
    horizon: int = 200
    iterations: int = 150
    lr: float = 0.03
    bc_epochs: int = 100
    eval_every: int = 5
    progress: bool = True

    def reward(self) -> StageCostReward:
        return StageCostReward(beta=self.beta)

    def irl_options(self) -> dict[str, Any]:
        return {"lr": self.lr, "eval_every": self.eval_every, "progress": self.progress}


class World:
    """The training grid, the test grids and their products with one task (cached)."""

    def __init__(self, setting: Setting, test_grids: int) -> None:
        from automata import product

        self.setting = setting
        self.tasks = gridworld_tasks()
        self.train_grid = training_grid()
        self.test_grids = [random_test_grid(TEST_GRID_SEED + i) for i in range(test_grids)]
        self._product = product
        self._cache: dict[tuple[str, int, str], Any] = {}

    def product(self, which: str, k: int = 3, task: str = "complete") -> Any:
        """The product of grid ``which`` ("train" or "test3") with ``task``, window ``k``."""
        key = (which, k, task)
        if key not in self._cache:
            grid = self.train_grid if which == "train" else self.test_grids[int(which[4:])]
            mdp = grid.to_mdp(k, gamma=self.setting.gamma)
            self._cache[key] = self._product(mdp, self.tasks[task])
        return self._cache[key]

    def tests(self, k: int = 3, task: str = "complete") -> list[Any]:
        return [self.product(f"test{i}", k, task) for i in range(len(self.test_grids))]

    def demos(self, n: int, repetition: int) -> Any:
        return expert_demonstrations(
            self.product("train"),
            n,
            seed=DEMO_SEED + repetition,
            reward=self.setting.reward(),
            horizon=self.setting.horizon,
            gamma=self.setting.gamma,
        )


def _task_performance(product: Any, policy: np.ndarray) -> float:
    """L_φ (3.9), exactly, by ``irl.task_performance``."""
    return task_performance(product, policy)[1]


def _expert_scores(world: World) -> dict[str, Any]:
    def policy(p: Any) -> np.ndarray:
        return expert_policy(p, world.setting.reward(), gamma=world.setting.gamma)

    tests = world.tests()
    policies = [policy(p) for p in tests]
    return {
        "train": _task_performance(world.product("train"), policy(world.product("train"))),
        "test": _stat([_task_performance(p, pi) for p, pi in zip(tests, policies, strict=True)]),
        "test_within_horizon": _stat(
            [
                success_within(p, pi, world.setting.horizon)
                for p, pi in zip(tests, policies, strict=True)
            ]
        ),
    }


def _curve(histories: list[list[tuple[int, float]]]) -> dict[str, Any]:
    """Mean ± CI of (step, value) histories recorded at the same steps."""
    steps = [s for s, _ in histories[0]]
    values = np.array([[v for _, v in h] for h in histories])
    stats = [mean_ci95(values[:, j]) for j in range(len(steps))]
    return {
        "steps": steps,
        "mean": [m for m, _ in stats],
        "ci95": [h for _, h in stats],
        "values": values.tolist(),
    }


# ---------------------------------------------------------------------------------- Fig. 6


@dataclass(frozen=True)
class Fig6Config:
    """Settings of the Fig. 6 experiment (see :func:`run_fig6`)."""

    seeds: int = 5
    demos: int = 100
    test_grids: int = 20
    seed_input: bool = True
    setting: Setting = field(default_factory=Setting)

    @classmethod
    def make(
        cls,
        *,
        seeds: int = 5,
        demos: int = 100,
        test_grids: int = 20,
        iterations: int | None = None,
        quick: bool = False,
        progress: bool = True,
    ) -> Fig6Config:
        """The CLI's settings; ``quick`` shrinks everything to a smoke test of seconds."""
        setting = Setting(progress=progress)
        if quick:
            setting = replace(setting, iterations=20, bc_epochs=10, eval_every=5)
            seeds, demos, test_grids = min(seeds, 2), min(demos, 30), min(test_grids, 3)
        if iterations is not None:
            setting = replace(setting, iterations=iterations)
        return cls(seeds=seeds, demos=demos, test_grids=test_grids, setting=setting)


@dataclass
class ExperimentResult:
    """What an experiment returns: its JSON data, the files written, the markdown table."""

    name: str
    data: dict[str, Any]
    markdown: str
    files: list[Path]

    def summary(self) -> str:
        lines = [self.markdown, "", f"wall time: {self.data['wall_time_s']:.1f} s", "files:"]
        lines += [f"  {p}" for p in self.files]
        return "\n".join(lines)


def run_fig6(out: Path | str, config: Fig6Config | None = None) -> ExperimentResult:
    """Fig. 6: train TODIRL, memoryless IRL and memory-based BC on the training grid.

    Writes ``out/results.json``, ``out/results.md``, ``out/fig6a.png`` (training
    L_φ per iteration of the IRL agents), ``out/fig6b.png`` (BC's training curve),
    ``out/fig6c.png`` (test L_φ of all), the demonstrations
    ``out/demos/seed{r}.npz`` and repetition 0's models in ``out/models/``
    (each loads with ``irl.TODIRL.load``, which rebuilds the reward network).

    Args:
        out: the output folder (created).
        config: the settings (default :class:`Fig6Config`).

    Returns:
        The :class:`ExperimentResult`.
    """
    import irl

    config = config or Fig6Config()
    s = config.setting
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    provenance = _provenance()
    world = World(s, config.test_grids)
    train = world.product("train")
    tests = world.tests()
    expert = _expert_scores(world)

    learners: dict[str, Callable[[int], Any]] = {
        TODIRL: lambda r: irl.TODIRL("stagewise", gamma=s.gamma, seed=r, **s.irl_options()),
        MEMORYLESS: lambda r: irl.MaxEntIRL("state", gamma=s.gamma, seed=r, **s.irl_options()),
    }
    if config.seed_input:
        learners[TODIRL_ONE_MLP] = lambda r: irl.TODIRL(
            "state", gamma=s.gamma, seed=r, **s.irl_options()
        )
        learners[TODIRL_SEED_INPUT] = lambda r: irl.TODIRL(
            "seed", gamma=s.gamma, seed=r, **s.irl_options()
        )
    curves: dict[str, list] = {name: [] for name in [*learners, BC]}
    bc_loss: list[list[float]] = []
    test_scores: dict[str, list[list[float]]] = {name: [] for name in [*learners, BC]}
    bounded: dict[str, list[list[float]]] = {name: [] for name in [*learners, BC]}
    fit_time: dict[str, list[float]] = {name: [] for name in [*learners, BC]}
    files: list[Path] = []
    (out / "demos").mkdir(exist_ok=True)
    (out / "models").mkdir(exist_ok=True)
    for r in _progress(range(config.seeds), s.progress, "fig6 repetitions"):
        demos = world.demos(config.demos, r)
        files.append(demos.save(out / "demos" / f"seed{r}.npz", overwrite=True))
        models: dict[str, Any] = {}
        for name, make in learners.items():
            t0 = time.perf_counter()
            model = make(r)
            history = model.fit(train, demos, iterations=s.iterations)
            fit_time[name].append(time.perf_counter() - t0)
            curves[name].append(history.l_phi)
            models[name] = model
        t0 = time.perf_counter()
        bc = irl.BehaviourCloning(seed=r, eval_every=1, progress=s.progress)
        history = bc.fit(train, demos, epochs=s.bc_epochs)
        fit_time[BC].append(time.perf_counter() - t0)
        curves[BC].append(history.l_phi)
        bc_loss.append([float(v) for v in history.loss])
        models[BC] = bc
        for name, model in models.items():
            policies = [model.policy(p) for p in tests]
            test_scores[name].append(
                [_task_performance(p, pi) for p, pi in zip(tests, policies, strict=True)]
            )
            bounded[name].append(
                [success_within(p, pi, s.horizon) for p, pi in zip(tests, policies, strict=True)]
            )
        if r == 0:
            files.append(models[TODIRL].save(out / "models" / "todirl.pt", overwrite=True))
            files.append(models[MEMORYLESS].save(out / "models" / "memoryless.pt", overwrite=True))
            files.append(bc.save(out / "models" / "bc.pt", overwrite=True))
            if config.seed_input:
                files.append(
                    models[TODIRL_ONE_MLP].save(
                        out / "models" / "todirl_one_mlp.pt", overwrite=True
                    )
                )
                files.append(
                    models[TODIRL_SEED_INPUT].save(
                        out / "models" / "todirl_seed_input.pt", overwrite=True
                    )
                )
    methods: dict[str, Any] = {}
    for name in curves:
        curve = _curve(curves[name])
        per_rep = [float(np.mean(row)) for row in test_scores[name]]
        methods[name] = {
            "train_curve": curve,
            "train_final": _stat([row[-1] for row in curve["values"]]),
            "test": _stat(per_rep),
            "test_per_grid": test_scores[name],
            "test_within_horizon": _stat([float(np.mean(row)) for row in bounded[name]]),
            "fit_time_s": _stat(fit_time[name]),
        }
    methods[BC]["loss_curve"] = {"epochs": list(range(1, len(bc_loss[0]) + 1)), "values": bc_loss}
    data = {
        "experiment": "fig6",
        "config": asdict(config),
        **provenance,
        "expert": expert,
        "methods": methods,
        "test_grid_seeds": [TEST_GRID_SEED + i for i in range(config.test_grids)],
        "wall_time_s": time.perf_counter() - start,
    }
    markdown = _fig6_markdown(data)
    files += _fig6_plots(out, data)
    files.append(write_text(out / "results.md", markdown + "\n"))
    data["wall_time_s"] = time.perf_counter() - start
    files.append(
        write_text(out / "results.json", json.dumps(data, indent=1, default=_json_default) + "\n")
    )
    return ExperimentResult("fig6", data, markdown, files)


def _fig6_markdown(data: dict[str, Any]) -> str:
    c = data["config"]
    lines = [
        f"### Fig. 6 — {c['demos']} demonstrations, {c['seeds']} repetitions, "
        f"{c['test_grids']} test grids",
        "",
        _provenance_line(data),
        "",
        "| agent | training L_φ (final) | test L_φ (mean ± 95 % CI) "
        f"| test success within {c['setting']['horizon']} steps | fit time (s) |",
        "|---|---|---|---|---|",
        f"| {EXPERT} | {data['expert']['train']:.3f} | {_fmt(data['expert']['test'])} "
        f"| {_fmt(data['expert']['test_within_horizon'])} | – |",
    ]
    for name, m in data["methods"].items():
        lines.append(
            f"| {name} | {_fmt(m['train_final'])} | {_fmt(m['test'])} "
            f"| {_fmt(m['test_within_horizon'])} | {m['fit_time_s']['mean']:.1f} |"
        )
    return "\n".join(lines)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    from gridworld.draw import save_figure

    save_figure(fig, path)
    _plt().close(fig)
    return path


def _band(ax: Any, x: Sequence[float], curve: dict[str, Any], label: str) -> None:
    mean = np.asarray(curve["mean"], dtype=float)
    half = np.asarray([0.0 if h is None else h for h in curve["ci95"]], dtype=float)
    (line,) = ax.plot(x, mean, marker=".", label=label)
    ax.fill_between(
        x, np.clip(mean - half, 0, 1), np.clip(mean + half, 0, 1), color=line.get_color(), alpha=0.2
    )


def _fig6_plots(out: Path, data: dict[str, Any]) -> list[Path]:
    plt = _plt()
    methods = data["methods"]
    files = []
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, m in methods.items():
        if name != BC:
            _band(ax, m["train_curve"]["steps"], m["train_curve"], name)
    ax.set(
        xlabel="iteration",
        ylabel="training L_φ",
        ylim=(-0.02, 1.02),
        title="Fig. 6a — IRL agents on the training grid",
    )
    ax.legend(fontsize=8)
    files.append(_save(fig, out / "fig6a.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    bc = methods[BC]
    _band(ax, bc["train_curve"]["steps"], bc["train_curve"], "training L_φ")
    ax.set(
        xlabel="epoch",
        ylabel="training L_φ",
        ylim=(-0.02, 1.02),
        title="Fig. 6b — memory-based BC on the training grid",
    )
    loss = np.asarray(bc["loss_curve"]["values"]).mean(axis=0)
    twin = ax.twinx()
    twin.plot(bc["loss_curve"]["epochs"], loss, color="grey", ls="--", label="loss (3.10)")
    twin.set_ylabel("cross-entropy")
    ax.legend(loc="center right", fontsize=8)
    twin.legend(loc="upper center", fontsize=8)
    files.append(_save(fig, out / "fig6b.png"))

    fig, ax = plt.subplots(figsize=(6.5, 4))
    names = [EXPERT, *methods]
    stats = [data["expert"]["test"]] + [m["test"] for m in methods.values()]
    means = [st["mean"] for st in stats]
    errs = [0.0 if st["ci95"] is None else st["ci95"] for st in stats]
    ax.bar(
        range(len(names)),
        means,
        yerr=errs,
        capsize=4,
        color=["grey"] + [f"C{i}" for i in range(len(names) - 1)],
    )
    for i, st in enumerate(stats):
        ax.plot([i] * len(st["values"]), st["values"], "k.", ms=4)
    ax.set_xticks(range(len(names)), [n.replace(", ", ",\n") for n in names], fontsize=7)
    ax.set(
        ylabel="test L_φ (mean over test grids)",
        ylim=(0, 1.05),
        title="Fig. 6c — generalisation to random test grids",
    )
    files.append(_save(fig, out / "fig6c.png"))
    return files


# ---------------------------------------------------------------------------------- Fig. 7

VARIANTS: dict[str, tuple[int, str]] = {
    "complete DFA": (3, "complete"),
    "incomplete DFA": (3, "incomplete"),
    "complete DFA, 5×5 input": (5, "complete"),
}
"""Fig. 7's panels: (reward-input window k, task the learner is given)."""


@dataclass(frozen=True)
class Fig7Config:
    """Settings of the Fig. 7 experiment (see :func:`run_fig7`)."""

    seeds: int = 3
    demo_counts: tuple[int, ...] = (10, 20, 50, 100, 200)
    test_grids: int = 10
    setting: Setting = field(default_factory=Setting)
    inferred: bool = True
    """Add the row "incomplete DFA + inferred clauses" (``gridworld.fig7_inferred``)."""

    @classmethod
    def make(
        cls,
        *,
        seeds: int = 3,
        demo_counts: Sequence[int] = (10, 20, 50, 100, 200),
        test_grids: int = 10,
        iterations: int | None = None,
        quick: bool = False,
        progress: bool = True,
        inferred: bool = True,
    ) -> Fig7Config:
        setting = Setting(progress=progress, eval_every=0)
        counts = tuple(int(n) for n in demo_counts)
        if quick:
            setting = replace(setting, iterations=20)
            seeds, test_grids, counts = min(seeds, 2), min(test_grids, 3), counts[:2]
        if iterations is not None:
            setting = replace(setting, iterations=iterations)
        return cls(
            seeds=seeds,
            demo_counts=counts,
            test_grids=test_grids,
            setting=setting,
            inferred=inferred,
        )


def _fit_and_judge(
    world: World,
    train: Any,
    demos: Any,
    learners: Sequence[Any],
    judges: Sequence[Any],
    seed: int,
) -> tuple[float, float]:
    """Train TODIRL on ``train`` and judge its policy on every test grid's complete task.

    Args:
        world: the experiment's setting.
        train: the training product (the learner's task).
        demos: the demonstrations, with ``train``'s DFA states.
        learners: per test grid, the product of the learner's task; the judge itself
            when the learner has the complete task, else its policy is carried over
            (``transfer_policy``).
        judges: per test grid, the complete task's product.
        seed: the learner's initialisation seed.

    Returns:
        The means over the test grids of L_φ (3.9) and of success within the horizon.
    """
    import irl

    s = world.setting
    model = irl.TODIRL("stagewise", gamma=s.gamma, seed=seed, **s.irl_options())
    model.fit(train, demos, iterations=s.iterations)
    test, within = [], []
    for learner, judge in zip(learners, judges, strict=True):
        policy = model.policy(learner)
        if learner is not judge:
            policy = transfer_policy(policy, learner, judge)
        test.append(_task_performance(judge, policy))
        within.append(success_within(judge, policy, s.horizon))
    return float(np.mean(test)), float(np.mean(within))


def run_fig7(out: Path | str, config: Fig7Config | None = None) -> ExperimentResult:
    """Fig. 7: TODIRL's test L_φ against the number of demonstrations, three ways.

    (a) the complete DFA, (b) the incomplete DFA (no "never OB"; its policy is
    judged on the complete task), (c) the complete DFA with a 5×5 reward input;
    with ``config.inferred`` (d) the incomplete DFA refined by the clauses
    inferred from the same demonstrations (``gridworld.fig7_inferred``), judged
    as (b). Every variant learns from the same demonstrations of the same expert.
    Writes ``out/results.json``, ``out/results.md`` and ``out/fig7.png``.
    """
    from automata import product
    from gridworld.fig7_inferred import INFERRED, inferred_task

    config = config or Fig7Config()
    s = config.setting
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    provenance = _provenance()
    world = World(s, config.test_grids)
    variants = [*VARIANTS, INFERRED] if config.inferred else list(VARIANTS)
    scores: dict[str, dict[int, list[float]]] = {v: {} for v in variants}
    bounded: dict[str, dict[int, list[float]]] = {v: {} for v in variants}
    inferred: dict[str, list[list[str]]] = {}
    runs = [(n, r) for n in config.demo_counts for r in range(config.seeds)]
    for n, r in _progress(runs, s.progress, "fig7 runs"):
        demos = world.demos(n, r)
        for variant, (k, task) in VARIANTS.items():
            train = world.product("train", k, task)
            variant_demos = (
                demos
                if task == "complete"
                else relabel_demonstrations(demos, train.mdp, world.tasks[task])
            )
            learners = [world.product(f"test{i}", k, task) for i in range(config.test_grids)]
            test, within = _fit_and_judge(
                world, train, variant_demos, learners, world.tests(k, "complete"), r
            )
            scores[variant].setdefault(n, []).append(test)
            bounded[variant].setdefault(n, []).append(within)
        if config.inferred:
            mdp = world.product("train").mdp
            refined, clauses = inferred_task(mdp, world.tasks["incomplete"], demos)
            inferred.setdefault(str(n), []).append(clauses)
            judges = world.tests(3, "complete")
            test, within = _fit_and_judge(
                world,
                product(mdp, refined),
                relabel_demonstrations(demos, mdp, refined),
                [product(judge.mdp, refined) for judge in judges],
                judges,
                r,
            )
            scores[INFERRED].setdefault(n, []).append(test)
            bounded[INFERRED].setdefault(n, []).append(within)
    results = {
        variant: {str(n): _stat(values) for n, values in by_n.items()}
        for variant, by_n in scores.items()
    }
    results_within = {
        variant: {str(n): _stat(values) for n, values in by_n.items()}
        for variant, by_n in bounded.items()
    }
    data = {
        "experiment": "fig7",
        "config": asdict(config),
        **provenance,
        "results": results,
        "results_within_horizon": results_within,
        **({"inferred_clauses": inferred} if config.inferred else {}),
        "test_grid_seeds": [TEST_GRID_SEED + i for i in range(config.test_grids)],
        "wall_time_s": time.perf_counter() - start,
    }
    markdown = _fig7_markdown(data)
    files = [_fig7_plot(out, data), write_text(out / "results.md", markdown + "\n")]
    data["wall_time_s"] = time.perf_counter() - start
    files.append(
        write_text(out / "results.json", json.dumps(data, indent=1, default=_json_default) + "\n")
    )
    return ExperimentResult("fig7", data, markdown, files)


def _fig7_markdown(data: dict[str, Any]) -> str:
    c = data["config"]
    counts = [str(n) for n in c["demo_counts"]]
    lines = [
        f"### Fig. 7 — TODIRL test L_φ (mean ± 95 % CI over {c['seeds']} repetitions, "
        f"{c['test_grids']} test grids)",
        "",
        _provenance_line(data),
        "",
        "| variant | " + " | ".join(f"{n} demos" for n in counts) + " |",
        "|---|" + "---|" * len(counts),
    ]
    for variant, by_n in data["results"].items():
        lines.append(f"| {variant} | " + " | ".join(_fmt(by_n[n]) for n in counts) + " |")
    lines += [
        "",
        f"Success within {c['setting']['horizon']} steps:",
        "",
        "| variant | " + " | ".join(f"{n} demos" for n in counts) + " |",
        "|---|" + "---|" * len(counts),
    ]
    for variant, by_n in data["results_within_horizon"].items():
        lines.append(f"| {variant} | " + " | ".join(_fmt(by_n[n]) for n in counts) + " |")
    if "inferred_clauses" in data:
        lines += ["", "Clauses inferred from each repetition's demonstrations:", ""]
        for n in counts:
            found = [" & ".join(c) or "(none)" for c in data["inferred_clauses"][n]]
            tally = {text: found.count(text) for text in dict.fromkeys(found)}
            lines.append(
                f"- {n} demos: " + ", ".join(f"`{text}` × {m}" for text, m in tally.items())
            )
    return "\n".join(lines)


def _fig7_plot(out: Path, data: dict[str, Any]) -> Path:
    plt = _plt()
    results = data["results"]
    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.6), sharey=True)
    for ax, (letter, (variant, by_n)) in zip(
        axes, zip("abcd", results.items(), strict=False), strict=False
    ):
        counts = [int(n) for n in by_n]
        curve = {"mean": [by_n[n]["mean"] for n in by_n], "ci95": [by_n[n]["ci95"] for n in by_n]}
        _band(ax, counts, curve, variant)
        ax.set_xscale("log")
        ax.set_xticks(counts, [str(n) for n in counts])
        ax.set(xlabel="demonstrations", title=f"Fig. 7{letter} — {variant}", ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("test L_φ")
    return _save(fig, out / "fig7.png")
