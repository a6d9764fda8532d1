"""ROS-free control logic of the manipulator: the P law and the setpoint split.

Shared by the controller and splitter nodes and by the offline closed-loop
simulation in ``pneu_twin``, so the ROS graph and the offline run compute the same
commands.  No numpy, no ROS: plain floats.
"""
from __future__ import annotations

from dataclasses import dataclass

from pneu_control.contract import GAIN_V_PER_M, SPLIT_RATIO_A, STROKE_A_M, STROKE_B_M
from pneu_control.parameters import Range

VALVE_MIN_V = 0.0
VALVE_MAX_V = 10.0
VALVE_CENTRE_V = 5.0   # spool centred: all ports closed


def p_law_voltage(gain_v_per_m: float, setpoint_m: float, position_m: float) -> float:
    """The P law: ``clip(5 V + gain * (setpoint - position), 0 V, 10 V)`` [V].

    Plain arithmetic on floats, so the offline closed loop compiles this very
    function (numba) and the controller node calls it as it is: both give the
    same bits.
    """
    return min(max(VALVE_CENTRE_V + gain_v_per_m * (setpoint_m - position_m), VALVE_MIN_V),
               VALVE_MAX_V)


# Each rule once: the nodes' parameter tables, the plant parameter sets and these
# cores check these ranges (pneu_control.parameters).
GAIN_RANGE = Range(0.0, 1e6, low_open=True)        # P gain [V/m]
SPLIT_RATIO_RANGE = Range(0, 1, low_open=True, high_open=True)   # share of a move for A
STROKE_RANGE = Range(0.0, 10.0, low_open=True)     # cylinder stroke [m]


@dataclass(frozen=True)
class PController:
    """Proportional position controller of one valve.

    ``voltage = clip(5 V + gain * (setpoint - position), 0 V, 10 V)``: a positive error
    opens the cap side to supply (extend).

    :param gain_v_per_m: proportional gain [V/m] (paper: 10, unit reconstructed), in
        :data:`GAIN_RANGE`: checked where it comes from (the controller node's
        parameter, the plant parameter set), not here.
    """

    gain_v_per_m: float = GAIN_V_PER_M

    def voltage(self, setpoint_m: float, position_m: float) -> float:
        """Valve coil command [V] for a setpoint and a measured position [m]."""
        return p_law_voltage(self.gain_v_per_m, float(setpoint_m), float(position_m))


@dataclass(frozen=True)
class SetpointSplitter:
    """Splits a total setpoint X between cylinder A (coarse) and B (fine).

    Checked here, because it is used without a node too (the offline closed loop,
    ``pneu setpoint``, the view).

    :param ratio_a: share of the move given to cylinder A, in :data:`SPLIT_RATIO_RANGE`
        (paper: 0.9).
    :param stroke_a_m: stroke of cylinder A [m], in :data:`STROKE_RANGE`.
    :param stroke_b_m: stroke of cylinder B [m], in :data:`STROKE_RANGE`.
    """

    ratio_a: float = SPLIT_RATIO_A
    stroke_a_m: float = STROKE_A_M
    stroke_b_m: float = STROKE_B_M

    def __post_init__(self) -> None:
        SPLIT_RATIO_RANGE.check('ratio_a', self.ratio_a)
        STROKE_RANGE.check('stroke_a_m', self.stroke_a_m)
        STROKE_RANGE.check('stroke_b_m', self.stroke_b_m)

    @property
    def max_setpoint_m(self) -> float:
        """Largest total setpoint [m] whose split stays inside both strokes."""
        return min(self.stroke_a_m / self.ratio_a, self.stroke_b_m / (1.0 - self.ratio_a))

    def check(self, setpoint_m: float) -> None:
        """Refuse a total setpoint that is not finite or not reachable.

        :raises ValueError: naming the field and the allowed range.
        """
        Range(0.0, self.max_setpoint_m).check('setpoint position', setpoint_m)

    def split(self, setpoint_m: float) -> tuple[float, float]:
        """(setpoint of A, setpoint of B) [m] for a total setpoint [m]; validated first."""
        self.check(setpoint_m)
        return self.ratio_a * setpoint_m, (1.0 - self.ratio_a) * setpoint_m
