"""The ``todirl`` command line through a subprocess: outputs, error paths and exit codes."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from automata import formats, ops
from automata.dfa import DFA
from automata.guards import Guard
from automata.render import to_dot
from todirl.cli import main
from todirl.traces import parse_trace

ROOT = Path(__file__).parents[2]
TODIRL = Path(sys.executable).parent / "todirl"
HAS_DOT = shutil.which("dot") is not None
ATOMS = ("O1", "O2", "O3", "OB")
O1, O2, O3, OB = (Guard.atom(a) for a in ATOMS)


def seed(never_ob: bool = True) -> DFA:
    """The seed's task; without ``never_ob`` OB is ignored (the "incomplete" task)."""
    if not never_ob:
        return DFA.from_table(
            [{O1: 1, "else": 0}, {O2: 2, "else": 1}, {O3: 3, "else": 2}, {"else": 3}],
            [3],
            ATOMS,
            exclusive=True,
        )
    return DFA.from_table(
        [
            {O1: 1, OB: 4, "else": 0},
            {O2: 2, OB: 4, "else": 1},
            {O3: 3, OB: 4, "else": 2},
            {OB: 4, "else": 3},
            {"else": 4},
        ],
        [3],
        ATOMS,
        exclusive=True,
    )


def todirl(
    *args: str | Path, env: dict[str, str] | None = None, real: bool = False
) -> subprocess.CompletedProcess:
    """Run ``todirl ARGS``: as a real subprocess (``real=True``) or in-process with click's runner.

    Both give ``returncode``, ``stdout`` and ``stderr``; a handful of tests use the
    real console script, the others the runner (a subprocess costs ~0.5 s to start).
    """
    if real:
        if not TODIRL.exists():
            pytest.skip("the todirl console script is not installed in this environment")
        return subprocess.run(
            [str(TODIRL), *map(str, args)],
            capture_output=True,
            text=True,
            timeout=60,
            env=env,
            cwd=ROOT,
        )
    result = CliRunner().invoke(main, [str(a) for a in args], env=env, catch_exceptions=False)
    return subprocess.CompletedProcess(args, result.exit_code, result.stdout, result.stderr)


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    out = {
        "complete.json": tmp_path / "complete.json",
        "complete.hoa": tmp_path / "complete.hoa",
        "incomplete.json": tmp_path / "incomplete.json",
    }
    formats.save(seed(), out["complete.json"])
    formats.save(seed(), out["complete.hoa"])
    formats.save(seed(never_ob=False), out["incomplete.json"])
    return out


def test_compile_prints_a_summary_and_converts(files: dict[str, Path], tmp_path: Path) -> None:
    hoa, dot = tmp_path / "out" / "c.hoa", tmp_path / "c.dot"
    r = todirl("compile", files["complete.json"], "-o", hoa)
    assert r.returncode == 0, r.stderr
    assert "atoms     O1 O2 O3 OB (exclusive" in r.stdout
    assert "states    5" in r.stdout
    assert "accepting q3" in r.stdout and "traps     q4" in r.stdout
    assert "edges     12" in r.stdout
    assert formats.load(hoa) == seed()
    r = todirl("compile", hoa, "-o", dot, "--hide-traps")
    assert r.returncode == 0, r.stderr
    text = dot.read_text()
    assert "q4" not in text and "start -> q0;" in text


@pytest.mark.skipif(not HAS_DOT, reason="graphviz's dot is not installed")
def test_compile_draws_pictures(files: dict[str, Path], tmp_path: Path) -> None:
    png = tmp_path / "c.png"
    r = todirl("compile", files["complete.json"], "-o", png, "--descriptions")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert f"wrote     {png}" in r.stdout


def test_compile_without_dot_says_how_to_install_and_writes_the_dot(
    files: dict[str, Path], tmp_path: Path
) -> None:
    env = {**os.environ, "PATH": str(tmp_path / "nothing-here")}
    r = todirl("compile", files["complete.json"], "-o", tmp_path / "c.svg", env=env, real=True)
    assert r.returncode == 2
    assert "install graphviz" in r.stderr
    assert (tmp_path / "c.dot").read_text().startswith('digraph "dfa"')
    assert not (tmp_path / "c.svg").exists()


