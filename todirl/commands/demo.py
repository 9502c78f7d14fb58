"""``todirl demo``: the main job, end to end, in a couple of minutes on a laptop.

Compile the grid-world task, render its DFA, train TODIRL on the training grid,
evaluate it on random test grids and write the pictures. Heavy modules are
imported inside the command body so that the CLI starts fast.
"""

from __future__ import annotations

from pathlib import Path

import click


@click.command(name="demo", short_help="The main job: grid-world task, DFA, TODIRL, test grids.")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("out/demo"),
    show_default=True,
    help="Folder for everything written.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--demos",
    type=click.IntRange(min=1),
    default=100,
    show_default=True,
    help="Number of expert demonstrations.",
)
@click.option(
    "--test-grids",
    "test_grids",
    type=click.IntRange(min=1),
    default=5,
    show_default=True,
    help="Number of random test grids.",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=1),
    default=None,
    help="TODIRL iterations (default: the experiments' setting).",
)
def demo(out: Path, seed: int, demos: int, test_grids: int, iterations: int | None) -> None:
    """Compile the grid-world task, train TODIRL, test it on new grids, draw it all."""
    from gridworld.demo import run_demo

    report = run_demo(
        out, seed=seed, demos=demos, test_grids=test_grids, iterations=iterations, echo=click.echo
    )
    click.echo(report)
