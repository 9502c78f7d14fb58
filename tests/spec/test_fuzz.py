"""A small seeded fuzz target: hostile inputs through the task language and the DFA
readers end in a result or a todirl error (``SpecError`` and its subclasses, such as
``FormatError``), never another exception, and each within a time bound (issue 14).

The generator mixes what broke before: random bytes and tokens, deep nesting, huge
numbers, and truncations and single-character mutations of valid files.
"""

from __future__ import annotations

import functools
import json
import random
import re
import time
from collections.abc import Callable, Iterator

import pytest

import spec
from automata import formats
from automata.errors import SpecError
from spec.limits import MAX_FORMULA_CHARS, MAX_NESTING

SEED = 14
CASES = 60  # per reader
TIME_BOUND = 10.0  # CPU seconds per input (most take milliseconds; CPU, not wall clock:
# another process's load does not count)

TASK_FILE = """\
exclusive atoms O1 O2 O3 OB
let safe = G !OB
task complete = F(O1 & F(O2 & F O3)) & safe   # ordered visits
task regex = {(!O1)* ; O1 ; true*} & safe
task bounded = {O1{2,3} ; O2} | X[!] last
"""

PIECES = [
    "(", ")", "{", "}", "!", "&", "|", "->", "<->", "X", "F", "G", "U", "R", "W", "WX",
    "a", "b", "O1", "true", "last", ";", "*", "+", "?", "{3}", "{2,}", "{,5}", "{1,2}",
    "task", "let", "atoms", "exclusive", "=", "#", "\n", " ", '"x y"', "label", "->",
]  # fmt: skip


