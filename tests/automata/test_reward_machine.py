"""automata.reward_machine: the file is read back by a port of the reward_machines project's
own reader (RewardMachine._load_reward_machine, evaluate_dnf, step) to the same machine."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from automata.reward_machine import to_reward_machine, write_reward_machine

from ._random_dfas import all_letters

# ---- a port of reward_machines/reward_machines/{reward_machine,reward_machine_utils}.py ----


class ConstantRewardFunction:
    def __init__(self, c):
        self.c = c

    def get_reward(self, s_info):
        return self.c


def evaluate_dnf(formula, true_props):
    if "|" in formula:
        return any(evaluate_dnf(f, true_props) for f in formula.split("|"))
    if "&" in formula:
        return all(evaluate_dnf(f, true_props) for f in formula.split("&"))
    if formula.startswith("!"):
        return not evaluate_dnf(formula[1:], true_props)
    if formula == "True":
        return True
    if formula == "False":
        return False
    return formula in true_props


class RewardMachine:
    terminal_u = -1

    def __init__(self, text):
        self.delta_u, self.delta_r, self.U = {}, {}, []
        lines = [line.rstrip() for line in text.splitlines()]
        scope = {"ConstantRewardFunction": ConstantRewardFunction}
        self.u0 = eval(lines[0], scope)
        terminal_states = eval(lines[1], scope)
        for e in lines[2:]:
            u1, u2, dnf_formula, reward_function = eval(e, scope)
            if u1 in terminal_states:
                continue
            if u2 in terminal_states:
                u2 = self.terminal_u
            for u in (u1, u2):
                if u not in self.U and u != self.terminal_u:
                    self.U.append(u)
            self.delta_u.setdefault(u1, {})[u2] = dnf_formula
            self.delta_r.setdefault(u1, {})[u2] = reward_function

    def step(self, u1, true_props):
        assert u1 != self.terminal_u
        u2 = self.terminal_u
        for candidate in self.delta_u[u1]:
            if evaluate_dnf(self.delta_u[u1][candidate], true_props):
                u2 = candidate
                break
        reward = 0
        if u1 in self.delta_r and u2 in self.delta_r[u1]:
            reward += self.delta_r[u1][u2].get_reward(None)
        return u2, reward, u2 == self.terminal_u


# ------------------------------------------------------------------------------------------

FORMULAS = [
    "F a & G !b",
    "a U (b & X c)",
    "G (a -> X b) & F c",
    "F (a & F (b & F c)) & G !d",
    "(!b U a) & F b",
    "{a ; b* ; c}",
]


def check_runs(task, text, rng, *, as_string: bool, success=1.0, failure=0.0) -> int:
    """Random traces: the machine's state is the DFA's; entering acceptance ends it with the
    success reward, entering the trap pays the failure reward once and stays there;
    returns how many traces were decided."""
    dfa = task.dfa
    rm = RewardMachine(text)
    assert rm.u0 == dfa.initial
    letters = all_letters(dfa.atoms, dfa.exclusive)
    decided = 0
    for _ in range(200):
        q = u = dfa.initial
        for _ in range(12):
            letter = letters[rng.integers(len(letters))]
            props = "".join(sorted(letter)) if as_string else letter
            was_trap = q in dfa.traps
            q = q if was_trap else dfa.step(q, letter)
            u, reward, done = rm.step(u, props)
            if q in dfa.accepting:
                assert (u, reward, done) == (-1, success, True)
                decided += 1
                break
            assert (u, done) == (q, False)
            assert reward == (failure if q in dfa.traps and not was_trap else 0)
        decided += q in dfa.traps
    return decided


@pytest.mark.slow
@settings(max_examples=24, deadline=None)
@given(formula=st.sampled_from(FORMULAS), exclusive=st.booleans(), seed=st.integers(0, 10**6))
def test_reader_gets_the_same_machine(formula: str, exclusive: bool, seed: int) -> None:
    task = spec.compile(formula, atoms=("a", "b", "c", "d"), exclusive=exclusive)
    text = to_reward_machine(task, failure_reward=-1)
    rng = np.random.default_rng(seed)
    # single-letter atoms: the reward_machines environments pass their events as a string
    check_runs(task, text, rng, as_string=True, failure=-1)
    check_runs(task, text, rng, as_string=False, failure=-1)


def test_multi_letter_atoms_and_a_file(tmp_path) -> None:
    tasks = spec.loads((__import__("pathlib").Path(__file__).parents[2] / "examples" / "tasks" /
                        "temporal_gridworld.task").read_text())  # fmt: skip
    task = next(iter(tasks.values()))
    path = write_reward_machine(task, tmp_path / "rm" / "t1.txt", success_reward=2.5)
    text = path.read_text()
    assert text.splitlines()[0] == "0 # initial state"
    ended = check_runs(task, text, np.random.default_rng(0), as_string=False, success=2.5)
    assert ended > 0


def test_hand_checked_file() -> None:
    """F a & G !b over exclusive a, b: 0 -a-> accept, 0 -b-> trap, else stay."""
    task = spec.compile("F a & G !b", atoms=("a", "b"), exclusive=True)
    lines = to_reward_machine(task, failure_reward=-0.5).splitlines()
    dfa = task.dfa
    (acc,) = dfa.accepting
    (trap,) = dfa.traps
    assert lines[1] == f"[{acc}] # terminal states"
    assert sorted(lines[2:]) == sorted(
        [
            "(0,0,'!a&!b',ConstantRewardFunction(0))",
            f"(0,{acc},'a',ConstantRewardFunction(1))",
            f"(0,{trap},'b',ConstantRewardFunction(-0.5))",
            f"({trap},{trap},'True',ConstantRewardFunction(0))",
        ]
    )


def test_bad_atom_and_absorbing_initial_state() -> None:
    from automata.dfa import DFA
    from automata.guards import TRUE, Guard

    g = Guard.atom("a|b")
    odd = DFA(atoms=("a|b",), exclusive=False, edges=(((g, 1), (~g, 0)), ((TRUE, 1),)),
              accepting=frozenset({1}))  # fmt: skip
    with pytest.raises(ValueError, match="cannot be written"):
        to_reward_machine(odd)
    never = DFA(atoms=("a",), exclusive=False, edges=(((TRUE, 0),),), accepting=frozenset())
    with pytest.raises(ValueError, match="initial state 0 is already a trap"):
        to_reward_machine(never)
