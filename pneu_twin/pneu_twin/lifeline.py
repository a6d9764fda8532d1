"""A node process that ends when its launcher ends, however the launcher ends.

``python -m pneu_twin.lifeline MODULE ARGS...`` sets up the lifeline, then runs
``python -m MODULE ARGS...`` in this same process (``runpy``).  The launcher
(:class:`pneu_twin.launcher.Launcher`) starts every node this way.  ROS-free.

Why: a launcher killed by SIGKILL (or by SIGHUP without a handler) cannot stop its
children; they were started in sessions of their own (so a Ctrl-C reaches only the
launcher), so nothing else stops them either, and a plant left stepping under PID 1
cross-talks with the next run.  Two mechanisms, from the environment the launcher sets:

- ``PNEU_LIFELINE_FD``: the read end of a pipe whose only write end the launcher
  holds.  A thread here blocks reading it; end of file means the launcher is gone
  (the kernel closes its files however it died).  The thread sends this process
  SIGTERM, which every twin node handles as a clean stop (the recorder closes its
  bag).  Works on any POSIX system and whatever thread of the launcher started us.
- ``PNEU_LIFELINE_PDEATHSIG`` (Linux): ``prctl(PR_SET_PDEATHSIG, SIGTERM)``, the
  kernel's own parent-death signal, which needs no Python thread to run.  The
  launcher asks for it only when it starts nodes from its main thread: the signal
  fires when the *thread* that forked the child ends.  When it is set the pipe is not
  watched (one SIGTERM, not two: a second signal during a clean stop means "stop
  now").  After setting it the parent pid is compared with ``PNEU_LIFELINE_PID``,
  closing the race of a launcher that died before the call.

A node that does not stop when asked is sent ``SIGUSR1`` (``STACK_DUMP_SIGNAL``)
before it is killed: :mod:`faulthandler` then prints the stack of every thread, so the
log says where it was stuck.

A Ctrl-C that lands before the node has installed its own handling (during its
imports) ends it with status 130 and no traceback.

Once the launcher is gone so is the reader of this process's output pipe; writes to
it would raise BrokenPipeError in the middle of a clean stop.  Standard output and
error are therefore wrapped so that a broken pipe sends the rest to /dev/null.
"""
from __future__ import annotations

import ctypes
import faulthandler
import os
import runpy
import signal
import sys
import threading
from typing import TextIO

FD_ENV = 'PNEU_LIFELINE_FD'
PID_ENV = 'PNEU_LIFELINE_PID'
PDEATHSIG_ENV = 'PNEU_LIFELINE_PDEATHSIG'
PR_SET_PDEATHSIG = 1     # <linux/prctl.h>
STACK_DUMP_SIGNAL = signal.SIGUSR1


class BrokenPipeSafe:
    """A text stream whose writes survive the reader's death (then go to /dev/null)."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def _silence(self) -> None:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, self._stream.fileno())
        finally:
            os.close(devnull)

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._silence()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._silence()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _parent_gone() -> None:
    os.kill(os.getpid(), signal.SIGTERM)


def _watch(fd: int) -> None:
    """Block until the launcher's end of the pipe closes, then stop this process."""
    try:
        while os.read(fd, 1):
            pass
    except OSError:
        pass
    _parent_gone()


def set_parent_death_signal(signum: int = signal.SIGTERM) -> bool:
    """Linux: ask the kernel to send ``signum`` when the parent ends; False elsewhere."""
    if not sys.platform.startswith('linux'):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    return libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) == 0


def install() -> None:
    """Set up the lifeline from the environment (a no-op without a launcher's variables)."""
    sys.stdout = BrokenPipeSafe(sys.stdout)
    sys.stderr = BrokenPipeSafe(sys.stderr)
    # a node that does not stop gets SIGUSR1 from the launcher before SIGKILL: the
    # kernel-level handler prints every thread's stack even when the main thread is
    # stuck inside C code (where Python signal handlers never run)
    faulthandler.register(STACK_DUMP_SIGNAL, file=sys.__stderr__, all_threads=True)
    parent = int(os.environ.pop(PID_ENV, '0') or 0)
    fd_text = os.environ.pop(FD_ENV, '')
    kernel = os.environ.pop(PDEATHSIG_ENV, '') == '1' and set_parent_death_signal()
    if fd_text and not kernel:
        # one mechanism only: a second SIGTERM while a node closes its files means
        # "stop now" to the recorder, which would then leave its bag without a footer
        threading.Thread(target=_watch, args=(int(fd_text),), name='lifeline',
                         daemon=True).start()
    elif fd_text:
        os.close(int(fd_text))
    if parent and os.getppid() != parent:
        _parent_gone()      # the launcher died before we could watch it


def main() -> None:
    if len(sys.argv) < 2:
        print('usage: python -m pneu_twin.lifeline MODULE [ARGS...]', file=sys.stderr)
        sys.exit(2)
    module = sys.argv[1]
    install()
    sys.argv = [module, *sys.argv[2:]]
    try:
        runpy.run_module(module, run_name='__main__', alter_sys=True)
    except KeyboardInterrupt:
        # a node stopped while it was still importing (the launcher stops a graph whose
        # other node failed at once) has nothing to report: no traceback, status 130
        sys.exit(130)


if __name__ == '__main__':
    main()
