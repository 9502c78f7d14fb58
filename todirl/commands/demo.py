"""``todirl demo``: the main job, end to end, in a couple of minutes on a laptop.

Compile the grid-world task, render its DFA, train TODIRL on the training grid,
evaluate it on random test grids and write the pictures. Heavy modules are
imported inside the command body so that the CLI starts fast.
"""

from __future__ import annotations

import os
from pathlib import Path

import click

from todirl.commands import UserError

MAX_SEED = 2**32 - 1  # what every random generator of the run accepts


def _seed(ctx: click.Context, param: click.Parameter, value: int) -> int:
    """``--seed``: a whole number in 0..MAX_SEED (numpy refuses negatives, torch 2^64)."""
    if not 0 <= value <= MAX_SEED:
        raise UserError(f"--seed must be a whole number from 0 to {MAX_SEED}, not {value}")
    return value


def _out_folder(ctx: click.Context, param: click.Parameter, value: Path) -> Path:
    """``--out``: a folder that exists or can be made, and can be written to; checked
    before the run starts (minutes of training would otherwise end in a traceback)."""
    try:
        value.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UserError(f"--out {value}: a file of that name exists; name a folder") from None
    except OSError as err:
        raise UserError(f"--out {value}: cannot make the folder: {err.strerror or err}") from None
    if not os.access(value, os.W_OK | os.X_OK):
        raise UserError(f"--out {value}: the folder cannot be written to")
    return value


@click.command(name="demo", short_help="The main job: grid-world task, DFA, TODIRL, test grids.")
@click.option(
    "--out",
    "out",
    type=click.Path(path_type=Path),
    default=Path("out/demo"),
    show_default=True,
    callback=_out_folder,
    help="Folder for everything written.",
)
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    callback=_seed,
    help=f"Random seed (0 to {MAX_SEED}).",
)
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
