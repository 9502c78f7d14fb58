"""The examples in the docstrings of spec's modules run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["spec.ast", "spec.holds", "spec.parse", "spec.compile"])
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failures, tried = doctest.testmod(module, verbose=False)
    assert tried > 0 and failures == 0
