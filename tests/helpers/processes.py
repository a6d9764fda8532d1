"""Test-side process helpers (ROS-free): `pneu` subprocesses, node pids, busy CPU loops."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

NODE_MODULES = ('pneu_twin.plant_node', 'pneu_control.controller_node',
                'pneu_control.splitter_node', 'pneu_twin.recorder_node')


def run_pneu(*args: str, timeout: float = 300.0,
             cwd: Path | str | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``pneu ARGS`` in a child process to its end; its output captured as text.

    :param timeout: seconds before the child is killed (and the test fails).
    """
    return subprocess.run([sys.executable, '-m', 'pneu_twin.cli', *args], cwd=cwd,
                          env=os.environ.copy(), capture_output=True, text=True, timeout=timeout)


class Pneu:
    """A ``pneu`` command in a child process, its output collected line by line."""

    def __init__(self, *args: str, env: dict[str, str] | None = None) -> None:
        self.proc = subprocess.Popen([sys.executable, '-m', 'pneu_twin.cli', *args],
                                     env=env if env is not None else os.environ.copy(),
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._pump, daemon=True)
        self._reader.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def output(self) -> str:
        return '\n'.join(self.lines)

    def wait_for(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            if self.proc.poll() is not None and not self._reader.is_alive():
                return condition()
            time.sleep(0.05)
        return condition()

    def saw(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    def finish(self, timeout_s: float) -> int:
        """Wait for the exit (kill after ``timeout_s``); returns the exit status."""
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
        self._reader.join(5)
        return self.proc.returncode


def _stat(pid: int) -> tuple[str, int] | None:
    """(state letter, parent pid) of a process, None when it is gone."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text.rsplit(')', 1)[1].split()
    return fields[0], int(fields[1])


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (Linux /proc)."""
    found = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[1] == pid:
                found.append(int(entry.name))
    return found


def node_pids(launcher_pid: int) -> dict[int, str]:
    """The launcher's node processes: pid -> node module."""
    nodes = {}
    for pid in children(launcher_pid):
        try:
            cmdline = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
        except FileNotFoundError:
            continue
        module = next((m for m in NODE_MODULES if m.encode() in cmdline), None)
        if module:
            nodes[pid] = module
    return nodes


def alive(pid: int) -> bool:
    """Running (a zombie, ended but not yet reaped by whoever adopted it, is not)."""
    stat = _stat(pid)
    return stat is not None and stat[0] not in ('Z', 'X')


BUSY_LOOP = 'import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end: pass\n'


@contextmanager
def busy_loops(n: int = 2, max_s: float = 300.0) -> Iterator[list[subprocess.Popen]]:
    """``n`` processes spinning a CPU core each (they end by themselves after ``max_s``)."""
    procs = [subprocess.Popen([sys.executable, '-c', BUSY_LOOP.format(s=max_s)])
             for _ in range(n)]
    try:
        yield procs
    finally:
        for proc in procs:
            proc.kill()
            proc.wait(10)
