"""Every size the task language documents compiles; beyond the limits, a located error.

The reproducers of issue 14's first two families: inputs inside the documented
limits that used to end in "nested too deeply" (a RecursionError caught without
a position), and inputs whose cost grew quadratically or exponentially.
"""

from __future__ import annotations

import gc
import importlib
import os
import sys
import time
from functools import partial

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from automata.guards import holding_nodes
from automata.transitions import DiagramFull
from spec import ast, progression
from spec.errors import SpecError, StateLimitError, TaskSyntaxError
from spec.limits import MAX_FILE_BYTES, MAX_FORMULA_CHARS, MAX_NESTING
from spec.parse import parse_file
from spec.progression import Engine, TooManySuccessors
from tests.spec.strategies import ATOMS, formulas

compile_module = importlib.import_module("spec.compile")  # the module, not spec.compile

# ----------------------------------------------------------------------------- documented sizes


def test_a_thousand_repetitions_compile_and_count_exactly():
    task = spec.compile("{a{1000}}")
    dfa = task.dfa
    assert dfa.num_states == 1002  # a count of 0..1000 a's, plus the trap
    assert dfa.accepts([{"a"}] * 1000)
    assert not dfa.accepts([{"a"}] * 999)
    assert not dfa.accepts([{"a"}] * 1001)
    assert all(isinstance(d, str) and d for d in dfa.descriptions)


def test_bounded_repetition_up_to_the_bound():
    dfa = spec.compile("{a{0,328}}").dfa
    assert dfa.accepts([{"a"}] * 328) and dfa.accepts([{"a"}])
    assert not dfa.accepts([{"a"}] * 329)
    assert not dfa.accepts([set()])


def test_a_flat_conjunction_of_497_atoms():
    names = [f"p{i}" for i in range(497)]
    dfa = spec.compile(" & ".join(names)).dfa
    assert dfa.num_states == 3
    assert dfa.accepts([set(names)])
    assert not dfa.accepts([set(names[1:])])  # one atom missing


def test_next_nested_327_times():
    dfa = spec.compile("X " * 327 + "a").dfa
    assert dfa.accepts([set()] * 327 + [{"a"}])
    assert not dfa.accepts([set()] * 328)
    assert not dfa.accepts([set()] * 326 + [{"a"}])


def test_a_thousand_exclusive_atoms():
    names = " ".join(f"p{i}" for i in range(1000))
    tasks = spec.loads(f"exclusive atoms {names}\ntask t = F p0 & F p999")
    dfa = tasks["t"].dfa
    assert dfa.num_states == 4  # neither seen (initial), p0 seen, p999 seen, both
    assert dfa.accepts([{"p999"}, {"p5"}, {"p0"}])
    assert not dfa.accepts([{"p999"}, {"p5"}])


def test_the_deepest_allowed_nesting_compiles():
    # MAX_NESTING levels of the parse tree: X operators inside one another
    formula = "X " * (MAX_NESTING - 1) + "a"
    dfa = spec.compile(formula).dfa
    assert dfa.accepts([set()] * (MAX_NESTING - 1) + [{"a"}])
    # in a file too: the file and its statement are not levels of the formula
    assert spec.loads(f"task t = {formula}")["t"].dfa.edges == dfa.edges


def test_printing_a_deep_tree_does_not_recurse_out() -> None:
    node: ast.Formula = ast.Atom("a")
    for _ in range(5_000):
        node = ast.Next(node)
    text = ast.to_string(node)
    assert text == "X " * 5_000 + "a"
    assert ast.atoms_of(node) == ("a",)
    assert not ast.is_propositional(node)


# ----------------------------------------------------------------------------- beyond the limits


def test_nesting_beyond_the_limit_is_a_located_error():
    text = "atoms a\ntask t = " + "X " * (MAX_NESTING + 5) + "a\n"
    with pytest.raises(TaskSyntaxError) as info:
        spec.loads(text, file="deep.task")
    err = info.value
    assert "nested too deeply" in err.message and str(MAX_NESTING) in err.message
    assert (err.file, err.line) == ("deep.task", 2)
    assert err.column is not None and err.column > 1


