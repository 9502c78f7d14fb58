"""Hostile inputs to FiniteMDP and product: each a located MDPError, never another type."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from automata import product
from automata.errors import MDPError
from automata.mdp import PROB_TOL, FiniteMDP
from tests.automata._cases import a_then_b, three_state_mdp

P = [[[0, 1], [1, 0]], [[0, 1], [0, 1]]]  # 2 states, 2 actions
RHO = [1, 0]
LABELS = [None, "a"]


def dense(**change):
    return FiniteMDP.from_dense(**{"transitions": P, "initial": RHO, "labels": LABELS, **change})


def sparse(**change):
    args = {
        "num_states": 2,
        "num_actions": 1,
        "state": [0, 1],
        "action": [0, 0],
        "next_state": [1, 1],
        "probability": [1.0, 1.0],
        "initial": RHO,
        "labels": LABELS,
        **change,
    }
    return FiniteMDP.from_sparse(**args)


def successors(fn=lambda s, a: [(1.0, 1)], **change):
    args = {"num_states": 2, "num_actions": 1, "initial": RHO, "labels": LABELS, **change}
    return FiniteMDP.from_successors(successors=fn, **args)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: dense(labels=None), "labels must give one label per state: got None"),
        (lambda: dense(labels=5), "labels must give one label per state: got int 5"),
        (lambda: dense(initial="abc"), "initial distribution must hold numbers, got dtype <U3"),
        (lambda: dense(initial=[1 + 1j, 0]), r"initial distribution must be real: entry \(0,\)"),
        (
            lambda: dense(transitions=[[[0, 1], [1]], [[0, 1], [0, 1]]]),
            "dense transitions is not a rectangular array",
        ),
        (lambda: dense(transitions=np.array(P).astype(str)), "must hold numbers, got dtype <U"),
        (
            lambda: dense(transitions=np.array(P) + 1e-3j),
            r"dense transitions must be real: entry \(0, 0, 0\) is 0.001j",
        ),
        (
            lambda: dense(features=np.ones((2, 2)) * 1j),
            r"features must be real: entry \(0, 0\) is 1j",
        ),
        (lambda: dense(features=[[1], [1, 2]]), "features is not a rectangular array"),
        (lambda: dense(features="ab"), "features must hold numbers"),
        (
            lambda: dense(features=np.zeros((2, 4)), feature_shape=4),
            "feature_shape must be a tuple of positive integers, got 4",
        ),
        (
            lambda: dense(features=np.zeros((2, 4)), feature_shape=(-1, -4)),
            r"feature_shape must be a tuple of positive integers, got \(-1, -4\)",
        ),
        (
            lambda: dense(features=np.zeros((2, 4)), feature_shape=(2.5, 1.6)),
            "feature_shape must be a tuple of positive integers",
        ),
        (lambda: dense(action_names="ab"), "action_names must be a sequence of 2 names, got the"),
        (lambda: dense(state_names=5), "state_names must be a sequence of 2 names, got 5"),
        (lambda: dense(gamma="0.9"), r"gamma must be a number in \[0, 1\), got '0.9'"),
        (lambda: dense(gamma=1j), r"gamma must be a number in \[0, 1\)"),
        # straight to the constructor, which takes arrays: hostile on purpose
        (lambda: FiniteMDP(2, 1, "abc", RHO, LABELS), "transitions must hold numbers"),  # type: ignore[arg-type]
        (lambda: FiniteMDP(2, 1, [[1, object()]], RHO, LABELS), "dtype object"),  # type: ignore[arg-type]
        (lambda: sparse(num_states=-1), "num_states must be a positive integer, got -1"),
        (lambda: sparse(num_states=2.5), "num_states must be a positive integer, got 2.5"),
        (lambda: sparse(num_states="3"), "num_states must be a positive integer, got '3'"),
        (lambda: sparse(num_actions=True), "num_actions must be a positive integer, got True"),
        (lambda: sparse(probability=["a", "b"]), "probability must hold numbers"),
        (lambda: sparse(state=[[0], [1, 2]]), "state is not a 1-D array of integers"),
        (lambda: sparse(next_state=[True, True]), "next_state must be integers, got dtype bool"),
        (lambda: sparse(state=None), r"state must be 1-D, got shape \(\)"),
        (
            lambda: sparse(num_states=10**10, initial=[1.0], labels=[None]),
            r"initial distribution has shape \(1,\), expected \(10000000000,\)",
        ),
        (
            lambda: sparse(num_states=3, num_actions=10**9, initial=[1, 0, 0], labels="abc"),
            "labels must give one label per state: got a string",
        ),
        (
            # rows sum to 1 only if each holds an entry: refused before allocating 3·10^9 rows
            lambda: sparse(num_states=3, num_actions=10**9, initial=[1, 0, 0], labels=[None] * 3),
            r"S\*A = 3\*1000000000 rows need at least one entry each, but 2 entries",
        ),
        (lambda: successors(num_states=-1), "num_states must be a positive integer, got -1"),
        (lambda: successors(num_states=2.5), "num_states must be a positive integer, got 2.5"),
        (lambda: successors(num_states="3"), "num_states must be a positive integer, got '3'"),
        (lambda: successors(lambda s, a: None), r"successors\(0, 0\) returned None, expected"),
        (lambda: successors(lambda s, a: [(1.0, True)]), "names next state True, not an integer"),
        (lambda: successors(lambda s, a: [(1.0, 1.0)]), "names next state 1.0, not an integer"),
        (lambda: successors(lambda s, a: [("x", 1)]), "gives probability 'x' to next state 1"),
        (lambda: successors(lambda s, a: [(1j, 1)]), "gives probability 1j to next state 1"),
        (lambda: successors("not callable"), "successors must be a function"),
    ],
    ids=lambda v: None,
)
def test_each_bad_input_is_a_located_mdp_error(build, message):
    with pytest.raises(MDPError, match=message):
        build()


def test_a_negative_probability_is_caught_before_duplicates_are_summed():
    # (s0, a0) -> s1 is listed as 2.0 and -1.0: their sum 1.0 would pass a row check
    with pytest.raises(MDPError, match=r"P\(s=0, a=0\) -> s'=1 is -1.0 \(negative\)"):
        FiniteMDP.from_sparse(2, 1, [0, 0, 1], [0, 0, 0], [1, 1, 1], [2.0, -1.0, 1.0], RHO, LABELS)
    coo = sp.coo_matrix(([2.0, -1.0, 1.0], ([0, 0, 1], [1, 1, 1])), shape=(2, 2))
    with pytest.raises(MDPError, match=r"P\(s=0, a=0\) -> s'=1 is -1.0 \(negative\)"):
        FiniteMDP(2, 1, coo, RHO, LABELS)
    # positive duplicates are still summed
    ok = FiniteMDP(2, 1, sp.coo_matrix(([0.5, 0.5, 1.0], ([0, 0, 1], [1, 1, 1]))), RHO, LABELS)
    np.testing.assert_array_equal(ok.to_dense()[:, 0], [[0, 1], [0, 1]])


def test_lossless_conversions_are_still_accepted():
    # complex with zero imaginary part, integer and bool arrays, sparse arrays, numpy ints
    base = dense()
    for other in (
        dense(transitions=np.array(P) + 0j),
        dense(transitions=np.array(P, dtype=bool)),
        FiniteMDP(np.int64(2), 2, sp.csr_array(np.array(P, float).reshape(4, 2)), RHO, LABELS),
        dense(gamma=np.float32(0.5)).__class__(2, 2, base.transitions, RHO, LABELS, gamma=0),
    ):
        np.testing.assert_array_equal(other.to_dense(), base.to_dense())


def test_an_absurd_size_is_refused_at_once():
    # nothing of size S*A is built: 2·10^10 entries would be gigabytes even at one bit
    # each, and the refusal allocates less than a megabyte
    tracemalloc.start()
    try:
        with pytest.raises(MDPError, match="initial distribution has shape"):
            FiniteMDP.from_sparse(10**10, 2, [0], [0], [0], [1.0], [1.0], [None])
        with pytest.raises(MDPError, match="initial distribution has shape"):
            FiniteMDP.from_successors(10**10, 2, lambda s, a: [(1.0, 0)], [1.0], [None])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20, peak


@pytest.mark.parametrize("bad", [float("nan"), 2.5, "10", True, 0, -3], ids=repr)
def test_product_max_states_must_be_a_positive_integer(bad):
    with pytest.raises(MDPError, match="max_states must be a positive integer or None"):
        product(three_state_mdp(), a_then_b(), max_states=bad)


def test_product_max_states_still_limits():
    assert product(three_state_mdp(), a_then_b(), max_states=np.int64(5)).num_states == 5
    with pytest.raises(MDPError, match="more than max_states=4"):
        product(three_state_mdp(), a_then_b(), max_states=4)


# ------------------------------------------------------------------ fuzzing

GARBAGE = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 4),
    st.integers(10**9, 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=2),
    st.text(max_size=3),
    st.binary(max_size=3),
    st.lists(st.one_of(st.integers(-1, 3), st.floats(-1, 2), st.none(), st.text(max_size=2))),
    st.lists(st.lists(st.one_of(st.floats(-1, 2), st.just(float("nan"))), max_size=3), max_size=3),
    hnp.arrays(
        dtype=st.sampled_from([np.dtype(t) for t in ("f8", "i8", "c16", "?", "U2")]),
        shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=3),
    ),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.builds(object),
    st.builds(lambda: sp.csr_matrix(np.eye(2))),
)
FUZZ = settings(
    max_examples=250,
    derandomize=True,  # seeded: the same inputs every run
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def _accepted_is_valid(mdp: FiniteMDP) -> None:
    """An accepted MDP must satisfy every invariant the constructors promise."""
    sums = np.asarray(mdp.transitions.sum(axis=1)).ravel()
    assert mdp.transitions.shape == (mdp.num_states * mdp.num_actions, mdp.num_states)
    assert np.all(np.abs(sums - 1) <= PROB_TOL) and np.all(mdp.transitions.data > 0)
    assert mdp.initial.shape == (mdp.num_states,) and abs(mdp.initial.sum() - 1) <= PROB_TOL
    assert len(mdp.labels) == mdp.num_states
    assert all(isinstance(n, str) for lab in mdp.labels for n in lab)
    assert 0 <= mdp.gamma < 1  # check_gamma: [0, 1)


def _fuzz(build, base: dict, data) -> None:
    names = data.draw(st.sets(st.sampled_from(sorted(base)), min_size=1, max_size=3))
    args = {**base, **{name: data.draw(GARBAGE, label=name) for name in names}}
    try:
        mdp = build(**args)
    except MDPError:
        return
    _accepted_is_valid(mdp)


DENSE_BASE = {
    "transitions": P,
    "initial": RHO,
    "labels": LABELS,
    "gamma": 0.9,
    "features": None,
    "feature_shape": None,
    "state_names": None,
    "action_names": None,
}
SPARSE_BASE = {
    "num_states": 2,
    "num_actions": 1,
    "state": [0, 1],
    "action": [0, 0],
    "next_state": [1, 1],
    "probability": [1.0, 1.0],
    "initial": RHO,
    "labels": LABELS,
    "gamma": 0.9,
    "features": None,
}


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_fuzz_from_dense(data):
    _fuzz(FiniteMDP.from_dense, DENSE_BASE, data)


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_fuzz_from_sparse(data):
    _fuzz(FiniteMDP.from_sparse, SPARSE_BASE, data)


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_fuzz_the_dataclass(data):
    base = {
        "num_states": 2,
        "num_actions": 2,
        "transitions": np.array(P, float).reshape(4, 2),
        "initial": RHO,
        "labels": LABELS,
        "gamma": 0.9,
        "features": np.zeros((2, 3)),
        "feature_shape": (3,),
        "state_names": ("x", "y"),
        "action_names": ("l", "r"),
    }
    _fuzz(FiniteMDP, base, data)


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_fuzz_from_successors(data):
    garbage = data.draw(GARBAGE, label="what successors returns")
    base = {
        "num_states": 2,
        "num_actions": 1,
        "initial": RHO,
        "labels": LABELS,
        "successors": lambda s, a: garbage,
    }
    _fuzz(FiniteMDP.from_successors, base, data)


@FUZZ
@given(max_states=GARBAGE)
def test_fuzz_product_max_states(max_states):
    try:
        prod = product(three_state_mdp(), a_then_b(), max_states=max_states)
    except MDPError:
        return
    assert prod.num_states == 5
