"""Fixtures of the study tests: the robust studies' noise file, one Dask cluster for the area.

One 2-worker LocalCluster (processes, one thread each) serves every test that needs a
scheduler address (the robust engine, fidelity and calibration on the engine): a cold
cluster costs tens of seconds on a loaded machine (start-up, numba's cache loaded in
each worker), so the area pays it once.  It is package-scoped: torn down once the last
study test is done, not left idle beside the graph tests that follow.
"""
from __future__ import annotations

import logging
from collections.abc import Iterator

import pytest

# three noise factors at two levels: the L4 outer array is full
NOISE_L4 = ('factors:\n  load_mass_kg: [2.0, 4.0]\n  friction_scale: [0.7, 1.3]\n'
            '  move_m: [0.01, 0.02]\n')


@pytest.fixture(scope='package')
def noise_file(tmp_path_factory) -> str:
    """The L4 noise file of the robust studies (its path, as `--noise` takes it)."""
    path = tmp_path_factory.mktemp('noise') / 'noise-l4.yaml'
    path.write_text(NOISE_L4)
    return str(path)


@pytest.fixture(scope='package')
def cluster() -> Iterator[object]:
    """A running ``distributed.LocalCluster`` of 2 worker processes (its address:
    ``cluster.scheduler_address``).  A test may SIGKILL a worker: the nanny restarts it."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as local:
        yield local