def test_a_chain_word_counts_one_level_per_letter():
    with pytest.raises(TaskSyntaxError, match="nested too deeply"):
        spec.parse("X" * (MAX_NESTING + 10) + " a")


def test_a_long_chain_of_or_is_refused_before_parsing(monkeypatch):
    formula = " | ".join(["a"] * 250_000)  # about 1 MB

    def no_parser(*args):
        raise AssertionError("a formula over the limit reached the parser")

    monkeypatch.setattr(importlib.import_module("spec.parse"), "_build_parser", no_parser)
    with pytest.raises(SpecError, match="too long") as info:
        spec.compile(formula)
    assert str(MAX_FORMULA_CHARS) in info.value.message


def test_a_long_formula_in_a_file_is_refused_before_parsing(monkeypatch):
    # 9 s of Lark before the nesting check refused it; now one scan of the text
    formula = " | ".join(["a"] * 250_000)  # about 1 MB
    text = f"atoms a  # {'task ' * 30_000}\nlet b = a\n  task t = {formula}\ntask u = a\n"

    def no_parser(*args):
        raise AssertionError("a statement over the limit reached the parser")

    with monkeypatch.context() as patch:
        patch.setattr(importlib.import_module("spec.parse"), "_build_parser", no_parser)
        with pytest.raises(SpecError, match="task statement is too long") as info:
            spec.loads(text, file="big.task")
        with pytest.raises(SpecError, match="let statement is too long") as let_info:
            spec.loads(f"let d = {formula}\ntask t = d")
    err = info.value
    assert (err.file, err.line, err.column) == ("big.task", 3, 3)
    assert str(MAX_FORMULA_CHARS) in err.message and "MAX_FORMULA_CHARS" in err.message
    assert err.source_line is not None and err.source_line.startswith("  task t = a | a")
    assert let_info.value.line == 1


