"""`pneu doe`: trials through the real graph (real nodes, real DDS), against the
offline simulation of the same sizes; resume; a failed trial; bad options.

Kept short for a loaded 2-core machine: two trials of 1 s through the graph (in
parallel, each in its own ROS domain), one more for the failure test.
"""
from __future__ import annotations

import json
import time

import pytest

from pneu_twin.analysis import analyse_run
from pneu_twin.bag import read_run
from pneu_twin.model.closed_loop import StepScenario, simulate_batch
from pneu_twin.model.params import load_params
from pneu_twin.study.sizes import sized_params
from tests.helpers.processes import run_pneu as pneu

pytestmark = pytest.mark.ros

DURATION_S = 1.0
PERIOD_S = 1e-3
TRIALS = (1, 2)


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    """Trials 1 and 2 of the L9, 1 s each, two graphs at once; and the same call again."""
    out = tmp_path_factory.mktemp('doe')
    args = ('doe', '--out', str(out), '--trials', ','.join(map(str, TRIALS)),
            '--duration', str(DURATION_S), '--jobs', '2', '--json')
    first = pneu(*args)
    mtimes = {n: (out / f'trial-{n}.mcap').stat().st_mtime_ns for n in TRIALS
              if (out / f'trial-{n}.mcap').exists()}
    start = time.monotonic()
    second = pneu(*args)
    return out, first, mtimes, second, time.monotonic() - start


def test_each_trial_through_the_graph_equals_the_offline_simulation(study):
    out, first, _, _, _ = study
    assert first.returncode == 0, first.stderr
    data = json.loads(first.stdout)
    assert data['complete'] is False and data['analysis'] is None
    trials = {t['number']: t for t in data['trials']}
    assert sorted(trials) == list(TRIALS) and all(t['ok'] for t in trials.values())
    # An independent offline run of the same sizes, analysed the same way.
    base = load_params('paper')
    levels = [tuple(trials[n]['levels']) for n in TRIALS]
    offline = simulate_batch([sized_params(base, lv) for lv in levels],
                             StepScenario(0.1, DURATION_S), period_s=PERIOD_S)
    for n, sim in zip(TRIALS, offline):
        expected = analyse_run(sim.run()).steps[0].total.settling_time_s
        got = trials[n]['settling_time_s']
        assert (got is None) == (expected is None)
        if expected is not None:
            assert got == pytest.approx(expected, abs=PERIOD_S)
        recorded = read_run(out / f'trial-{n}.mcap')
        assert len(recorded.a.t_s) == len(sim.t_s) == int(DURATION_S / PERIOD_S) + 1
        assert recorded.a.position_m[-1] == pytest.approx(sim.states[-1, 0], abs=1e-9)
        assert recorded.b.position_m[-1] == pytest.approx(sim.states[-1, 5], abs=1e-9)
        assert trials[n]['final_a_m'] == pytest.approx(sim.states[-1, 0], abs=1e-9)
    # The study's own check says the same.
    assert [c['equal'] for c in data['offline']] == [True] * len(TRIALS)
    csv_lines = (out / 'trials.csv').read_text().splitlines()
    assert csv_lines[0] == 'trial,P1,P2,P3,P4,settling_time_s,settled' and len(csv_lines) == 3
    assert 'FAILED' not in (out / 'report.md').read_text()


def test_a_second_call_resumes_without_rerunning(study):
    out, _, mtimes, second, wall_s = study
    assert second.returncode == 0, second.stderr
    data = json.loads(second.stdout)
    assert all(t['resumed'] for t in data['trials'])
    assert mtimes == {n: (out / f'trial-{n}.mcap').stat().st_mtime_ns for n in TRIALS}
    assert '(resumed)' in second.stderr
    assert wall_s < 60.0   # no graph ran: imports and two bag reads


def test_a_changed_parameter_reruns_only_that_trial(study, tmp_path):
    """The resume check is the hash of the parameters, not the file names."""
    from pneu_twin.model.closed_loop import StepScenario as Scenario
    from pneu_twin.study.doe_trials import TrialPlan, load_finished
    from pneu_twin.study.doe_study import plan_l9

    out = study[0]
    plan = plan_l9(load_params('paper'), (1,))[0]
    scenario = Scenario(0.1, DURATION_S)
    assert load_finished(out, plan, scenario) is not None
    params = json.loads(json.dumps(plan.params))
    params['cylinder_a']['piston_mass_kg'] *= 2
    changed = TrialPlan(plan.key, plan.levels, params, plan.number)
    assert load_finished(out, changed, scenario) is None
    assert load_finished(out, plan, Scenario(0.1, 2 * DURATION_S)) is None


def test_a_failed_trial_is_reported_and_the_others_go_on(tmp_path):
    from pneu_twin.model.closed_loop import StepScenario as Scenario
    from pneu_twin.study.doe_trials import TrialPlan
    from pneu_twin.study.doe_study import StudyConfig, plan_l9, run_study

    good, bad = plan_l9(load_params('paper'), (1, 3))   # trial-1, trial-3
    params = json.loads(json.dumps(bad.params))
    params['cylinder_a']['supply_pressure_pa'] = -1.0   # refused by the plant's loader
    broken = TrialPlan(bad.key, bad.levels, params, bad.number)
    seen = []
    result = run_study(StudyConfig(out=tmp_path, scenario=Scenario(0.1, DURATION_S)),
                       on_progress=seen.append, plans=[broken, good])   # the bad one first
    by_key = {t.key: t for t in result.trials}
    assert not by_key['trial-3'].ok and 'supply_pressure_pa' in by_key['trial-3'].error
    # the good trial ran to its end and was analysed (with the paper preset it does not
    # settle in 1 s: it counts as the run duration, flagged)
    assert by_key['trial-1'].ok and by_key['trial-1'].response_s is not None
    assert not result.ok and not result.complete and result.analysis is None
    assert len(result.failures) == 1 and result.failures[0].startswith('trial-3')
    assert [p.done for p in seen] == [0, 1, 2] and seen[-1].failed == 1
    assert 'FAILED' in (tmp_path / 'report.md').read_text()
    assert not (tmp_path / 'trial-3.result.json').exists()


@pytest.mark.parametrize('args, fragment', [
    (['--jobs', '0'], '--jobs 0 is outside the allowed range [1, 9]'),
    (['--jobs', '10'], '--jobs 10 is outside the allowed range [1, 9]'),
    (['--duration', '-1'], '--duration -1.0 must be a positive number of seconds'),
])
def test_bad_options_exit_2_with_one_line(args, fragment, tmp_path):
    done = pneu('doe', '--out', str(tmp_path / 'never'), *args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], done.stderr
    assert not (tmp_path / 'never').exists()


def test_the_plans_are_pydoe3s_l9_in_its_order():
    """plan_l9 takes Table III from the level table (no pyDOE3 import before the first
    trial); it must be pyDOE3's L9 array row for row, so a pyDOE3 that reorders its
    rows fails here, and each plan's parameters are its levels' sizes."""
    from pneu_twin.study.doe_study import plan_l9
    from pneu_twin.study.l9 import l9_design

    base = load_params('paper')
    plans = plan_l9(base)
    assert [plan.levels for plan in plans] == [tuple(map(int, row)) for row in l9_design()]
    assert [plan.number for plan in plans] == list(range(1, 10))
    for plan in plans:
        assert plan.params == sized_params(base, plan.levels, plan.key).to_dict()
    assert [p.key for p in plan_l9(base, (2, 7))] == ['trial-2', 'trial-7']
