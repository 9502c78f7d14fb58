"""Environment adapters: toy-text ``P`` tables (:func:`automata.envs.from_gymnasium`)."""

from __future__ import annotations

import numpy as np
import pytest

from automata.envs import from_gymnasium
from automata.errors import MDPError

# --- Gymnasium -----------------------------------------------------------------

# A toy-text P with a duplicated next state and a terminal state with moves:
#   P[0][0]: 0.5 -> 1, 0.25 -> 1 again, 0.25 -> 0       (summed: 0.25 / 0.75)
#   P[0][1]: 1.0 -> 2, terminated                       (2 is terminal)
#   P[1][*]: 1.0 -> 0
#   P[2][*]: 1.0 -> 0  (Gymnasium lists moves from a terminal state, e.g. CliffWalking)
TOY_P = {
    0: {0: [(0.5, 1, 0.0, False), (0.25, 1, 0.0, False), (0.25, 0, 0.0, False)],
        1: [(1.0, 2, 1.0, True)]},
    1: {0: [(1.0, 0, 0.0, False)], 1: [(1.0, 0, 0.0, False)]},
    2: {0: [(1.0, 0, 0.0, False)], 1: [(1.0, 0, 0.0, False)]},
}  # fmt: skip


def test_from_gymnasium_dict_absorbs_terminal_states() -> None:
    mdp = from_gymnasium(TOY_P, initial=[1, 0, 0], labels=lambda s: f"c{s}")
    P = mdp.to_dense()
    np.testing.assert_array_equal(P[0, 0], [0.25, 0.75, 0.0])  # duplicates summed
    np.testing.assert_array_equal(P[2], [[0, 0, 1], [0, 0, 1]])  # terminal -> self-loops
    assert mdp.labels[2] == frozenset({"c2"})
    kept = from_gymnasium(TOY_P, initial=[1, 0, 0], terminal="keep")
    np.testing.assert_array_equal(kept.to_dense()[2], [[1, 0, 0], [1, 0, 0]])


def test_from_gymnasium_errors() -> None:
    with pytest.raises(MDPError, match="initial is required"):
        from_gymnasium(TOY_P)
    with pytest.raises(MDPError, match="no toy-text transition dictionary"):
        from_gymnasium(object())
    broken = {0: {0: [(1.0, 0, 0.0)]}}
    with pytest.raises(MDPError, match=r"\(probability, next_state, reward, terminated\)"):
        from_gymnasium(broken, initial=[1])
    with pytest.raises(MDPError, match="terminal must be"):
        from_gymnasium(TOY_P, initial=[1, 0, 0], terminal="drop")  # type: ignore[arg-type]


def test_from_gymnasium_frozenlake() -> None:
    gym = pytest.importorskip("gymnasium")
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True)
    desc = env.unwrapped.desc
    mdp = from_gymnasium(env, labels=lambda s: desc.flat[s].decode())
    assert (mdp.num_states, mdp.num_actions) == (64, 4)
    assert mdp.initial[0] == 1.0 and mdp.labels[63] == frozenset({"G"})
    # slippery: from s0 moving down (a=1) goes down/left/right w.p. 1/3 each;
    # left and "stay" are the same cell, so the duplicate entries are summed
    nxt, prob = mdp.successors(0, 0)  # left: up/left/down -> stay, stay, down
    np.testing.assert_array_equal(nxt, [0, 8])
    np.testing.assert_allclose(prob, [2 / 3, 1 / 3])
    holes = [s for s in range(64) if desc.flat[s] == b"H"]
    for s in [*holes, 63]:
        np.testing.assert_array_equal(mdp.to_dense()[s, :, s], np.ones(4))


def test_from_gymnasium_cliffwalking_goal_becomes_absorbing() -> None:
    gym = pytest.importorskip("gymnasium")
    env_id = "CliffWalking-v1" if "CliffWalking-v1" in gym.registry else "CliffWalking-v0"
    mdp = from_gymnasium(gym.make(env_id))
    assert (mdp.num_states, mdp.num_actions) == (48, 4)
    assert mdp.initial[36] == 1.0  # start: bottom-left of the 4 x 12 grid
    P = mdp.to_dense()
    np.testing.assert_array_equal(P[47, :, 47], np.ones(4))  # the goal, moves in P: absorbed
    # actions: 0 up, 1 right, 2 down, 3 left
    assert P[36, 1, 36] == 1.0  # right from the start steps onto the cliff: back to the start
    assert P[36, 0, 24] == 1.0  # up from the start: (2, 0)
    assert P[24, 2, 36] == 1.0  # down from (2, 0): the start
    assert P[35, 2, 47] == 1.0  # down from (2, 11): the goal


