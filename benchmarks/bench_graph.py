"""Node-graph benchmark: lock-step steps/s vs the raw rclpy round trip; real-time period and delay.

1. raw: a ValveCommand ping-pong between two child processes (same QoS and
   executor as the nodes, rclpy message objects), before, between and after the
   lock-step runs - the transport's own limit, measured in the run;
2. lock-step: the real graph (plant, two controllers, splitter; separate processes)
   for a 5 s scenario of the 0 -> 100 mm step, twice, each against the raw runs
   beside it (aims >= 0.6 of the raw round trip, >= 1.5x real time); steps/s from the
   plant's summary (one step = the plant's two states out, two commands back; counted
   from the first step, so start-up is left out); then the same nodes composed (``pneu launch
   --composed``: one process, one executor) on the EventsExecutor three times, each
   after the floor of a composed step (``graph_floor.py``: its callbacks, nothing
   else), medians against the aim >= 5x real time; the twin's own work per step without
   DDS (``graph_twin_work.py``); once with the recorder, once on the
   SingleThreadedExecutor;
3. real time: the same graph with the 1 ms wall-clock loop for 3 s; the plant's
   achieved period and the delay from a state's publication to the plant's receipt
   of the command answering it (p50/p99);
4. command timeout: the real-time graph for REALTIME_TIMEOUT_S with the valve
   timeout out of the way (60 s), once as the machine is and once with two busy CPU
   loops beside it: answer delays (p50/p99/max), the longest gap between two
   commands of each valve and the oldest a held command got (by the state it
   answers) before the next, the figure ``command_timeout_s`` must exceed (the plant's
   default is chosen from these, see DEFAULT_COMMAND_TIMEOUT_S in plant_node.py);
   then the default itself under the two loops, counting timeouts;
5. discovery: how long a new participant takes to see a publisher already on the
   domain (what the graph guard's DISCOVERY_SETTLE_S must cover), idle and busy.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time

RAW_S = 3.0
LOCKSTEP_S = 5.0
LOCKSTEP_RUNS = 2       # multi-process lock-step runs, each between two raw runs
REALTIME_S = 3.0
REALTIME_TIMEOUT_S = 10.0
DISCOVERY_TRIALS = 5

# the composed part (this folder's graph_composed.py; this folder is on the path when a
# script of it runs, directly or through run_all.py)
from graph_composed import composed_figures, steps_per_s  # noqa: E402


def pong() -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from pneu_control.qos import VALVE_QOS
    from pneu_control.spinning import spin
    from pneu_interfaces.msg import ValveCommand
    rclpy.init()
    node = Node('bench_pong')
    pub = node.create_publisher(ValveCommand, '/bench/back', VALVE_QOS)
    node.create_subscription(ValveCommand, '/bench/out', pub.publish, VALVE_QOS)
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass     # the bench's SIGINT (rclpy's default handlers shut the context down)


def ping() -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from pneu_control.qos import VALVE_QOS
    from pneu_interfaces.msg import ValveCommand
    rclpy.init()
    node = Node('bench_ping')
    pub = node.create_publisher(ValveCommand, '/bench/out', VALVE_QOS)
    count = [0]
    msg = ValveCommand()

    def back(_msg) -> None:
        count[0] += 1
        pub.publish(msg)

    sub = node.create_subscription(ValveCommand, '/bench/back', back, VALVE_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    pub.publish(msg)                       # warm up
    while count[0] < 50:
        executor.spin_once(timeout_sec=0.1)
    count[0] = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < RAW_S:
        executor.spin_once(timeout_sec=0.1)
    print(f'rate {count[0] / (time.monotonic() - t0)}', flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


def raw_round_trips() -> float:
    """Round trips/s of a ping process and a pong process (both children, like the nodes)."""
    from pneu_twin.dds import transport_env
    env = dict(os.environ, **transport_env(os.environ))   # the nodes' transport (launcher)
    child = subprocess.Popen([sys.executable, __file__, '--pong'], env=env)
    try:
        out = subprocess.run([sys.executable, __file__, '--ping'], env=env,
                             capture_output=True, text=True, timeout=120).stdout
    finally:
        child.send_signal(2)
        child.wait(10)
    return float(re.search(r'rate ([\d.]+)', out).group(1))


PROCESSES_AIM = 1.5    # x real time at 1 ms, lock-step, one process per node (issue 12)
RAW_RATIO_AIM = 0.6    # lock-step steps/s over raw round trips/s, same run (issue 12)


def run_graph(sim_time: bool, duration_s: float, plant_parameters: dict | None = None) -> str:
    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.launcher import Launcher
    from pneu_twin.setpoint_client import LatchedSetpoint
    from pneu_twin.model.params import load_params
    specs = graph_for_params(load_params('paper'), 'paper', sim_time=sim_time,
                             duration_s=duration_s, wait_for_setpoint=sim_time,
                             plant_parameters=plant_parameters)
    with Launcher(out=None) as launcher:
        launcher.start(specs)
        setpoint = LatchedSetpoint(0.1, node_name='bench_setpoint')
        try:
            outcome = launcher.wait(until='plant', timeout_s=300)
        finally:
            setpoint.close()
        launcher.stop()
        out = launcher['plant'].output()
    if outcome != 'done':
        raise RuntimeError(f'graph run ended {outcome}:\n{out}')
    return next(line for line in out.splitlines() if 'summary' in line)


class BusyLoops:
    """Two processes spinning a core each, for as long as the ``with`` lasts."""

    CODE = 'while True: pass'

    def __init__(self, n: int) -> None:
        self.n = n
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> BusyLoops:
        self.procs = [subprocess.Popen([sys.executable, '-c', self.CODE]) for _ in range(self.n)]
        return self

    def __exit__(self, *exc) -> None:
        for proc in self.procs:
            proc.kill()
            proc.wait(10)


def command_timeout_figures() -> None:
    """Answer delays and command gaps of healthy controllers, idle and with two busy loops."""
    from pneu_twin.plant_node import DEFAULT_COMMAND_TIMEOUT_S
    for busy in (0, 2):
        with BusyLoops(busy):
            line = run_graph(False, REALTIME_TIMEOUT_S, {'command_timeout_s': 60.0})
        delay = re.search(r'answer delay (.*?\(n \d+\))', line).group(1)
        gap = re.search(r'longest command gap (a [\d.]+ ms b [\d.]+ ms)', line).group(1)
        # what the timeout sees: a held command's age (plant time - state_stamp) when
        # the next replaces it, the answer delay plus the gap
        oldest = re.search(r'oldest held command (a [\d.]+ ms b [\d.]+ ms)', line).group(1)
        print(f'real time {REALTIME_TIMEOUT_S:g} s, {busy} busy loops beside, load '
              f'{os.getloadavg()[0]:.2f}: answer delay {delay}; longest command gap {gap}; '
              f'oldest held command {oldest}', flush=True)
    with BusyLoops(2):
        line = run_graph(False, REALTIME_TIMEOUT_S)
    centred = re.search(r'timeouts (\d+ \(.*?\))', line).group(1)
    stale = re.search(r'stale commands (a \d+ b \d+)', line).group(1)
    print(f'default command_timeout_s {DEFAULT_COMMAND_TIMEOUT_S:g} s, 2 busy loops, '
          f'{REALTIME_TIMEOUT_S:g} s: timeouts {centred}, stale commands {stale}', flush=True)


def discovery_s() -> float:
    """Seconds until a new participant counts a publisher already on the domain."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    context = Context()
    start = time.monotonic()
    rclpy.init(context=context, args=[])
    node = Node('bench_discovery', context=context, enable_rosout=False)
    try:
        while node.count_publishers('/bench/back') < 1:
            if time.monotonic() - start > 30:
                raise RuntimeError('no publisher discovered in 30 s')
            time.sleep(0.005)
        return time.monotonic() - start
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def discovery_figures() -> None:
    child = subprocess.Popen([sys.executable, __file__, '--pong'], env=os.environ.copy())
    try:
        time.sleep(3.0)    # let the pong process start and announce itself
        for busy in (0, 2):
            with BusyLoops(busy):
                times = [discovery_s() for _ in range(DISCOVERY_TRIALS)]
            print(f'discovery of an existing publisher, {busy} busy loops: '
                  f'{min(times) * 1e3:.0f}-{max(times) * 1e3:.0f} ms over {DISCOVERY_TRIALS} '
                  f'new participants', flush=True)
    finally:
        child.send_signal(2)
        child.wait(10)


