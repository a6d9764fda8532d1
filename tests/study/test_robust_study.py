"""`pneu robust` in-process: the same code path as `pneu simulate`, resume from the
output folder, no Dask imported, the command's outputs and its bad-input lines.

Runs are short (DURATION_S) so the suite stays fast; the L4 noise file has three
factors so that the outer array is full (``noise_file``, in the conftest).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pneu_twin.engine.executors import InProcessExecutor
from pneu_twin.engine.store import TaskStore
from pneu_twin.engine.sweep import run_sweep
from pneu_twin.engine.tasks import plan_tasks
from pneu_twin.study.robust_study import PAPER_OPTIMUM, RobustConfig, plan_study, run_robust
from tests.helpers.processes import run_pneu as pneu

DURATION_S = 1.5


@pytest.fixture(scope='module')
def config(noise_file, tmp_path_factory) -> RobustConfig:
    return RobustConfig(noise=noise_file, outer='L4', duration_s=DURATION_S,
                        out=tmp_path_factory.mktemp('robust'), batch_size=5)


@pytest.fixture(scope='module')
def result(config):
    return run_robust(config, InProcessExecutor())


def test_study_layout_and_the_issue_keys(result, config):
    data = result.to_dict()
    for key in ('inner', 'outer', 'settling_times_s', 'sn_db', 'mean_s', 'optimum', 'engine'):
        assert key in data
    assert data['engine'] == {'kind': 'in-process', 'workers': 1}
    assert len(data['inner']) == 9 and len(data['outer']) == 4
    assert [len(row) for row in data['settling_times_s']] == [4] * 9
    assert data['outer'][3] == {'run': 4, 'levels': [2, 2, 1], 'load_mass_kg': 4.0,
                                'friction_scale': 1.3, 'move_m': 0.01}
    # some runs settle within 1.5 s and some do not: the study is not degenerate
    flat = [v for row in data['settled'] for v in row]
    assert any(flat) and not all(flat)
    for times, settled in zip(data['settling_times_s'], data['settled']):
        for t, s in zip(times, settled):
            assert (0 < t < DURATION_S) if s else t == DURATION_S   # censored at the duration
    labels = [c['levels'] for c in data['confirmations']]
    assert data['optimum'] in labels and list(PAPER_OPTIMUM) in labels
    for c in data['confirmations']:
        assert len(c['settling_times_s']) == 4
    json.dumps(data, allow_nan=False)


def test_a_run_is_what_pneu_simulate_reports_for_the_same_parameters(result, config, tmp_path):
    """Trial 5 under outer run 2, written out as a parameter file, through `pneu simulate`."""
    plan = plan_study(config)
    run = plan.runs_at(list(result.inner[4]), 'trial-5', config)[1]
    params = tmp_path / 'noisy.yaml'
    params.write_text(yaml.safe_dump(dict(run.params), sort_keys=False))
    done = pneu('simulate', '--params', str(params), '--setpoint', repr(run.setpoint_m),
                '--duration', repr(DURATION_S), '--json')
    assert done.returncode == 0, done.stderr
    total = json.loads(done.stdout)['steps'][0]['total']
    expected = total['settling_time_s'] if total['settling_time_s'] is not None else DURATION_S
    assert result.settling_times_s[4][1] == expected
    assert result.settled[4][1] == (total['settling_time_s'] is not None)


class CountingExecutor(InProcessExecutor):
    def __init__(self) -> None:
        self.tasks_run = 0

    def run(self, tasks):
        for item in super().run(tasks):
            self.tasks_run += 1
            yield item


def test_resume_runs_only_missing_tasks_and_gives_the_same_results(result, config):
    plan = plan_study(config)
    runs = [r for n, levels in enumerate(plan.design, start=1)
            for r in plan.runs_at([int(v) for v in levels], f'trial-{n}', config)]
    tasks = plan_tasks(runs, config.batch_size)
    store = TaskStore(config.out / 'tasks')
    assert all(store.path(t).is_file() for t in tasks)
    store.path(tasks[2]).unlink()                  # as if the sweep stopped before it
    store.path(tasks[4]).write_text('{"trunc')     # a half-written file is not a result
    counting = CountingExecutor()
    again = run_robust(config, counting)
    assert counting.tasks_run == 2
    assert again.to_dict() == result.to_dict()


def test_batch_size_does_not_change_a_bit(config):
    plan = plan_study(config)
    runs = plan.runs_at([1, 2, 2, 2], 'trial-2', config) + plan.runs_at([3, 3, 1, 2], 'p', config)
    one = run_sweep(runs, InProcessExecutor(), batch_size=1)
    all_at_once = run_sweep(runs, InProcessExecutor(), batch_size=8)
    assert one == all_at_once


def test_command_in_process_imports_no_dask_and_writes_its_files(noise_file, tmp_path):
    out = tmp_path / 'study'
    code = ('import sys, runpy; sys.argv = ["pneu", "robust", "--noise", sys.argv[1], "--outer", '
            '"L4", "--duration", sys.argv[2], "--out", sys.argv[3], "--json", "--plot", '
            'sys.argv[4], "--no-confirm"]\n'
            'from pneu_twin.cli import main\nstatus = main()\n'
            'loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("dask", "distributed"))\n'
            'print("DASK-MODULES", loaded, file=sys.stderr)\nsys.exit(status)\n')
    done = subprocess.run([sys.executable, '-c', code, noise_file, repr(DURATION_S), str(out),
                           str(tmp_path / 'effects.png')], capture_output=True, text=True,
                          timeout=300, env=os.environ.copy())
    assert done.returncode == 0, done.stderr
    assert 'DASK-MODULES []' in done.stderr
    data = json.loads(done.stdout)
    assert data == json.loads((out / 'robust.json').read_text())
    assert data['confirmations'] == []
    assert (out / 'report.md').read_text().startswith('# Robust design')
    assert (tmp_path / 'effects.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert '36/36' in done.stderr   # the progress bar counted every run


@pytest.mark.parametrize('args, message', [
    (['--outer', 'L5'], "--outer 'L5' must be one of L4, L8, L9"),
    (['--inner', 'L18'], "--inner 'L18' must be one of L9"),
    (['--workers', '0'], '--workers 0 must be at least 1'),
    (['--batch-size', '0'], '--batch-size 0 must be at least 1'),
    (['--duration', '-1'], '--duration -1.0 is outside the allowed range (0, 3600] s'),
    (['--band', '1.5'], '--band 1.5 is outside the allowed range (0, 1)'),
    (['--outer', 'L4'], 'L4 holds at most 3 noise factors'),
    (['--noise', 'no-such-noise'], '--noise no-such-noise: no such noise file or preset (presets: default)'),
    (['--noise', '/no/such.yaml'], '--noise /no/such.yaml: cannot read a noise file'),
    (['--params', 'no-such'], "--params: preset 'no-such' does not exist"),
])
def test_bad_input_gives_one_line_and_status_2(args, message, tmp_path):
    done = pneu('robust', '--out', str(tmp_path / 'x'), *args, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert not (tmp_path / 'x').exists()


def test_factorial_check_through_the_engine_equals_a_direct_batch():
    """`pneu doe`'s factorial check now runs on the engine: the same 81 settling times
    as one direct simulate_batch call analysed here."""
    import itertools

    from pneu_twin.analysis import analyse_run
    from pneu_twin.model.closed_loop import StepScenario, simulate_batch
    from pneu_twin.model.params import load_params
    from pneu_twin.study.sizes import sized_params
    from pneu_twin.study.doe_checks import factorial_check
    from pneu_twin.model.closed_loop import StepScenario as Scenario

    base = load_params('paper')
    scenario = Scenario(0.02, DURATION_S)
    check = factorial_check(base, PAPER_OPTIMUM, scenario)
    levels = list(itertools.product((1, 2, 3), repeat=4))
    direct = simulate_batch([sized_params(base, c) for c in levels],
                            StepScenario(scenario.setpoint_m, scenario.duration_s))
    settling = [analyse_run(r.run()).steps[0].total.settling_time_s for r in direct]
    assert check.not_settled == sum(s is None for s in settling)
    assert 0 < check.not_settled < 81
    best = min((s, c) for s, c in zip(settling, levels) if s is not None)
    assert (check.true_optimum_settling_time_s, check.true_optimum_levels) == best
    assert check.l9_optimum_settling_time_s == settling[levels.index(PAPER_OPTIMUM)]


def test_a_worker_with_other_model_code_refuses_the_task(config):
    import dataclasses

    from pneu_twin.engine.tasks import run_task

    plan = plan_study(config)
    task = plan_tasks(plan.runs_at([1, 1, 1, 1], 'trial-1', config))[0]
    stale = dataclasses.replace(task, fingerprint='0' * 64)
    assert stale.digest != task.digest   # the code is part of the resume key
    with pytest.raises(RuntimeError, match='other model code than the client'):
        run_task(stale)
