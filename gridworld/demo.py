"""The main job, end to end (``todirl demo``): task → DFA picture → TODIRL → new grids.

1. compile the grid-world task file (the seed's complete and incomplete tasks);
2. render the complete task's DFA (``automata.render``; PNG where graphviz's
   ``dot`` exists, the DOT text always);
3. draw the training grid with a few expert demonstrations;
4. train TODIRL on the training grid's product from the soft expert's demonstrations;
5. evaluate its policy on random test grids (exact L_φ), and draw one of them
   with trajectories of the learned policy;
6. plot the training curve; write ``summary.json``, the model and the demonstrations.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gridworld.experiments import (
    DEMO_SEED,
    TEST_GRID_SEED,
    Setting,
    World,
    write_text,
)


def _compile_tasks(echo: Callable[[str], Any]) -> dict[str, Any]:
    from gridworld.tasks import TASK_FILE, gridworld_tasks

    tasks = gridworld_tasks()
    echo(
        f"compiled {TASK_FILE.name}: "
        + ", ".join(f"{name} ({task.dfa.num_states} states)" for name, task in tasks.items())
    )
    return tasks


def _render_dfa(dfa: Any, path: Path, title: str, echo: Callable[[str], Any]) -> list[Path]:
    from automata.render import render, to_dot

    written = [write_text(path.with_suffix(".dot"), to_dot(dfa, descriptions=True, title=title))]
    try:
        written.append(render(dfa, path, descriptions=True, title=title))
    except Exception as err:  # no `dot`: the DOT text above is still there
        echo(f"note: could not render {path.name} ({err}); wrote {written[0].name}")
    return written


def run_demo(
    out: Path | str,
    *,
    seed: int = 0,
    demos: int = 100,
    test_grids: int = 5,
    iterations: int | None = None,
    echo: Callable[[str], Any] = print,
) -> str:
    """Run the demo and return a short report (the same text as ``out/report.md``).

    Args:
        out: the output folder (created).
        seed: repetition seed (demonstrations ``DEMO_SEED + seed``, network ``seed``).
        demos: number of expert demonstrations.
        test_grids: number of random test grids.
        iterations: TODIRL gradient steps (default: the experiments' setting).
        echo: where progress lines go.
    """
    import irl
    from gridworld.draw import draw_grid
    from irl.evaluation import success_within
    from irl.ground_truth import expert_policy

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    setting = Setting(progress=True, eval_every=10)
    if iterations is not None:
        setting = Setting(progress=True, eval_every=10, iterations=iterations)
    files: list[Path] = []

    tasks = _compile_tasks(echo)
    files += _render_dfa(
        getattr(tasks["complete"], "dfa", tasks["complete"]),
        out / "dfa_complete.png",
        "O1, O2, O3 in order, never OB",
        echo,
    )
    files += _render_dfa(
        getattr(tasks["incomplete"], "dfa", tasks["incomplete"]),
        out / "dfa_incomplete.png",
        "O1, O2, O3 in order",
        echo,
    )

    world = World(setting, test_grids)
    world.tasks = tasks
    train = world.product("train")
    echo(f"training grid: 12×12, product {train.num_states} states × {train.num_actions} actions")
    demonstrations = world.demos(demos, seed)
    (out / "demos").mkdir(exist_ok=True)
    files.append(demonstrations.save(out / "demos" / "train.npz", overwrite=True))
    files.append(
        draw_grid(
            world.train_grid,
            out / "grid_train.png",
            title=f"training grid (Fig. 5a) with 5 of {demos} expert demonstrations",
            trajectories=list(demonstrations.mdp_states[:5]),
        )
    )

    echo(f"training TODIRL for {setting.iterations} iterations on {demos} demonstrations")
    t0 = time.perf_counter()
    model = irl.TODIRL("stagewise", gamma=setting.gamma, seed=seed, **setting.irl_options())
    history = model.fit(train, demonstrations, iterations=setting.iterations)
    fit_s = time.perf_counter() - t0
    (out / "models").mkdir(exist_ok=True)
    files.append(model.save(out / "models" / "todirl.pt", overwrite=True))
    train_l = float(irl.task_performance(train, model.policy(train))[1])

    rows = []
    for i, product in enumerate(world.tests()):
        policy = model.policy(product)
        learned = float(irl.task_performance(product, policy)[1])
        expert = float(
            irl.task_performance(
                product, expert_policy(product, setting.reward(), gamma=setting.gamma)
            )[1]
        )
        rows.append(
            {
                "grid_seed": TEST_GRID_SEED + i,
                "todirl": learned,
                "expert": expert,
                "todirl_within_horizon": success_within(product, policy, setting.horizon),
            }
        )
    test_product = world.product("test0")
    rollouts = irl.sample_demonstrations(
        test_product, model.policy(test_product), 5, horizon=setting.horizon, seed=seed
    )
    files.append(
        draw_grid(
            world.test_grids[0],
            out / "grid_test.png",
            title=f"test grid {TEST_GRID_SEED} with 5 rollouts of TODIRL's policy",
            trajectories=list(rollouts.mdp_states),
        )
    )
    files.append(_plot_history(out / "training.png", history))

    mean_test = float(np.mean([row["todirl"] for row in rows]))
    summary = {
        "seed": seed,
        "demos": demos,
        "demo_seed": DEMO_SEED + seed,
        "iterations": setting.iterations,
        "fit_time_s": fit_s,
        "train_L_phi": train_l,
        "test": rows,
        "mean_test_L_phi": mean_test,
        "history": {
            "log_likelihood": history.log_likelihood,
            "l_phi": history.l_phi,
        },
        "wall_time_s": time.perf_counter() - start,
    }
    lines = [
        "# todirl demo — the seed's temporal grid-world",
        "",
        f"TODIRL, {demos} demonstrations, {setting.iterations} iterations "
        f"({fit_s:.1f} s): training L_φ = {train_l:.3f}",
        "",
        f"| test grid | TODIRL L_φ | TODIRL success within {setting.horizon} steps | expert L_φ |",
        "|---|---|---|---|",
        *[
            f"| {r['grid_seed']} | {r['todirl']:.3f} | {r['todirl_within_horizon']:.3f} "
            f"| {r['expert']:.3f} |"
            for r in rows
        ],
        "",
        f"mean test L_φ = {mean_test:.3f}; wall time {summary['wall_time_s']:.1f} s",
    ]
    report = "\n".join(lines)
    files.append(write_text(out / "report.md", report + "\n"))
    files.append(write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n"))
    return report + "\n\nfiles:\n" + "\n".join(f"  {p}" for p in files)


def _plot_history(path: Path, history: Any) -> Path:
    from gridworld.experiments import _plt, _save

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(range(1, len(history.log_likelihood) + 1), history.log_likelihood, color="C0")
    ax.set(xlabel="iteration", ylabel="log-likelihood L_D (3.7)", title="TODIRL training")
    if history.l_phi:
        twin = ax.twinx()
        steps, values = zip(*history.l_phi, strict=True)
        twin.plot(steps, values, "o-", color="C1", label="training L_φ")
        twin.set(ylabel="training L_φ", ylim=(-0.02, 1.02))
        twin.legend(loc="lower right", fontsize=8)
    return _save(fig, path)