def main(lockstep_only: bool = False) -> None:
    from pneu_twin.domain import claim_domain
    lease = claim_domain()
    os.environ.update(lease.env())
    print(f'load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores', flush=True)
    # raw, lock-step, raw, lock-step, raw: each lock-step run against the mean of the
    # raw runs just before and after it (the load of other work swings within minutes)
    raws = [raw_round_trips()]
    print(f'raw rclpy round trip between two processes: {raws[0]:.0f} /s', flush=True)
    rates = []
    for _ in range(LOCKSTEP_RUNS):
        line = run_graph(True, LOCKSTEP_S)
        rates.append(steps_per_s(line))
        raws.append(raw_round_trips())
        raw = (raws[-2] + raws[-1]) / 2
        print(f'lock-step, {LOCKSTEP_S:g} s scenario, processes: {rates[-1]:.0f} steps/s = '
              f'{rates[-1] / raw:.2f} of the raw round trip ({raws[-2]:.0f} and {raws[-1]:.0f} '
              f'/s before and after; aim >= {RAW_RATIO_AIM:g}), {rates[-1] / 1000:.2f} x real '
              f'time at 1 ms (aim >= {PROCESSES_AIM:g}x); load {os.getloadavg()[0]:.2f}',
              flush=True)
        print(f'  {line.split("] ", 1)[-1]}')
    rate = sum(rates) / len(rates)
    raw = sum(raws) / len(raws)
    composed_figures(LOCKSTEP_S, rate, raw)
    if lockstep_only:
        return
    line = run_graph(False, REALTIME_S)
    print(f'real time, {REALTIME_S:g} s: {line.split("summary: ", 1)[-1]}', flush=True)
    command_timeout_figures()
    discovery_figures()
    lease.release()


if __name__ == '__main__':
    if '--pong' in sys.argv:
        pong()
    elif '--ping' in sys.argv:
        ping()
    elif '--lockstep-only' in sys.argv:     # parts 1 and 2 alone
        main(lockstep_only=True)
    elif '--timeout-only' in sys.argv:      # parts 4 and 5 alone
        from pneu_twin.domain import claim_domain
        lease = claim_domain()   # held (the lock file) until the process exits
        os.environ.update(lease.env())
        command_timeout_figures()
        discovery_figures()
    else:
        main()
