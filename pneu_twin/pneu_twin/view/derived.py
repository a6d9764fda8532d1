"""The live view's derived sample: total position X and the applied setpoint, ROS-free.

X = x_a + x_b is formed only from two states of the *same* plant instant (header
stamps equal), never from the latest of each: the bridge takes the latest samples of
shallow best-effort subscriptions, so A's newest state may be a period ahead of B's,
and a sum across instants would show a position the manipulator never had.  The
tracker keeps the last few positions of each axis by stamp and gives the newest
instant both have.

The setpoint shown is the one the splitter *applied*: the sum of the latched axis
setpoints ``/pneu/a/setpoint`` + ``/pneu/b/setpoint`` (a refused ``/pneu/setpoint``
never reaches them), from the moment both are known.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from pneu_control.contract import AXES
from pneu_control.stamps import raw_stamp_ns as stamp_ns   # the view's name for it
from pneu_twin.bag.cdr import CYLINDER_STATE, SETPOINT, decode_message

MEMORY = 64      # positions kept per axis [samples]; A and B are never further apart


@dataclass(frozen=True)
class TotalSample:
    """X and the setpoint at one plant instant.

    :param stamp_ns: plant time of both states [ns].
    :param x_a_m: position of A [m].
    :param x_b_m: position of B [m].
    :param setpoint_m: applied total setpoint [m], None before one is known.
    """

    stamp_ns: int
    x_a_m: float
    x_b_m: float
    setpoint_m: float | None

    @property
    def x_m(self) -> float:
        """X = x_a + x_b [m]."""
        return self.x_a_m + self.x_b_m

    def to_json(self) -> dict:
        """The sample as the derived channel's JSON schema states it
        (:data:`pneu_twin.view.channels.TOTAL_JSON_SCHEMA`)."""
        sec, nsec = divmod(self.stamp_ns, 1_000_000_000)
        error = None if self.setpoint_m is None else self.setpoint_m - self.x_m
        return {'timestamp': {'sec': sec, 'nsec': nsec}, 'x_m': self.x_m,
                'x_a_m': self.x_a_m, 'x_b_m': self.x_b_m,
                'setpoint_m': self.setpoint_m, 'error_m': error}


class TotalTracker:
    """Pairs the states of A and B by plant instant; see the module docstring.

    :param memory: positions kept per axis [samples].
    """

    def __init__(self, memory: int = MEMORY) -> None:
        self.memory = int(memory)
        self._positions: dict[str, OrderedDict[int, float]] = {a: OrderedDict() for a in AXES}
        self._axis_setpoints: dict[str, float] = {}
        self._last_given_ns: int | None = None
        self.restarts = 0           # times plant time went back (a new run)

    def add_state(self, axis: str, data: bytes | memoryview) -> None:
        """A serialized ``CylinderState`` of ``axis`` ('a' or 'b')."""
        values = decode_message(CYLINDER_STATE, data)
        t_ns = values['header.stamp.sec'] * 1_000_000_000 + values['header.stamp.nanosec']
        self.add_position(axis, t_ns, float(values['position']))

    def add_position(self, axis: str, t_ns: int, position_m: float) -> None:
        """The position [m] of ``axis`` at plant time ``t_ns`` [ns]."""
        positions = self._positions[axis]
        if positions and t_ns < next(reversed(positions)):
            # plant time went back: a new run on this domain (lock-step restarts at 0)
            for memory in self._positions.values():
                memory.clear()
            self._last_given_ns = None
            self.restarts += 1
        positions[t_ns] = position_m
        while len(positions) > self.memory:
            positions.popitem(last=False)

    def add_axis_setpoint(self, axis: str, data: bytes | memoryview) -> None:
        """A serialized ``Setpoint`` the splitter published for ``axis``."""
        self._axis_setpoints[axis] = float(decode_message(SETPOINT, data)['position'])

    @property
    def setpoint_m(self) -> float | None:
        """The applied total setpoint [m] (sum of both axis setpoints), None before both."""
        if len(self._axis_setpoints) < len(AXES):
            return None
        return sum(self._axis_setpoints[a] for a in AXES)

    def take(self) -> TotalSample | None:
        """The newest instant both axes have, if newer than the last one given; else None."""
        a, b = (self._positions[axis] for axis in AXES)
        common = [t for t in reversed(a) if t in b]
        if not common:
            return None
        t_ns = common[0]
        if self._last_given_ns is not None and t_ns <= self._last_given_ns:
            return None
        self._last_given_ns = t_ns
        return TotalSample(t_ns, a[t_ns], b[t_ns], self.setpoint_m)
