"""Live-view benchmark: the graph's speed with and without the view, and what one client gets.

Each scenario runs the real graph (plant, two controllers, splitter; separate
processes) on the 0 -> 100 mm step, alternately without and with the view node
(``pneu_twin.view_node`` at its default 100 Hz per stream) and one plain Foxglove
WebSocket client subscribed to every channel and reading in a thread
(``tests/helpers/foxglove_client.py``):

1. lock-step, LOCKSTEP_S of plant time: steps/s from the plant's summary; the ratio
   with / without is the view's cost to the graph;
2. real time, REALTIME_S: the answer delay p99 (state published -> command received
   by the plant) and the timeouts, without and with;
3. messages per second delivered to the client (every binary message frame, over
   the wall time from the first to the last), in both runs with the view; and once
   more in lock-step with the view at 1000 Hz, and with a client that never reads.

The runs alternate (without, with, without, with) so that a drift in the machine's
load shows as a spread rather than as a cost.
"""
from __future__ import annotations

import os
import re
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))

from pneu_control.contract import TWIN_TOPICS  # noqa: E402
from pneu_twin.view.channels import TOTAL_TOPIC  # noqa: E402

LOCKSTEP_S = 5.0
REALTIME_S = 5.0
REPEATS = 2
# Every twin topic and the view's own derived channel.
ALL_TOPICS = [topic.name for topic in TWIN_TOPICS] + [TOTAL_TOPIC]


class ReadingClient(threading.Thread):
    """A client subscribed to everything, reading until told to stop; counts frames."""

    def __init__(self, url: str, reads: bool = True) -> None:
        super().__init__(daemon=True)
        from helpers.foxglove_client import FoxgloveClient
        kwargs = {} if reads else {'receive_buffer_bytes': 4096, 'max_queue': 1}
        self.client = FoxgloveClient(url, **kwargs)
        assert self.client.wait_channels(ALL_TOPICS, 60.0), 'channels not advertised'
        self.client.subscribe(*ALL_TOPICS)
        self.reads = reads
        self.stop = threading.Event()
        self.first: float | None = None
        self.last: float | None = None
        self.count = 0

    def run(self) -> None:
        if not self.reads:
            self.stop.wait()
            return

        def done(got) -> bool:
            n = sum(len(v) for v in got.messages.values())
            if n != self.count:
                now = time.monotonic()
                self.first = self.first or now
                self.last = now
                self.count = n
            return self.stop.is_set()
        self.client.read(done, 3600.0)

    def rate(self) -> float:
        if self.first is None or self.last is None or self.last <= self.first:
            return 0.0
        return self.count / (self.last - self.first)

    def finish(self) -> None:
        self.stop.set()
        self.join(10)
        self.client.close()


def run_graph(sim_time: bool, duration_s: float, view: dict | None,
              reads: bool = True) -> tuple[str, float | None, str]:
    """One scenario; returns (plant summary, client msg/s or None, view summary or '').

    The view summary gets `` = N msg/s relayed, M ticks/s`` appended: over the wall
    time from the setpoint to the plant's exit.
    """
    from helpers.foxglove_client import server_url
    from pneu_twin.graph_wiring import NodeSpec, graph_for_params
    from pneu_twin.launcher import Launcher
    from pneu_twin.setpoint_client import LatchedSetpoint
    from pneu_twin.model.params import load_params
    specs = graph_for_params(load_params('paper'), 'paper', sim_time=sim_time,
                             duration_s=duration_s, wait_for_setpoint=sim_time,
                             extra_state_subscribers=1 if view is not None else 0)
    if view is not None:
        specs.append(NodeSpec('view', 'pneu_twin.view_node',
                              {'port': 0, 'use_sim_time': sim_time, **view}))
    client = None
    with Launcher(out=None) as launcher:
        launcher.start(specs)
        if view is not None:
            deadline = time.monotonic() + 120
            url = None
            while url is None and time.monotonic() < deadline:
                url = server_url(launcher['view'].lines)
                time.sleep(0.1)
            client = ReadingClient(url, reads)
            client.start()
        setpoint = LatchedSetpoint(0.1, node_name='bench_view_setpoint',
                                   stamp_ns=1 if sim_time else None)
        t0 = time.monotonic()
        try:
            outcome = launcher.wait(until='plant', timeout_s=300)
            wall_s = time.monotonic() - t0
        finally:
            setpoint.close()
            if client is not None:
                client.finish()
        launcher.stop()
        out = launcher['plant'].output()
        view_out = launcher['view'].output() if view is not None else ''
    if outcome != 'done':
        raise RuntimeError(f'graph run ended {outcome}:\n{out}')
    summary = next(line for line in out.splitlines() if 'summary' in line)
    view_summary = next((line for line in view_out.splitlines() if 'view summary' in line), '')
    if view_summary:
        relayed = int(re.search(r'relayed (\d+) messages', view_summary).group(1))
        ticks = int(re.search(r'(\d+) ticks', view_summary).group(1))
        view_summary += f' = {relayed / wall_s:.0f} msg/s relayed, {ticks / wall_s:.0f} ticks/s'
    return summary, (client.rate() if client is not None and reads else None), view_summary


