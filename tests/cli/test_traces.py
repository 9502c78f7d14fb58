"""The trace syntax of ``todirl check --trace``."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from automata.dfa import DFA
from automata.errors import LabelError
from automata.guards import Guard
from todirl.traces import format_trace, parse_trace

F = frozenset


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("O1; O2; O3", [F({"O1"}), F({"O2"}), F({"O3"})]),
        ("a, b; {}; none; ; {a & b}", [F({"a", "b"}), F(), F(), F(), F({"a", "b"})]),
        ("  a  ", [F({"a"})]),
        ("{ }", [F()]),
        ("a;", [F({"a"}), F()]),
    ],
)
def test_parse(text: str, expected: list[frozenset[str]]) -> None:
    assert parse_trace(text) == expected


@given(st.lists(st.frozensets(st.sampled_from(["a", "b", "O1", "x_2"])), min_size=1, max_size=6))
def test_format_then_parse_is_identity(trace: list[frozenset[str]]) -> None:
    assert parse_trace(format_trace(trace)) == trace


def test_validation_goes_through_the_alphabet_and_names_the_step() -> None:
    d = DFA.from_table([{"else": 0}], [], ("a", "b"), exclusive=True)
    assert parse_trace("a; b", d.letter) == [F({"a"}), F({"b"})]
    with pytest.raises(LabelError, match=r"step 2 \(a, b\).*exclusive"):
        parse_trace("a; a, b", d.letter)
    with pytest.raises(LabelError, match=r"step 1 \(c\): unknown atom"):
        parse_trace("c", d.letter)
    with pytest.raises(LabelError, match="empty"):
        parse_trace("  ")
    assert Guard.atom("a").evaluate(parse_trace("a")[0])
