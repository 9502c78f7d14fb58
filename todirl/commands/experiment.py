"""``todirl experiment``: the seed's Figs. 6 and 7 on the temporal grid-world, and the
transfer suite.

Heavy modules (torch, ``gridworld``, ``irl``) are imported inside the command
bodies so that ``todirl compile`` and ``todirl --help`` start fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click


@click.group(name="experiment", short_help="The grid-world Figs. 6 and 7, and the transfer suite.")
def experiment() -> None:
    """The seed's grid-world experiments (Figs. 6 and 7) and the transfer suite."""


@experiment.command(name="fig6")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Folder for results.json, results.md, plots and the trained model.",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=5,
    show_default=True,
    help="Independent repetitions (demonstrations and initialisation).",
)
@click.option(
    "--demos",
    type=click.IntRange(min=1),
    default=100,
    show_default=True,
    help="Number of expert demonstrations on the training grid.",
)
@click.option(
    "--test-grids",
    "test_grids",
    type=click.IntRange(min=1),
    default=20,
    show_default=True,
    help="Number of random test grids.",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=1),
    default=None,
    help="TODIRL / memoryless IRL iterations (default: 150, quick: 20).",
)
@click.option("--quick", is_flag=True, help="A small, fast run (smoke test).")
def fig6(
    out: Path, seeds: int, demos: int, test_grids: int, iterations: int | None, quick: bool
) -> None:
    """Fig. 6: TODIRL vs memoryless IRL vs memory-based BC, training and test L_phi."""
    from gridworld.experiments import Fig6Config, run_fig6

    config = Fig6Config.make(
        seeds=seeds, demos=demos, test_grids=test_grids, iterations=iterations, quick=quick
    )
    result = run_fig6(out, config)
    click.echo(result.summary())


@experiment.command(name="fig7")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Folder for results.json, results.md and plots.",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=3,
    show_default=True,
    help="Independent repetitions per point.",
)
@click.option(
    "--demos",
    "demo_counts",
    type=str,
    default="10,20,50,100,200",
    show_default=True,
    help="Comma-separated numbers of demonstrations.",
)
@click.option(
    "--test-grids",
    "test_grids",
    type=click.IntRange(min=1),
    default=10,
    show_default=True,
    help="Number of random test grids.",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=1),
    default=None,
    help="TODIRL iterations (default: 150, quick: 20).",
)
@click.option(
    "--inferred/--no-inferred",
    default=True,
    show_default=True,
    help="Add the row 'incomplete DFA + inferred clauses' (the slowest of the four).",
)
@click.option("--quick", is_flag=True, help="A small, fast run (smoke test).")
def fig7(
    out: Path,
    seeds: int,
    demo_counts: str,
    test_grids: int,
    iterations: int | None,
    inferred: bool,
    quick: bool,
) -> None:
    """Fig. 7: test L_phi against the number of demonstrations (complete / incomplete / 5x5,
    and the incomplete DFA refined by inferred clauses)."""
    from gridworld.experiments import Fig7Config, run_fig7

    try:
        counts = tuple(int(part) for part in demo_counts.split(",") if part.strip())
    except ValueError as err:
        raise click.BadParameter(
            f"expected comma-separated integers, got {demo_counts!r}", param_hint="--demos"
        ) from err
    if not counts or min(counts) < 1:
        raise click.BadParameter(
            f"expected positive integers, got {demo_counts!r}", param_hint="--demos"
        )
    config = Fig7Config.make(
        seeds=seeds,
        demo_counts=counts,
        test_grids=test_grids,
        iterations=iterations,
        quick=quick,
        inferred=inferred,
    )
    result = run_fig7(out, config)
    click.echo(result.summary())


@experiment.command(name="transfer")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Folder for results.json, results.md and transfer.png.",
)
@click.option(
    "--family",
    "family_names",
    multiple=True,
    help="A family to run (repeatable; default: all of them).",
)
@click.option(
    "--learner",
    "learner_names",
    multiple=True,
    help="A learner to run (repeatable; default: all of them).",
)
@click.option(
    "--train-layouts",
    type=click.IntRange(min=1),
    default=None,
    help="Training layouts per family, each in turn (default: 3, quick: 1).",
)
@click.option(
    "--repetitions",
    type=click.IntRange(min=1),
    default=None,
    help="Repetitions per training layout (default: 5, quick: 1).",
)
@click.option(
    "--test-layouts",
    type=click.IntRange(min=1),
    default=None,
    help="Held-out layouts per family (default: 20, quick: 3).",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=1),
    default=None,
    help="IRL iterations (default: the learners' own; quick: 20).",
)
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Families run side by side in this many processes (one thread each).",
)
@click.option("--quick", is_flag=True, help="Small families and one short run each (smoke test).")
def transfer(
    out: Path,
    family_names: tuple[str, ...],
    learner_names: tuple[str, ...],
    train_layouts: int | None,
    repetitions: int | None,
    test_layouts: int | None,
    iterations: int | None,
    jobs: int,
    quick: bool,
) -> None:
    """The transfer suite: train on one layout, score on held-out layouts, every learner."""
    from transfer import FAMILIES, SuiteConfig, run_transfer
    from transfer import learner_names as all_learners

    unknown = [n for n in family_names if n not in FAMILIES]
    if unknown:
        raise click.BadParameter(
            f"unknown families {unknown}; expected some of {sorted(FAMILIES)}",
            param_hint="--family",
        )
    unknown = [n for n in learner_names if n not in all_learners()]
    if unknown:
        raise click.BadParameter(
            f"unknown learners {unknown}; expected some of {all_learners()}",
            param_hint="--learner",
        )
    given = {
        "train_layouts": train_layouts,
        "repetitions": repetitions,
        "test_layouts": test_layouts,
        "iterations": iterations,
    }
    options: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
    options["families"] = family_names or None
    options["learners"] = learner_names or None
    options["jobs"] = jobs
    config = SuiteConfig.quick_run(**options) if quick else SuiteConfig(**options)
    result = run_transfer(out, config)
    click.echo(result.markdown)
