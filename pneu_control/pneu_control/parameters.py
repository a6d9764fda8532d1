"""Parameters declared once: a plain table per node that both declares and validates (ROS-free).

Each node lists its parameters as :class:`ParamSpec` rows (name, type, default, range or
choices, description, read-only or not).  :mod:`pneu_control.node_parameters` turns the
rows into ROS parameter declarations with descriptors (ranges as
``FloatingPointRange`` / ``IntegerRange``) and checks every value against them, at
start-up and on ``set_parameters``.  A ROS-free core that is used without a node (the
offline closed loop, :class:`pneu_control.logic.SetpointSplitter`, the plant parameter
sets) checks the same :class:`Range` objects, so each rule is written once.

Messages name the field and the allowed range, the way every bad input is reported:
``gain_v_per_m = 0.0 is outside the allowed range (0.0, 1000000.0]``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


def is_number(value: Any) -> bool:
    """A real int or float (a bool is not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True)
class Range:
    """An interval of allowed values; ``None`` for an unbounded side.

    :param low: lower bound (units of the quantity), or None.
    :param high: upper bound, or None.
    :param low_open: the lower bound itself is refused.
    :param high_open: the upper bound itself is refused.
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __str__(self) -> str:
        low = '-inf' if self.low is None else repr(self.low)
        high = 'inf' if self.high is None else repr(self.high)
        return (f'{"(" if self.low_open or self.low is None else "["}{low}, '
                f'{high}{")" if self.high_open or self.high is None else "]"}')

    def contains(self, value: Any) -> bool:
        """True for a finite number inside the interval."""
        if not is_number(value) or not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return self.high is None or (value < self.high if self.high_open else value <= self.high)

    def refusal(self, name: str, value: Any, *, say_finite: bool = False) -> str | None:
        """The one-line reason ``value`` is refused, or None when it is allowed.

        :param name: the field as the user knows it (``control.gain_v_per_m``).
        :param say_finite: a non-number or non-finite value is reported as "must be a
            finite number" (parameter files) rather than as outside the range.
        """
        if self.contains(value):
            return None
        if say_finite and not (is_number(value) and math.isfinite(value)):
            return f'{name} = {value!r} must be a finite number'
        return f'{name} = {value!r} is outside the allowed range {self}'

    def check(self, name: str, value: Any, error: type[Exception] = ValueError, *,
              say_finite: bool = False) -> None:
        """Raise ``error`` with :meth:`refusal`'s line when ``value`` is not allowed."""
        reason = self.refusal(name, value, say_finite=say_finite)
        if reason is not None:
            raise error(reason)


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter, declared and validated from this row.

    :param name: ROS parameter name.
    :param kind: ``float``, ``int``, ``bool``, ``str`` or ``list`` (of strings).
    :param default: default value; None: declared without one (unset, the node's
        fallback applies; ``kind`` gives its type).
    :param description: what it does, with its unit.
    :param range: allowed interval (numbers).
    :param choices: allowed values (strings).
    :param constraints: the rule in words for ``ros2 param describe`` and for the
        refusal of a choice (default: derived from ``range`` or ``choices``).
    :param read_only: refused after start-up.
    """

    name: str
    kind: type
    default: Any
    description: str
    range: Range | None = None
    choices: Sequence[str] | None = None
    constraints: str = ''
    read_only: bool = True

    @property
    def rule(self) -> str:
        if self.constraints:
            return self.constraints
        if self.choices is not None:
            return 'one of ' + ', '.join(self.choices)
        return f'in {self.range}' if self.range is not None else ''

    def refusal(self, value: Any) -> str | None:
        """Why ``value`` is refused for this parameter, or None (None itself: unset)."""
        if value is None:
            return None
        if self.choices is not None and value not in self.choices:
            return f'{self.name} = {value!r} must be {self.rule}'
        if self.range is not None:
            return self.range.refusal(self.name, value)
        return None
