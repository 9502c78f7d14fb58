"""The ``todirl`` command line: look at, check, compare and export compiled tasks.

Commands: ``compile``, ``check``, ``equiv``, ``diff`` (here), ``demo`` and
``experiment`` (``todirl.commands``, which import their heavy modules inside
the command bodies). Only ``spec`` and ``automata`` are imported at start-up,
so ``todirl compile`` starts fast.

Exit codes: 0 ok; 1 a negative answer (trace rejected, automata not
equivalent, ``diff`` found a difference); 2 a mistake in the input or in the
command line: every todirl error (``todirl.Error``: a task file, a trace, a DFA
file, an MDP, a checkpoint, ...) of any command is caught once, by the command
group, and printed as ``Error: ...``.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import click

from automata import formats, ops
from automata.dfa import DFA
from automata.errors import SpecError, TodirlError
from automata.render import FORMATS as PICTURE_FORMATS
from automata.render import render
from todirl.commands import UserError
from todirl.commands.demo import demo
from todirl.commands.experiment import experiment
from todirl.commands.infer import infer
from todirl.traces import format_trace, parse_trace

if TYPE_CHECKING:  # spec loads lark: imported only when a .task file is read
    from spec.parse import Syntax
    from spec.task import Task

__all__ = ["main"]

OUTPUT_SUFFIXES = (*PICTURE_FORMATS, "json", "hoa")
SYNTAX_CHOICES = ("todirl", "spot", "ltlf2dfa")  # spec.parse.SYNTAXES, without loading lark
Letter = frozenset[str]


# --------------------------------------------------------------------------- errors


def _fail(message: str) -> click.ClickException:
    return UserError(message)


def _quiet_broken_pipe() -> None:
    """Stop quietly when the reader of our output has gone (``todirl check … | head``),
    as Unix tools do: no message, the exit status of a SIGPIPE death (128 + 13), and
    stdout pointed at /dev/null so that the final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # no real stdout (a test runner's): nothing to flush
        pass
    sys.exit(128 + 13)


def _warning_printer(fallback: Callable[..., None]) -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints the task language's warnings
    (``spec.SpecWarning``: an ambiguous form, a trivial task) as ``Warning: ...`` with
    their caret, and hands the others to ``fallback``."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:  # type: ignore[no-untyped-def]
        diagnostics = sys.modules.get("spec.diagnostics")  # loaded with spec, if it was
        if diagnostics is not None and issubclass(category, diagnostics.SpecWarning):
            click.echo(f"Warning: {message}", err=True)
        else:
            fallback(message, category, filename, lineno, file, line)

    return show


def _run(action: Callable[[], bool]) -> None:
    """Run a command body: a file the system refuses is exit 2 (todirl's own errors are
    the command group's), a negative answer exit 1, a reader gone quiet; the task
    language's warnings go to stderr as ``Warning: ...``."""
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _warning_printer(warnings.showwarning)
            # shown whatever -W says (SpecWarning is a UserWarning; spec loads lazily)
            warnings.simplefilter("default", UserWarning)
            ok = action()
    except BrokenPipeError:
        _quiet_broken_pipe()
    except OSError as err:
        raise _fail(f"{err.filename or ''}: {err.strerror or err}".lstrip(": ")) from None
    if not ok:
        click.get_current_context().exit(1)


# --------------------------------------------------------------------------- loading


@dataclass(frozen=True, slots=True)
class Loaded:
    """An automaton read from a file, with what the command line needs to talk about it.

    Attributes:
        dfa: the automaton.
        label: how to name it in output ("temporal_gridworld.task:complete").
        source: the task's formula as written, for task files.
        letter: one step's names -> a letter (the task's labeling map, or the DFA's atoms).
        task: the ``spec`` Task, for task files.
    """

    dfa: DFA
    label: str
    source: str | None
    letter: Callable[[Iterable[str]], Letter]
    task: Task | None = None
    path: Path | None = None


