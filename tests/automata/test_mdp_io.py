"""FiniteMDP.save / load: exact round trips, and damaged or foreign files refused by name."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata.errors import MDPError
from automata.mdp import FiniteMDP


def _same(a: FiniteMDP, b: FiniteMDP) -> bool:
    ta, tb = a.transitions, b.transitions
    return (
        (a.num_states, a.num_actions, a.gamma) == (b.num_states, b.num_actions, b.gamma)
        and np.array_equal(ta.indptr, tb.indptr)
        and np.array_equal(ta.indices, tb.indices)
        and np.array_equal(ta.data, tb.data)
        and np.array_equal(a.initial, b.initial)
        and a.labels == b.labels
        and (a.features is None) == (b.features is None)
        and (a.features is None or b.features is None or np.array_equal(a.features, b.features))
        and a.feature_shape == b.feature_shape
        and a.state_names == b.state_names
        and a.action_names == b.action_names
    )


NAMES = st.text(st.characters(codec="utf-8"), max_size=4)  # any text, "" and "é b" included


@st.composite
def small_mdps(draw) -> FiniteMDP:
    S, A = draw(st.integers(1, 5)), draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    P = rng.random((S, A, S)) * (rng.random((S, A, S)) < 0.6)
    P[:, :, 0] += P.sum(axis=2) == 0  # every row holds an entry
    P /= P.sum(axis=2, keepdims=True)
    rho = rng.random(S) + 0.01
    labels = [draw(st.frozensets(NAMES, max_size=3)) for _ in range(S)]
    d = draw(st.integers(0, 4))
    features = rng.normal(size=(S, d)) if d else None
    kwargs = {}
    if d and draw(st.booleans()):
        kwargs["feature_shape"] = (1, d)
    if draw(st.booleans()):
        kwargs["state_names"] = draw(st.lists(NAMES, min_size=S, max_size=S, unique=True))
    if draw(st.booleans()):
        kwargs["action_names"] = draw(st.lists(NAMES, min_size=A, max_size=A, unique=True))
    gamma = draw(st.floats(0.0, 1.0, exclude_max=True))
    return FiniteMDP.from_dense(P, rho / rho.sum(), labels, gamma, features, **kwargs)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(mdp=small_mdps())
def test_save_load_round_trips_any_small_mdp(mdp):
    with tempfile.TemporaryDirectory() as tmp:
        back = FiniteMDP.load(mdp.save(Path(tmp) / "m.npz"))
        assert [p.name for p in Path(tmp).iterdir()] == ["m.npz"]  # no temporary left
    assert _same(back, mdp)


def _example() -> FiniteMDP:
    P = np.zeros((3, 2, 3))
    P[0, 0] = [0.0, 0.5, 0.5]
    P[0, 1, 0] = P[1, 0, 2] = P[2, 0, 2] = P[2, 1, 2] = 1.0
    P[1, 1] = [0.25, 0.75, 0.0]
    return FiniteMDP.from_dense(
        P,
        [0.6, 0.4, 0.0],
        [None, "a", {"a", "door open"}],
        gamma=0.9,
        features=np.arange(6.0).reshape(3, 2),
        feature_shape=(2, 1),
        state_names=["x", "y", "z"],
        action_names=["stay", "go"],
    )


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> tuple[FiniteMDP, bytes]:
    mdp = _example()
    return mdp, mdp.save(tmp_path_factory.mktemp("mdp") / "m.npz").read_bytes()


def test_save_refuses_to_overwrite_unless_asked(tmp_path):
    mdp = _example()
    path = mdp.save(tmp_path / "m.npz")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        mdp.save(path)
    assert _same(FiniteMDP.load(mdp.save(path, overwrite=True)), mdp)
    with pytest.raises(FileNotFoundError):
        FiniteMDP.load(tmp_path / "none.npz")


def test_every_truncation_is_a_located_error(tmp_path, saved):
    mdp, data = saved
    path = tmp_path / "cut.npz"
    for size in range(0, len(data), 3):
        path.write_bytes(data[:size])
        with pytest.raises(MDPError, match=str(path)):
            FiniteMDP.load(path)
    path.write_bytes(data)
    assert _same(FiniteMDP.load(path), mdp)


@pytest.mark.slow
def test_bit_flips_are_refused_or_change_nothing(tmp_path, saved):
    mdp, data = saved
    path = tmp_path / "flip.npz"
    rng = np.random.default_rng(14)
    refused = 0
    for bit in rng.choice(len(data) * 8, size=300, replace=False):
        damaged = bytearray(data)
        damaged[bit // 8] ^= 1 << (bit % 8)
        path.write_bytes(bytes(damaged))
        try:
            back = FiniteMDP.load(path)
        except MDPError as err:
            assert str(path) in str(err)
            refused += 1
        else:  # a flip in a field the zip reader ignores
            assert _same(back, mdp), f"bit {bit}: a changed MDP was loaded"
    assert refused > 150


def _arrays(mdp: FiniteMDP, tmp_path: Path) -> dict[str, np.ndarray]:
    with np.load(mdp.save(tmp_path / "src.npz")) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda a: a.update(format_version=np.int64(2)), "format version 2, this code reads 1"),
        (
            lambda a: a.update(shape=np.array([3.0, 2.0])),
            r"array 'shape' must be an integer array of shape \(2,\), got shape \(2,\) of float64",
        ),
        (lambda a: a.update(shape=np.array([0, 2])), "S >= 1 and A >= 1"),
        (
            lambda a: a.update(indptr=a["indptr"][:-1]),
            r"array 'indptr' must be an integer array of shape \(7,\), got shape \(6,\)",
        ),
        (lambda a: a.update(indptr=a["indptr"][::-1].copy()), "array 'indptr' must rise"),
        (lambda a: a.update(indices=a["indices"] + 3), r"'indices' must hold states in \[0, 3\)"),
        (
            lambda a: a.update(data=a["data"].astype(str)),
            r"array 'data' must be a float array of shape \(n,\), got shape \(8,\) of <U",
        ),
        (lambda a: a.update(data=-a["data"]), r"P\(s=0, a=0\) -> s'=1 is -0.5 \(negative\)"),
        (lambda a: a.update(initial=np.ones(3)), "initial distribution must sum to 1"),
        (lambda a: a.update(gamma=np.float64(1.0)), r"gamma must be in \[0, 1\)"),
        (lambda a: a.update(label_sets=a["label_sets"] + 9), "'label_sets' must hold name ids"),
        (
            lambda a: a.update(label_ends=a["label_ends"][:2]),
            r"'label_ends' must be an integer array of shape \(3,\)",
        ),
        (lambda a: a.update(label_names=np.full(10, 0xFF, np.uint8)), "is not UTF-8 text"),
        (
            lambda a: a.update(features=np.zeros((2, 2))),
            r"'features' must be a float array of shape \(3, n\)",
        ),
        (lambda a: a.update(feature_shape=np.array([3, 3])), "has 9 entries"),
        (lambda a: a.pop("state_name_ends"), r"missing arrays \['state_name_ends'\]"),
        (lambda a: a.update(present=np.array([1, 1, 2, 0])), "'present' must hold 0 or 1"),
        (lambda a: a.pop("initial"), r"missing arrays \['initial'\]"),
        (lambda a: a.update(extra=np.zeros(1)), "unexpected member 'extra.npy'"),
        (
            lambda a: a.update(label_names=np.array(["a"], dtype=object)),
            "holds Python objects",
        ),
    ],
    ids=lambda v: None,
)
def test_foreign_arrays_are_named_with_what_was_expected(tmp_path, edit, message):
    arrays = _arrays(_example(), tmp_path)
    edit(arrays)
    path = tmp_path / "bad.npz"
    np.savez(path, allow_pickle=True, **arrays)
    with pytest.raises(MDPError, match=message) as info:
        FiniteMDP.load(path)
    assert str(info.value).startswith(str(path))