def test_compile_error_paths(files: dict[str, Path], tmp_path: Path) -> None:
    r = todirl("compile", files["complete.json"], "-o", tmp_path / "c.gif")
    assert r.returncode == 2 and "unknown output format '.gif'" in r.stderr
    r = todirl("compile", tmp_path / "missing.task", real=True)
    assert r.returncode == 2 and "does not exist" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "todirl-dfa", "version": 1, "atoms": ["a"]}')
    r = todirl("compile", bad)
    assert r.returncode == 2 and "missing field 'exclusive'" in r.stderr
    assert "Traceback" not in r.stderr
    r = todirl("compile", files["complete.json"], "--task", "complete")
    assert r.returncode == 2 and "--task names a task of a .task file" in r.stderr


def test_check_accepts_rejects_and_shows_the_states(files: dict[str, Path]) -> None:
    r = todirl("check", files["complete.hoa"], "--trace", "O1; {}; O2; O3", real=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("accepted")
    assert [line.split()[-1] for line in r.stdout.splitlines()[3:]] == [
        "q1",
        "q1",
        "q2",
        "(accepting)",
    ]
    r = todirl("check", files["complete.hoa"], "--trace", "O1; OB; O2; O3", real=True)
    assert r.returncode == 1, r.stderr
    assert r.stdout.startswith("rejected") and "q4 (trap: can never accept)" in r.stdout


@pytest.mark.parametrize(
    ("trace", "words"),
    [
        ("O1; O5", "step 2 (O5): unknown atom(s) ['O5']"),
        ("O1 & O2", "exclusive"),
        ("", "the trace is empty"),
        ("O1; O-2", "'O-2' is not an atom name"),
    ],
    ids=["unknown-atom", "two-atoms", "empty", "bad-name"],
)
def test_check_bad_traces_exit_2(files: dict[str, Path], trace: str, words: str) -> None:
    r = todirl("check", files["complete.json"], "--trace", trace, real=trace == "")
    assert r.returncode == 2
    assert words in r.stderr


def test_equiv_and_diff(files: dict[str, Path]) -> None:
    r = todirl("equiv", files["complete.json"], files["complete.hoa"])
    assert r.returncode == 0 and r.stdout.startswith("equivalent")
    r = todirl("equiv", files["complete.json"], files["incomplete.json"], real=True)
    assert r.returncode == 1
    assert "incomplete.json accepts and" in r.stdout
    printed = r.stdout.splitlines()[1].strip()
    trace = parse_trace(printed)
    # the printed trace really tells them apart, and no shorter one does
    assert seed(never_ob=False).accepts(trace) and not seed().accepts(trace)
    assert len(trace) == len(ops.equivalent(seed(), seed(never_ob=False)) or [])
    r = todirl("diff", files["complete.json"], files["incomplete.json"])
    assert r.returncode == 1
    assert r.stdout.startswith("A  ") and "  5 states" in r.stdout and "  4 states" in r.stdout
    assert "L(A) ⊂ L(B)" in r.stdout
    assert "only A accepts: (nothing)" in r.stdout
    r = todirl("diff", files["complete.json"], files["complete.hoa"])
    assert r.returncode == 0 and "L(A) = L(B)" in r.stdout


def test_diff_usage_errors(files: dict[str, Path]) -> None:
    r = todirl("diff", files["complete.json"])
    assert r.returncode == 2 and "name two tasks" in r.stderr
    r = todirl("diff", files["complete.json"], "--drop", "G !OB")
    assert r.returncode == 2 and "not a saved DFA" in r.stderr


@pytest.mark.parametrize("command", ["compile", "check", "equiv", "diff"])
def test_help_is_a_manual_page(command: str) -> None:
    r = todirl(command, "--help", real=command == "compile")
    assert r.returncode == 0
    assert "Examples" in r.stdout or "todirl diff" in r.stdout
    assert f"todirl {command}" in r.stdout


def test_the_cli_does_not_import_torch_or_networkx_at_start_up() -> None:
    code = (
        "import sys, todirl.cli; bad = [m for m in ('torch', 'networkx', 'irl', 'gridworld')"
        " if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_demo_and_experiment_are_registered() -> None:
    from todirl.cli import main

    assert {"compile", "check", "equiv", "diff", "demo", "experiment"} <= set(main.commands)


def test_dot_golden_is_what_compile_writes(files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "g.dot"
    r = todirl("compile", files["complete.json"], "-o", out)
    assert r.returncode == 0
    assert out.read_text() == to_dot(seed(), title=str(files["complete.json"]))


TASKS = """\
exclusive atoms O1 O2 O3 OB
let safe = G !OB
task complete = F(O1 & F(O2 & F O3)) & safe
task incomplete = F(O1 & F(O2 & F O3))
label lava -> OB
"""


@pytest.fixture
def task_file(tmp_path: Path) -> Path:
    path = tmp_path / "grid.task"
    path.write_text(TASKS)
    return path


def test_task_files_compile_check_and_name_errors(task_file: Path, tmp_path: Path) -> None:
    r = todirl("compile", task_file, "--task", "complete", "-o", tmp_path / "c.json")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("task grid.task:complete: F(O1 & F(O2 & F O3)) & safe")
    assert ops.equivalent(formats.load(tmp_path / "c.json"), seed()) is None
    r = todirl("check", task_file, "-t", "complete", "--trace", "O1; lava; O2; O3")
    assert r.returncode == 1 and "OB" in r.stdout  # the MDP label 'lava' is the atom OB
    r = todirl("compile", task_file, "-t", "incomplete", "--descriptions")
    listed = [line.split()[0] for line in r.stdout.splitlines() if line.startswith("  q")]
    assert listed == ["q0", "q1", "q2", "q3"]
    assert "(accepting)   true" in r.stdout and "(initial)" in r.stdout
    r = todirl("compile", task_file)
    assert r.returncode == 2 and "2 tasks (complete, incomplete)" in r.stderr
    r = todirl("compile", task_file, "-t", "nope")
    assert r.returncode == 2 and "no task 'nope'" in r.stderr
    bad = tmp_path / "bad.task"
    bad.write_text("atoms a\ntask t = F a &\n")
    r = todirl("compile", bad, real=True)
    assert r.returncode == 2 and "line 2" in r.stderr and "^" in r.stderr
    assert "Traceback" not in r.stderr


def test_diff_two_tasks_and_drop_agree(task_file: Path) -> None:
    r = todirl("diff", task_file, "--task", "complete", "--task", "incomplete")
    assert r.returncode == 1
    assert "L(A) ⊂ L(B)" in r.stdout and "only A accepts: (nothing)" in r.stdout
    witness = r.stdout.split("only B accepts: ")[1].split("   (")[0]
    trace = parse_trace(witness)
    assert seed(never_ob=False).accepts(trace) and not seed().accepts(trace)
    r2 = todirl("diff", task_file, "--task", "complete", "--drop", "G !OB")
    assert r2.returncode == 1
    assert "complete without G !OB" in r2.stdout and "  4 states" in r2.stdout
    assert r2.stdout.splitlines()[2:] == r.stdout.splitlines()[2:]
    r = todirl("equiv", task_file, task_file, "--task-a", "incomplete", "--task-b", "complete")
    assert r.returncode == 1 and "grid.task:incomplete accepts" in r.stdout


def test_diff_drop_a_let_definition_on_the_seed_task_file() -> None:
    path = ROOT / "examples" / "tasks" / "temporal_gridworld.task"
    r = todirl("diff", path, "--task", "complete_lenient", "--drop", "safe")
    assert r.returncode == 1, r.stderr
    lines = r.stdout.splitlines()
    assert "complete_lenient without safe" in lines[1] and "F (O1 & F (O2 & F O3))" in lines[1]
    assert "  4 states" in lines[1]
    r = todirl("equiv", path, path, "--task-a", "incomplete", "--task-b", "complete_lenient")
    assert r.returncode == 1
    r = todirl("diff", path, "--task", "complete", "--drop", "G O1")
    assert r.returncode == 2 and "does not occur" in r.stderr
