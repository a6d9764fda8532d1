"""Recorder benchmark: sustained msg/s on one core against the graph's rate; losses under load.

1. throughput: a publisher process (pinned to CPU 1) sends the graph's five streams
   (``/pneu/a|b/state``, ``/pneu/a|b/valve``, ``/clock``, the twin's QoS) as fast as
   it can for ``--seconds``; the recorder (``pneu record``, pinned to CPU 0) records
   them.  Sustained rate = messages written / the span of their receive times.  Two
   baselines measured in the same run: the graph's own rate (4 streams x 1 kHz and
   ``/clock`` at 100 Hz = 4,100 msg/s) and a bare rclpy subscriber of the same topics
   that only counts (SingleThreadedExecutor, raw): what a recorder costs beyond taking the messages.
   Lost = the recorder's own count (gaps in publication sequence numbers).
2. load (``--load``; about 80 s): a 60 s real-time ``pneu launch --record`` with two
   busy loops (``python -c 'while 1: pass'``) beside it and a setpoint every 6 s;
   messages in the bag per topic against what the plant published (1 per ms per
   state), and the recorder's loss count.

    python benchmarks/bench_recorder.py [--seconds 8] [--load]

The recorder's per-message cost, before and after batching, in one run (in-process, and
the composed graph with it): ``benchmarks/bench_recorder_cost.py``.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pneu_control.contract import (CLOCK_TOPIC, SETPOINT_A_TOPIC, SETPOINT_TOPIC, STATE_A_TOPIC,
                                   STATE_B_TOPIC, VALVE_A_TOPIC, VALVE_B_TOPIC)

STREAMS = (STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC, VALVE_B_TOPIC, CLOCK_TOPIC)
# the graph's message rate at 1 kHz: 4 streams every step, /clock every 10 ms [msg/s]
# (the benchmark's publisher still sends all five flat out: a harder load)
GRAPH_RATE = 4 * 1000.0 + 100.0


def _types():
    from pneu_interfaces.msg import CylinderState, ValveCommand
    from rosgraph_msgs.msg import Clock
    return {STATE_A_TOPIC: CylinderState, STATE_B_TOPIC: CylinderState,
            VALVE_A_TOPIC: ValveCommand, VALVE_B_TOPIC: ValveCommand, CLOCK_TOPIC: Clock}


def publisher(seconds: float, subscribers: int) -> None:
    """Publish the five streams flat out for ``seconds``; print what was sent as JSON."""
    import rclpy
    from rclpy.node import Node

    from pneu_control.qos import STATE_QOS
    rclpy.init()
    node = Node('bench_recorder_publisher')
    types = _types()
    pubs = {t: node.create_publisher(types[t], t, STATE_QOS) for t in STREAMS}
    messages = {t: types[t]() for t in STREAMS}
    deadline = time.monotonic() + 60.0
    while any(p.get_subscription_count() < subscribers for p in pubs.values()):
        if time.monotonic() > deadline:
            raise SystemExit('bench: the recorder never subscribed')
        time.sleep(0.05)
    time.sleep(1.0)                   # both ends matched (the reader sees us later)
    sent = 0
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        for _ in range(100):
            sec, nanosec = divmod(sent * 1_000_000, 1_000_000_000)
            for topic, pub in pubs.items():
                message = messages[topic]
                stamp = message.clock if topic == CLOCK_TOPIC else message.header.stamp
                stamp.sec, stamp.nanosec = sec, nanosec
                pub.publish(message)
            sent += 1
    elapsed = time.monotonic() - start
    time.sleep(2.0)                   # let the last samples go out before the writers die
    print(json.dumps({'rounds': sent, 'messages': sent * len(pubs), 'seconds': elapsed}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def counter() -> None:
    """The baseline: a bare raw subscriber per stream that counts; prints on SIGINT."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from pneu_control.qos import STATE_QOS
    rclpy.init()
    node = Node('bench_recorder_counter')
    types = _types()
    times: list[int] = []
    for topic in STREAMS:
        node.create_subscription(types[topic], topic, lambda _m: times.append(time.time_ns()),
                                 STATE_QOS, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print('recording to nothing (counting)', flush=True)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    span = (times[-1] - times[0]) / 1e9 if len(times) > 1 else 0.0
    print(json.dumps({'received': len(times), 'span_s': span}), flush=True)


def _start(command: list[str], cpu: int) -> subprocess.Popen:
    return subprocess.Popen(['taskset', '-c', str(cpu), *command], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def _wait_line(process: subprocess.Popen, word: str) -> None:
    for line in process.stdout:
        if word in line:
            return
    raise SystemExit(f'bench: child ended before saying {word!r}: {process.stderr.read()}')


def _bag_rate(path: Path) -> tuple[int, float, dict]:
    from mcap.reader import make_reader

    from pneu_twin.bag.recording_info import RECORDING_METADATA, decode_recording
    first = last = None
    count = 0
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        for _, channel, message in reader.iter_messages(topics=list(STREAMS),
                                                        log_time_order=False):
            count += 1
            first = message.log_time if first is None else min(first, message.log_time)
            last = message.log_time if last is None else max(last, message.log_time)
        losses = {}
        for record in reader.iter_metadata():
            if record.name == RECORDING_METADATA:
                losses = {t: v.lost for t, v in decode_recording(record.metadata).items()}
    return count, (last - first) / 1e9 if count > 1 else 0.0, losses


def throughput(seconds: float) -> None:
    here = str(Path(__file__).resolve())
    with tempfile.TemporaryDirectory() as folder:
        bag = Path(folder) / 'bench.mcap'
        rows = {}
        for name, command in (
                ('bare rclpy subscriber (counts only)', [sys.executable, here, '--child',
                                                         'counter']),
                ('pneu record', [sys.executable, '-m', 'pneu_twin.cli', 'record', '-o',
                                 str(bag), '--topics', *STREAMS])):
            receiver = _start(command, cpu=0)
            _wait_line(receiver, 'recording to')
            sender = _start([sys.executable, here, '--child', 'publisher', str(seconds)], cpu=1)
            sent_out, sent_err = sender.communicate(timeout=seconds + 120)
            if sender.returncode != 0:
                raise SystemExit(f'bench: publisher failed: {sent_err}')
            sent = json.loads(sent_out.strip().splitlines()[-1])
            receiver.send_signal(signal.SIGINT)
            out, err = receiver.communicate(timeout=120)
            if name.startswith('bare'):
                got = json.loads(out.strip().splitlines()[-1])
                received, span, lost = got['received'], got['span_s'], None
            else:
                received, span, losses = _bag_rate(bag)
                lost = sum(v for v in losses.values() if v) if losses else None
            rows[name] = (sent, received, span, lost)
        print(f'throughput: the five graph streams published flat out for {seconds:g} s '
              '(publisher on CPU 1, receiver on CPU 0)')
        print(f'  {"receiver":<38}{"sent msg/s":>12}{"received":>10}{"msg/s":>9}'
              f'{"x graph":>9}{"lost":>8}')
        for name, (sent, received, span, lost) in rows.items():
            rate = received / span if span else 0.0
            print(f'  {name:<38}{sent["messages"] / sent["seconds"]:>12.0f}{received:>10}'
                  f'{rate:>9.0f}{rate / GRAPH_RATE:>9.2f}'
                  f'{"-" if lost is None else lost:>8}')
        print(f'  (graph rate {GRAPH_RATE:.0f} msg/s; "x graph" = sustained rate / graph rate)')


def load(seconds: float = 60.0) -> None:
    """A real-time run with two busy loops beside it: what reaches the bag."""
    busy = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(2)]
    launch = None
    try:
        with tempfile.TemporaryDirectory() as folder:
            bag = Path(folder) / 'load.mcap'
            launch = subprocess.Popen([sys.executable, '-m', 'pneu_twin.cli', 'launch',
                                       '--setpoint', '0.05', '--duration', str(seconds),
                                       '--record', str(bag)], stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True,
                                      env=os.environ.copy())
            sent = failed = 0
            start = time.monotonic()
            for k in range(1, 10):
                while time.monotonic() - start < 6.0 * k:
                    time.sleep(0.2)
                if time.monotonic() - start > seconds - 3.0:
                    break                          # a slow call ate the schedule
                position = 0.05 + 0.02 * (k % 3)
                try:
                    done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'setpoint',
                                           f'{position}'], capture_output=True, timeout=20,
                                          env=os.environ.copy())
                    failed += done.returncode != 0
                except subprocess.TimeoutExpired:
                    failed += 1
                sent += 1
            out, _ = launch.communicate(timeout=seconds + 120)
            log = out.splitlines()
            from pneu_twin.bag import read_topics
            contents = read_topics(bag)
            counts = {t: len(d) for t, d in contents.topics.items()}
            print(f'load: {seconds:g} s real time, two busy loops, {sent + 1} setpoints sent '
                  f'(launch + {sent} pneu setpoint calls, {failed} of them exited non-zero '
                  'or timed out)')
            losses = getattr(contents, 'losses', None) or {}
            for topic in (*STREAMS[:4], SETPOINT_TOPIC, SETPOINT_A_TOPIC):
                loss = losses.get(topic)
                print(f'  {topic:<18}{counts.get(topic, 0):>8} in the bag'
                      + ('' if loss is None else f', lost {loss.lost} ({loss.method})'))
            plant = [line for line in log if 'summary' in line and 'plant' in line]
            print('  plant: ' + (plant[-1].strip() if plant else '(no summary line)'))
            recorder = [line for line in log if line.startswith('[recorder]') and
                        ('lost' in line or 'missing' in line)]
            print('\n'.join(f'  {line.strip()}' for line in recorder))
    finally:
        if launch is not None and launch.poll() is None:
            launch.send_signal(signal.SIGINT)
            launch.wait(timeout=60)
        for process in busy:
            process.kill()
            process.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=8.0)
    parser.add_argument('--load', action='store_true', help='also the 60 s run under load')
    parser.add_argument('--child', nargs='+', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        if args.child[0] == 'publisher':
            publisher(float(args.child[1]), subscribers=1)
        else:
            counter()
        return
    from pneu_twin.domain import claim_domain
    lease = claim_domain()            # a domain of our own, exported to every child
    os.environ.update(lease.env())
    try:
        if args.seconds > 0:
            throughput(args.seconds)
        if args.load:
            load()
    finally:
        lease.release()


if __name__ == '__main__':
    main()
