"""The engine flags every study command shares: ``--workers N | --scheduler ADDRESS``.

No flag: the work runs in this process, without Dask.  ``--workers N``: a local
Dask cluster of N worker processes.  ``--scheduler ADDRESS``: a running cluster
(``dask scheduler`` plus ``dask worker ADDRESS`` on machines with this checkout
bootstrapped and ``scripts/env.sh`` sourced).  Results are identical on every engine.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from pneu_twin.commands.usage import UsageError


def add_engine_arguments(parser: argparse.ArgumentParser) -> Any:
    """Add the two flags as a mutually exclusive group; returns the group (for an alias).

    :param parser: the command's parser.
    """
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument('--workers', type=int, metavar='N',
                        help='start a local Dask cluster of N worker processes '
                             '(default: in this process, no Dask)')
    engine.add_argument('--scheduler', metavar='ADDRESS',
                        help='use a running Dask scheduler, e.g. tcp://10.0.0.5:8786')
    return engine


def make_executor(workers: int | None, scheduler: str | None) -> Any:
    """The executor the flags ask for.

    :param workers: ``--workers`` (None: not given); must be >= 1.
    :param scheduler: ``--scheduler`` (None: not given).
    :raises UsageError: workers < 1, or a scheduler that cannot be reached or has no worker.
    """
    from pneu_twin.engine.executors import EngineError, InProcessExecutor, dask_executor

    if workers is not None and workers < 1:
        raise UsageError(f'--workers {workers} must be at least 1')
    if workers is None and scheduler is None:
        return InProcessExecutor()
    try:
        return dask_executor(workers=workers, scheduler=scheduler)
    except EngineError as error:
        raise UsageError(f'--scheduler: {error}') from None


class ProgressBar:
    """One tqdm bar on stderr (count, rate, ETA), opened at the first update.

    :param desc: the bar's label.
    :param unit: what it counts.
    """

    def __init__(self, desc: str, unit: str) -> None:
        self.desc = desc
        self.unit = unit
        self.bar = None

    def update(self, done: int, total: int, postfix: str | None = None) -> None:
        """Show ``done`` of ``total``."""
        from tqdm import tqdm

        if self.bar is None:
            self.bar = tqdm(total=total, initial=done, unit=self.unit, desc=self.desc,
                            file=sys.stderr, dynamic_ncols=True, mininterval=0.5)
        if postfix is not None:
            self.bar.set_postfix_str(postfix, refresh=False)
        self.bar.update(done - self.bar.n)

    def write(self, line: str) -> None:
        """A line above the bar (or plain, before it opens)."""
        if self.bar is None:
            print(line, file=sys.stderr, flush=True)
        else:
            self.bar.write(line, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
