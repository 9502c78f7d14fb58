"""``todirl infer``: the clauses a task file leaves out, proposed from demonstrations.

It prints the refinements ``irl.infer_clauses`` ranks, with their evidence, and
with ``--write`` adds the chosen one to the task file as ``task NAME_inferred =
(the task as written) & clause & ...`` — in a new file (``--write new``, written
atomically beside the old one) or appended to the task file (``--write append``).
The user's text is never changed: the new task follows it, and the result is
compiled again and checked against the refinement before anything is written.
Heavy modules (torch, ``irl``) are imported inside the command body.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from todirl.commands import UserError

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


def _table(refinements: list[Any], n: int) -> list[str]:
    """The ranked refinements as text lines: score, gain, prior, violations, clauses."""
    head = ("#", 2), ("score", 8), ("gain", 8), ("prior", 6), ("broken", 7), ("expected", 8)
    lines = ["  ".join(f"{word:>{width}}" for word, width in head) + "  clauses"]
    for i, ref in enumerate(refinements, start=1):
        e = ref.evidence
        note = "   (only absence: the given task would hardly break it either)"
        lines.append(
            f"{i:>2}  {ref.score:8.2f}  {e.log_likelihood_gain:8.2f}  {e.prior:6.2f}  "
            f"{e.violated_by:>3}/{n:<3}  {e.expected_violations:8.1f}  "
            f"{' & '.join(ref.clauses)}{note if e.only_absence else ''}"
        )
    return lines


def _new_task_text(text: str, name: str, source: str, clauses: tuple[str, ...]) -> str:
    """The file's text followed by the refined task (the user's text kept byte for byte)."""
    body = " & ".join([f"({' '.join(source.split())})", *clauses])
    separator = "" if not text or text.endswith("\n") else "\n"
    note = "# inferred from demonstrations by `todirl infer`"
    return f"{text}{separator}\n{note}\ntask {name} = {body}\n"


def write_refinement(
    path: Path, task: Any, refinement: Any, *, mode: str, out: Path | None = None
) -> tuple[Path, str]:
    """Add a refinement to a task file as ``task NAME_inferred = ...``, atomically.

    Args:
        path: the task file the task came from.
        task: the given ``spec.Task`` (its ``source`` is the text as written).
        refinement: an ``irl.infer.Refinement`` of it.
        mode: ``"new"`` (write ``out``, default ``path`` with suffix ``.inferred.task``;
            never an existing file) or ``"append"`` (replace ``path`` by its text plus
            the new task).
        out: the new file for ``mode="new"``.

    Returns:
        The path written and the new task's name.

    Raises:
        SpecError: the new text does not compile to the refinement (never expected), or
            the file already has a task of that name.
        FileExistsError: ``mode="new"`` and the target exists.
    """
    import spec
    from automata.atomic import write_atomic
    from automata.errors import SpecError
    from automata.ops import equivalent
    from spec.parse import read_text

    text = read_text(path.read_bytes(), str(path))
    name = f"{task.name}_inferred"
    existing = spec.loads(text, file=str(path))
    if name in existing:
        raise SpecError(f"{path} already has a task {name!r}; rename or remove it first")
    new_text = _new_task_text(text, name, task.source, refinement.clauses)
    compiled = spec.loads(new_text, file=str(path))[name]
    if equivalent(compiled.dfa, refinement.task.dfa) is not None:  # pragma: no cover
        raise SpecError(f"the text written for {name!r} does not compile to the refinement")
    if mode == "append":
        target = path
    else:
        target = out if out is not None else path.with_suffix(".inferred.task")
        if target.exists():
            raise FileExistsError(f"{target} exists; name another file with --out")
    write_atomic(target, new_text)
    return target, name


@click.command(name="infer", short_help="Propose the clauses a task leaves out, from demos.")
@click.argument("taskfile", type=_FILE)
@click.option("--task", "-t", "task_name", metavar="NAME", required=True, help="The task.")
@click.option(
    "--mdp", "mdp_path", type=_FILE, required=True, help="The MDP (.npz, FiniteMDP.save)."
)
@click.option(
    "--demos",
    "demos_path",
    type=_FILE,
    required=True,
    help="Demonstrations on any product of that MDP (.npz, Demonstrations.save).",
)
@click.option(
    "--template",
    "templates",
    multiple=True,
    metavar="TEXT",
    help="A clause template in the task language with placeholders $a $b $c "
    "(repeatable; replaces the built-in templates).",
)
@click.option("--max-clauses", type=click.IntRange(min=1), default=3, show_default=True)
@click.option(
    "--write",
    "write",
    type=click.Choice(["new", "append"]),
    default=None,
    help="Add the chosen refinement as task NAME_inferred: to a new file, or appended to TASKFILE.",
)
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The new file for --write new (default: TASKFILE with suffix .inferred.task).",
)
@click.option(
    "--pick", type=click.IntRange(min=1), default=1, show_default=True, help="Which rank to write."
)
@click.option(
    "--top", type=click.IntRange(min=1), default=10, show_default=True, help="Rows to print."
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
def infer(
    taskfile: Path,
    task_name: str,
    mdp_path: Path,
    demos_path: Path,
    templates: tuple[str, ...],
    max_clauses: int,
    write: str | None,
    out: Path | None,
    pick: int,
    top: int,
    seed: int,
) -> None:
    """Propose clauses TASKFILE's task leaves out, ranked by how much better they explain
    the demonstrations (docs/inference.md).

    \b
    score = log-likelihood gain - prior (nats); above 0: proposed
    broken = demonstrations that break the refinement
    expected = how many the given task's policy would have broken

    \b
    Example:
      todirl infer grid.task --task incomplete --mdp train.npz --demos demos.npz
      todirl infer grid.task -t incomplete --mdp train.npz --demos demos.npz --write new
    """
    import spec
    from automata.mdp import FiniteMDP
    from irl.demos import Demonstrations
    from irl.infer import infer_clauses

    if out is not None and write != "new":
        raise UserError("--out names the file of --write new")
    try:
        tasks = spec.load(taskfile)
        if task_name not in tasks:
            raise UserError(f"{taskfile} has no task {task_name!r}; it has {', '.join(tasks)}")
        task = tasks[task_name]
        mdp = FiniteMDP.load(mdp_path)
        demos = Demonstrations.load(demos_path)
        found = infer_clauses(
            mdp,
            task,
            demos,
            templates=list(templates) or None,
            max_clauses=max_clauses,
            seed=seed,
        )
        click.echo(f"task {task_name}: {task.source}")
        click.echo(f"{len(demos)} demonstrations from {demos_path}")
        if not found:
            click.echo("nothing proposed: no refinement scores above 0")
        else:
            for line in _table(found[:top], len(demos)):
                click.echo(line)
            if len(found) > top:
                click.echo(f"... and {len(found) - top} more above 0 (--top)")
        if write is not None:
            if pick > len(found):
                raise UserError(f"--pick {pick}: only {len(found)} refinement(s) proposed")
            target, name = write_refinement(taskfile, task, found[pick - 1], mode=write, out=out)
            click.echo(f"wrote task {name} to {target}")
    except FileExistsError as err:  # todirl errors: the command group prints them
        raise UserError(str(err)) from None
    except OSError as err:
        raise UserError(f"{err.filename or ''}: {err.strerror or err}".lstrip(": ")) from None