def _task_file(path: Path, syntax: str | None = None) -> dict[str, Task]:
    """The tasks of a ``.task`` file by name, in file order (``spec`` loads lark: lazily),
    its formulas read in ``syntax`` (None: todirl's) unless the file names its own.

    On a terminal, a task whose automaton takes a while (thousands of states) shows
    how far the exploration has got, on one line of stderr that is cleared after."""
    from spec.compile import load as load_tasks

    shown = []

    def progress(name: str, explored: int, found: int) -> None:
        shown.append(True)
        click.echo(
            f"\rcompiling {name}: {explored} states explored, {found} found", nl=False, err=True
        )

    try:
        shown_progress = progress if sys.stderr.isatty() else None
        how = cast("Syntax", syntax or "todirl")
        return dict(load_tasks(path, progress=shown_progress, syntax=how))
    finally:
        if shown:
            click.echo("\r\033[K", nl=False, err=True)  # clear the progress line


def load(path: Path, task: str | None, option: str = "--task", syntax: str | None = None) -> Loaded:
    """Read one automaton: a task of a ``.task`` file, or a ``.json`` / ``.hoa`` DFA.

    Args:
        path: the file.
        task: the task's name; may be left out when the file has one task.
        option: the command-line option that names the task (for messages).
        syntax: how a ``.task`` file's formulas read (``--syntax``; None: todirl's).

    Raises:
        SpecError: the file is not valid, or the task is unknown or ambiguous.
    """
    suffix = path.suffix.lower()
    if suffix in (".json", ".hoa"):
        if task is not None:
            raise SpecError(f"{option} names a task of a .task file; {path} is a {suffix} DFA")
        dfa = formats.load(path)
        return Loaded(dfa, str(path), None, dfa.letter)
    tasks = _task_file(path, syntax)
    if task is None:
        if len(tasks) != 1:
            raise SpecError(
                f"the file has {len(tasks)} tasks ({', '.join(tasks)}); "
                f"choose one with {option} NAME",
                file=str(path),
            )
        task = next(iter(tasks))
    if task not in tasks:
        raise SpecError(
            f"no task {task!r} in the file; its tasks are {', '.join(tasks)}", file=str(path)
        )
    t = tasks[task]
    return Loaded(t.dfa, f"{path.name}:{task}", t.source, t.letter, t, path)


# --------------------------------------------------------------------------- printing


def _states(states: Iterable[int]) -> str:
    items = sorted(states)
    return ", ".join(f"q{q}" for q in items) if items else "none"


def summary(loaded: Loaded, *, states: bool = False) -> str:
    """The short summary ``todirl compile`` prints; ``states`` adds one line per state."""
    d = loaded.dfa
    lines = [f"task {loaded.label}" + (f": {loaded.source}" if loaded.source else "")]
    kind = "exclusive: at most one per step" if d.exclusive else "any subset per step"
    lines.append(f"atoms     {' '.join(d.atoms) or '(none)'} ({kind})")
    lines.append(f"states    {d.num_states} (initial q{d.initial})")
    lines.append(f"accepting {_states(d.accepting)}")
    lines.append(f"traps     {_states(d.traps)}")
    lines.append(f"edges     {d.num_edges}")
    if states:
        for q in range(d.num_states):
            kind = ", ".join(
                k
                for k, yes in (
                    ("initial", q == d.initial),
                    ("accepting", q in d.accepting),
                    ("trap", q in d.traps),
                )
                if yes
            )
            text = d.descriptions[q] if d.descriptions is not None else ""
            lines.append(f"  q{q:<3} {('(' + kind + ')') if kind else '':<13} {text}".rstrip())
    return "\n".join(lines)


# --------------------------------------------------------------------------- the group


class _Commands(click.Group):
    """The command group: a todirl error escaping any command (``todirl.Error``, the
    root of them all) becomes one ``Error: ...`` line and exit 2."""

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except TodirlError as err:
            raise _fail(str(err)) from None


@click.group(
    cls=_Commands,
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
)
@click.version_option(package_name="todirl", message="todirl %(version)s")
def main() -> None:
    """todirl: task-oriented deep inverse reinforcement learning.

    Write a task in a .task file (LTLf and regular expressions), look at its
    DFA, check traces against it, compare two versions, then learn a reward
    with it (demo, experiment).

    \b
    Exit codes: 0 ok, 1 a negative answer (trace rejected, not equivalent,
    a difference found), 2 a mistake in the input or the command line.
    """


