"""Where a results file came from: the checkout's commit and the command that wrote it.

Every experiment that writes results (``todirl experiment fig6/fig7/transfer``,
``examples/sb3_doorkey.py``) records both, so that a number in the docs can be
traced to the code that produced it and rerun; a test compares the docs' tables
with those files.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
"""The checkout that holds the packages (when they are run from one)."""
SOURCES = ("automata", "spec", "irl", "gridworld", "transfer", "todirl", "examples")
"""The folders whose uncommitted edits can change a result (``+dirty``)."""


def source_commit() -> str | None:
    """The checkout's commit, with ``+dirty`` when tracked sources differ from it.

    Returns:
        40 hex digits (``+dirty`` appended when a tracked file under :data:`SOURCES`
        has uncommitted changes), or None where the packages are not at the top of a
        git checkout (an installed wheel, also one in a virtual environment inside
        another checkout) or git is missing.
    """

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True
        ).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != ROOT.resolve():
            return None  # an installed copy inside another checkout (a venv in it)
        head = git("rev-parse", "HEAD")
        # the working tree against HEAD: staged and unstaged edits both count (git still
        # lists paths through the index, so a file committed from another index reads dirty)
        dirty = git("diff", "--name-only", "HEAD", "--", *SOURCES)
    except (OSError, subprocess.CalledProcessError):
        return None
    return (head + ("+dirty" if dirty else "")) or None


def command_line() -> str:
    """This process's command line, quoted so that a shell runs it again."""
    return shlex.join(sys.argv)
