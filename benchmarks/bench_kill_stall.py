"""A SIGKILLed node must not stall the rest of the real-time graph: how long does it?

Repeatedly starts the real-time graph (plant, two controllers, splitter; a recorder
too when it is the victim), each node its own process on a domain of its own, SIGKILLs
one node once both valves are commanded, and measures from this process (one more
participant, see ``kill_stall_trial.py``) how long A's states and A's commands stop
arriving, and reads the plant's log for valve A being centred by its command timeout
(A's loop stalled past it) and for late periods.  The distribution over the trials:
max, median, how many stalled > 0.1 s and > 1 s; ``--victim none`` is the control (the
same windows, nothing killed), which separates what the kill does from what the load
does.

``python benchmarks/bench_kill_stall.py [--trials N] [--victim NAME ...] [--busy]
[--transport udp|shm ...] [--window S]``.  ``--busy`` runs two busy CPU loops beside
(killed by pid at the end); ``--transport udp`` runs the graph on UDPv4 only (the
project's default, :mod:`pneu_twin.dds`), ``shm`` with Fast DDS's shared memory too
(``PNEU_DDS_TRANSPORT=shm``); with both, the trials alternate, so both see the same
machine.  This reader keeps the environment's transport (discovery on localhost:
shared memory and UDP, so it meets either graph).  The load average is printed beside
the figures; the plant's /dev/shm/fastrtps_* mappings show which transport it had.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUSY_LOOP = 'import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end: pass\n'
# a killed participant stays in its peers' discovery until its lease ends (Fast DDS:
# 20 s): a domain is reused only after that, or the next graph would see a rival
DOMAIN_COOLDOWN_S = 25.0
VICTIMS = ('controller_b', 'controller_a', 'splitter', 'recorder', 'none')   # none: control


def summary(name: str, values: list[float]) -> str:
    return (f'{name}: max {max(values):.3f} s, median {statistics.median(values):.3f} s, '
            f'> 0.1 s in {sum(v > 0.1 for v in values)}/{len(values)}, '
            f'> 1 s in {sum(v > 1.0 for v in values)}/{len(values)}')


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--trials', type=int, default=10)
    parser.add_argument('--victim', nargs='+', default=['controller_b'], choices=VICTIMS)
    parser.add_argument('--busy', action='store_true', help='two busy CPU loops beside')
    parser.add_argument('--transport', nargs='+', default=['shm', 'udp'], choices=('udp', 'shm'))
    parser.add_argument('--window', type=float, default=4.0,
                        help='how long to watch after the kill [s]')
    args = parser.parse_args(argv)
    if not 1 <= args.trials <= 1000:
        print(f'--trials = {args.trials} must be in 1-1000', file=sys.stderr)
        return 2
    if not 1.5 <= args.window <= 60:
        print(f'--window = {args.window} must be in [1.5, 60] s', file=sys.stderr)
        return 2
    from kill_stall_trial import run_trial
    from pneu_twin.domain import claim_domain
    busy = [subprocess.Popen([sys.executable, '-c', BUSY_LOOP.format(s=3600)])
            for _ in range(2 if args.busy else 0)]
    leases: list[tuple[float, object]] = []
    results = {(v, t): [] for v in args.victim for t in args.transport}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for trial in range(args.trials):
                for victim, transport in results:
                    leases = [(t, l) for t, l in leases
                              if time.monotonic() - t < DOMAIN_COOLDOWN_S or l.release()]
                    lease = claim_domain()
                    leases.append((time.monotonic(), lease))
                    os.environ.update(lease.env())
                    result = run_trial(victim, args.window, Path(tmp), transport)
                    results[victim, transport].append(result)
                    print(f'[{trial + 1}/{args.trials}] domain {lease.domain_id}, load '
                          f'{os.getloadavg()[0]:.1f}: {result.line()}', flush=True)
                    for line in result.late_lines[:3]:
                        print(f'    plant: {line}')
    finally:
        for proc in busy:
            proc.kill()
            proc.wait(10)
        for _, lease in leases:
            lease.release()
    print(f'== {"two busy loops beside" if args.busy else "no busy loops"}, window {args.window} s,'
          f' load {os.getloadavg()[0]:.1f}')
    for (victim, transport), rows in results.items():
        print(f'-- SIGKILL {victim}, graph on {transport}, {len(rows)} trials')
        print('  ' + summary("A's states, reception gap after the kill",
                             [r.gap_rx_a_s for r in rows]))
        print('  ' + summary("A's states, publication gap after the kill",
                             [r.gap_src_a_s for r in rows]))
        print('  ' + summary("A's commands, reception gap after the kill",
                             [r.gap_valve_a_s for r in rows]))
        print('  ' + summary("A's states, reception gap in the 1.5 s before the kill",
                             [r.base_rx_a_s for r in rows]))
        timed = [r.a_timed_out_s for r in rows if r.a_timed_out_s is not None]
        print(f'  valve A centred by the timeout after the kill in {len(timed)}/{len(rows)}'
              + (f' (at +{", +".join(f"{t:.2f}" for t in timed)} s)' if timed else ''))
        print(f'  plant SHM mappings: {sorted({r.shm_maps for r in rows})}')
    return 0


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).parent))
    sys.exit(main(sys.argv[1:]))
