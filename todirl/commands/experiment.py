"""``todirl experiment``: reproduce the seed's Figs. 6 and 7 on the temporal grid-world.

Heavy modules (torch, ``gridworld``, ``irl``) are imported inside the command
bodies so that ``todirl compile`` and ``todirl --help`` start fast.
"""

from __future__ import annotations

from pathlib import Path

import click


@click.group(name="experiment", short_help="Reproduce the seed's grid-world Figs. 6 and 7.")
def experiment() -> None:
    """Reproduce the seed's grid-world experiments (Figs. 6 and 7)."""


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
@click.option("--quick", is_flag=True, help="A small, fast run (smoke test).")
def fig7(
    out: Path, seeds: int, demo_counts: str, test_grids: int, iterations: int | None, quick: bool
) -> None:
    """Fig. 7: test L_phi against the number of demonstrations (complete / incomplete / 5x5)."""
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
        seeds=seeds, demo_counts=counts, test_grids=test_grids, iterations=iterations, quick=quick
    )
    result = run_fig7(out, config)
    click.echo(result.summary())