def _mutations(text: str, rng: random.Random) -> Iterator[str]:
    """Truncations, deletions and insertions of ``text``, and hostile pieces grafted on."""
    big = "".join(rng.choice("0123456789") for _ in range(5_000))  # past int()'s digit limit
    while True:
        choice = rng.randrange(9)
        at = rng.randrange(len(text) + 1)
        if choice == 0:
            yield text[:at]
        elif choice == 1:
            yield text[:at] + text[at + rng.randrange(1, 20) :]
        elif choice == 2:
            yield text[:at] + rng.choice(PIECES) + text[at:]
        elif choice == 3:
            depth = rng.choice([1_500, 3_000, 6_000])
            opener, closer = rng.choice([("(", ")"), ("[", "]"), ("!", ""), ("X ", ""), ("{", "}")])
            yield text[:at] + opener * depth + "a" + closer * depth + text[at:]
        elif choice == 4:
            yield text[:at] + big + text[at:]
        elif choice == 5:
            yield bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200))).decode("latin-1")
        elif choice == 7:  # a documented repetition of a body that may match ε (was cubic)
            rx = _repetition(rng)
            yield text + f"\ntask rep = {rx}\n" if "task" in text else f"{rx} & ({text})"
        elif choice == 8:  # a long chain, around the size limits (was seconds of Lark)
            size = rng.choice([MAX_NESTING + 10, MAX_FORMULA_CHARS // 4 + 10, 250_000])
            yield text[:at] + " | ".join(["O1"] * size) + text[at:]
        else:
            yield " ".join(rng.choice(PIECES) for _ in range(rng.randrange(1, 40)))


# (O1;O2?|O2){380,545} is left out: its minimal DFA tracks two counts (about 150 000
# states), so it ends in the state limit, after seconds
BODIES = ["O1?", "O1?;O2?", "(O1|O2)?", "O1*;O2?", "(O1;O2)*", "!O1", "O1+", "O1;O2?"]


def _repetition(rng: random.Random) -> str:
    """``{(body){low,high}}`` with the documented bounds (high up to 1000)."""
    high = rng.choice([rng.randrange(1001), 1000])
    return f"{{({rng.choice(BODIES)}){{{rng.randrange(high + 1)},{high}}}}}"


def _valid_dfa_texts() -> tuple[str, str]:
    dfa = spec.compile("F(a & X b) & G !c", atoms=["a", "b", "c"]).dfa
    return formats.to_json(dfa), formats.to_hoa(dfa)


def _outcome(read: Callable[[str], object], text: str) -> str:
    start = time.process_time()
    try:
        read(text)
        outcome = "result"
    except SpecError:
        outcome = "error"
    elapsed = time.process_time() - start
    assert elapsed < TIME_BOUND, f"{elapsed:.1f} s on {text[:80]!r}..."
    return outcome


def _readers() -> dict[str, tuple[Callable[[str], object], str]]:
    json_text, hoa_text = _valid_dfa_texts()
    return {
        "task file": (spec.loads, TASK_FILE),
        "formula": (spec.compile, "F(O1 & F O2) & G !OB"),
        "json": (formats.from_json, json_text),
        "hoa": (formats.from_hoa, hoa_text),
    }


@pytest.mark.slow
@pytest.mark.parametrize("reader", ["task file", "formula", "json", "hoa"])
def test_hostile_inputs_end_in_a_result_or_a_todirl_error(reader):
    read, valid = _readers()[reader]
    rng = random.Random(f"{SEED}-{reader}")
    outcomes = {"result": 0, "error": 0}
    inputs = _mutations(valid, rng)
    for _ in range(CASES):
        outcomes[_outcome(read, next(inputs))] += 1
    assert _outcome(read, valid) == "result"
    # the generator reaches both sides: it would check little if everything failed
    assert outcomes["error"] > CASES // 4, outcomes
    assert outcomes["result"] > 0 or reader in ("json", "hoa"), outcomes


def test_json_documents_of_the_wrong_shape_are_format_errors():
    json_text, _ = _valid_dfa_texts()
    doc = json.loads(json_text)
    rng = random.Random(SEED)
    # none of these is valid for any top-level field
    hostile_values = [None, -1, 2.5, 10**30, "x", [[[]]], "0" * 5_000]
    for _ in range(CASES):
        mutated = json.loads(json_text)
        key = rng.choice(list(doc))
        mutated[key] = rng.choice(hostile_values)
        assert _outcome(formats.from_json, json.dumps(mutated)) == "error", (key, mutated[key])


@pytest.mark.slow
def test_documented_repetitions_of_any_body_compile_and_count():
    # bounds up to 1000 over bodies that match ε or not: each compiles (within the CPU
    # bound) and accepts O1^n exactly when n is a sum of low..high lengths the body
    # matches (an independent count: Python's re backtracks for ever on these)
    rng = random.Random(f"{SEED}-repetitions")
    for _ in range(CASES // 6):
        formula = _repetition(rng)
        start = time.process_time()
        dfa = spec.compile(formula, atoms=["O1", "O2"], exclusive=True).dfa
        assert time.process_time() - start < TIME_BOUND, formula
        body = formula[2 : formula.rindex(")")]
        low, high = map(int, formula[formula.rindex("{") + 1 : -2].split(","))
        for n in {1, max(low, 1), high, high + 1}:
            assert dfa.accepts([{"O1"}] * n) == _sum_of_lengths(body, n, low, high), (formula, n)


def _sum_of_lengths(body: str, n: int, low: int, high: int) -> bool:
    """Whether O1^n is low..high words of ``body`` (each O1^j) one after the other."""
    pattern = re.compile(body.replace("O1", "1").replace("O2", "2").replace(";", "")
                         .replace("!1", "[02]").replace("(", "(?:"))  # fmt: skip
    lengths = [j for j in range(n + 1) if pattern.fullmatch("1" * j)]
    sums, reached = 1, 0  # bit s: a sum of s is reachable with k words (k = 0 first)
    for k in range(high + 1):
        if k >= low:
            reached |= sums
        sums = functools.reduce(lambda acc, j: acc | (sums << j), lengths, 0) & ((2 << n) - 1)
    return bool(reached >> n & 1)
