"""The one error type of the ``pneu`` subcommands: a user mistake.

In a module of its own so that the commands and the dispatcher (:mod:`pneu_twin.cli`)
both import it and neither imports the other.
"""
from __future__ import annotations


class UsageError(Exception):
    """A user mistake: printed as one line `pneu COMMAND: error: ...`, exit status 2."""
