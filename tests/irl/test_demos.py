"""Rollouts and Demonstrations: dynamics respected, frequencies right, files round-trip."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata import product
from irl.demos import (
    Demonstrations,
    DemonstrationsError,
    from_product_states,
    sample_demonstrations,
)
from tests.automata._cases import a_then_b, four_state_mdp, random_dfa, random_mdp, three_state_mdp


def test_deterministic_rollout_by_hand() -> None:
    prod = product(three_state_mdp(), a_then_b())
    pi = np.zeros((5, 2))
    pi[prod.index_of(0, 0)] = [1, 0]  # (0,0) -a0-> (1,1)
    pi[prod.index_of(1, 1)] = [1, 0]  # (1,1) -a0-> (0,1)
    pi[prod.index_of(0, 1)] = [0, 1]  # (0,1) -a1-> (2,2) success: stop
    demos = sample_demonstrations(prod, pi, 3, seed=1)
    assert len(demos) == 3
    for i in range(3):
        np.testing.assert_array_equal(demos.mdp_states[i], [0, 1, 0, 2])
        np.testing.assert_array_equal(demos.dfa_states[i], [0, 1, 1, 2])
        np.testing.assert_array_equal(demos.actions[i], [0, 0, 1])
    counts = demos.counts(prod)
    assert counts.shape == (5, 2)
    assert counts[prod.index_of(0, 0), 0] == 3 and counts[prod.index_of(0, 1), 1] == 3
    assert counts.sum() == 9  # absorbing end states take no action


def test_horizon_cuts_and_absorbing_start() -> None:
    prod = product(three_state_mdp(), a_then_b())
    always_a0 = np.tile([1.0, 0.0], (5, 1))  # loops (1,1) <-> (0,1) forever
    with pytest.raises(ValueError, match="never reaches an absorbing state; pass a horizon"):
        sample_demonstrations(prod, always_a0, 2)
    demos = sample_demonstrations(prod, always_a0, 2, horizon=4)
    np.testing.assert_array_equal(demos.lengths, [4, 4])
    np.testing.assert_array_equal(demos.mdp_states[0], [0, 1, 0, 1, 0])
    # starting on b is an immediate failure: a trajectory of one state and no action
    start_fail = product(three_state_mdp((0.0, 0.0, 1.0)), a_then_b())
    demos = sample_demonstrations(start_fail, np.ones((1, 2)) / 2, 2)
    np.testing.assert_array_equal(demos.lengths, [0, 0])
    assert demos.dfa_states[0].tolist() == [3]
    assert len(sample_demonstrations(prod, always_a0, 0, horizon=3)) == 0


def test_seeded_and_different_seeds_differ() -> None:
    prod = product(four_state_mdp(), a_then_b())
    pi = np.ones((5, 1))
    one = sample_demonstrations(prod, pi, 50, seed=7)
    two = sample_demonstrations(prod, pi, 50, seed=7)
    other = sample_demonstrations(prod, pi, 50, seed=8)
    assert all(np.array_equal(a, b) for a, b in zip(one.mdp_states, two.mdp_states, strict=True))
    assert not all(
        np.array_equal(a, b) for a, b in zip(one.mdp_states, other.mdp_states, strict=True)
    )


def test_transition_frequencies_match_the_kernel() -> None:
    # four-state chain: from (0,0) half go to (1,1), half to (2,0); (2,0) -> failure w.p. 0.3
    prod = product(four_state_mdp(), a_then_b())
    demos = sample_demonstrations(prod, np.ones((5, 1)), 20000, seed=3)
    per_traj = demos.product_states(prod)
    xs = np.concatenate(per_traj)
    nxt = np.concatenate([x[1:] for x in per_traj])
    src = np.concatenate([x[:-1] for x in per_traj])
    idx = {pair: prod.index_of(*pair) for pair in [(0, 0), (1, 1), (2, 0), (3, 2), (3, 3)]}
    kernel = {
        (0, 0): {(1, 1): 0.5, (2, 0): 0.5},
        (2, 0): {(0, 0): 0.7, (3, 3): 0.3},
        (1, 1): {(3, 2): 1.0},
    }
    for pair, row in kernel.items():
        x = idx[pair]
        seen = np.bincount(nxt[src == x], minlength=5) / (src == x).sum()
        want = np.zeros(5)
        for to, p in row.items():
            want[idx[to]] = p
        np.testing.assert_allclose(seen, want, atol=0.015)
    assert set(np.unique(xs)) == set(range(5))
    # every trajectory ends absorbed: success fraction near y0 = 10/13, to 5 standard
    # deviations of a mean of 20 000 Bernoulli(10/13) draws (sqrt(p(1-p)/n) = 0.003);
    # the frequencies above rest on at least 10 000 visits each, so 0.015 is >= 3 sd
    last = np.array([x[-1] for x in per_traj])
    assert abs(prod.success[last].mean() - 10 / 13) < 0.015


def test_action_frequencies_and_only_possible_transitions() -> None:
    rng = np.random.default_rng(0)
    prod = product(random_mdp(rng, 20, 3, ["p"]), random_dfa(rng, 3, ["p"]))
    pi = rng.dirichlet(np.ones(3), size=prod.num_states)
    pi[:, 1] = 0.0  # action 1 is never allowed
    pi /= pi.sum(1, keepdims=True)
    demos = sample_demonstrations(prod, pi, 500, horizon=60, seed=2)
    T = prod.transitions.toarray()
    A = prod.num_actions
    for xs, acts in zip(demos.product_states(prod), demos.actions, strict=True):
        assert np.all(acts != 1)
        assert np.all(T[xs[:-1] * A + acts, xs[1:]] > 0)  # each step has positive probability
        assert not prod.absorbing[xs[:-1]].any()  # no action from an absorbing state
    counts = demos.counts(prod)
    busy = counts.sum(1) > 400
    np.testing.assert_allclose(
        counts[busy] / counts[busy].sum(1, keepdims=True), pi[busy], atol=0.08
    )


def test_save_load_round_trip(tmp_path) -> None:
    prod = product(four_state_mdp(), a_then_b())
    demos = sample_demonstrations(prod, np.ones((5, 1)), 25, seed=0)
    path = demos.save(tmp_path / "demos.npz")
    back = Demonstrations.load(path)
    assert len(back) == 25
    for name in ("mdp_states", "dfa_states", "actions"):
        for a, b in zip(getattr(demos, name), getattr(back, name), strict=True):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(back.counts(prod), demos.counts(prod))
    with pytest.raises(FileExistsError, match="overwrite=True"):
        demos.save(path)
    demos.save(path, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]  # no temp files left
    empty = Demonstrations((), (), ())
    assert len(Demonstrations.load(empty.save(tmp_path / "empty.npz"))) == 0


def test_load_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        Demonstrations.load(tmp_path / "none.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(DemonstrationsError, match=r"not a demonstrations \.npz"):
        Demonstrations.load(tmp_path / "text.npz")
    np.savez(tmp_path / "partial.npz", offsets=np.array([0, 1]))
    with pytest.raises(DemonstrationsError, match=r"missing arrays \['actions'"):
        Demonstrations.load(tmp_path / "partial.npz")
    good: dict[str, Any] = dict(  # Any: np.savez(**good) also meets allow_pickle: bool
        format_version=np.int64(1),
        offsets=np.array([0, 2]),
        mdp_states=np.array([0, 1]),
        dfa_states=np.array([0, 1]),
        actions=np.array([0]),
    )
    np.savez(tmp_path / "v2.npz", **{**good, "format_version": np.int64(2)})
    with pytest.raises(DemonstrationsError, match="format version 2"):
        Demonstrations.load(tmp_path / "v2.npz")
    np.savez(tmp_path / "off.npz", **{**good, "offsets": np.array([0, 3])})
    with pytest.raises(DemonstrationsError, match="do not fit"):
        Demonstrations.load(tmp_path / "off.npz")
    np.savez(tmp_path / "neg.npz", **{**good, "actions": np.array([-1])})
    with pytest.raises(DemonstrationsError, match="negative"):
        Demonstrations.load(tmp_path / "neg.npz")
    np.savez(tmp_path / "ok.npz", **good)
    assert Demonstrations.load(tmp_path / "ok.npz").lengths.tolist() == [1]


def test_construction_errors_and_foreign_pairs() -> None:
    with pytest.raises(DemonstrationsError, match="hold \\(1, 0, 1\\) trajectories"):
        Demonstrations((np.array([0]),), (), (np.array([]),))
    with pytest.raises(
        DemonstrationsError, match="trajectory 0 has 2 MDP states, 2 DFA states and 2"
    ):
        Demonstrations((np.array([0, 1]),), (np.array([0, 1]),), (np.array([0, 0]),))
    with pytest.raises(DemonstrationsError, match="must be integers"):
        Demonstrations((np.array([0.5]),), (np.array([0]),), (np.array([]),))
    prod = product(three_state_mdp(), a_then_b())
    # (1, q0) is unreachable
    foreign = Demonstrations((np.array([0, 1]),), (np.array([0, 0]),), (np.array([0]),))
    with pytest.raises(DemonstrationsError, match=r"step 1: \(s=1, q=0\) is not a state"):
        foreign.counts(prod)
    bad_action = Demonstrations((np.array([0, 1]),), (np.array([0, 1]),), (np.array([5]),))
    with pytest.raises(DemonstrationsError, match="action 5 is out of range"):
        bad_action.counts(prod)
    path = [prod.index_of(0, 0), prod.index_of(1, 1), prod.index_of(2, 2)]
    demos = from_product_states(prod, [path], [[0, 1]])
    assert demos.mdp_states[0].tolist() == [0, 1, 2] and demos.dfa_states[0].tolist() == [0, 1, 2]
    with pytest.raises(DemonstrationsError, match="out of range"):
        from_product_states(prod, [[0, 9]], [[0]])


def test_argument_errors() -> None:
    prod = product(three_state_mdp(), a_then_b())
    pi = np.full((5, 2), 0.5)
    with pytest.raises(ValueError, match="n must be >= 0"):
        sample_demonstrations(prod, pi, -1)
    with pytest.raises(ValueError, match="horizon must be"):
        sample_demonstrations(prod, pi, 1, horizon=-2)


def test_frozen_read_only_and_generator_seed() -> None:
    import dataclasses

    prod = product(four_state_mdp(), a_then_b())
    demos = sample_demonstrations(prod, np.ones((5, 1)), 5, seed=np.random.default_rng(4))
    again = sample_demonstrations(prod, np.ones((5, 1)), 5, seed=np.random.default_rng(4))
    assert all(
        np.array_equal(a, b) for a, b in zip(demos.mdp_states, again.mdp_states, strict=True)
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        demos.actions = ()  # type: ignore[misc]
    with pytest.raises(ValueError):
        demos.mdp_states[0][0] = 3
    # every trajectory starts where rho puts its mass: (s0, q0)
    assert {int(s[0]) for s in demos.mdp_states} == {0}


@settings(max_examples=25, deadline=None)
@given(
    lengths=st.lists(st.integers(0, 6), max_size=6),
    data=st.data(),
)
def test_save_load_round_trips_any_demonstrations(lengths, data) -> None:
    import tempfile
    from pathlib import Path

    ints = st.integers(0, 50)
    trajs = [
        (
            data.draw(st.lists(ints, min_size=t + 1, max_size=t + 1)),
            data.draw(st.lists(ints, min_size=t + 1, max_size=t + 1)),
            data.draw(st.lists(ints, min_size=t, max_size=t)),
        )
        for t in lengths
    ]
    demos = Demonstrations(
        tuple(np.array(s, dtype=np.int64) for s, _, _ in trajs),
        tuple(np.array(q, dtype=np.int64) for _, q, _ in trajs),
        tuple(np.array(a, dtype=np.int64) for _, _, a in trajs),
    )
    with tempfile.TemporaryDirectory() as tmp:
        back = Demonstrations.load(demos.save(Path(tmp) / "d.npz"))
    assert len(back) == len(demos)
    for name in ("mdp_states", "dfa_states", "actions"):
        for a, b in zip(getattr(demos, name), getattr(back, name), strict=True):
            assert a.tolist() == b.tolist()


# ------------------------------------------------------- damaged and foreign files


def _same(a: Demonstrations, b: Demonstrations) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x, y)
        for name in ("mdp_states", "dfa_states", "actions")
        for x, y in zip(getattr(a, name), getattr(b, name), strict=True)
    )


@pytest.fixture(scope="module")
def saved_demos(tmp_path_factory) -> tuple[Demonstrations, bytes]:
    prod = product(four_state_mdp(), a_then_b())
    demos = sample_demonstrations(prod, np.ones((5, 1)), 7, seed=3)
    path = demos.save(tmp_path_factory.mktemp("demos") / "d.npz")
    return demos, path.read_bytes()


def test_every_truncation_of_a_file_is_a_located_error(tmp_path, saved_demos) -> None:
    demos, data = saved_demos
    path = tmp_path / "cut.npz"
    for size in range(len(data)):
        path.write_bytes(data[:size])
        with pytest.raises(DemonstrationsError, match=str(path)):
            Demonstrations.load(path)
    path.write_bytes(data)
    assert _same(Demonstrations.load(path), demos)


def test_bit_flips_are_refused_or_change_nothing(tmp_path, saved_demos) -> None:
    demos, data = saved_demos
    rng = np.random.default_rng(14)
    path = tmp_path / "flip.npz"
    refused = 0
    for bit in rng.choice(len(data) * 8, size=400, replace=False):
        damaged = bytearray(data)
        damaged[bit // 8] ^= 1 << (bit % 8)
        path.write_bytes(bytes(damaged))
        try:
            back = Demonstrations.load(path)
        except DemonstrationsError as err:
            assert str(path) in str(err)
            refused += 1
        else:  # a flip in a field zip readers ignore (a time stamp, an attribute)
            assert _same(back, demos), f"bit {bit}: changed demonstrations were loaded"
    assert refused > 200  # most bytes are compressed data, guarded by the CRC


GOOD_ARRAYS: dict[str, Any] = dict(  # Any: np.savez(**...) also meets allow_pickle: bool
    format_version=np.int64(1),
    offsets=np.array([0, 2]),
    mdp_states=np.array([0, 1]),
    dfa_states=np.array([0, 1]),
    actions=np.array([0]),
)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"format_version": np.array([1, 1])},
            r"format_version must be one integer.*\(2,\)",
        ),
        ({"format_version": np.float64(1.0)}, "format_version must be one integer.*float64"),
        ({"format_version": np.array("1")}, "format_version must be one integer"),
        ({"offsets": np.array([0.0, 2.0])}, "offsets must be a 1-D integer array.*float64"),
        (
            {"offsets": np.array([[0, 2]])},
            r"offsets must be a 1-D integer.*\(1, 2\)",
        ),
        ({"actions": np.array([0.5])}, "actions must be a 1-D integer array"),
        ({"mdp_states": np.array([0, 1], dtype=object)}, "Python objects"),
        ({"extra": np.zeros(1)}, "unexpected member 'extra.npy'"),
    ],
    ids=[
        "version-shape",
        "version-float",
        "version-str",
        "float-offsets",
        "2d-offsets",
        "float-actions",
        "objects",
        "extra-array",
    ],
)
def test_foreign_arrays_are_located_errors(tmp_path, change, message) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, allow_pickle=True, **{**GOOD_ARRAYS, **change})
    with pytest.raises(DemonstrationsError, match=message) as info:
        Demonstrations.load(path)
    assert str(path) in str(info.value)


def test_a_header_that_lies_about_its_size_is_refused_before_reading(tmp_path) -> None:
    import io
    import zipfile

    path = tmp_path / "huge.npz"
    np.savez(path, **{k: v for k, v in GOOD_ARRAYS.items() if k != "offsets"})
    member = io.BytesIO()  # a valid zip member (CRC and all) whose header claims 8 TB
    header = {"descr": "<i8", "fortran_order": False, "shape": (10**12,)}
    np.lib.format.write_array_header_1_0(member, header)
    member.write(np.array([0, 2], dtype="<i8").tobytes())
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("offsets.npy", member.getvalue())
    with pytest.raises(DemonstrationsError, match=r"'offsets' declares shape \(1000000000000,\)"):
        Demonstrations.load(path)


DEMO_GARBAGE = st.one_of(
    st.none(),
    st.integers(-2, 2**70),
    st.floats(allow_nan=True),
    st.complex_numbers(max_magnitude=2),
    st.text(max_size=3),
    st.binary(max_size=3),
    st.lists(st.one_of(st.integers(-1, 3), st.none(), st.floats(0, 2), st.text(max_size=1))),
    st.lists(st.lists(st.integers(-1, 3), max_size=3), max_size=3),
    st.lists(st.lists(st.lists(st.integers(0, 2), max_size=2), max_size=2), max_size=2),
    st.builds(object),
)


@pytest.mark.slow
@settings(max_examples=300, derandomize=True, deadline=None)
@given(data=st.data())
def test_fuzz_demonstrations_construction_raises_only_demonstrations_error(data) -> None:
    # garbage on purpose: whatever hypothesis draws, of any type
    fields: dict[str, Any] = {"mdp_states": ([0, 1],), "dfa_states": ([0, 1],), "actions": ([0],)}
    for name in data.draw(st.sets(st.sampled_from(sorted(fields)), min_size=1)):
        fields[name] = data.draw(DEMO_GARBAGE, label=name)
    try:
        demos = Demonstrations(**fields)
    except DemonstrationsError:
        return
    for s, q, a in zip(demos.mdp_states, demos.dfa_states, demos.actions, strict=True):
        assert s.dtype == q.dtype == a.dtype == np.int64
        assert s.size == q.size == a.size + 1 and (s.size == 0 or s.min() >= 0)
