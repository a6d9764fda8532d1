"""Noise factors and outer arrays of `pneu robust`: pyDOE3's arrays, the mapping of
each noise factor onto the parameter fields, and one clear line for bad noise files."""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pyDOE3
import pytest

from pneu_twin.model.params import load_params
from pneu_twin.study.l9 import find_orthogonality_violation
from pneu_twin.study.robust_noise import (NoiseError, apply_noise, load_noise, outer_array,
                                          outer_conditions)
from pneu_twin.study.robust_study import RobustConfig, plan_study

# Taguchi's standard L4(2^3) table, as printed in the textbooks (levels 1, 2).
STANDARD_L4 = [[1, 1, 1], [1, 2, 2], [2, 1, 2], [2, 2, 1]]


def _noise_file(tmp_path: Path, text: str) -> str:
    path = tmp_path / 'noise.yaml'
    path.write_text(text)
    return str(path)


def test_outer_arrays_are_pydoe3_and_orthogonal():
    assert outer_array('L4').tolist() == STANDARD_L4
    assert outer_array('L4').tolist() == (np.array(pyDOE3.get_orthogonal_array('L4(2^3)')) + 1).tolist()
    assert outer_array('L9').tolist() == (np.array(pyDOE3.get_orthogonal_array('L9(3^4)')) + 1).tolist()
    for name, levels in (('L4', 2), ('L8', 2), ('L9', 3)):
        assert find_orthogonality_violation(outer_array(name), levels) is None, name


def test_default_noise_on_l9_covers_every_level_pair_once():
    spec = load_noise()
    assert [f.name for f in spec.factors] == ['load_mass_kg', 'supply_pressure_pa',
                                              'friction_scale', 'move_m']
    conditions = outer_conditions(spec, 'L9')
    assert len(conditions) == 9
    # each pair of factors meets every pair of values exactly once (strength 2)
    for first, second in itertools.combinations([f.name for f in spec.factors], 2):
        pairs = {(c.values[first], c.values[second]) for c in conditions}
        assert len(pairs) == 9, (first, second)
    assert conditions[0].values == {'load_mass_kg': 2.0, 'supply_pressure_pa': 5e5,
                                    'friction_scale': 0.7, 'move_m': 0.05}


def test_two_level_array_takes_first_and_last_level_and_holds_single_levels(tmp_path):
    spec = load_noise(_noise_file(tmp_path, 'factors:\n  load_mass_kg: [2.0, 3.0, 4.0]\n'
                                            '  friction_scale: [0.7, 1.3]\n  move_m: [0.08]\n'))
    conditions = outer_conditions(spec, 'L4')
    assert [c.levels for c in conditions] == [(1, 1), (1, 2), (2, 1), (2, 2)]
    assert [(c.values['load_mass_kg'], c.values['friction_scale']) for c in conditions] == [
        (2.0, 0.7), (2.0, 1.3), (4.0, 0.7), (4.0, 1.3)]
    assert all(c.move_m == 0.08 for c in conditions)


def test_noise_maps_onto_the_parameter_fields():
    base = load_params('paper')
    condition = outer_conditions(load_noise(), 'L9')[8]   # levels 3, 3, 2, 1
    assert condition.levels == (3, 3, 2, 1)
    noisy = apply_noise(base, condition)
    assert noisy.load_mass_kg == 4.0
    for name in ('cylinder_a', 'cylinder_b'):
        before, after = getattr(base, name), getattr(noisy, name)
        assert after.supply_pressure_pa == 7e5
        assert after.friction.viscous_n_s_m == before.friction.viscous_n_s_m * 1.0
        assert after.friction.coulomb_n == before.friction.coulomb_n
        assert after.friction.stribeck_velocity_m_s == before.friction.stribeck_velocity_m_s
    scaled = apply_noise(base, outer_conditions(load_noise(), 'L9')[0])   # friction x 0.7
    for field in ('breakaway_n', 'coulomb_n', 'viscous_n_s_m'):
        for name in ('cylinder_a', 'cylinder_b'):
            want = 0.7 * getattr(getattr(base, name).friction, field)
            assert getattr(getattr(scaled, name).friction, field) == pytest.approx(want, rel=1e-15)
    assert scaled.cylinder_a.friction.seal_coefficient_m2 == base.cylinder_a.friction.seal_coefficient_m2


@pytest.mark.parametrize('text, outer, message', [
    ('factors:\n  mass: [1, 2]\n', 'L4', "unknown noise factor 'mass'"),
    ('factors:\n  load_mass_kg: [2, -1]\n', 'L4', 'load_mass_kg level 2 = -1 is outside the allowed range (0, 10000]'),
    ('factors:\n  load_mass_kg: [2, .nan]\n', 'L4', 'load_mass_kg level 2 = nan must be a finite number'),
    ('factors:\n  load_mass_kg: [2, 3]\n', 'L9', 'L9 needs 3 levels per factor'),
    ('factors:\n  load_mass_kg: [2, 3]\n  friction_scale: [1, 2]\n  move_m: [0.05, 0.1]\n'
     '  supply_pressure_pa: [5.0e+5, 6.0e+5]\n', 'L4', 'L4 holds at most 3 noise factors'),
    ('factors:\n  load_mass_kg: [3]\n', 'L4', 'nothing to vary'),
    ('- 1\n', 'L4', 'a noise file is a mapping'),
])
def test_bad_noise_files_name_the_field(tmp_path, text, outer, message):
    with pytest.raises(NoiseError) as caught:
        outer_conditions(load_noise(_noise_file(tmp_path, text)), outer)
    assert message in str(caught.value)
    assert '\n' not in str(caught.value)


def test_unreachable_move_and_impossible_supply_are_refused_before_any_run(tmp_path):
    far = _noise_file(tmp_path, 'factors:\n  move_m: [0.05, 0.15]\n')
    with pytest.raises(NoiseError, match=r'move_m = 0.15 m is out of reach of trial 1 '
                                          r'\(levels 1111\).*\[0.0, 0.111'):
        plan_study(RobustConfig(noise=far, outer='L4'))
    low = tmp_path / 'low.yaml'
    low.write_text('factors:\n  supply_pressure_pa: [0.5e+5, 6.0e+5]\n')
    with pytest.raises(NoiseError, match='cylinder_a.supply_pressure_pa = 50000.0 is outside'):
        plan_study(RobustConfig(noise=str(low), outer='L4'))