def test_from_gymnasium_taxi() -> None:
    gym = pytest.importorskip("gymnasium")
    env_id = "Taxi-v4" if "Taxi-v4" in gym.registry else "Taxi-v3"
    env = gym.make(env_id).unwrapped
    mdp = from_gymnasium(env)
    assert (mdp.num_states, mdp.num_actions) == (500, 6)
    # the only terminal states: passenger delivered, taxi at the destination (4 of them)
    delivered = [s for s in range(500) if env.decode(s)[2] == env.decode(s)[3]]
    absorbing = [s for s in range(500) if np.all(mdp.to_dense()[s, :, s] == 1.0)]
    assert len(absorbing) == 4 and set(absorbing) <= set(delivered)
    assert mdp.initial.sum() == pytest.approx(1.0) and (mdp.initial > 0).sum() == 300


def _toy(entry: object, *, row: object = None) -> dict:
    """TOY_P with P[1][0] replaced by ``[entry]`` (or P[1] by ``row``)."""
    P = {s: dict(actions) for s, actions in TOY_P.items()}
    P[1] = row if row is not None else {0: [entry], 1: TOY_P[1][1]}
    return P


@pytest.mark.parametrize(
    ("P", "message"),
    [
        (_toy(None, row=[[(1.0, 0, 0.0, False)], [(1.0, 0, 0.0, False)]]),
         r"P\[1\] must be a dict \{action: \[\(probability, next_state, reward, terminated\)"),
        (_toy((1.0, 1.7, 0.0, False)), r"P\[1\]\[0\] names next state 1\.7; expected an integer"),
        (_toy((1.0, True, 0.0, False)), r"P\[1\]\[0\] names next state True; expected an integer"),
        (_toy((1.0, 3, 0.0, False)), r"P\[1\]\[0\] names next state 3, not in \[0, 3\)"),
        (_toy((1.0, 0, 0.0, "False")), r"P\[1\]\[0\] has terminated='False'; expected True or"),
        (_toy((1 + 0j, 0, 0.0, False)), r"P\[1\]\[0\] has probability \(1\+0j\); expected a real"),
        (_toy(("1", 0, 0.0, False)), r"P\[1\]\[0\] has probability '1'; expected a real"),
        (_toy((1.0, 0, 0.0)), r"P\[1\]\[0\] entries must be \(probability, next_state"),
        (_toy(None, row={0: (1.0, 0, 0.0, False), 1: TOY_P[1][1]}), r"P\[1\]\[0\] entries must"),
        (_toy(None, row={0: TOY_P[1][0]}), r"P\[1\] must have the actions 0\.\.1"),
    ],
    ids=["row-list", "float-next", "bool-next", "next-out-of-range", "string-done",
         "complex-prob", "string-prob", "3-tuple", "entries-not-list", "missing-action"],
)  # fmt: skip
def test_from_gymnasium_bad_entries_name_state_and_action(P: dict, message: str) -> None:
    with pytest.raises(MDPError, match=message):
        from_gymnasium(P, initial=[1, 0, 0])


def test_from_gymnasium_accepts_numpy_scalars() -> None:
    # numpy integers, floats and bools are what some toy-text tables hold
    P = {0: {0: [(np.float32(1.0), np.int64(1), 0.0, np.bool_(True))]},
         1: {0: [(1, 0, 0.0, False)]}}  # fmt: skip
    mdp = from_gymnasium(P, initial=[1, 0])
    np.testing.assert_array_equal(mdp.to_dense()[:, 0], [[0, 1], [0, 1]])


def test_from_gymnasium_refuses_a_list_for_p() -> None:
    with pytest.raises(MDPError, match=r"P must be a dict \{state: \{action:.*got a list"):
        from_gymnasium([{0: [(1.0, 0, 0.0, False)]}], initial=[1])


def test_docstring_examples() -> None:
    import doctest

    import automata.envs

    result = doctest.testmod(automata.envs, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
