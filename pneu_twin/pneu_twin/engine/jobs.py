"""Jobs: units of study work that are not one batch of closed-loop runs.

A fidelity reading (its fit and its nine trials), a regime map, a calibration's
local fit from one start or a chunk of its global-stage points: each is a
module-level function of plain, picklable arguments whose answer is JSON data.
They run on the same executors as the run tasks (:mod:`.executors`: in-process,
a local Dask cluster, an existing scheduler), with the same retries, and resume
from a :class:`JobStore` folder keyed by the job's inputs and the package's code.

Why the answer is JSON data: a result computed now, one computed on a worker of
another machine and one loaded from the store must be the same value, to the bit
and in type.  :func:`run_job` therefore returns ``json.loads(json.dumps(answer))``
on every engine (floats are written with ``repr``, which round-trips exactly), and
the caller rebuilds its own objects from that data.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

JOB_SCHEMA = 1
"""Version of the job hash and of the stored layout; bump when either changes."""


@lru_cache(maxsize=1)
def package_fingerprint() -> str:
    """sha-256 of every source and preset of ``pneu_twin`` and ``pneu_control.logic``,
    and of the model's compiled dependencies (:func:`.tasks.code_fingerprint`).

    Jobs run study code (fits, Taguchi analysis, readings, presets) on top of the
    model, so their resume key covers the whole package, not just the model: any
    change of the code gives other keys, and no stale answer is resumed.
    """
    import pneu_twin

    from .tasks import code_fingerprint

    root = Path(pneu_twin.__file__).resolve().parent
    digest = hashlib.sha256(code_fingerprint().encode() + b'\0')
    for path in sorted([*root.rglob('*.py'), *root.rglob('*.yaml')]):
        digest.update(str(path.relative_to(root)).encode() + b'\0' + path.read_bytes() + b'\0')
    return digest.hexdigest()


@dataclass(frozen=True)
class Job:
    """One call of ``function(*args)`` on an executor.

    :param index: position of the job in its list.
    :param name: what it is, for progress lines and errors.
    :param function: a module-level function (pickled by reference to a worker).
    :param args: its arguments (picklable; plain data where possible).
    :param key: its inputs as plain JSON data, for the resume digest; None: the job
        is never stored (its inputs are not plain data, e.g. a bag's trajectories).
    :param fingerprint: :func:`package_fingerprint` of the client; a worker with
        other code refuses the job.
    """

    index: int
    name: str
    function: Callable[..., Any] = field(repr=False)
    args: tuple[Any, ...] = field(repr=False)
    key: Any = field(default=None, repr=False)
    fingerprint: str = field(default='', repr=False)

    def describe(self) -> str:
        return f'job {self.index} ({self.name})'

    @property
    def digest(self) -> str | None:
        """sha-256 of the function, its inputs and the package code: the resume key."""
        if self.key is None:
            return None
        text = json.dumps({'schema': JOB_SCHEMA, 'code': self.fingerprint,
                           'function': f'{self.function.__module__}.{self.function.__qualname__}',
                           'key': self.key}, sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


def make_jobs(specs: Sequence[tuple[str, Callable[..., Any], tuple[Any, ...], Any]]) -> list[Job]:
    """Jobs from ``(name, function, args, key)`` tuples, numbered in order.

    :param specs: one tuple per job (``key`` None: not stored).
    """
    fingerprint = package_fingerprint()
    return [Job(i, name, function, tuple(args), key, fingerprint)
            for i, (name, function, args, key) in enumerate(specs)]


def run_job(job: Job) -> Any:
    """Call the job's function (what a worker executes); its answer as JSON data.

    :raises RuntimeError: this process runs other code than the client.
    """
    if job.fingerprint != package_fingerprint():
        raise RuntimeError('this worker runs other pneu-twin code than the client (package '
                           f'fingerprint {package_fingerprint()[:12]}, job {job.fingerprint[:12]}):'
                           ' install the same pneu-twin checkout on every worker')
    return json.loads(json.dumps(job.function(*job.args)))


class JobStore:
    """Job answers under ``folder``, one ``<digest>.json`` each (created on first save).

    Written by the client only (workers on other machines share no disk), atomically.
    Non-finite floats are kept (Python's JSON reads ``NaN`` and ``Infinity`` back), so
    a loaded answer equals the computed one.

    :param folder: where the files live.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def load(self, job: Job) -> tuple[bool, Any]:
        """(found, answer): the stored answer of ``job`` if it has one of its own."""
        digest = job.digest
        if digest is None:
            return False, None
        try:
            stored = json.loads((self.folder / f'{digest}.json').read_text())
        except (OSError, ValueError):
            return False, None
        if not isinstance(stored, Mapping) or stored.get('schema') != JOB_SCHEMA \
                or stored.get('digest') != digest or 'answer' not in stored:
            return False, None
        return True, stored['answer']

    def save(self, job: Job, answer: Any) -> None:
        digest = job.digest
        if digest is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f'{digest}.json'
        tmp = path.with_suffix('.tmp')
        tmp.write_text(json.dumps({'schema': JOB_SCHEMA, 'digest': digest, 'name': job.name,
                                   'answer': answer}) + '\n')
        tmp.replace(path)


@dataclass(frozen=True)
class JobProgress:
    """Where a list of jobs is.

    :param done: jobs finished (computed now or loaded from the store), of ``total``.
    :param resumed: jobs loaded from the store.
    :param last: the job that just finished, or None before any.
    :param answer: its answer.
    """

    done: int
    total: int
    resumed: int
    last: Job | None = None
    answer: Any = None


def run_jobs(jobs: Sequence[Job], executor: Any, store: JobStore | None = None,
             on_progress: Callable[[JobProgress], None] | None = None) -> list[Any]:
    """Every job's answer: ``answers[i]`` is that of the job with index ``i``, whatever
    order the jobs are submitted (the order of ``jobs``: longest first balances a
    cluster) or finish in.

    :param jobs: the jobs of one :func:`make_jobs` list, in any order.
    :param executor: an executor of :mod:`.executors` (the graph executor runs no jobs).
    :param store: resume folder, or None.
    :param on_progress: called once before any job runs and after each job.
    """
    if sorted(job.index for job in jobs) != list(range(len(jobs))):
        raise ValueError('the jobs must be one make_jobs list (indices 0..n-1, each once)')
    answers: list[Any] = [None] * len(jobs)
    found = [False] * len(jobs)
    pending = []
    for job in jobs:
        if store is not None:
            found[job.index], answers[job.index] = store.load(job)
        if not found[job.index]:
            pending.append(job)
    resumed = sum(found)
    done = resumed
    if on_progress is not None:
        on_progress(JobProgress(done, len(jobs), resumed))
    for job, answer in executor.run(pending, run_job):
        if store is not None:
            store.save(job, answer)
        answers[job.index] = answer
        found[job.index] = True
        done += 1
        if on_progress is not None:
            on_progress(JobProgress(done, len(jobs), resumed, job, answer))
    missing = [i for i, ok in enumerate(found) if not ok]
    if missing:
        raise RuntimeError(f'jobs {missing[:5]} got no answer (executor {executor.kind})')
    return answers
