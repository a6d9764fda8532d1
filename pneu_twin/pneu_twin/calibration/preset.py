"""Write a calibrated parameter set as a full YAML parameter file with provenance."""
from __future__ import annotations

from pathlib import Path

import yaml

from .fit_result import CalibrationResult


def preset_yaml(result: CalibrationResult) -> str:
    """The fitted parameters as YAML text loadable by ``load_params(path)``, headed by
    a comment saying what they were fitted to, how well, and what is undetermined."""
    lines = ['# Calibrated by `pneu calibrate` (pneu_twin.calibration).',
             f'# Reference: {result.reference} ({result.kind}, {len(result.items)} items, '
             f'{result.residual_count} residuals)',
             f'# RMS error: {result.rms:.6g} {result.unit} (at the start: '
             f'{result.start_rms:.6g} {result.unit})',
             '# Fitted (value +- approximate standard error; profile interval):']
    for p in result.parameters:
        std = f' +- {p.std_error:.3g}' if p.std_error is not None else ''
        interval = p.profile_text() and f'; {p.profile_text()}'
        flag = '' if p.determined else f'  UNDETERMINED: {p.reason}'
        lines.append(f'#   {p.name} = {p.value:.6g}{std} {p.unit}{interval}{flag}')
    lines.append('# Every other value is the base parameter set\'s, unchanged.')
    body = yaml.safe_dump(result.fitted_params.to_dict(), sort_keys=False,
                          default_flow_style=False)
    return '\n'.join(lines) + '\n' + body


def write_preset(path: str | Path, result: CalibrationResult) -> Path:
    """Write :func:`preset_yaml` to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(preset_yaml(result))
    return path
