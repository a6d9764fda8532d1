"""`pneu doe`'s long-lived graph worker: the same bags as a fresh process per trial,
one worker process for trial after trial and for two lanes stepping at once, and clean
stops (cancel, a trial past its time limit, Ctrl-C, a worker killed mid-trial).  Real
graphs over real DDS, 1 s trials, bags read back.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import pytest

from pneu_control.contract import RUN_END_TOPIC, STATE_A_TOPIC
from pneu_twin.bag import read_run
from pneu_twin.graph_lanes import GATED_LINE
from pneu_twin.model.closed_loop import StepScenario
from pneu_twin.model.params import load_params
from pneu_twin.study import doe_runner
from pneu_twin.study.doe_runner import run_trial, run_trials
from pneu_twin.study.doe_study import plan_l9
from pneu_twin.study.doe_worker_pool import WorkerPool

pytestmark = pytest.mark.ros

SCENARIO = StepScenario(0.1, 1.0)
STARTED = 'publishing state 0'    # the plant's line once the lock-step run begins
FIELDS = ('t_s', 'position_m', 'velocity_m_s', 'pressure_cap_pa', 'pressure_rod_pa')


def _wait_for(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.05)


def _log_says(path, text: str) -> bool:
    return path.is_file() and text in path.read_text(errors='replace')


def _running(process: psutil.Process) -> bool:
    try:
        return process.is_running() and process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _states(bag) -> dict[str, np.ndarray]:
    run = read_run(bag)
    return {f'{axis}.{name}': getattr(getattr(run, axis), name)
            for axis in ('a', 'b') for name in FIELDS}


def _state_publish_span_ns(bag) -> tuple[int, int]:
    """The publish times (the plant's wall clock) of the bag's first and last state of A
    [ns], read by the mcap library."""
    from mcap.reader import make_reader

    with open(bag, 'rb') as handle:
        times = [message.publish_time for _schema, _channel, message in
                 make_reader(handle).iter_messages(topics=[STATE_A_TOPIC])]
    return min(times), max(times)


def test_workers_record_the_bags_a_process_per_trial_records(tmp_path):
    """Three trials on two lanes of one worker, the first against a fresh child
    process: every state of every sample identical; the one worker process ran all
    three, two of them at once (ungated) and the third gated until a plant ended."""
    plans = plan_l9(load_params('paper'), (2, 3, 4))
    for side in ('workers', 'child'):
        (tmp_path / side).mkdir()
    with WorkerPool(2) as pool:
        pool.prestart(len(plans))
        (worker,) = pool._all
        new = run_trials(tmp_path / 'workers', plans, SCENARIO, jobs=2, pool=pool)
        assert pool._all == [worker] and worker.alive     # the same process ran all
    # two lanes: the three requests came together (the worker warm-up queued them), two
    # children stepped at once and one was gated (one lane: two would be) ...
    gated = [plan.key for plan in plans
             if GATED_LINE in (tmp_path / 'workers' / f'{plan.key}.log').read_text()]
    assert len(gated) == 1, gated
    # ... and its plant stepped only after one of the others had ended
    spans = {plan.key: _state_publish_span_ns(tmp_path / 'workers' / f'{plan.key}.mcap')
             for plan in plans}
    first_state_ns = spans.pop(gated[0])[0]
    assert first_state_ns > min(last for _, last in spans.values()), (gated, spans)
    # one trial is enough for the old path (a fresh process costs seconds of start-up)
    old = run_trials(tmp_path / 'child', plans[:1], SCENARIO, per_trial_process=True)
    assert all(r.ok for r in new + old), [r.error for r in new + old]
    assert new[1].samples == SCENARIO.samples and new[1].wall_s > 0   # ran, not resumed
    for plan, a, b in zip(plans, new, old):
        assert (a.settling_time_s, a.final_a_m, a.final_b_m, a.samples) == \
            (b.settling_time_s, b.final_a_m, b.final_b_m, b.samples)
        got, want = (_states(tmp_path / side / f'{plan.key}.mcap') for side in ('workers', 'child'))
        assert len(got['a.t_s']) == SCENARIO.samples
        for name in want:
            assert np.array_equal(got[name], want[name]), name
        log = (tmp_path / 'workers' / f'{plan.key}.log').read_text()
        assert '[recorder] wrote' in log and 'scenario done' in log   # its own log


def test_a_cancelled_trial_stops_cleanly_and_leaves_a_complete_bag(tmp_path):
    plan = plan_l9(load_params('paper'), (1,))[0]
    long_run = StepScenario(0.1, 60.0)
    cancel = threading.Event()
    paths = tmp_path / f'{plan.key}.log', tmp_path / f'{plan.key}.mcap'
    with WorkerPool(1) as pool:
        watcher = threading.Thread(target=lambda: (
            _wait_for(lambda: _log_says(paths[0], STARTED), 120, 'the run to start'),
            cancel.set()))
        watcher.start()
        result = run_trial(tmp_path, plan, long_run, cancel=cancel, pool=pool)
        watcher.join()
        assert pool._all == []          # an interrupted worker is not reused
    assert not result.ok and result.error == 'interrupted'
    run = read_run(paths[1])            # closed with its footer: readable
    assert 0 < len(run.a.t_s) < long_run.samples
    assert '[recorder] wrote' in paths[0].read_text()


def test_a_trial_past_its_time_limit_is_stopped_alone(tmp_path, monkeypatch):
    """Two lanes, two 600 s trials: the one allowed a few seconds of wall time is
    stopped cleanly (its bag closed with part of the run) while the other steps on;
    the worker is not stopped: the freed lane runs a third trial to its end meanwhile.
    (600 s of sim time: no trial can end by itself in the test.)"""
    limited_plan, other_plan, next_plan = plan_l9(load_params('paper'), (1, 2, 3))
    limited, other = StepScenario(0.1, 600.0), StepScenario(0.1, 600.0)
    limit_s = 5.0    # a worker's graph gets PIPELINE_DEPTH times this (10 s) to end
    usual = doe_runner.trial_timeout_s
    monkeypatch.setattr(doe_runner, 'trial_timeout_s',
                        lambda scenario: limit_s if scenario is limited else usual(scenario))
    results = {}
    cancel = threading.Event()     # ends the other trial at the test's end

    def run(plan, scenario, cancel=None) -> None:
        results[plan.key] = run_trial(tmp_path, plan, scenario, cancel=cancel, pool=pool)

    with WorkerPool(2) as pool:
        pool.prestart(2)
        (worker,) = pool._all
        _wait_for(lambda: worker.ready, 120, 'the worker to warm up')   # steps in time
        runs = [threading.Thread(target=run, args=(limited_plan, limited)),
                threading.Thread(target=run, args=(other_plan, other, cancel))]
        for thread in runs:
            thread.start()
        runs[0].join()                                    # the limited one, stopped
        assert pool._all == [worker] and worker.usable    # the worker was not stopped
        after = run_trial(tmp_path, next_plan, SCENARIO, pool=pool)   # on the freed lane
        assert pool._all == [worker] and runs[1].is_alive()          # the other steps on
        cancel.set()
        runs[1].join()
    stopped = results[limited_plan.key]
    assert not stopped.ok and f'no end after {limit_s:.0f} s' in stopped.error, stopped.error
    bags = {plan.key: tmp_path / f'{plan.key}.mcap' for plan in (limited_plan, other_plan)}
    stopped_run = read_run(bags[limited_plan.key])        # closed with its footer
    assert 0 < len(stopped_run.a.t_s) < limited.samples
    assert '[recorder] wrote' in (tmp_path / f'{limited_plan.key}.log').read_text()
    assert after.ok and after.samples == SCENARIO.samples, after.error
    # the other trial stepped on after the limited one's stop, until its cancel
    assert results[other_plan.key].error == 'interrupted'
    stopped_last_ns = _state_publish_span_ns(bags[limited_plan.key])[1]
    other_last_ns = _state_publish_span_ns(bags[other_plan.key])[1]
    assert other_last_ns > stopped_last_ns + 1e9, (stopped_last_ns, other_last_ns)


def test_a_worker_killed_mid_trial_fails_that_trial_and_the_next_runs(tmp_path):
    first, second = plan_l9(load_params('paper'), (1, 2))
    log = tmp_path / f'{first.key}.log'
    with WorkerPool(1) as pool:
        pool.prestart(1)
        (worker,) = pool._all
        pid = worker._process.proc.pid
        children: list[psutil.Process] = []
        killer = threading.Thread(target=lambda: (
            _wait_for(lambda: _log_says(log, STARTED), 120, 'the run to start'),
            children.extend(psutil.Process(pid).children()),
            os.kill(pid, signal.SIGKILL)))
        killer.start()
        failed = run_trial(tmp_path, first, SCENARIO, pool=pool)
        killer.join()
        after = run_trial(tmp_path, second, SCENARIO, pool=pool)
    assert not failed.ok and 'graph worker died' in failed.error, failed.error
    assert not (tmp_path / f'{first.key}.result.json').exists()
    assert after.ok and after.samples == SCENARIO.samples
    (orphan,) = children
    # the trial's child got the parent-death signal and stopped: nothing left running
    _wait_for(lambda: not _running(orphan), 30, 'the orphaned child to end')


# The bound on the delay from the Ctrl-C of `pneu doe` to its graph's last step [s]: the
# study's thread looks at signals every doe_runner.WAIT_S (0.1 s) and then signals the
# workers at once; the worker passes the signal on from its select(); the graph's spin
# loop looks at its stop every spinning.LOOK_PERIOD_S (0.1 s): 0.2 s of looks, plus
# four processes' wake-ups on a loaded 2-core machine, allowed 0.8 s more (measured
# 0.06-0.35 s beside two busy loops at load 5-7).
STOP_DELAY_BOUND_S = 0.1 + 0.1 + 0.8


def _default_sigint() -> None:
    # A background job of a non-interactive shell (a suite started with `cmd &` in a
    # script) inherits SIGINT ignored, and Python then leaves it ignored: `pneu doe`
    # would never see the test's Ctrl-C (seen: the trial ran to its end, exit 0).
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt_doe(tmp_path, trials: str, ready) -> int:
    """Start `pneu doe` with one job on ``trials``, Ctrl-C it once ``ready()`` holds: it
    exits 130 and every process it started ends.  Each trial is 600 s of sim time (the
    composed graph steps at 1-10x real time): it cannot end by itself in the test.

    :returns: the wall-clock time of the Ctrl-C [ns].
    """
    command = [sys.executable, '-m', 'pneu_twin.cli', 'doe', '--out', str(tmp_path),
               '--trials', trials, '--duration', '600', '--jobs', '1']
    doe = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                           preexec_fn=_default_sigint)
    try:
        ready()
        family = psutil.Process(doe.pid).children(recursive=True)
        assert family, 'no worker process'
        sent_ns = time.time_ns()
        doe.send_signal(signal.SIGINT)
        assert doe.wait(60) == 130, doe.stderr.read()
    finally:
        if doe.poll() is None:
            doe.kill()
    _wait_for(lambda: not any(_running(p) for p in family), 30, 'the workers to end')
    return sent_ns


def _last_state_publish_ns(bag) -> int:
    """The publish time (the plant's wall clock, DDS source timestamp) of the bag's last
    state of A [ns], read by the mcap library."""
    from mcap.reader import make_reader

    with open(bag, 'rb') as handle:
        return max(message.publish_time for _schema, _channel, message in
                   make_reader(handle).iter_messages(topics=[STATE_A_TOPIC]))


def test_ctrl_c_stops_pneu_doe_and_its_workers(tmp_path):
    """Ctrl-C while the trial steps: exit 130, the bag closed, no result, and the
    graph's stepping ended within STOP_DELAY_BOUND_S of the Ctrl-C (the bag's last
    state, and the graph's own account of its signal in its log)."""
    log = tmp_path / 'trial-1.log'
    sent_ns = _interrupt_doe(tmp_path, '1', lambda: _wait_for(
        lambda: _log_says(log, STARTED), 180, 'the run to start'))
    text = log.read_text()
    assert '[recorder] wrote' in text
    assert not (tmp_path / 'trial-1.result.json').exists(), text[-3000:]
    delay_s = (_last_state_publish_ns(tmp_path / 'trial-1.mcap') - sent_ns) / 1e9
    print(f'Ctrl-C to the last state: {delay_s:.3f} s (bound {STOP_DELAY_BOUND_S:g} s)')
    assert delay_s < STOP_DELAY_BOUND_S, text[-1500:]
    seen = re.search(r'SIGINT at ([0-9.]+) s wall clock; stepping ended (-?[0-9.]+) s later',
                     text)
    assert seen, text[-1500:]
    assert 0 <= float(seen.group(1)) - sent_ns / 1e9 < STOP_DELAY_BOUND_S
    assert float(seen.group(2)) < STOP_DELAY_BOUND_S


def _bag_messages(path) -> dict[str, int]:
    """Messages per topic of a closed MCAP file, by the mcap library's reader (its
    summary: a file without its footer has none)."""
    from mcap.reader import make_reader

    with open(path, 'rb') as handle:
        summary = make_reader(handle).get_summary()
    assert summary is not None and summary.statistics is not None, f'{path}: not closed'
    topics = {channel.id: channel.topic for channel in summary.channels.values()}
    return {topics[cid]: n for cid, n in summary.statistics.channel_message_counts.items()}


def test_ctrl_c_with_a_trial_stepping_and_the_next_gated_leaves_both_bags_closed(tmp_path):
    """One job, two trials: the worker holds the second, started up and gated, while
    the first steps.  Ctrl-C stops both: exit 130, each bag closed with its run-end
    record, and the gated one has no state (its plant never stepped)."""
    logs = [tmp_path / f'trial-{n}.log' for n in (1, 2)]

    def both_up() -> None:
        _wait_for(lambda: any(_log_says(log, STARTED) for log in logs), 180, 'a run to start')
        _wait_for(lambda: all(_log_says(log, 'published (latched)') for log in logs), 60,
                  'the second graph to start up')

    _interrupt_doe(tmp_path, '1,2', both_up)
    counts = [_bag_messages(tmp_path / f'trial-{n}.mcap') for n in (1, 2)]
    stepped = [c.get(STATE_A_TOPIC, 0) for c in counts]
    assert sorted(stepped)[0] == 0 and sorted(stepped)[1] > 0, stepped   # one ran, one gated
    assert all(c.get(RUN_END_TOPIC) == 1 for c in counts), counts
    assert all('[recorder] wrote' in log.read_text() for log in logs)
    assert not any((tmp_path / f'trial-{n}.result.json').exists() for n in (1, 2))
