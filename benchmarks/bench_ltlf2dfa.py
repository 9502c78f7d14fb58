"""Cross-check: ``syntax="ltlf2dfa"`` reads what ltlf2dfa reads, as ltlf2dfa reads it.

Random texts in ltlf2dfa's notation (chains of -> <-> U R without parentheses,
glued operators such as ``Fa``, constants in any case, ``last``) go to both
tools. Each text must be refused by both, or accepted by both with the same
language: every non-empty trace up to ``LENGTH`` steps over a, b, c is run
through our DFA and through ltlf2dfa's (its ``to_dfa()`` DOT output, through
MONA). ltlf2dfa accepts the empty trace for some formulas (``G a``), where we
never do (docs/semantics.md), so the empty trace is left out.

Needs ``pip install ltlf2dfa`` and MONA (``apt-get install mona``): a bench-only
dependency (``pip install -e ".[bench]"``), never one of the library or its tests.

Run: ``python -m benchmarks ltlf2dfa`` (``BENCH_LTLF2DFA_TEXTS=N`` texts, default 150).
"""

from __future__ import annotations

import itertools
import os
import random
import re
import shutil
import time
import warnings
from dataclasses import dataclass

import spec
from spec.parse import Syntax

TEXTS = int(os.environ.get("BENCH_LTLF2DFA_TEXTS", "150"))
LENGTH = 4
ATOMS = ("a", "b", "c")
LEAVES = ("a", "b", "c", "a", "b", "true", "True", "FALSE", "last", "LAST", "O1")
UNARY = ("!", "~", "X", "WX", "F", "G")
BINARY = ("&", "|", "->", "<->", "U", "R", "=>", "<=>", "&&", "||")


def random_text(rng: random.Random, depth: int = 3) -> str:
    """A random text in ltlf2dfa's notation, parenthesised only now and then."""
    roll = rng.random()
    if depth == 0 or roll < 0.25:
        return rng.choice(LEAVES)
    if roll < 0.5:
        op, arg = rng.choice(UNARY), random_text(rng, depth - 1)
        glue = rng.choice(["", " ", "("])  # "" makes Fa, G!a, ... (some of them errors)
        return f"{op}({arg})" if glue == "(" else f"{op}{glue}{arg}"
    parts = [random_text(rng, depth - 1) for _ in range(rng.randint(2, 3))]
    text = parts[0]
    for part in parts[1:]:
        text += f" {rng.choice(BINARY)} {part}"
    return f"({text})" if rng.random() < 0.3 else text


@dataclass
class MonaDFA:
    """ltlf2dfa's DOT automaton: edges as (source, label, target)."""

    initial: int
    accepting: frozenset[int]
    edges: dict[int, list[tuple[str, int]]]

    @classmethod
    def from_dot(cls, dot: str) -> MonaDFA:
        accepting = re.search(r"node \[shape = doublecircle\];([^\n]*)", dot)
        initial = re.search(r"init -> (\d+);", dot)
        if initial is None:
            raise ValueError("no initial state in ltlf2dfa's DOT output")
        edges: dict[int, list[tuple[str, int]]] = {}
        for source, target, label in re.findall(r'(\d+) -> (\d+) \[label="([^"]*)"\];', dot):
            edges.setdefault(int(source), []).append((label, int(target)))
        states = re.findall(r"\d+", accepting.group(1)) if accepting else []
        return cls(int(initial.group(1)), frozenset(map(int, states)), edges)

    def accepts(self, trace: tuple[frozenset[str], ...]) -> bool:
        q = self.initial
        for letter in trace:
            q = next(t for label, t in self.edges.get(q, []) if _label_holds(label, letter))
        return q in self.accepting


def _label_holds(label: str, letter: frozenset[str]) -> bool:
    """A MONA/sympy edge label (``~a & b | c``, ``true``) on one letter."""

    def word(match: re.Match[str]) -> str:
        w = match.group()
        return {"true": "True", "false": "False"}.get(w, str(w.lower() in letter))

    python = re.sub(r"[A-Za-z_][A-Za-z0-9_]*", word, label)
    python = python.replace("~", " not ").replace("&", " and ").replace("|", " or ")
    return bool(eval(python, {"__builtins__": {}}))  # only True/False/not/and/or/()


def theirs(text: str) -> MonaDFA | str:
    """ltlf2dfa's automaton, or the name of the error it raised."""
    from ltlf2dfa.parser.ltlf import LTLfParser

    try:
        formula = LTLfParser()(text)
    except Exception as err:  # its parser raises Lark's and its own errors
        return type(err).__name__
    return MonaDFA.from_dot(formula.to_dfa())


def ours(text: str, syntax: Syntax = "ltlf2dfa") -> spec.Task | str:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", spec.SpecWarning)
            return spec.compile(text, atoms=ATOMS, syntax=syntax)
    except spec.SpecError as err:
        return err.message


def main(syntax: Syntax = "ltlf2dfa") -> None:
    """Run the cross-check (``syntax``: ours to compare; anything but "ltlf2dfa" must
    show mismatches, which is how this check is checked)."""
    try:
        import ltlf2dfa  # noqa: F401
    except ImportError:
        print('ltlf2dfa is not installed: pip install -e ".[bench]" (and apt-get install mona)')
        return
    if shutil.which("mona") is None:
        print("MONA is not installed (apt-get install mona): ltlf2dfa's to_dfa() needs it")
        return
    rng = random.Random(14)
    letters = [
        frozenset(c) for r in range(len(ATOMS) + 1) for c in itertools.combinations(ATOMS, r)
    ]
    traces = [t for n in range(1, LENGTH + 1) for t in itertools.product(letters, repeat=n)]
    both_refuse = both_read = 0
    mismatches: list[str] = []
    seconds = {"ours": 0.0, "theirs": 0.0}
    for _ in range(TEXTS):
        text = random_text(rng)
        start = time.perf_counter()
        mine = ours(text, syntax)
        seconds["ours"] += time.perf_counter() - start
        start = time.perf_counter()
        other = theirs(text)
        seconds["theirs"] += time.perf_counter() - start
        if isinstance(mine, str) and isinstance(other, str):
            both_refuse += 1
            continue
        if isinstance(mine, str) or isinstance(other, str):
            mismatches.append(f"{text!r}: ours {mine!r}, ltlf2dfa {other!r}")
            continue
        differ = next((t for t in traces if mine.dfa.accepts(list(t)) != other.accepts(t)), None)
        if differ is None:
            both_read += 1
        else:
            mismatches.append(f"{text!r}: the trace {[set(x) for x in differ]} is read differently")
    print(f"{TEXTS} random texts in ltlf2dfa's notation ({len(traces)} traces each)")
    print(f"  both refuse: {both_refuse}   both read, same language: {both_read}")
    print(f"  seconds: ours {seconds['ours']:.2f}, ltlf2dfa (parse + MONA) {seconds['theirs']:.2f}")
    print(f"  mismatches: {len(mismatches)}")
    for line in mismatches:
        print(f"    {line}")


if __name__ == "__main__":
    main()
