"""`pneu fidelity` and `pneu calibrate` on the sweep engine: the same study in-process,
with `--workers 2` and on the address of a LocalCluster (the study area's) gives identical
JSON (wall times and the engine's own entry aside; the calibration is compared
in-process against the scheduler: `--workers` is the same flag code, and a second
cold cluster costs tens of seconds on a loaded machine); a fidelity rerun with the same
--out resumes every job and gives the same JSON again.

Small budgets keep it to seconds of work per run: two fidelity readings (one not
evaluated, one fit from its start alone with 1 evaluation of its local fit), and a 2-parameter fit of the
table of the L9 (Table IV's times x 0.45, so 1.5 s runs can settle).  The figures are compared engine against engine, never
against pinned numbers (the presets may change).
"""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from pneu_twin.calibration import resolve_free, table_reference_from_csv
from pneu_twin.calibration.engine_jobs import EngineEvaluator
from pneu_twin.calibration.residuals import Evaluator
from pneu_twin.cli import main as pneu_main
from pneu_twin.engine.executors import InProcessExecutor
from pneu_twin.model.closed_loop import StepScenario
from pneu_twin.model.params import load_params
from pneu_twin.study.table_csv import paper_table_iv_path

READINGS = ('two-term', 'area-1e-4')   # a job that is not evaluated, and a fit
FIDELITY_BUDGET = ('--starts', '1', '--max-nfev', '1')
CALIBRATION = ('--free', 'friction.coulomb_n', 'control.gain_v_per_m', '--starts', '3',
               '--refine', '2', '--max-nfev', '2', '--profile-points', '2', '--duration', '1.5')
TIMES = ('wall_s', 'wall_time_s')   # wall times differ between runs, nothing else may


def pneu(capsys, *args: str):
    """The real command in this process (its imports are paid once per test session,
    which matters on a loaded machine); returns the captured stdout and stderr."""
    capsys.readouterr()
    status = pneu_main(list(args))
    done = capsys.readouterr()
    assert status == 0, done.err[-3000:]
    return done


def without_times(value):
    """``value`` with every wall-time entry removed, at any depth."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items() if k not in TIMES}
    if isinstance(value, list):
        return [without_times(v) for v in value]
    return value


def fidelity(capsys, out, *engine: str) -> tuple[dict, str]:
    done = pneu(capsys, 'fidelity', '--reading', *READINGS, *FIDELITY_BUDGET, '--json',
                '--out', str(out), *engine)
    return json.loads(done.out), done.err


@pytest.mark.slow   # about 40 s: three engines, each fitting a reading (opt-in: -m slow)
def test_fidelity_is_identical_in_process_on_local_workers_and_on_a_scheduler(cluster, tmp_path,
                                                                             capsys):
    alone, _ = fidelity(capsys, tmp_path / 'alone')
    two, _ = fidelity(capsys, tmp_path / 'two', '--workers', '2')
    remote, _ = fidelity(capsys, tmp_path / 'remote', '--scheduler', cluster.scheduler_address)
    assert alone['engine'] == {'kind': 'in-process', 'workers': 1}
    assert two['engine'] == {'kind': 'local-cluster', 'workers': 2}
    assert remote['engine'] == {'kind': 'scheduler', 'workers': 2}
    strip = lambda data: without_times({k: v for k, v in data.items() if k != 'engine'})  # noqa: E731
    assert strip(two) == strip(alone)
    assert strip(remote) == strip(alone)
    # in reading order (the fit was submitted first); the fit ran inside its job
    assert [r['name'] for r in alone['readings']] == list(READINGS)
    fitted = alone['readings'][1]
    assert fitted['fit']['simulations'] > 9 and len(fitted['settling_times_s']) == 9
    # what the command wrote is what it printed
    written = json.loads((tmp_path / 'alone' / 'fidelity.json').read_text())
    assert strip(written) == strip(alone)
    # a rerun in the same folder resumes both jobs (none run again) and says the same
    again, stderr = fidelity(capsys, tmp_path / 'alone')
    assert '2 of 2 jobs resumed' in stderr, stderr
    assert again['readings'] == alone['readings']        # wall times included: loaded
    assert len(list((tmp_path / 'alone' / 'jobs').glob('*.json'))) == 2


def test_fidelity_jobs_is_a_deprecated_alias_with_a_one_line_notice(tmp_path, capsys):
    done = pneu(capsys, 'fidelity', '--reading', 'two-term', '--jobs', '1', '--json',
                '--out', str(tmp_path / 'f'))
    notices = [line for line in done.err.splitlines() if 'deprecated' in line]
    assert notices == ['pneu fidelity: --jobs is deprecated: no flag runs in this process']
    assert json.loads(done.out)['engine'] == {'kind': 'in-process', 'workers': 1}


@pytest.fixture(scope='module')
def short_table(tmp_path_factory) -> str:
    """The L9 with Table IV's settling times x 0.45 (0.54-1.17 s)."""
    with open(paper_table_iv_path(), newline='') as source:
        rows = list(csv.DictReader(source))
    path = tmp_path_factory.mktemp('table') / 'short-table.csv'
    lines = ['P1,P2,P3,P4,settling_time_s']
    lines += [','.join([*(row[f'P{j}'] for j in range(1, 5)),
                        repr(round(0.45 * float(row['settling_time_s']), 3))]) for row in rows]
    path.write_text('\n'.join(lines) + '\n')
    return str(path)


def calibrate(capsys, table: str, *engine: str) -> dict:
    done = pneu(capsys, 'calibrate', '--reference', table, *CALIBRATION, '--json', *engine)
    return json.loads(done.out)


def test_calibration_is_identical_in_process_and_on_a_scheduler(cluster, short_table, capsys):
    alone = calibrate(capsys, short_table)
    remote = calibrate(capsys, short_table, '--scheduler', cluster.scheduler_address)
    assert without_times(remote) == without_times(alone)
    # two local fits ran (one job each), and the answer is at least as good as both
    assert len(alone['starts']) == 2
    assert alone['rms'] <= min(s['end_rms'] for s in alone['starts'])
    assert alone['rms'] <= alone['start_rms']


def test_chunked_engine_evaluations_equal_one_batch_of_every_point():
    """The engine splits a list of points into jobs; the residuals do not depend on it."""
    reference = table_reference_from_csv(paper_table_iv_path(),
                                         scenario=StepScenario(setpoint_m=0.1, duration_s=3.5))
    base = load_params('paper')
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], base)
    points = [np.array(u) for u in ([0.2, 0.3], [0.5, 0.5], [0.9, 0.1])]
    one_batch = Evaluator(reference, base, free).many(points)
    engine = EngineEvaluator(reference, base, free, InProcessExecutor())
    chunked = engine.many(points)
    for a, b in zip(one_batch, chunked):
        assert a.tobytes() == b.tobytes()
    assert engine.simulations == 3 * len(reference.items)
    assert engine.best_cost == min(0.5 * float(r @ r) for r in one_batch)
