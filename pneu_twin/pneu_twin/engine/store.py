"""Finished task results in a folder, one ``<task digest>.json`` each: resume a sweep.

The client writes them (never a worker: workers on other machines share no disk),
atomically, as each task finishes; a sweep started again with the same folder loads
every task whose digest (its inputs and the model code) has a file, and runs the
rest.  Floats are written with ``repr`` (JSON does), so a loaded result equals the
computed one to the bit.
"""
from __future__ import annotations

import json
from pathlib import Path

from .tasks import TASK_SCHEMA, RunOutcome, Task


class TaskStore:
    """Task results under ``folder`` (created on first save).

    :param folder: where the ``<digest>.json`` files live.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def path(self, task: Task) -> Path:
        return self.folder / f'{task.digest}.json'

    def load(self, task: Task) -> list[RunOutcome] | None:
        """The stored outcomes of ``task``, or None (missing, unreadable, or not its own)."""
        path = self.path(task)
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if stored.get('schema') != TASK_SCHEMA or stored.get('digest') != task.digest:
            return None
        outcomes = stored.get('outcomes')
        if not isinstance(outcomes, list) or len(outcomes) != len(task.runs):
            return None
        try:
            return [RunOutcome(**item) for item in outcomes]
        except TypeError:
            return None

    def save(self, task: Task, outcomes: list[RunOutcome]) -> None:
        """Write ``task``'s outcomes (temporary file, then rename: no half-written result)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.path(task)
        tmp = path.with_suffix('.tmp')
        tmp.write_text(json.dumps({'schema': TASK_SCHEMA, 'digest': task.digest,
                                   'outcomes': [o.to_dict() for o in outcomes]},
                                  allow_nan=False) + '\n')
        tmp.replace(path)
