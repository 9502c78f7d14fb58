"""todirl: task-oriented deep inverse reinforcement learning (command line and umbrella)."""

__version__ = "0.1.0"