@pytest.mark.slow
def test_statements_are_measured_one_by_one_comments_and_strings_aside():
    # many statements, a long comment inside one, keywords inside strings and comments:
    # together far over the limit, each under it
    comment = "# " + "task let " * (MAX_FORMULA_CHARS // 9 + 10)
    many = "".join(f"task t{i} = F a{i % 7}\n" for i in range(MAX_FORMULA_CHARS // 12))
    atoms = 'atoms a0 a1 a2 a3 a4 a5 a6 "task let"'
    text = f'{atoms}\ntask long = F a0 {comment}\n & F "task let"\n{many}'
    assert len(text) > 2 * MAX_FORMULA_CHARS
    tasks = spec.loads(text)
    assert tasks["long"].dfa.accepts([{"a0"}, {"task let"}])
    assert not tasks["long"].dfa.accepts([{"a0"}])
    # just over the limit: refused; just under: read
    statement = "task t = F a" + " " * (MAX_FORMULA_CHARS - 12)
    assert len(statement) == MAX_FORMULA_CHARS
    assert spec.loads(statement)["t"].atoms == ("a",)
    with pytest.raises(SpecError, match="too long"):
        spec.loads(statement + " ")


def test_a_chain_of_or_in_a_file_is_nested_too_deeply_with_its_line():
    text = "task t = " + " | ".join(["a"] * (MAX_NESTING + 100))
    with pytest.raises(TaskSyntaxError, match="nested too deeply") as info:
        spec.loads(text)
    assert info.value.line == 1


def test_a_file_too_large_is_refused_before_parsing():
    text = "task t = a\n" + "#" * MAX_FILE_BYTES
    with pytest.raises(SpecError, match="too large"):
        spec.loads(text)


# ----------------------------------------------------------------------------- linear time


def _cpu_seconds(work, repeat: int = 3) -> float:
    """The least CPU time of ``repeat`` runs of ``work()`` (CPU, not wall: other load
    on the machine does not count), each after a collection and without the cyclic
    collector (whose passes cost with the heap the other tests left, not with the
    work)."""
    times = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            start = time.process_time()
            work()
            times.append(time.process_time() - start)
        finally:
            gc.enable()
    return min(times)


def test_shared_definitions_cost_their_size_not_their_unfolding():
    # d0 unfolds to 2^depth atoms; walked as a tree this took minutes at depth 24. The
    # cost of depth 24 over depth 12 is 2 if it is linear in the definitions, 2^12 if in
    # the unfolding: the bound 16 sits far from both
    def text(depth: int, body: str) -> str:
        lines = "".join(f"let d{i} = d{i + 1} & d{i + 1}\n" for i in range(depth))
        return f"{lines}let d{depth} = a\ntask t = {body}\n"

    for body in ("F d0", "{d0}"):
        tasks = spec.loads(text(24, body))
        assert tasks["t"].atoms == ("a",)
        assert tasks["t"].dfa.accepts([{"a"}])
        assert not tasks["t"].dfa.accepts([set()])
        small, large = (_cpu_seconds(partial(spec.loads, text(d, body))) for d in (12, 24))
        assert large < 16 * small, (body, small, large)
    tree = spec.parse_file(text(24, "d0")).tasks[0].formula
    assert ast.atoms_of(tree) == ("a",)
    assert ast.is_propositional(tree)
    assert ast.tree_size(tree) == 2**25 - 1


@pytest.mark.slow
def test_ten_thousand_tasks_parse_in_linear_time():
    # 10x the tasks costs 10x if linear, 100x if quadratic (the scans that took 17-27 s
    # at 10 000 tasks): the bound 32 is about the geometric middle, 3x from either. The
    # least of 3 runs each, the collector paused: at 4x with a bound of 8, CI measured
    # 0.20 / 1.78 s and 0.23 / 1.92 s where quiet runs give 0.35 / 1.45 s
    def text(n: int) -> str:
        return "atoms a\n" + "".join(f"task t{i} = a\n" for i in range(n))

    small, large = (_cpu_seconds(partial(parse_file, text(n))) for n in (1_000, 10_000))
    assert large < 32 * small, (small, large)
    text = text(10_000)
    tree = parse_file(text)
    assert len(tree.tasks) == 10_000
    with pytest.raises(spec.SpecError, match="task 't3' is defined twice") as info:
        parse_file(text + "task t3 = a\n")
    assert info.value.line == 10_002


# ----------------------------------------------------------------------------- options


def test_max_states_none_means_no_limit():
    task = spec.compile("F a", max_states=None)
    assert task.dfa.num_states == 2
    with pytest.raises(spec.SpecError, match="max_states"):
        spec.compile("F a", max_states=0)
    with pytest.raises(spec.SpecError, match="max_states"):
        spec.compile("F a", max_states=2.5)  # type: ignore[arg-type]
    with pytest.raises(spec.SpecError, match="more than 2 states"):
        spec.compile("F a & F b", max_states=2)


def test_atoms_of_the_wrong_type_is_a_spec_error():
    with pytest.raises(spec.SpecError, match="atoms must be"):
        spec.compile("F a", atoms=5)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- files


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.task"
    os.mkfifo(fifo)
    with pytest.raises(SpecError, match=r"not a regular file \(a FIFO\)") as info:
        spec.load(fifo)
    assert info.value.file == str(fifo)


def test_a_device_and_a_directory_are_refused(tmp_path):
    with pytest.raises(SpecError, match="a device"):
        spec.load("/dev/zero")
    with pytest.raises(SpecError, match="a directory"):
        spec.load(tmp_path)


def test_a_file_over_the_size_limit_is_refused(tmp_path):
    big = tmp_path / "big.task"
    big.write_bytes(b"task t = a\n" + b" " * MAX_FILE_BYTES)
    with pytest.raises(SpecError, match="too large"):
        spec.load(big)


def test_progress_is_reported_while_a_large_automaton_is_explored() -> None:
    reports: list[tuple[str, int, int]] = []
    task = spec.compile("X " * 1_999 + "a", name="long", progress=lambda *r: reports.append(r))
    assert task.dfa.num_states == 2_002
    assert [r[:2] for r in reports] == [("long", 1_000), ("long", 2_000)]
    assert all(found > explored for _, explored, found in reports)
    seen: list[str] = []
    spec.loads("task t = " + "X " * 1_500 + "a", progress=lambda name, *_: seen.append(name))
    assert seen == ["t"]


def test_the_state_limit_error_says_how_far_it_got_and_estimates_the_rest():
    # exclusive F a & F b & F c & F d: level k holds the C(4, k) sets of atoms seen. At 8
    # states: levels 1, 4 found (x4 a level), so 1 + 4 + 4·4 + 4·16 + 4·64 = 341 by level 4
    with pytest.raises(spec.SpecError) as info:
        spec.compile("F a & F b & F c & F d", exclusive=True, max_states=8)
    assert info.value.message.startswith("the automaton has more than 8 states (")
    assert "breadth-first level 1 holds 4 (x4.00 a level over the last 1)" in info.value.message
    assert "about 341 states by level 4" in info.value.message
    # a chain grows with its depth only: x1.00, and the estimate is the states so far + 3
    with pytest.raises(
        spec.SpecError,
        match=r"x1\.00 a level over the last 3\): at that rate "
        r"about 1003 states by level 1002",
    ):
        spec.compile("X " * 1_500 + "a", max_states=1_000)
    with pytest.raises(spec.SpecError, match="the initial state alone has more than 50 successors"):
        spec.compile("F a & F b & F c & F d & F e & F f", max_states=50)


def _conjunction_of_eventualities(n: int) -> str:
    return " & ".join(f"F p{i}" for i in range(n))


@pytest.mark.parametrize("n", [12, 18, 24])
def test_the_state_limit_speaks_before_all_successors_of_a_state_are_computed(
    monkeypatch: pytest.MonkeyPatch, n: int
) -> None:
    # F p0 & … & F p(n-1): the initial state has 2^n successors. The cap is checked while
    # its partition is built (in that of F p1 & … & F p(n-1) already), so the guard
    # conjunctions spent stay a small multiple of the cap, whatever n: it used to be
    # all 2^n, and more for their sub-partitions (n = 18: seconds; n = 24: minutes).
    calls = [0]
    real = progression.node_and

    def counting(u: int, v: int) -> int:
        calls[0] += 1
        return real(u, v)

    monkeypatch.setattr(progression, "node_and", counting)
    with pytest.raises(StateLimitError, match="initial state alone has more than 1000 successors"):
        spec.compile(_conjunction_of_eventualities(n), max_states=1_000)
    assert calls[0] <= 8 * 1_000
    # the same formula under a cap it fits, explored by partitions (the shared diagram
    # off): the count is not bounded by the cap, an edge per (state, successor)
    calls[0] = 0
    monkeypatch.setattr(compile_module, "_explore_shared", _no_shared_diagram)
    assert spec.compile(_conjunction_of_eventualities(10), max_states=1_024).dfa.num_states == 1024
    assert calls[0] > 3**10  # sum of 2^|S| over subsets S


def _no_shared_diagram(*args: object, **kwargs: object) -> None:
    raise DiagramFull(0)


def _expanded(formula: ast.Formula, successor: int | None, limit: int) -> int | None:
    """How many successors a fresh engine finds for the initial state of ``formula``
    (``successor`` None) or for its successor number ``successor``, under ``limit``:
    None when it raises TooManySuccessors. Caps only that last expansion."""
    engine = Engine(ATOMS)
    engine.care = engine.invariants()
    u = engine.canon((engine.bdd(engine.formula(formula)) << 1) | 1) >> 1
    if successor is not None:
        u = engine.psym(u)[successor][0] >> 1
    engine.successor_limit = limit
    try:
        return len(engine.psym(u))
    except TooManySuccessors:
        return None


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(formulas(), st.integers(min_value=1, max_value=6))
def test_a_state_raises_too_many_successors_iff_it_has_more_than_the_limit(
    formula: ast.Formula, limit: int
) -> None:
    # the check inside the partitions may only speak where the whole partition is larger
    with holding_nodes():
        count = _expanded(formula, None, sys.maxsize)
        assert count is not None
        for successor in [None, *range(count)]:
            size = _expanded(formula, successor, sys.maxsize)
            assert size is not None
            assert _expanded(formula, successor, limit) == (size if size <= limit else None)
