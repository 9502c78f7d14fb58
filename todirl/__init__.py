"""todirl: task-oriented deep inverse reinforcement learning (command line and umbrella).

``todirl.Error`` is the root of every error todirl raises on purpose
(:class:`automata.errors.TodirlError`; the hierarchy is in ``automata.errors``).
"""

from automata.errors import TodirlError as Error

__all__ = ["Error", "__version__"]

__version__ = "0.1.0"
