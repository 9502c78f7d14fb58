"""Bounded repetitions compile in time linear in their bound, and count exactly.

``r{m,n}`` is unrolled (``spec.progression.Engine.regex``). Over a body that matches
the empty word, each derivative of the unrolled form was a union of all the shorter
tails: ``(a?){1000}`` took about 90 s (issue 14). Now the body loses its ε first
(``r{m,n} = (r - ε){0,n}`` when ``r`` matches ε), and a union keeps only the longest
of the tails ``x ; r{0,k}`` that differ in ``k``.
"""

from __future__ import annotations

import itertools
import re
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from spec import progression


def _regex_table_size(formula: str, monkeypatch: pytest.MonkeyPatch) -> int:
    """The total size of the regex nodes one compilation of ``formula`` builds (every
    derivative is one of them: a quadratic blow-up of the residuals shows here)."""
    engines: list[progression.Engine] = []
    init = progression.Engine.__init__

    def recording_init(self: progression.Engine, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        engines.append(self)

    monkeypatch.setattr(progression.Engine, "__init__", recording_init)
    spec.compile(formula, atoms=["a", "b"])
    (engine,) = engines
    return sum(len(args) for args in engine.rargs)


@pytest.mark.parametrize(
    "template",
    ["{(a?){N}}", "{(a?;b?){N}}", "{(a;b?|b){0,N}}", "{((a|b)?){N,N}}", "{(a+){N}}"],
    ids=["a-optional", "two-optional", "optional-inside", "union-optional", "plus"],
)
def test_repetitions_of_an_optional_body_grow_linearly(template, monkeypatch):
    # unrolled over a body that matches the empty word, each derivative was a union of
    # all the shorter tails ((a?){1000}: 90 s); 4x the bound must be about 4x the table
    small, large = (
        _regex_table_size(template.replace("N", str(n)), monkeypatch) for n in (50, 200)
    )
    assert large < 6 * small, (small, large)


def test_a_thousand_optional_repetitions_count_exactly():
    dfa = spec.compile("{(a?){1000}}").dfa
    assert dfa.num_states == 1002  # 0..1000 a's seen, and the trap
    assert dfa.accepts([{"a"}]) and dfa.accepts([{"a"}] * 1000)
    assert not dfa.accepts([{"a"}] * 1001)
    assert not dfa.accepts([{"a"}, set()])
    two = spec.compile("{(a?;b?){1000}}").dfa
    assert two.accepts([{"a"}, {"b"}] * 1000) and two.accepts([{"b"}] * 1000)
    assert not two.accepts([{"b"}] * 1001)
    assert not two.accepts([{"a"}, {"a"}] * 500 + [{"a"}])


# a regex over {a, b} as (task-language text, Python `re` pattern over one character
# per letter: 0 = {}, 1 = {a}, 2 = {b}, 3 = {a, b}), an oracle independent of spec
_LETTERS = st.sampled_from([("a", "[13]"), ("b", "[23]"), ("!a", "[02]"), ("true", "[0-3]")])
_BODIES = st.recursive(
    _LETTERS,
    lambda inner: st.one_of(
        st.builds(lambda x, y: (f"({x[0]};{y[0]})", f"(?:{x[1]}{y[1]})"), inner, inner),
        st.builds(lambda x, y: (f"({x[0]}|{y[0]})", f"(?:{x[1]}|{y[1]})"), inner, inner),
        st.builds(lambda x: (f"({x[0]})?", f"(?:{x[1]})?"), inner),
        st.builds(lambda x: (f"({x[0]})*", f"(?:{x[1]})*"), inner),
        st.builds(lambda x: (f"({x[0]})+", f"(?:{x[1]})+"), inner),
    ),
    max_leaves=4,
)
_WORDS = ["".join(w) for n in range(1, 6) for w in itertools.product("0123", repeat=n)]


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::spec.diagnostics.TrivialTaskWarning")  # {(false){1,1}}
@settings(max_examples=120, deadline=None)
@given(_BODIES, st.tuples(st.integers(0, 4), st.integers(0, 4)).map(sorted))
def test_repetitions_agree_with_python_re(body, bounds):
    # the unrolling (ε dropped from a body that matches it, shorter tails dropped from
    # unions) against Python's regex engine, on every trace of up to 5 letters
    (text, pattern), (low, high) = body, bounds
    dfa = spec.compile(f"{{({text}){{{low},{high}}}}}", atoms=["a", "b"]).dfa
    reference = re.compile(f"(?:{pattern}){{{low},{high}}}")
    letters = {"0": set(), "1": {"a"}, "2": {"b"}, "3": {"a", "b"}}
    for word in _WORDS:
        expected = reference.fullmatch(word) is not None
        assert dfa.accepts([letters[c] for c in word]) == expected, (text, bounds, word)
