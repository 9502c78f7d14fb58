"""``--syntax {todirl,spot,ltlf2dfa}``: the commands that read task files read their
formulas with another tool's conventions (``spec.load(..., syntax=)``), unless the
file names its own with a ``syntax`` statement (issue 14)."""

from __future__ import annotations

from pathlib import Path

import pytest

from spec.parse import SYNTAXES
from tests.cli.test_cli import todirl
from todirl.cli import SYNTAX_CHOICES


@pytest.fixture
def next_a(tmp_path: Path) -> Path:
    # X is strong in todirl and ltlf2dfa (a next step must exist), weak in Spot's LTLf
    path = tmp_path / "next.task"
    path.write_text("atoms a\ntask t = X a\n")
    return path


def test_the_choices_are_the_syntaxes_spec_reads():
    assert SYNTAX_CHOICES == SYNTAXES


@pytest.mark.parametrize(
    ("syntax", "code"),
    [(None, 1), ("todirl", 1), ("ltlf2dfa", 1), ("spot", 0)],
    ids=["default", "todirl", "ltlf2dfa", "spot"],
)
def test_check_reads_the_formula_in_the_syntax_given(next_a, syntax, code):
    options = [] if syntax is None else ["--syntax", syntax]
    result = todirl("check", next_a, "--trace", "{}", *options)  # one step: no next one
    assert result.returncode == code, result.stdout + result.stderr
    assert ("accepted" if code == 0 else "rejected") in result.stdout


def test_compile_reads_an_operator_chain_as_spot_does(tmp_path):
    # without declared atoms, Spot reads GFa as G F a; in todirl it is an atom's name
    path = tmp_path / "chain.task"
    path.write_text("task t = GFa\n")
    ours = todirl("compile", path)
    spot = todirl("compile", path, "--syntax", "spot")
    assert ours.returncode == 0 and spot.returncode == 0, ours.stderr + spot.stderr
    assert "atoms     GFa (any subset per step)" in ours.stdout
    assert "Spot reads it as 'G F a'" in ours.stderr  # the ambiguity warning
    assert "atoms     a (any subset per step)" in spot.stdout
    assert "states    2" in spot.stdout and "Warning" not in spot.stderr


def test_a_files_own_syntax_statement_wins_over_the_option(next_a, tmp_path):
    weak = tmp_path / "weak.task"
    weak.write_text("syntax todirl\natoms a\ntask t = WX a\n")
    # next.task read as Spot reads it (X weak) equals weak.task, which stays todirl's
    assert todirl("equiv", next_a, weak, "--syntax", "spot").returncode == 0
    assert todirl("equiv", next_a, weak).returncode == 1
    assert todirl("diff", next_a, weak, "--syntax", "spot").returncode == 0


def test_diff_drop_reads_the_file_and_the_conjunct_in_the_syntax_given(tmp_path):
    path = tmp_path / "two.task"
    path.write_text("atoms a b\nlet later = X a\ntask t = later & F b\n")
    result = todirl("diff", path, "--drop", "F b", "--syntax", "spot")
    assert result.returncode == 1, result.stdout + result.stderr
    # X a weak, F b dropped: the one-step trace {} is accepted by B only
    assert "only B accepts: {}" in result.stdout
    dropped_let = todirl("diff", path, "--drop", "later", "--syntax", "spot")
    assert dropped_let.returncode == 1, dropped_let.stdout + dropped_let.stderr


def test_an_unknown_syntax_is_a_usage_error(next_a):
    result = todirl("compile", next_a, "--syntax", "ltl2tgba")
    assert result.returncode == 2
    assert "'--syntax'" in result.stderr and "spot" in result.stderr
