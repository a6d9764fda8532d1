"""The Taguchi size parameters (Table II) applied to a base parameter set.

``P1``: cylinder A's areas, ``P2``: A's stroke, ``P3``: B's areas, ``P4``: B's
stroke, each at levels 1-3 (``study/data/l9_levels.yaml``, areas in m^2, strokes in
m).  The study's notion: the model knows cylinders, not levels.
"""
from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from ..model.params import ParameterError, PlantParams

FACTORS = ('P1', 'P2', 'P3', 'P4')
LEVELS_FILE = Path(__file__).resolve().parent / 'data' / 'l9_levels.yaml'


@lru_cache(maxsize=1)
def _level_table() -> dict[str, Any]:
    return yaml.safe_load(LEVELS_FILE.read_text())


def paper_trials() -> list[tuple[int, int, int, int]]:
    """Table III: the paper's nine trials as levels of (P1, P2, P3, P4), in its order."""
    return [tuple(row) for row in _level_table()['paper_trials']]


def with_sizes(base: PlantParams, area_a_m2: tuple[float, float], stroke_a_m: float,
               area_b_m2: tuple[float, float], stroke_b_m: float) -> PlantParams:
    """``base`` with the four Taguchi size parameters replaced (validated on construction).

    :param area_a_m2: cylinder A's (cap, rod) side areas [m^2].
    :param stroke_a_m: A's stroke [m].
    :param area_b_m2: cylinder B's (cap, rod) side areas [m^2].
    :param stroke_b_m: B's stroke [m].
    """
    return replace(
        base,
        cylinder_a=replace(base.cylinder_a, area_cap_m2=area_a_m2[0],
                           area_rod_m2=area_a_m2[1], stroke_m=stroke_a_m),
        cylinder_b=replace(base.cylinder_b, area_cap_m2=area_b_m2[0],
                           area_rod_m2=area_b_m2[1], stroke_m=stroke_b_m))


def sized_params(base: PlantParams, levels: Sequence[int], name: str = '') -> PlantParams:
    """``base`` with the four size parameters set to ``levels`` (each 1, 2 or 3).

    :param name: the result's name (default ``levels-ABCD``).
    :raises ParameterError: not four levels, or a level outside 1-3.
    """
    if len(levels) != 4:
        raise ParameterError(f'levels = {list(levels)!r} must give 4 levels (P1..P4)')
    table = _level_table()
    for factor, level in zip(FACTORS, levels):
        if level not in (1, 2, 3):
            raise ParameterError(f'{factor} level = {level!r} is outside the allowed range 1-3')
    p1, p2, p3, p4 = (table[f][lv] for f, lv in zip(FACTORS, levels))
    sized = with_sizes(base, (p1['area_cap_m2'], p1['area_rod_m2']), p2['stroke_m'],
                       (p3['area_cap_m2'], p3['area_rod_m2']), p4['stroke_m'])
    return replace(sized, name=name or 'levels-' + ''.join(str(v) for v in levels))


def l9_param_sets(base: PlantParams) -> list[PlantParams]:
    """The nine L9 trials of Table III applied to ``base``, named ``trial-1`` .. ``trial-9``."""
    return [sized_params(base, levels, f'trial-{i}')
            for i, levels in enumerate(paper_trials(), start=1)]


def factorial_param_sets(base: PlantParams) -> list[PlantParams]:
    """All 3^4 = 81 size combinations, in lexicographic level order."""
    return [sized_params(base, levels) for levels in itertools.product((1, 2, 3), repeat=4)]
