"""The heavier ``todirl`` commands (``demo``, ``experiment``), and the error they share
with the rest of the command line."""

from __future__ import annotations

import click

__all__ = ["UserError"]


class UserError(click.ClickException):
    """A mistake in the input or the options: printed as one line ``Error: ...``, exit 2."""

    exit_code = 2
