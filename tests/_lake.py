"""The 3×3 FrozenLake task the wrapper, recording, reward-wrapper and shaping tests share.

Cells are labelled by their map letter; one cell also holds the key. The task is "take
the key, then reach the goal, and never fall in a hole": DFA states 0 (no key yet),
1 (key), then success and the hole trap.
"""

from __future__ import annotations

from typing import Any

LAKE_TASK = """
exclusive atoms key goal hole
label "H" -> hole
label "G" -> goal
ignore "S", "F"
task key_then_goal = (!goal U key) & F goal & G !hole
"""
LAKE = ["SFF", "FHF", "FFG"]


def lake_task(text: str = LAKE_TASK, name: str = "key_then_goal") -> Any:
    """A task of the lake's task file (``text`` may add tasks to :data:`LAKE_TASK`)."""
    import spec

    return spec.loads(text)[name]


def lake_labels(desc: list[str] = LAKE, key: int | None = 1) -> list[frozenset[str]]:
    """Each cell's label: its map letter, with ``key`` on cell ``key`` (None: no key)."""
    cells = "".join(desc)
    return [frozenset({c, "key"} if s == key else {c}) for s, c in enumerate(cells)]
