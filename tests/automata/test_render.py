"""DOT text (golden for the seed's task), pictures through ``dot``, and the missing-``dot`` path."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from automata.dfa import DFA
from automata.guards import Guard
from automata.render import DotNotFoundError, edge_labels, render, to_dot

DATA = Path(__file__).parent / "data"
HAS_DOT = shutil.which("dot") is not None
ATOMS = ("O1", "O2", "O3", "OB")
O1, O2, O3, OB = (Guard.atom(a) for a in ATOMS)
DESCRIPTIONS = (
    "F(O1 & F(O2 & F O3)) & G !OB",
    "F(O2 & F O3) & G !OB",
    "F O3 & G !OB",
    "G !OB",
    "false",
)


def seed_dfa() -> DFA:
    """The seed's task (Table 3): O1, O2, O3 in this order, never OB; q4 is the failure trap."""
    return DFA.from_table(
        [
            {O1: 1, OB: 4, "else": 0},  # q0: nothing reached yet
            {O2: 2, OB: 4, "else": 1},  # q1: O1 reached
            {O3: 3, OB: 4, "else": 2},  # q2: O1, O2 reached
            {OB: 4, "else": 3},  # q3: done (stays done unless OB)
            {"else": 4},  # q4: OB touched
        ],
        [3],
        ATOMS,
        exclusive=True,
        descriptions=DESCRIPTIONS,
    )


def edges_of(dot: str) -> dict[tuple[str, str], str]:
    return {(m[1], m[2]): m[3] for m in re.finditer(r'(\w+) -> (\w+) \[label="([^"]*)"', dot)}


def test_golden_dot_for_the_seed_task() -> None:
    assert to_dot(seed_dfa()) == (DATA / "seed_complete.dot").read_text()


def test_golden_dot_for_the_compiled_seed_task() -> None:
    spec = pytest.importorskip("spec")
    path = Path(__file__).parents[2] / "examples" / "tasks" / "temporal_gridworld.task"
    tasks = spec.load(path)
    assert to_dot(tasks["complete"].dfa) == (DATA / "temporal_gridworld_complete.dot").read_text()
    # seed_dfa() is "F(O1 & F(O2 & F O3)) & G !OB" (early O2/O3 ignored, OB fails even
    # after winning): the compiler and the hand-written table agree on it ...
    from automata.ops import equivalent

    plain = spec.compile("F(O1 & F(O2 & F O3)) & G !OB", atoms=ATOMS, exclusive=True)
    assert equivalent(plain.dfa, seed_dfa()) is None
    # ... and the file's Table-3 reading differs from it: O2 before O1 fails there
    early = ["O2", "O1", "O2", "O3"]
    assert seed_dfa().accepts(early) and not tasks["complete"].dfa.accepts(early)
    assert equivalent(tasks["complete"].dfa, seed_dfa()) is not None


def test_dot_structure() -> None:
    dot = to_dot(seed_dfa())
    assert "start -> q0;" in dot
    assert re.search(r"q3 \[[^\]]*shape=doublecircle", dot)
    assert not re.search(r"q[0124] \[[^\]]*doublecircle", dot)
    assert re.search(r'q4 \[[^\]]*style="dashed"', dot)
    assert "rank=sink; q4;" in dot
    edges = edges_of(dot)
    # one edge per pair of states; guards are short formulas under the exclusive rule
    assert edges[("q0", "q1")] == "O1" and edges[("q2", "q3")] == "O3"
    assert edges[("q0", "q4")] == "OB"
    assert edges[("q0", "q0")] == "else"  # !O1 & !OB
    assert edges[("q3", "q3")] == "!OB"  # one literal: clearer than "else"
    assert edges[("q4", "q4")] == "true"
    assert len(edges) == seed_dfa().num_edges


def test_hide_traps_drops_the_trap_and_spells_out_what_else_would_hide() -> None:
    dot = to_dot(seed_dfa(), hide_traps=True)
    assert "q4" not in dot
    assert "trap state hidden" in dot
    edges = edges_of(dot)
    assert edges[("q0", "q0")] == "!O1 & !OB"
    assert all("q4" not in pair for pair in edges)


def test_descriptions_are_shown_on_request() -> None:
    plain = to_dot(seed_dfa())
    assert "F O3" not in plain
    shown = to_dot(seed_dfa(), descriptions=True, title='task "complete"')
    assert 'label="q2\\nF O3 & G !OB"' in shown
    assert 'label="task \\"complete\\""' in shown
    assert "peripheries=2" in shown  # accepting boxes get a double border


def test_else_is_the_complement_of_the_other_edges() -> None:
    d = seed_dfa()
    for q in range(d.num_states):
        labels = edge_labels(d, q)
        others = [g for g, t in d.edges[q] if labels[t] != "else"]
        rest = [g for g, t in d.edges[q] if labels[t] == "else"]
        assert len(rest) <= 1
        if rest:
            union = Guard.atom("O1") & ~Guard.atom("O1")
            for g in others:
                union = union | g
            assert (rest[0] & d.care) is (~union & d.care)


@pytest.mark.skipif(not HAS_DOT, reason="graphviz's dot is not installed")
@pytest.mark.parametrize(
    ("suffix", "magic"), [("png", b"\x89PNG"), ("svg", b"<svg"), ("pdf", b"%PDF")]
)
def test_render_pictures(tmp_path: Path, suffix: str, magic: bytes) -> None:
    out = render(seed_dfa(), tmp_path / f"seed.{suffix}", descriptions=True)
    data = out.read_bytes()
    assert magic in data[:400]
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"seed.{suffix}"]  # no temp files


def test_render_dot_text_needs_no_graphviz(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    out = render(seed_dfa(), tmp_path / "sub" / "seed.dot")
    assert out.read_text() == to_dot(seed_dfa())
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_missing_dot_says_how_to_install_and_still_writes_the_dot(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(DotNotFoundError) as info:
        render(seed_dfa(), tmp_path / "seed.png")
    message = str(info.value)
    assert "install graphviz" in message and "apt-get install graphviz" in message
    assert info.value.dot_path == tmp_path / "seed.dot"
    assert (tmp_path / "seed.dot").read_text() == to_dot(seed_dfa())
    assert not (tmp_path / "seed.png").exists()


def test_unknown_format_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="choose one of dot, svg, png, pdf"):
        render(seed_dfa(), tmp_path / "seed.gif")
