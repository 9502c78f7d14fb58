"""``--trace`` text: quoted names (with spaces, separators, keywords) and the round trip."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from automata.errors import LabelError
from todirl.traces import format_trace, parse_trace


@pytest.mark.parametrize(
    ("text", "trace"),
    [
        ('O1; {}; O2 & "door open"', [{"O1"}, set(), {"O2", "door open"}]),
        ('"a;b", c; none', [{"a;b", "c"}, set()]),
        ('{"x y", "p&q"}', [{"x y", "p&q"}]),
        ('"none"', [{"none"}]),  # a quoted none is a name
        ("a,b ; ; {}", [{"a", "b"}, set(), set()]),
    ],
)
def test_quoted_names(text, trace):
    assert parse_trace(text) == [frozenset(x) for x in trace]


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("a b", "write a name that is not an identifier in quotes"),
        ('"open', "must end with"),
        ('a; ""', "is not an atom name"),
        ('a & "b', "must end with"),
    ],
)
def test_bad_names_are_label_errors(text, words):
    with pytest.raises(LabelError, match=words):
        parse_trace(text)


NAMES = st.text(
    alphabet=st.characters(exclude_characters='"\n\r', exclude_categories=["Cs"]),
    min_size=1,
    max_size=6,
).filter(lambda s: s.strip() == s)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.frozensets(NAMES, max_size=3), min_size=1, max_size=4))
def test_format_then_parse_is_the_identity_for_any_name(trace):
    assert parse_trace(format_trace(trace)) == trace


def test_a_label_with_spaces_reaches_the_task():
    (task,) = spec.loads('atoms OB\nlabel "hot lava" -> OB\ntask t = G !OB').values()
    letters = parse_trace('{}; "hot lava"', task.letter)
    assert letters == [frozenset(), frozenset({"OB"})]
    assert not task.dfa.accepts(letters)
