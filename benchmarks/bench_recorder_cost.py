"""The recorder's cost per message: the batched path against the per-message one before it.

1. In-process, ROS-free: the takes a composed lock-step graph gives its recorder (each
   stream's samples per 10 ms tick, with rclpy's message info) through the counting,
   the queue, the writer thread, the chunks, compression and the file; CPU time of the
   process (every thread: the writer thread shares the interpreter lock with the
   executor, so in a composed graph its time is the graph's) per message, both paths
   alternating on the same takes.  The path before is ``TakeLedger.one`` +
   ``BagWriter(engine='mcap')`` (the ``mcap`` library's writer), kept for this.
2. ``--graph``: the composed lock-step graph (``pneu launch --composed --sim-time
   --record``, 20 s step), without the recorder, with the recorder before
   (``PNEU_RECORDER_PATH=baseline``) and now, alternating: steps/s, and the CPU time of
   each run's process, which a shared machine's load changes far less than the rate
   (the recorder's cost per message = CPU with it minus CPU without, over its messages).

    python benchmarks/bench_recorder_cost.py [--graph] [--repeats 3] [--duration 20]
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pneu_control.contract import (CLOCK_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC,
                                   VALVE_B_TOPIC)

STREAMS = (STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC, VALVE_B_TOPIC, CLOCK_TOPIC)
GRAPH_S = 20.0     # the composed scenario's length [s, sim time]
GRAPH_RATE = 4 * 1000.0 + 100.0   # messages per sim second: 4 streams at 1 kHz, /clock 100 Hz


def _graph_takes(ticks: int, steps_per_tick: int) -> list:
    """Takes as a composed lock-step graph gives them to the recorder: per 10 ms tick,
    each stream's samples of ``steps_per_tick`` steps (``/clock`` every 10 steps), with
    rclpy's message info."""
    from pneu_twin.bag import cdr
    types = {STATE_A_TOPIC: cdr.CYLINDER_STATE, STATE_B_TOPIC: cdr.CYLINDER_STATE,
             VALVE_A_TOPIC: cdr.VALVE_COMMAND, VALVE_B_TOPIC: cdr.VALVE_COMMAND,
             CLOCK_TOPIC: cdr.CLOCK}
    takes, step = [], 0
    for _ in range(ticks):
        for topic in STREAMS:
            samples = []
            for k in range(step, step + steps_per_tick, 10 if topic == CLOCK_TOPIC else 1):
                t = k * 1_000_000
                data = cdr.encode_message(types[topic], {
                    'header.stamp.sec': t // 10**9, 'header.stamp.nanosec': t % 10**9,
                    'clock.sec': t // 10**9, 'clock.nanosec': t % 10**9,
                    'header.frame_id': 'a', 'position': k * 1e-6})
                samples.append((data, {'source_timestamp': t, 'received_timestamp': t,
                                       'publication_sequence_number': k + 1}))
            takes.append((topic, samples, step * 1_000_000))
        step += steps_per_tick
    return takes


