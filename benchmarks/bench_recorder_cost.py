"""The recorder's cost per message: the batched path against the per-message one before it.

1. In-process, ROS-free: the takes a composed lock-step graph gives its recorder (each
   stream's samples per 10 ms tick, with rclpy's message info) through the counting,
   the queue, the writer thread, the chunks, compression and the file; CPU time of the
   process (every thread: the writer thread shares the interpreter lock with the
   executor, so in a composed graph its time is the graph's) per message, both paths
   alternating on the same takes.  The path before is ``TakeLedger.one`` +
   ``BagWriter(engine='mcap')`` (the ``mcap`` library's writer), kept for this.
2. ``--graph``: the composed lock-step graph (``pneu launch --composed --sim-time
   --record``, 5 s step), steps/s without the recorder, with the recorder before
   (``PNEU_RECORDER_PATH=baseline``) and now, alternating.

    python benchmarks/bench_recorder_cost.py [--graph] [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pneu_control.contract import (CLOCK_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC,
                                   VALVE_B_TOPIC)

STREAMS = (STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC, VALVE_B_TOPIC, CLOCK_TOPIC)
GRAPH_S = 5.0      # the composed scenario's length [s, sim time]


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


def composed_steps_per_s(record: str | None) -> float:
    """One composed lock-step run; ``record``: None (no recorder), 'baseline' or 'batched'."""
    env = os.environ.copy()
    env.pop('PNEU_RECORDER_PATH', None)
    if record == 'baseline':
        env['PNEU_RECORDER_PATH'] = 'baseline'
    with tempfile.TemporaryDirectory(prefix='bench-cost-') as folder:
        args = [sys.executable, '-m', 'pneu_twin.cli', 'launch', '--composed', '--sim-time',
                '--setpoint', '0.1', '--duration', str(GRAPH_S)]
        if record:
            args += ['--record', os.path.join(folder, 'bench.mcap')]
        done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    line = next((line for line in done.stdout.splitlines() if '[plant] lockstep summary' in line),
                None)
    if done.returncode != 0 or line is None:
        raise SystemExit(f'bench: composed run failed ({done.returncode}):\n{done.stdout[-2000:]}')
    return float(re.search(r'([\d.]+) steps/s', line).group(1))


def graph(repeats: int) -> None:
    from pneu_twin.domain import claim_domain
    lease = claim_domain()
    os.environ.update(lease.env())
    rates: dict[str | None, list[float]] = {None: [], 'baseline': [], 'batched': []}
    try:
        for _ in range(repeats):
            for record, results in rates.items():
                results.append(composed_steps_per_s(record))
                print(f'  composed, recorder {record or "off"}: {results[-1]:.0f} steps/s; '
                      f'load {os.getloadavg()[0]:.2f}', flush=True)
    finally:
        lease.release()
    off, before, now = (sum(rates[k]) / repeats for k in (None, 'baseline', 'batched'))
    print(f'composed lock-step ({GRAPH_S:g} s step, mean of {repeats}, alternating): '
          f'{off:.0f} steps/s without the recorder, {before:.0f} with it before '
          f'({before / off:.2f} of without), {now:.0f} now ({now / off:.2f} of without; '
          f'{now / before:.2f}x before); {now / 1000:.2f}x real time at 1 ms', flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--graph', action='store_true', help='also the composed graph A/B')
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    per_message_cost(args.repeats)
    if args.graph:
        graph(args.repeats)


if __name__ == '__main__':
    main()