_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)
_SYNTAX = click.option(
    "--syntax",
    type=click.Choice(SYNTAX_CHOICES),
    default=None,
    help="How the formulas of a .task file read: todirl (the default), or the "
    "conventions of spot or ltlf2dfa, for formulas pasted from those tools "
    "(docs/syntax-compatibility.md). A file's own 'syntax' statement wins.",
)


@main.command(name="compile", short_help="Compile a task; print a summary; draw or save its DFA.")
@click.argument("file", type=_FILE)
@click.option(
    "--task",
    "-t",
    "task",
    metavar="NAME",
    help="The task to compile (needed when FILE has several).",
)
@click.option(
    "--output",
    "-o",
    "output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the DFA here; the suffix picks the format: "
    ".svg .png .pdf (pictures, need graphviz), .dot, .json, .hoa.",
)
@click.option("--hide-traps", is_flag=True, help="Leave trap states out of the picture.")
@click.option(
    "--descriptions",
    is_flag=True,
    help="List each state with the residual formula it stands for (what is still "
    "to be done), and show it in the picture.",
)
@_SYNTAX
def compile_command(
    file: Path,
    task: str | None,
    output: Path | None,
    hide_traps: bool,
    descriptions: bool,
    syntax: str | None,
) -> None:
    """Compile a task to its minimal DFA, print a summary, and save or draw it.

    FILE is a .task file, or a DFA saved as .json or .hoa (then it is only
    summarised and converted).

    \b
    Examples:
      todirl compile examples/tasks/temporal_gridworld.task --task complete
      todirl compile grid.task -t complete -o complete.svg --descriptions
      todirl compile grid.task -t complete -o complete.png --hide-traps
      todirl compile grid.task -t complete -o complete.hoa    # for Spot / Owl
      todirl compile complete.json -o complete.pdf
    """

    def action() -> bool:
        if output is not None:
            suffix = output.suffix.lower().lstrip(".")
            if suffix not in OUTPUT_SUFFIXES:
                raise click.BadParameter(
                    f"unknown output format {output.suffix or '(no suffix)'!r}; "
                    f"use one of {', '.join('.' + s for s in OUTPUT_SUFFIXES)}",
                    param_hint="'-o' / '--output'",
                )
        loaded = load(file, task, syntax=syntax)
        click.echo(summary(loaded, states=descriptions))
        if output is None:
            return True
        if output.suffix.lower() in (".json", ".hoa"):
            formats.save(loaded.dfa, output, name=loaded.source or loaded.label)
        else:
            title = f"{loaded.label}: {loaded.source}" if loaded.source else loaded.label
            render(
                loaded.dfa, output, hide_traps=hide_traps, descriptions=descriptions, title=title
            )
        click.echo(f"wrote     {output}")
        return True

    _run(action)