def per_message_cost(repeats: int = 3) -> None:
    """The recorder's interpreter time per message after the take (counting, queue,
    writer thread, chunks, compression, file), both paths on the same takes,
    alternating: CPU time of this process (all threads) / messages."""
    from pneu_twin.bag.queued_writer import QueuedWriter
    from pneu_twin.bag.take_ledger import TakeLedger
    from pneu_twin.bag.writer import BagWriter
    for steps in (17, 43):         # 10 ms ticks at 1.7x and 4.3x real time
        takes = _graph_takes(4000 // steps * 10, steps)
        count = sum(len(samples) for _t, samples, _c in takes)
        cost: dict[str, list[float]] = {'per message (before)': [], 'batched (now)': []}
        with tempfile.TemporaryDirectory() as folder:
            for _ in range(repeats):
                for name, results in cost.items():
                    batched = name.startswith('batched')
                    ledger = TakeLedger(STREAMS, periodic_topics=STREAMS)
                    writer = QueuedWriter(BagWriter(Path(folder) / 'cost.mcap', overwrite=True,
                                                    engine='batch' if batched else 'mcap'), 0.5)
                    for topic in STREAMS:
                        writer.add_topic(topic)
                    start = time.process_time()
                    for topic, samples, clock_ns in takes:
                        if batched:
                            writer.write_batch(topic, *ledger.batch(topic, samples, clock_ns))
                            continue
                        for data, info in samples:
                            source = ledger.one(topic, data, info, clock_ns)
                            writer.write(topic, data, clock_ns, source)
                    writer.close()
                    results.append((time.process_time() - start) / count * 1e6)
        before, now = min(cost['per message (before)']), min(cost['batched (now)'])
        print(f'recorder cost per message after the take, {steps} steps per 10 ms take '
              f'({count} messages, best of {repeats}, CPU time of all threads): before '
              f'{before:.2f} us, now {now:.2f} us = {before / now:.2f}x less; '
              f'load {os.getloadavg()[0]:.2f}', flush=True)


def composed_run(record: str | None, duration_s: float) -> tuple[float, float]:
    """One composed lock-step run; ``record``: None (no recorder), 'baseline' or 'batched'.

    :returns: (steps/s as the plant reports it, CPU time of the run's process [s]: user +
        system, every thread; unlike the rate, it does not depend on how much of the
        shared cores the run got).
    """
    env = os.environ.copy()
    env.pop('PNEU_RECORDER_PATH', None)
    if record == 'baseline':
        env['PNEU_RECORDER_PATH'] = 'baseline'
    with tempfile.TemporaryDirectory(prefix='bench-cost-') as folder:
        args = [sys.executable, '-m', 'pneu_twin.cli', 'launch', '--composed', '--sim-time',
                '--setpoint', '0.1', '--duration', str(duration_s)]
        if record:
            args += ['--record', os.path.join(folder, 'bench.mcap')]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=900)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    line = next((line for line in done.stdout.splitlines() if '[plant] lockstep summary' in line),
                None)
    if done.returncode != 0 or line is None:
        raise SystemExit(f'bench: composed run failed ({done.returncode}):\n{done.stdout[-2000:]}')
    cpu_s = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return float(re.search(r'([\d.]+) steps/s', line).group(1)), cpu_s


def graph(repeats: int, duration_s: float) -> None:
    from pneu_twin.domain import claim_domain
    lease = claim_domain()
    os.environ.update(lease.env())
    runs: dict[str | None, list[tuple[float, float]]] = {None: [], 'baseline': [], 'batched': []}
    try:
        for _ in range(repeats):
            for record, results in runs.items():
                results.append(composed_run(record, duration_s))
                print(f'  composed, recorder {record or "off"}: {results[-1][0]:.0f} steps/s, '
                      f'{results[-1][1]:.2f} s CPU; load {os.getloadavg()[0]:.2f}', flush=True)
    finally:
        lease.release()
    rate = {k: sum(r for r, _ in v) / repeats for k, v in runs.items()}
    cpu = {k: min(c for _, c in v) for k, v in runs.items()}
    messages = duration_s * GRAPH_RATE
    before, now = ((cpu[k] - cpu[None]) / messages * 1e6 for k in ('baseline', 'batched'))
    print(f'composed lock-step ({duration_s:g} s step, {repeats} runs each, alternating): '
          f'steps/s (mean) {rate[None]:.0f} without the recorder, {rate["baseline"]:.0f} with '
          f'it before, {rate["batched"]:.0f} now ({rate["batched"] / rate["baseline"]:.2f}x '
          f'before; {rate["batched"] / 1000:.2f}x real time at 1 ms)', flush=True)
    print(f'  CPU of the whole run (least of {repeats}): {cpu[None]:.2f} s without the '
          f'recorder, {cpu["baseline"]:.2f} s before, {cpu["batched"]:.2f} s now: the '
          f'recorder {before:.1f} us per message before, {now:.1f} us now '
          f'({before / now if now > 0 else float("inf"):.2f}x less; {messages:.0f} messages, '
          f'start-up included)', flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--graph', action='store_true', help='also the composed graph A/B')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--duration', type=float, default=GRAPH_S, help='graph scenario [s]')
    args = parser.parse_args()
    per_message_cost(args.repeats)
    if args.graph:
        graph(args.repeats, args.duration)


if __name__ == '__main__':
    main()
