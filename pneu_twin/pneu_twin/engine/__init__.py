"""The sweep engine: many closed-loop runs, batched into tasks, run in-process or on Dask.

A general API for every study that needs settling times of many parameter sets
(``pneu robust`` today; the fidelity study, calibration starts and the factorial
check can hand it their runs the same way):

1. describe each run as a :class:`~.tasks.RunSpec` (a plain parameter dict, the
   step scenario and the settling band);
2. pick an executor: :class:`~.executors.InProcessExecutor` (no Dask imported),
   or :func:`~.executors.dask_executor` with ``workers=N`` (a local cluster of N
   processes) or ``scheduler='tcp://host:8786'`` (an existing cluster);
3. call :func:`~.sweep.run_sweep` with an optional resume folder and progress
   callback; it returns one :class:`~.tasks.RunOutcome` per run, in run order.

Runs are grouped into tasks by :func:`~.tasks.plan_tasks` (runs sharing a scenario,
at most ``batch_size`` per task, in run order), and every task is one call of the
compiled batch ``simulate_batch``: the batching and the compiled function are the
same whatever the executor and the worker count, so the results are identical to
the bit.  Finished tasks are stored in the resume folder as ``<sha256>.json``,
keyed by the task's inputs and the model code (:func:`~.tasks.code_fingerprint`).

Study work that is not one batch of runs (a fidelity reading with its fit, a
calibration's local fit from one start) goes through the same executors as
:class:`~.jobs.Job` lists: :func:`~.jobs.run_jobs` returns their JSON answers in
order, resuming from a :class:`~.jobs.JobStore`.

Import the names from their modules (``from pneu_twin.engine.sweep import
run_sweep``): this package re-exports nothing, so ``import pneu_twin.engine.tasks``
imports neither numba nor Dask until a run needs them.
"""
