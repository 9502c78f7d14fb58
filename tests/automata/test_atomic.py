"""Every save is atomic and cleans up after a killed one (automata.atomic).

A save killed with SIGKILL while it writes leaves its temporary file
``.NAME.XXXXXXXX.tmp`` beside the target; the next save of that target removes
it, and touches nothing else: not the user's files, not other targets'
temporaries, not a temporary that a live save holds locked (issue 14).
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from automata.atomic import atomic_writer, remove_stale_temporaries, write_atomic

fcntl = pytest.importorskip("fcntl")  # without advisory locks nothing is removed

ROOT = Path(__file__).resolve().parents[2]  # the repository root: the packages importable

# Each child builds a small object and saves it to argv[1] with the writer stuck
# half-way: it prints "writing" once half a file is on disk, then waits to be killed.
STUCK = """
import sys, time
import numpy as np
def stuck(handle, *args, **kwargs):
    handle.write(b"half an archive"); handle.flush()
    print("writing", flush=True); time.sleep(60)
np.savez_compressed = stuck
"""
SAVES = {
    "demonstrations": STUCK
    + "from irl.demos import Demonstrations\n"
    + "Demonstrations(([0, 1],), ([0, 0],), ([1],)).save(sys.argv[1])\n",
    "mdp": STUCK
    + "from automata.mdp import FiniteMDP\n"
    + "FiniteMDP.from_sparse(1, 1, [0], [0], [0], [1.0], [1.0], [frozenset()]).save(sys.argv[1])\n",
    "checkpoint": """
import sys, time, torch
def stuck(obj, handle):
    handle.write(b"half a checkpoint"); handle.flush()
    print("writing", flush=True); time.sleep(60)
torch.save = stuck
from irl.checkpoint import save_checkpoint
save_checkpoint(sys.argv[1], kind="TODIRL", config={}, state_dict={})
""",
}


def _kill_midway(script: str, target: Path) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", script, str(target)], stdout=subprocess.PIPE, text=True, cwd=ROOT
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "writing"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()


def _save_again(kind: str, target: Path) -> None:
    if kind == "demonstrations":
        import numpy as np

        from irl.demos import Demonstrations

        Demonstrations((np.array([0, 1]),), (np.array([0, 0]),), (np.array([1]),)).save(target)
        assert Demonstrations.load(target).actions[0].tolist() == [1]
    elif kind == "mdp":
        from automata.mdp import FiniteMDP

        mdp = FiniteMDP.from_sparse(1, 1, [0], [0], [0], [1.0], [1.0], [frozenset()])
        mdp.save(target)
        assert FiniteMDP.load(target).num_states == 1
    else:
        from irl.checkpoint import load_checkpoint, save_checkpoint

        save_checkpoint(target, kind="TODIRL", config={"a": 1}, state_dict={})
        assert load_checkpoint(target, kind="TODIRL")[0] == {"a": 1}


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(SAVES))
def test_a_save_killed_midway_is_cleaned_up_by_the_next(tmp_path, kind):
    target = tmp_path / "out.npz"
    users = {  # the user's files beside it, some with names close to a temporary's
        "keep.txt": b"mine",
        ".out.npz.notours": b"mine",
        "out.npz.tmp": b"mine",
        ".other.npz.abcd1234.tmp": b"another target's",
    }
    for name, data in users.items():
        (tmp_path / name).write_bytes(data)
    _kill_midway(SAVES[kind], target)
    left = sorted(p.name for p in tmp_path.iterdir() if p.name not in users)
    assert len(left) == 1 and left[0].startswith(".out.npz.") and left[0].endswith(".tmp")
    assert not target.exists()  # the half-written file never took the target's name
    _save_again(kind, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*users, "out.npz"])
    assert all((tmp_path / name).read_bytes() == data for name, data in users.items())


def test_a_temporary_being_written_is_kept_and_a_dead_one_removed(tmp_path):
    target = tmp_path / "f.bin"
    dead = tmp_path / ".f.bin.ab1_cd2e.tmp"
    live = tmp_path / ".f.bin.zz9zz9zz.tmp"
    dead.write_bytes(b"partial")
    live.write_bytes(b"partial")
    with open(live, "rb") as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX)  # another process's save, still writing
        write_atomic(target, b"new")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, "f.bin"])
    assert target.read_bytes() == b"new"
    assert remove_stale_temporaries(target) == [live]  # its lock is gone now


def test_a_write_holds_its_temporary_locked_until_it_is_in_place(tmp_path):
    target = tmp_path / "f.bin"
    with atomic_writer(target) as handle:
        handle.write(b"half")
        (temporary,) = tmp_path.iterdir()
        assert remove_stale_temporaries(target) == []  # locked by this write: kept
        assert temporary.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]
    assert target.read_bytes() == b"half"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="disk full"), atomic_writer(target) as handle:
        handle.write(b"new, half")
        raise RuntimeError("disk full")
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]
    assert target.read_bytes() == b"old"
