"""A total setpoint the bag lacks is recovered from the splitter's answers, and said so.

Under load, ``pneu setpoint`` can leave (the splitter has applied the setpoint) before
the recorder has matched its latched publisher: the bag then holds the splitter's two
cylinder setpoints, stamped with the total's stamp, but no ``/pneu/setpoint`` sample.
The synthetic bags here are written with the project's writer and read back by the
analysis; the reference is the same run with every total recorded.
"""
from __future__ import annotations

import numpy as np
import pytest

from pneu_control.contract import SETPOINT_TOPIC
from pneu_twin.analysis.bag_analysis import analyse_bag
from pneu_twin.analysis.run_analysis import analyse_run
from pneu_twin.bag import read_run
from pneu_twin.setpoint_client import SUM_TOLERANCE_M
from tests.helpers.synthetic import write_synthetic_run

STEPS = ((1.0, 0.1), (3.0, 0.15), (5.0, 0.05))


def write(path, unrecorded=()):
    write_synthetic_run(path, duration_s=7.0, steps=STEPS, tau_s=0.1,
                        unrecorded_totals=unrecorded)
    return path


@pytest.mark.parametrize('unrecorded', [(0, 1, 2), (1,)], ids=['every total', 'the second'])
def test_unrecorded_totals_come_from_the_splitters_answers_with_a_note(tmp_path, unrecorded):
    full = write(tmp_path / 'full.mcap')
    cut = write(tmp_path / 'cut.mcap', unrecorded)
    run = read_run(cut)
    # X = x_a + x_b: the splitter's 0.9 X + 0.1 X sums to X within its own echo tolerance
    np.testing.assert_array_equal(run.setpoint.t_s, [t for t, _ in STEPS])
    np.testing.assert_allclose(run.setpoint.position_m, [x for _, x in STEPS],
                               rtol=0, atol=SUM_TOLERANCE_M)
    notes = [n for n in run.notes if n.startswith(SETPOINT_TOPIC)]
    assert len(notes) == 1 and f'{len(unrecorded)} setpoint(s)' in notes[0], run.notes
    for t in (STEPS[k][0] for k in unrecorded):
        assert f'{t:.6f}' in notes[0]
    # the figures are those of the full bag; the streamed analysis gives the same answer
    reference = analyse_bag(full).to_dict()['steps']
    streamed = analyse_bag(cut).to_dict()
    assert streamed == analyse_run(run).to_dict()
    assert len(streamed['steps']) == len(STEPS)
    for got, want in zip(streamed['steps'], reference):
        for figure in ('settling_time_s', 'rise_time_s', 'final_m'):
            assert got['total'][figure] == pytest.approx(want['total'][figure], abs=1e-9), figure
    assert any(n.startswith(SETPOINT_TOPIC) for n in streamed['notes'])


def test_a_bag_with_every_total_has_no_note_and_the_recorded_setpoints(tmp_path):
    run = read_run(write(tmp_path / 'full.mcap'))
    assert not [n for n in run.notes if n.startswith(SETPOINT_TOPIC)], run.notes
    np.testing.assert_array_equal(run.setpoint.position_m, [x for _, x in STEPS])
