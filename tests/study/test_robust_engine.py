"""The engine on Dask: the same study in-process, with `--workers 2` and on the address
of a LocalCluster gives identical JSON; a worker process killed while it runs a task
costs only its tasks, and the sweep still equals the in-process one.

The area's 2-worker LocalCluster (processes; the conftest's ``cluster``) serves the
scheduler-address and the killed-worker tests; `--workers 2` starts the command's own.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from pneu_twin.engine.executors import DaskExecutor, InProcessExecutor
from pneu_twin.engine.sweep import run_sweep
from pneu_twin.study.robust_study import RobustConfig, plan_study

DURATION_S = 1.5
# engine-dependent entries; everything else must be identical
VARYING = ('engine', 'config')


def robust(out, noise_file, *engine: str) -> dict:
    done = subprocess.run(
        [sys.executable, '-m', 'pneu_twin.cli', 'robust', '--noise', noise_file, '--outer', 'L4',
         '--duration', repr(DURATION_S), '--out', str(out), '--batch-size', '4', '--json',
         *engine], capture_output=True, text=True, timeout=400, env=os.environ.copy())
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def test_in_process_local_workers_and_scheduler_give_identical_json(noise_file, cluster,
                                                                    tmp_path):
    alone = robust(tmp_path / 'alone', noise_file)
    two = robust(tmp_path / 'two', noise_file, '--workers', '2')
    remote = robust(tmp_path / 'remote', noise_file, '--scheduler', cluster.scheduler_address)
    assert alone['engine'] == {'kind': 'in-process', 'workers': 1}
    assert two['engine'] == {'kind': 'local-cluster', 'workers': 2}
    assert remote['engine'] == {'kind': 'scheduler', 'workers': 2}
    strip = lambda data: {k: v for k, v in data.items() if k not in VARYING}  # noqa: E731
    assert strip(two) == strip(alone)
    assert strip(remote) == strip(alone)
    # every task file the cluster runs wrote is the in-process one, byte for byte
    names = sorted(p.name for p in (tmp_path / 'alone' / 'tasks').iterdir())
    assert names == sorted(p.name for p in (tmp_path / 'remote' / 'tasks').iterdir())
    for name in names:
        assert ((tmp_path / 'alone' / 'tasks' / name).read_bytes()
                == (tmp_path / 'remote' / 'tasks' / name).read_bytes())


def _runs(noise_file):
    config = RobustConfig(noise=noise_file, outer='L4', duration_s=DURATION_S)
    plan = plan_study(config)
    return [r for n, levels in enumerate(plan.design, start=1)
            for r in plan.runs_at([int(v) for v in levels], f'trial-{n}', config)]


def _wait_for(condition, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f'timed out after {timeout_s:.0f} s waiting for {what}')


def test_worker_killed_mid_sweep_costs_only_its_tasks(noise_file, cluster):
    from distributed import Client

    runs = _runs(noise_file)
    reference = run_sweep(runs, InProcessExecutor(), batch_size=2)
    with Client(cluster) as client:
        client.wait_for_workers(2, timeout=120)
        pids = client.run(os.getpid)                  # worker address -> process id
        executor = DaskExecutor(client, None, 'scheduler')
        finished: list[int] = []
        box: dict[str, object] = {}

        def sweep() -> None:
            try:
                box['outcomes'] = run_sweep(runs, executor, batch_size=2,
                                            on_progress=lambda p: finished.append(p.done))
            except BaseException as error:   # noqa: BLE001 - reported by the test
                box['error'] = error

        thread = threading.Thread(target=sweep)
        thread.start()
        # a worker that is running a task right now, after some tasks have finished
        busy = _wait_for(lambda: len(finished) > 2 and next(
            (address for address, keys in client.processing().items()
             if keys and address in pids), None), 300, 'a busy worker mid-sweep')
        os.kill(pids[busy], signal.SIGKILL)
        killed_at = finished[-1]
        thread.join(600)
        assert not thread.is_alive()
        assert 'error' not in box, box.get('error')
        assert killed_at < len(runs)                    # the kill came before the end
        assert box['outcomes'] == reference            # to the bit
        # the nanny replaced the killed process: that worker is gone
        _wait_for(lambda: len(client.scheduler_info()['workers']) == 2, 120, 'the restart')
        assert pids[busy] not in client.run(os.getpid).values()