@main.command(name="check", short_help="Run a trace: accepted or rejected, and the states.")
@click.argument("file", type=_FILE)
@click.option(
    "--task", "-t", "task", metavar="NAME", help="The task (needed when FILE has several)."
)
@click.option(
    "--trace",
    "trace_text",
    required=True,
    metavar="TRACE",
    help='The labels of the visited states, e.g. "O1; {}; O2; O3".',
)
@_SYNTAX
def check_command(file: Path, task: str | None, trace_text: str, syntax: str | None) -> None:
    """Run a trace through a task's DFA: accepted or rejected, and the states visited.

    TRACE lists one letter per step (the label of each visited state, the
    first one included), separated by ';'. A letter is atom names separated
    by ',' or '&' (optionally in braces); '{}', 'none' or nothing is a step
    where no atom holds. For a .task file the names may also be MDP label
    names the file binds to atoms ('label lava -> OB').

    Exit code 0 when accepted, 1 when rejected, 2 for a bad trace.

    \b
    Examples:
      todirl check grid.task -t complete --trace "O1; O2; O3"
      todirl check grid.task -t complete --trace "{}; O1; OB; O2; O3"
      todirl check dfa.json --trace "a, b; none; b"
    """

    def action() -> bool:
        loaded = load(file, task, syntax=syntax)
        dfa = loaded.dfa
        trace = parse_trace(trace_text, lambda names: loaded.letter(names))
        states = dfa.run(trace)
        accepted = states[-1] in dfa.accepting
        click.echo(f"{'accepted' if accepted else 'rejected'} by {loaded.label}")
        width = max(len("letter"), *(len(format_trace([x], dfa.atoms)) for x in trace))
        click.echo(f"  {'step':>4}  {'letter':<{width}}  state")
        click.echo(f"  {'':>4}  {'':<{width}}  q{states[0]} (initial)")
        for i, (x, q) in enumerate(zip(trace, states[1:], strict=True), start=1):
            notes = []
            if q in dfa.accepting:
                notes.append("accepting")
            if q in dfa.traps:
                notes.append("trap: can never accept")
            note = f" ({', '.join(notes)})" if notes else ""
            click.echo(f"  {i:>4}  {format_trace([x], dfa.atoms):<{width}}  q{q}{note}")
        return accepted

    _run(action)


@main.command(name="equiv", short_help="Same language? If not, a shortest trace that differs.")
@click.argument("file_a", type=_FILE)
@click.argument("file_b", type=_FILE)
@click.option("--task-a", metavar="NAME", help="The task of FILE_A.")
@click.option("--task-b", metavar="NAME", help="The task of FILE_B.")
@_SYNTAX
def equiv_command(
    file_a: Path, file_b: Path, task_a: str | None, task_b: str | None, syntax: str | None
) -> None:
    """Whether two automata accept the same traces; if not, a shortest trace that tells them apart.

    FILE_A and FILE_B are .task files (pick the task with --task-a/--task-b
    when a file has several) or DFAs saved as .json or .hoa; both may be the
    same file. Atoms are aligned: the union of both atom sets. The
    distinguishing trace is printed in the syntax 'todirl check --trace' reads.

    Exit code 0 when equivalent, 1 when not.

    \b
    Examples:
      todirl equiv grid.task grid.task --task-a complete --task-b incomplete
      todirl equiv grid.task complete.hoa --task-a complete
    """

    def action() -> bool:
        a = load(file_a, task_a, "--task-a", syntax)
        b = load(file_b, task_b, "--task-b", syntax)
        trace = ops.equivalent(a.dfa, b.dfa)
        if trace is None:
            click.echo(f"equivalent: {a.label} and {b.label} accept the same traces")
            return True
        accepts_a = _accepts(a.dfa, trace)
        yes, no = (a, b) if accepts_a else (b, a)
        atoms, _ = ops.align(a.dfa, b.dfa)
        click.echo(f"not equivalent: {yes.label} accepts and {no.label} rejects")
        click.echo(f"  {format_trace(trace, atoms)}")
        return False

    _run(action)


def _accepts(dfa: DFA, trace: list[Letter]) -> bool:
    """Acceptance of a trace over an aligned (larger) alphabet, as ``automata.ops`` reads it."""
    q = dfa.initial
    for x in trace:
        seen = x & frozenset(dfa.atoms)
        if dfa.exclusive and len(seen) > 1:
            return False
        q = dfa.step(q, seen)
    return q in dfa.accepting


