"""The one check of every output file a command writes (``--plot``, ``--report``,
``--out``, ``--record``, ``-o``), made before any work: see
:func:`pneu_twin.bag.writer.check_writable`."""
from __future__ import annotations

import os
from pathlib import Path

from pneu_twin.bag.writer import OutputPathError, check_writable
from pneu_twin.commands.usage import UsageError


def check_output_file(path: str | os.PathLike[str] | None, option: str, *,
                      overwrite: bool = True, min_free_bytes: int = 0) -> Path | None:
    """:func:`check_writable` as a usage error (one line, exit status 2); None passes.

    :param path: the output file, or None when the option was not given.
    :param option: the option's name for the message.
    """
    if path is None:
        return None
    try:
        return check_writable(path, option=option, overwrite=overwrite,
                              min_free_bytes=min_free_bytes)
    except OutputPathError as error:
        raise UsageError(str(error)) from None
