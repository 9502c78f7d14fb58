"""The transfer suite: does a learned reward transfer to layouts it never saw?

Families of environments (:mod:`transfer.families`), each with a task, a ground
truth and many layouts; the suite (:func:`run_transfer`) trains every learner on
one layout and scores it on held-out ones (docs/transfer.md). Imports torch
through ``irl``.
"""

from transfer.families import FAMILIES, families
from transfer.family import Family
from transfer.suite import SuiteConfig, learner_names, run_transfer

__all__ = ["FAMILIES", "Family", "SuiteConfig", "families", "learner_names", "run_transfer"]