@main.command(name="diff", short_help="Compare two versions of a task (or one minus --drop).")
@click.argument("files", type=_FILE, nargs=-1, required=True)
@click.option(
    "--task",
    "-t",
    "tasks",
    metavar="NAME",
    multiple=True,
    help="A task to compare; give it twice to compare two tasks of one file.",
)
@click.option(
    "--drop",
    metavar="CONJUNCT",
    help='Compare the task with a part of it dropped: a conjunct (--drop "G !OB", '
    "or its position: --drop 2), a let name (--drop safe) or any sub-formula "
    "(replaced by true).",
)
@_SYNTAX
def diff_command(
    files: tuple[Path, ...], tasks: tuple[str, ...], drop: str | None, syntax: str | None
) -> None:
    """What changes between two versions of a task: sizes and one shortest trace each way.

    \b
    Three ways to name the two versions:
      todirl diff grid.task --task complete --task incomplete   # two tasks of one file
      todirl diff old.task new.task [--task NAME]               # the same task in two files
      todirl diff grid.task --task complete --drop "G !OB"      # a task without a conjunct
      todirl diff grid.task --task complete --drop safe         # ... or without a let

    Prints both sizes, how the languages relate (equal, one inside the other,
    incomparable) and a shortest trace accepted by one and not the other, in
    each direction. Exit code 0 when the languages are equal, 1 otherwise
    (like diff(1)).
    """

    def action() -> bool:
        a, b = _diff_operands(files, tasks, drop, syntax)
        s = ops.diff(a.dfa, b.dfa)
        atoms, _ = ops.align(a.dfa, b.dfa)
        width = max(len(a.label), len(b.label))
        for tag, side, n in (("A", a, s.states_a), ("B", b, s.states_b)):
            click.echo(f"{tag}  {side.label:<{width}}  {n:>3} states  {side.source or ''}".rstrip())
        relation = {
            "equal": "L(A) = L(B)",
            "a ⊂ b": "L(A) ⊂ L(B): B allows more",
            "b ⊂ a": "L(B) ⊂ L(A): A allows more",
            "incomparable": "incomparable: each allows something the other does not",
        }
        click.echo(relation[s.relation])
        click.echo(f"only A accepts: {_trace_or_none(s.only_a, atoms)}")
        click.echo(f"only B accepts: {_trace_or_none(s.only_b, atoms)}")
        return s.equivalent

    _run(action)


def _trace_or_none(trace: list[Letter] | None, atoms: tuple[str, ...]) -> str:
    if trace is None:
        return "(nothing)"
    return f"{format_trace(trace, atoms)}   (shortest, {len(trace)} step{'s' * (len(trace) != 1)})"


def _diff_operands(
    files: tuple[Path, ...], tasks: tuple[str, ...], drop: str | None, syntax: str | None
) -> tuple[Loaded, Loaded]:
    if len(files) > 2:
        raise click.UsageError("give one FILE (with two --task, or --drop) or two FILEs")
    if len(tasks) > 2:
        raise click.UsageError("give --task at most twice")
    if drop is not None:
        if len(files) != 1 or len(tasks) > 1:
            raise click.UsageError(
                "--drop compares one task with itself minus a conjunct: "
                "give one FILE and at most one --task"
            )
        a = load(files[0], tasks[0] if tasks else None, syntax=syntax)
        return a, _dropped(a, drop)
    if len(files) == 1:
        if len(tasks) != 2:
            raise click.UsageError(
                "with one FILE, name two tasks (--task A --task B) or use --drop"
            )
        return load(files[0], tasks[0], syntax=syntax), load(files[0], tasks[1], syntax=syntax)
    task_a = tasks[0] if tasks else None
    task_b = tasks[-1] if tasks else None
    return load(files[0], task_a, syntax=syntax), load(files[1], task_b, syntax=syntax)


def _dropped(a: Loaded, conjunct: str) -> Loaded:
    if a.task is None or a.path is None:
        raise SpecError("--drop edits a task of a .task file, not a saved DFA")
    from spec.edit import drop_conjunct
    from spec.parse import parse_file, read_text

    text = read_text(a.path.read_bytes(), str(a.path))
    tree = parse_file(text, str(a.path), syntax=a.task.syntax)  # the file's, or --syntax
    definitions = {d.name: d.formula for d in tree.definitions}
    which: str | int = int(conjunct) if conjunct.strip().isdigit() else conjunct
    edited = drop_conjunct(a.task, which, definitions=definitions)
    prefix = a.label.rsplit(":", 1)[0]
    return Loaded(
        edited.dfa,
        f"{prefix}:{edited.name}",
        edited.source,
        edited.letter,
        edited,
    )


main.add_command(demo)
main.add_command(experiment)
main.add_command(infer)


if __name__ == "__main__":  # pragma: no cover
    main()
