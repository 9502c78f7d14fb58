"""The grid-world's tasks: compiled from the task file, and a hand-built reference DFA.

The task file ``examples/tasks/temporal_gridworld.task`` (engineer A's) holds
``complete`` — "reach O1, O2 and O3 in this order and never reach OB", the
seed's 5-state DFA of Table 3 — and ``incomplete``, the same without "never OB"
(4 states; an obstacle does not move the DFA). :func:`reference_dfa` writes the
same automata down by hand, as an independent check of the compiler (never as a
stand-in for it: a task file that is missing or does not compile is an error).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

ATOMS: tuple[str, ...] = ("O1", "O2", "O3", "OB")
TASK_FILE: Path = (
    Path(__file__).resolve().parents[1] / "examples" / "tasks" / "temporal_gridworld.task"
)
TASK_NAMES: tuple[str, ...] = ("complete", "incomplete")


def reference_dfa(*, complete: bool = True) -> Any:
    """The seed's task DFA (Table 3), written by hand.

    States: q0 (nothing yet), q1 (O1 reached), q2 (O1 then O2), q3 (accepting,
    absorbing) and, for the complete task, qf (an obstacle was reached; a trap).
    An object out of order leaves the state unchanged. In the incomplete DFA an
    obstacle leaves the state unchanged too.

    Args:
        complete: include "never reach OB" (5 states) or not (4 states).

    Returns:
        An ``automata.dfa.DFA`` over the exclusive atoms O1, O2, O3, OB.
    """
    from automata.dfa import DFA

    ob = 4 if complete else None
    rows: list[dict[Any, int]] = []
    for q, target in enumerate(("O1", "O2", "O3")):
        row: dict[Any, int] = {target: q + 1, "else": q}
        if ob is not None:
            row["OB"] = ob
        rows.append(row)
    rows.append({"else": 3})
    descriptions = ["none of O1, O2, O3 reached", "O1 reached", "O1 then O2 reached", "done"]
    if complete:
        rows.append({"else": 4})
        descriptions.append("an obstacle was reached (failure)")
    return DFA.from_table(
        rows, accepting=[3], atoms=ATOMS, exclusive=True, descriptions=descriptions
    )


def load_tasks(path: Path | str | None = None) -> dict[str, Any]:
    """Compile the grid-world task file: ``{"complete": Task, "incomplete": Task}``.

    Args:
        path: the task file (default :data:`TASK_FILE`).

    Raises:
        FileNotFoundError: the file does not exist.
        KeyError: the file lacks the ``complete`` or ``incomplete`` task.
        spec.SpecError: the file does not compile.
    """
    import spec

    path = Path(path) if path is not None else TASK_FILE
    if not path.exists():
        raise FileNotFoundError(f"the grid-world task file {path} does not exist")
    tasks = spec.load(path)
    missing = [name for name in TASK_NAMES if name not in tasks]
    if missing:
        raise KeyError(f"{path} lacks the task(s) {', '.join(missing)}; it has {sorted(tasks)}")
    return {name: tasks[name] for name in TASK_NAMES}


def gridworld_tasks() -> dict[str, Any]:
    """The tasks the experiments use, compiled from :data:`TASK_FILE`.

    There is no fallback: a missing file, a file that does not compile or a
    ``spec`` that does not import raises (see :func:`load_tasks`), so that an
    experiment never runs silently on other automata than the file's.
    """
    return load_tasks()
