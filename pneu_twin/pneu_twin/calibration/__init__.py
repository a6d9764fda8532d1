"""Calibration of the twin's uncertain parameters to reference data, ROS-free.

- :mod:`.free`: free parameters by dotted name, physical bounds, unit coordinates;
- :mod:`.reference_data`: references (tables of settling times, step responses from bags
  or runs) as items with observations;
- :mod:`.residuals`: the one residual path, batch-simulated;
- :mod:`.fit`: global stage + bounded least squares, uncertainty, profiles;
- :mod:`.fit_result`: frozen results with JSON; :mod:`.preset`: the fitted YAML.
"""
from .fit import FitOptions, calibrate
from .free import (CalibrationError, FreeParameter, allowed_names, apply_values, parse_bounds,
                   resolve_free)
from .preset import preset_yaml, write_preset
from .reference_data import (Reference, ReferenceItem, SettlingTimeObservation,
                             TrajectoryObservation, bag_reference, run_reference_item,
                             runs_reference, table_reference, table_reference_from_csv)
from .fit_result import CalibrationResult, ItemResidual, ParameterEstimate, Profile, StartResult

__all__ = ['CalibrationError', 'CalibrationResult', 'FitOptions', 'FreeParameter',
           'ItemResidual', 'ParameterEstimate', 'Profile', 'Reference', 'ReferenceItem',
           'SettlingTimeObservation', 'StartResult', 'TrajectoryObservation', 'allowed_names',
           'apply_values', 'bag_reference', 'calibrate', 'parse_bounds', 'preset_yaml',
           'resolve_free', 'run_reference_item', 'runs_reference', 'table_reference',
           'table_reference_from_csv', 'write_preset']
