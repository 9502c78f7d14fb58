"""A task DFA as a reward machine file of the reward_machines project's text format.

The format (one machine per file, read line by line with Python literals)::

    0        # initial state
    [3, 4]   # terminal states
    (0,0,'!key&!goal&!hole',ConstantRewardFunction(0))
    (0,1,'key',ConstantRewardFunction(0))
    ...

Line 1 is the initial state, line 2 the list of terminal states, and every
further line one transition ``(u1, u2, dnf, reward function)``: ``dnf`` is a
disjunction of conjunctions of literals written with ``|``, ``&`` and ``!``
and no parentheses (``True`` for every letter), and a transition is taken when
its ``dnf`` holds on the set of propositions true at that step. Transitions out
of terminal states are not listed (the reader ignores them); a transition into
one ends the episode.

The DFA maps onto it as follows (docs/semantics.md, Semantics 5). The
reader merges all terminal states into one and keeps one transition per
state and target, so only *success* can be terminal: the accepting states are
the terminal states, and each state's transitions into them are written as
one line (the disjunction of their guards) paying ``success_reward``. The
trap (failure) is an ordinary state entered with ``failure_reward``, where the
machine stays with reward 0 (``'True'`` self-loop); every other transition
pays 0. Each guard is written as a sum of products over the task's atoms,
exact on the letters of the alphabet (under an exclusive alphabet, letters
with two atoms never occur and may match more than one line).

One difference is in the *driver*, not the file: the reward_machines
environments start the machine in its initial state without reading the
reset state's label, while ``automata.product`` and
:class:`automata.wrappers.TaskWrapper` read it (Semantics 1). Both agree
whenever the reset state has no label; otherwise feed that first label to the
machine as well.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from automata.atomic import write_atomic
from automata.guards import Guard, disjunction
from automata.product_mdp import _dfa_of

__all__ = ["to_reward_machine", "write_reward_machine"]

_NAME = re.compile(r"[A-Za-z0-9_]+")


def _dnf(guard: Guard, care: Guard, atoms: tuple[str, ...]) -> str:
    """The guard as ``a&!b|c`` (their parser has no parentheses), exact wherever ``care`` holds."""
    rank = {name: i for i, name in enumerate(atoms)}
    cubes = sorted(
        (sorted(cube, key=lambda lit: rank[lit[0]]) for cube in guard.cover(care)),
        key=lambda cube: [rank[name] for name, _ in cube],
    )
    terms = [
        "&".join(("" if pol else "!") + name for name, pol in cube) or "True" for cube in cubes
    ]
    return "|".join(terms) if terms else "False"


def _number(value: float) -> str:
    return repr(int(value)) if float(value).is_integer() else repr(float(value))


def to_reward_machine(
    task: Any, *, success_reward: float = 1.0, failure_reward: float = 0.0
) -> str:
    """The text of a reward machine file for a task's DFA (see the module docstring).

    Args:
        task: a compiled task (``.dfa``) or a bare DFA.
        success_reward: the reward of a transition into an accepting state.
        failure_reward: the reward of a transition into a trap.

    Returns:
        The file's text.

    Raises:
        ValueError: an atom name the format cannot carry (only letters, digits and
            ``_``; not ``True``/``False``), or an initial state that already absorbs
            (the format has no machine that is decided before it starts).
    """
    dfa = _dfa_of(task)
    for name in dfa.atoms:
        if not _NAME.fullmatch(name) or name in ("True", "False"):
            raise ValueError(
                f"atom {name!r} cannot be written in a reward machine formula: use letters, "
                "digits and '_' only (and not True/False)"
            )
    accepting, traps = dfa.accepting, dfa.traps
    if dfa.initial in accepting or dfa.initial in traps:
        kind = "accepting" if dfa.initial in accepting else "a trap"
        raise ValueError(
            f"the initial state {dfa.initial} is already {kind}; a reward machine cannot start "
            "where the task is decided"
        )
    lines = [f"{dfa.initial} # initial state", f"{sorted(accepting)} # terminal states"]
    for q in range(dfa.num_states):
        if q in accepting:
            continue
        if q in traps:  # failure: the machine stays, earning nothing
            lines.append(f"({q},{q},'True',ConstantRewardFunction(0))")
            continue
        to_accept = [g for g, t in dfa.edges[q] if t in accepting]
        for guard, target in sorted(dfa.edges[q], key=lambda edge: edge[1]):
            if target in accepting:
                continue
            reward = failure_reward if target in traps else 0.0
            formula = _dnf(guard, dfa.care, dfa.atoms)
            lines.append(f"({q},{target},'{formula}',ConstantRewardFunction({_number(reward)}))")
        if to_accept:  # the reader keeps one transition per (state, terminal): one line
            target = min(t for _, t in dfa.edges[q] if t in accepting)
            formula = _dnf(disjunction(to_accept), dfa.care, dfa.atoms)
            lines.append(
                f"({q},{target},'{formula}',ConstantRewardFunction({_number(success_reward)}))"
            )
    return "\n".join(lines) + "\n"


def write_reward_machine(
    task: Any,
    path: str | os.PathLike[str],
    *,
    success_reward: float = 1.0,
    failure_reward: float = 0.0,
) -> Path:
    """Writes :func:`to_reward_machine` to ``path`` atomically; returns the path."""
    text = to_reward_machine(task, success_reward=success_reward, failure_reward=failure_reward)
    return write_atomic(path, text)
