"""FiniteMDP: constructors agree, arrays are frozen, and every bad input is named."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from automata.errors import MDPError
from automata.mdp import FiniteMDP, normalize_label

# A 3-state, 2-action MDP used throughout (rows commented):
#   s0 --a0--> s1 (0.5) | s2 (0.5)      s0 --a1--> s0 (1)
#   s1 --a0--> s2 (1)                   s1 --a1--> s0 (0.25) | s1 (0.75)
#   s2 --a0--> s2 (1)                   s2 --a1--> s2 (1)
DENSE = np.array(
    [
        [[0.0, 0.5, 0.5], [1.0, 0.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.25, 0.75, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]],
    ]
)
RHO = np.array([0.6, 0.4, 0.0])
LABELS = [None, "a", {"a", "b"}]


def three_state() -> FiniteMDP:
    return FiniteMDP.from_dense(DENSE, RHO, LABELS, gamma=0.9)


def test_from_dense_fields() -> None:
    mdp = three_state()
    assert (mdp.num_states, mdp.num_actions, mdp.gamma) == (3, 2, 0.9)
    assert isinstance(mdp.transitions, sp.csr_matrix)
    assert mdp.transitions.shape == (6, 3)
    # row s*A + a holds P(.|s, a): row 3 = (s1, a1)
    np.testing.assert_array_equal(mdp.transitions[3].toarray().ravel(), [0.25, 0.75, 0.0])
    np.testing.assert_array_equal(mdp.to_dense(), DENSE)
    assert mdp.labels == (frozenset(), frozenset({"a"}), frozenset({"a", "b"}))
    nxt, prob = mdp.successors(0, 0)
    np.testing.assert_array_equal(nxt, [1, 2])
    np.testing.assert_array_equal(prob, [0.5, 0.5])
    assert mdp.transitions.nnz == 8  # zeros are not stored
    assert mdp.num_features == 0


def test_constructors_agree() -> None:
    dense = three_state()
    s, a, s2 = np.nonzero(DENSE)
    coo = FiniteMDP.from_sparse(3, 2, s, a, s2, DENSE[s, a, s2], RHO, LABELS, gamma=0.9)

    def successors(si: int, ai: int) -> list[tuple[float, int]]:
        return [(float(p), int(j)) for j, p in enumerate(DENSE[si, ai]) if p > 0]

    fn = FiniteMDP.from_successors(3, 2, successors, RHO, LABELS, gamma=0.9)
    for other in (coo, fn):
        np.testing.assert_array_equal(other.transitions.toarray(), dense.transitions.toarray())
        np.testing.assert_array_equal(other.initial, dense.initial)
        assert other.labels == dense.labels


def test_duplicates_are_summed() -> None:
    # (s0, a0) -> s1 listed as 0.25 + 0.25 + the 0.5 to s2
    mdp = FiniteMDP.from_sparse(
        2, 1, [0, 0, 0, 1], [0, 0, 0, 0], [1, 1, 0, 1], [0.25, 0.25, 0.5, 1.0], [1, 0], [None, None]
    )
    np.testing.assert_array_equal(mdp.to_dense()[0, 0], [0.5, 0.5])


def test_frozen_and_read_only() -> None:
    mdp = three_state()
    with pytest.raises(dataclasses.FrozenInstanceError):
        mdp.gamma = 0.5  # type: ignore[misc]
    for arr in (mdp.initial, mdp.transitions.data, mdp.transitions.indices, mdp.transitions.indptr):
        with pytest.raises(ValueError):
            arr[0] = 0
    # the input array is copied, not aliased
    rho = RHO.copy()
    other = FiniteMDP.from_dense(DENSE, rho, LABELS)
    rho[0] = 5
    assert other.initial[0] == 0.6


def test_features_and_names() -> None:
    feats = np.arange(12.0).reshape(3, 4)
    mdp = FiniteMDP.from_dense(
        DENSE,
        RHO,
        LABELS,
        features=feats,
        feature_shape=(2, 2),
        state_names=["x", "y", "z"],
        action_names=["stay", "go"],
    )
    assert mdp.num_features == 4 and mdp.feature_shape == (2, 2)
    assert mdp.features is not None
    with pytest.raises(ValueError):
        mdp.features[0, 0] = 1.0
    assert mdp.state_names == ("x", "y", "z")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        pytest.param({"transitions": DENSE[:, :, :2]}, r"shape \(S, A, S\)", id="not-square"),
        pytest.param({"transitions": DENSE[0]}, r"shape \(S, A, S\)", id="2-d"),
        pytest.param({"initial": [1.0, 0.0]}, r"shape \(2,\), expected \(3,\)", id="rho-length"),
        pytest.param({"initial": [0.5, 0.6, 0.0]}, "sums to 1.1", id="rho-sum"),
        pytest.param({"initial": [1.5, -0.5, 0.0]}, r"rho\[1\] = -0.5", id="rho-negative"),
        pytest.param({"initial": [np.nan, 1.0, 0.0]}, r"rho\[0\] = nan", id="rho-nan"),
        pytest.param({"labels": [None, None]}, "got 2 labels, expected 3", id="labels-length"),
        pytest.param({"labels": [None, 3, None]}, "label of state 1", id="label-not-str"),
        pytest.param({"labels": [None, [1], None]}, "state 1 contains 1", id="label-item"),
        pytest.param({"gamma": 1.5}, r"gamma must be in \[0, 1\)", id="gamma-big"),
        pytest.param({"gamma": 1.0}, r"gamma must be in \[0, 1\)", id="gamma-one"),
        pytest.param({"gamma": -0.1}, r"gamma must be in \[0, 1\)", id="gamma-negative"),
        pytest.param({"gamma": float("nan")}, r"gamma must be in \[0, 1\)", id="gamma-nan"),
        pytest.param({"features": np.zeros((2, 4))}, r"features have shape \(2, 4\)", id="feat"),
        pytest.param(
            {"features": np.zeros((3, 4)), "feature_shape": (3, 3)}, "has 9 entries", id="fshape"
        ),
        pytest.param({"feature_shape": (3,)}, "features is None", id="fshape-alone"),
        pytest.param({"features": np.full((3, 1), np.inf)}, "features of state 0", id="feat-inf"),
        pytest.param({"state_names": ["x", "y"]}, "state_names has 2 names", id="names-len"),
        pytest.param({"action_names": ["u", "u"]}, "'u' appears twice", id="names-dup"),
    ],
)
def test_validation_errors(change: dict, message: str) -> None:
    kwargs = {"transitions": DENSE, "initial": RHO, "labels": LABELS, **change}
    with pytest.raises(MDPError, match=message):
        FiniteMDP.from_dense(**kwargs)


def test_row_sum_error_names_state_action_and_sum() -> None:
    bad = DENSE.copy()
    bad[1, 1] = [0.25, 0.5, 0.0]  # (s1, a1) sums to 0.75
    with pytest.raises(MDPError, match=r"\(s=1, a=1\) sums to 0\.75"):
        FiniteMDP.from_dense(bad, RHO, LABELS)


def test_many_bad_rows_are_counted() -> None:
    bad = np.zeros((4, 2, 4))  # every one of the 8 rows sums to 0
    with pytest.raises(MDPError, match="and 3 more rows"):
        FiniteMDP.from_dense(bad, [1, 0, 0, 0], [None] * 4)


def test_negative_and_nan_probabilities_named() -> None:
    bad = DENSE.copy()
    bad[2, 0] = [-0.5, 0.0, 1.5]  # (s2, a0) -> s'=0 negative (row still sums to 1)
    with pytest.raises(MDPError, match=r"P\(s=2, a=0\) -> s'=0 is -0\.5 \(negative\)"):
        FiniteMDP.from_dense(bad, RHO, LABELS)
    bad = DENSE.copy()
    bad[0, 1, 2] = np.nan
    with pytest.raises(MDPError, match=r"P\(s=0, a=1\) -> s'=2 is nan"):
        FiniteMDP.from_dense(bad, RHO, LABELS)


def test_sparse_matrix_shape_mismatch_names_both_sides() -> None:
    labels = tuple(map(normalize_label, LABELS))
    with pytest.raises(MDPError, match=r"shape \(5, 3\), expected \(S\*A, S\) = \(6, 3\)"):
        FiniteMDP(3, 2, sp.csr_matrix(np.eye(3)[[0, 1, 2, 0, 1]]), RHO, labels)


def test_from_sparse_errors() -> None:
    with pytest.raises(MDPError, match="next_state\\[0\\] = 7 is out of range"):
        FiniteMDP.from_sparse(2, 1, [0], [0], [7], [1.0], [1, 0], [None, None])
    with pytest.raises(MDPError, match="one length"):
        FiniteMDP.from_sparse(2, 1, [0, 1], [0], [0], [1.0], [1, 0], [None, None])
    with pytest.raises(MDPError, match="must be integers"):
        FiniteMDP.from_sparse(2, 1, [0.5], [0], [0], [1.0], [1, 0], [None, None])


def test_from_successors_errors() -> None:
    with pytest.raises(MDPError, match=r"successors\(0, 0\) names next state 9"):
        FiniteMDP.from_successors(2, 1, lambda s, a: [(1.0, 9)], [1, 0], [None, None])
    with pytest.raises(MDPError, match="pairs"):
        FiniteMDP.from_successors(2, 1, lambda s, a: [1.0], [1, 0], [None, None])  # type: ignore[list-item]  # not pairs, on purpose


def test_normalize_label() -> None:
    assert normalize_label(None) == frozenset()
    assert normalize_label("goal") == frozenset({"goal"})
    assert normalize_label(["a", "b", "a"]) == frozenset({"a", "b"})
