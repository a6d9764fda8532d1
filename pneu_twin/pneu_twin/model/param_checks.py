"""How a plant parameter set is checked: each field's rule declared with the field (ROS-free).

A field made with :func:`ranged` (an interval, :class:`pneu_control.parameters.Range`)
or :func:`chosen` (a set of words) carries its rule in its metadata; :class:`Checked`
checks every such field in declaration order and names the first bad one, with its
path and the allowed range.  Rules that depend on another field (the rod side smaller
than the cap side, supply above exhaust, an initial position within its stroke) are
written in the class's ``validate`` with :func:`check_range`.  Nothing is clamped.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import field, fields
from typing import Any

from pneu_control.parameters import Range

POSITIVE = Range(0.0, None, low_open=True)
MASS = Range(0.0, 1e4, low_open=True)            # [kg]
PRESSURE = Range(0.0, 1e8, low_open=True)        # [Pa abs]
FORCE_COEFFICIENT = Range(0.0, 1e6)              # friction terms [N, N s/m]


class ParameterError(ValueError):
    """An impossible parameter set; the message names the field and the allowed range."""


def check_range(path: str, value: Any, low: float | None = None, high: float | None = None,
                *, low_open: bool = True, high_open: bool = False) -> None:
    """Refuse ``value`` outside (low, high] (by default), naming ``path`` and the range."""
    Range(low, high, low_open, high_open).check(path, value, ParameterError, say_finite=True)


def ranged(default: Any = dataclasses.MISSING, *, within: Range) -> Any:
    """A field whose allowed interval is declared with it."""
    return field(default=default, metadata={'range': within})


def chosen(default: str, choices: Sequence[str]) -> Any:
    """A field that must be one of ``choices``."""
    return field(default=default, metadata={'choices': tuple(choices)})


class Checked:
    """Mixin: :meth:`validate` checks every :func:`ranged` and :func:`chosen` field."""

    def validate(self, path: str) -> None:
        """:param path: where the object sits in the set (``cylinder_a.valve``), '' at the top.
        :raises ParameterError: naming the first bad field."""
        for f in fields(self):
            where = f'{path}.{f.name}' if path else f.name
            value = getattr(self, f.name)
            if 'range' in f.metadata:
                f.metadata['range'].check(where, value, ParameterError, say_finite=True)
            elif 'choices' in f.metadata and value not in f.metadata['choices']:
                raise ParameterError(f'{where} = {value!r} must be one of '
                                     f'{", ".join(f.metadata["choices"])}')