def relayed_rate(view_line: str) -> str:
    """``; view relayed N msg/s at M ticks/s`` from an annotated view summary."""
    match = re.search(r'= (\d+) msg/s relayed, (\d+) ticks/s', view_line)
    return f'; view relayed {match.group(1)} msg/s at {match.group(2)} ticks/s' if match else ''


def main() -> None:
    from pneu_twin.domain import claim_domain
    lease = claim_domain()
    os.environ.update(lease.env())
    print(f'load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores', flush=True)
    rates = {False: [], True: []}
    client_rates = []
    for _ in range(REPEATS):
        for with_view in (False, True):
            line, msg_s, view_line = run_graph(True, LOCKSTEP_S, {} if with_view else None)
            rate = float(re.search(r'([\d.]+) steps/s', line).group(1))
            rates[with_view].append(rate)
            if msg_s is not None:
                client_rates.append(msg_s)
            print(f'lock-step {LOCKSTEP_S:g} s, view {"on " if with_view else "off"}: '
                  f'{rate:.0f} steps/s' + (f', client got {msg_s:.0f} msg/s' if msg_s else '')
                  + f' (load {os.getloadavg()[0]:.2f})' + relayed_rate(view_line), flush=True)
    off, on = (sum(rates[k]) / len(rates[k]) for k in (False, True))
    print(f'lock-step mean: {off:.0f} steps/s without the view, {on:.0f} with = {on / off:.2f}x '
          f'(spread without {min(rates[False]):.0f}-{max(rates[False]):.0f}, with '
          f'{min(rates[True]):.0f}-{max(rates[True]):.0f})', flush=True)

    p99 = {False: [], True: []}
    for _ in range(REPEATS):
        for with_view in (False, True):
            line, msg_s, view_line = run_graph(False, REALTIME_S, {} if with_view else None)
            delay = float(re.search(r'answer delay p50 [\d.]+ ms p99 ([\d.]+) ms', line).group(1))
            timeouts = re.search(r'timeouts (\d+)', line).group(1)
            p99[with_view].append(delay)
            if msg_s is not None:
                client_rates.append(msg_s)
            print(f'real time {REALTIME_S:g} s, view {"on " if with_view else "off"}: answer delay '
                  f'p99 {delay:.1f} ms, timeouts {timeouts}'
                  + (f', client got {msg_s:.0f} msg/s' if msg_s else '')
                  + f' (load {os.getloadavg()[0]:.2f})' + relayed_rate(view_line), flush=True)
    off, on = (sum(p99[k]) / len(p99[k]) for k in (False, True))
    print(f'real-time answer delay p99 mean: {off:.1f} ms without the view, {on:.1f} ms with '
          f'= {on / off:.2f}x', flush=True)
    print(f'messages per second to one client at 100 Hz per stream: '
          f'{min(client_rates):.0f}-{max(client_rates):.0f}', flush=True)

    line, msg_s, view_line = run_graph(True, LOCKSTEP_S, {'rate_hz': 1000.0})
    rate = float(re.search(r'([\d.]+) steps/s', line).group(1))
    print(f'lock-step with the view at 1000 Hz per stream: {rate:.0f} steps/s, client got '
          f'{msg_s:.0f} msg/s' + relayed_rate(view_line), flush=True)
    line, _, view_line = run_graph(True, LOCKSTEP_S, {'rate_hz': 1000.0, 'backlog': 16},
                                   reads=False)
    rate = float(re.search(r'([\d.]+) steps/s', line).group(1))
    stale = re.search(r'stale commands (\d+)', line).group(1)
    relayed = re.search(r'relayed (\d+) messages', view_line).group(1)
    print(f'lock-step, view at 1000 Hz, a client that never reads: {rate:.0f} steps/s, stale '
          f'commands {stale}, view relayed {relayed} messages', flush=True)
    lease.release()


if __name__ == '__main__':
    main()
