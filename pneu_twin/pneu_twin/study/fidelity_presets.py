"""Presets from the evidence: write the closest reproduction of Table IV as a preset.

``paper-fit`` is the closest reproduction of Table IV found, regardless of
plausibility: the best reading of the study, from the study's own fit, refitted with
wide bounds (viscous, Coulomb, break-away, and the gain and the sonic conductance)
and written as a full
parameter file at the paper's optimum sizes, every value tagged and every value
outside the physical bounds of :mod:`.fidelity_plausibility` flagged ``IMPLAUSIBLE``.

    python -m pneu_twin.study.fidelity_presets READING [--out presets/paper-fit.yaml]

(minutes: a five-parameter fit of the nine trials.)
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..calibration import CalibrationResult, FitOptions, calibrate, resolve_free
from ..model.params import PRESET_DIR, PlantParams
from .sizes import sized_params
from .fidelity_plausibility import design_bores, judge, violations
from .fidelity_readings import Reading, select_readings
from .fidelity_runner import evaluate, reading_reference

# Wide bounds: what any cylinder and valve could have, not what is plausible here.
WIDE_BOUNDS: dict[str, tuple[float, float]] = {
    'friction.viscous_n_s_m': (0.0, 5000.0),
    'friction.coulomb_n': (0.0, 300.0),
    'friction.breakaway_n': (0.0, 500.0),
    'control.gain_v_per_m': (1.0, 1e4),
    'valve.sonic_conductance_m3_s_pa': (1e-9, 1e-7),
}
WIDE_FIT = FitOptions(starts=40, refine=2, max_nfev=8, profile_points=0, seed=1)
OPTIMUM_LEVELS = (3, 3, 1, 2)   # Table V


def wide_fit(reading: Reading, start: PlantParams | None = None,
             options: FitOptions = WIDE_FIT) -> CalibrationResult:
    """Refit a reading with :data:`WIDE_BOUNDS` from ``start`` (default: its base, with
    values clipped into the bounds).

    :returns: the :class:`~pneu_twin.calibration.CalibrationResult`.
    """
    from .fidelity_runner import _clip_into
    base = start if start is not None else reading.base()
    friction = {k: v for k, v in WIDE_BOUNDS.items() if k.startswith('friction.')}
    base = _clip_into(base, friction)
    free = resolve_free(list(WIDE_BOUNDS), base, WIDE_BOUNDS)
    return calibrate(reading_reference(reading.area_scale), base, free, options)


PLAUSIBLE_REFIT = FitOptions(starts=32, refine=2, max_nfev=8, profile_points=0, seed=2)


def plausible_refit(reading: Reading, options: FitOptions = PLAUSIBLE_REFIT) -> dict[str, Any]:
    """Refit a reading's lost friction values inside the plausible box of its bores (as the
    study does, with a larger search), for a preset: returns the evaluation (JSON data)
    with the fitted values."""
    from .fidelity_plausibility import friction_bounds
    from .fidelity_runner import _clip_into
    bounds = friction_bounds(design_bores(reading.base(), reading.area_scale))
    base = _clip_into(reading.base(), bounds)
    free = resolve_free(list(bounds), base, bounds)
    result = calibrate(reading_reference(reading.area_scale), base, free, options)
    evaluation = evaluate(reading.name, reading.summary, result.fitted_params,
                          reading.area_scale)
    out = evaluation.to_dict()
    out['fitted'] = {p.name: p.value for p in result.parameters}
    out['fit_rmse_s'] = result.rms
    return out


def _fmt(value: Any) -> str:
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        text = repr(value)
        # YAML 1.1 reads 1e5 as a string: write exponents with a sign and a point
        if 'e' in text and '.' not in text.split('e')[0]:
            mantissa, exponent = text.split('e')
            text = f'{mantissa}.0e{exponent}'
        if 'e' in text and text.split('e')[1][0] not in '+-':
            mantissa, exponent = text.split('e')
            text = f'{mantissa}e+{exponent}'
        return text
    return str(value)


def preset_text(params: PlantParams, header: list[str], notes: dict[str, str]) -> str:
    """A full parameter file: ``header`` comment lines, then every field with its note."""
    lines = [f'# {h}' if h else '#' for h in header]

    def emit(data: dict[str, Any], path: str, indent: int) -> None:
        for key, value in data.items():
            where = f'{path}.{key}' if path else key
            if isinstance(value, dict):
                lines.append(' ' * indent + f'{key}:')
                emit(value, where, indent + 2)
                continue
            note = notes.get(where, '')
            text = ' ' * indent + f'{key}: {_fmt(value)}'
            lines.append(f'{text:<43} # {note}' if note else text)

    emit(params.to_dict(), '', 0)
    return '\n'.join(lines) + '\n'


def paper_fit_preset(reading_name: str, out: Path) -> dict[str, Any]:
    """Fit, evaluate and write ``paper-fit``; returns the evaluation (as JSON data)."""
    reading = select_readings([reading_name])[0]
    # Start from the study's own fit of the reading (deterministic), so the wide search
    # can only improve on it: the start is the first point of its global stage.
    from .fidelity_runner import run_reading
    study_fit = run_reading(reading).fitted_params
    result = wide_fit(reading, start=study_fit)
    fitted = replace(result.fitted_params, name='paper-fit')
    evaluation = evaluate('paper-fit', f'wide refit of {reading.name}', fitted,
                          reading.area_scale)
    bores = design_bores(fitted, reading.area_scale)
    plausible, why = judge(fitted, bores)
    at_optimum = sized_params(fitted, OPTIMUM_LEVELS, 'paper-fit')
    if reading.area_scale != 1.0:
        from ..calibration.residuals import scale_areas
        at_optimum = scale_areas(at_optimum, reading.area_scale)
    flagged: dict[str, list[str]] = {}
    for where, reason in violations(fitted, bores):
        flagged.setdefault(where, []).append(reason)
    notes: dict[str, str] = {}
    for p in result.parameters:
        keys = [p.name] if p.name.startswith('control.') else \
            [f'{cyl}.{p.name}' for cyl in ('cylinder_a', 'cylinder_b')]
        for key in keys:
            notes[key] = f'[fitted] to Table IV within [{p.low:g}, {p.high:g}] {p.unit}'
    for key, reasons in flagged.items():
        notes[key] = (notes.get(key, '[paper-as-read]') + '; IMPLAUSIBLE: ' + '; '.join(reasons))
    scale_note = f'x {1e-4 * reading.area_scale:g} m^2'
    for cyl in ('cylinder_a', 'cylinder_b'):
        notes[f'{cyl}.area_cap_m2'] = f'[reading {reading.name}] Table II level at the optimum {scale_note}'
        notes[f'{cyl}.area_rod_m2'] = f'[reading {reading.name}] Table II level {scale_note}'
    times = ', '.join('n.s.' if t is None else f'{t:.2f}' for t in evaluation.settling_times_s)
    header = ['paper-fit: the closest reproduction of the paper\'s Table IV found by `pneu fidelity`,',
              'regardless of physical plausibility (do not read its values as a real rig\'s).',
              f'From reading {reading.name} ({reading.summary}),',
              'refitted with wide bounds: ' + ', '.join(WIDE_BOUNDS) + '.',
              f'Sizes: the paper\'s optimum (P1, P2 level 3; P3 level 1; P4 level 2), areas {scale_note}.',
              f'Against Table IV: RMSE {evaluation.rmse_s:.3f} s; settling times [s]: {times};',
              f'Taguchi optimum {"".join(map(str, evaluation.optimum))} (paper 3312), ranking '
              f'{" ".join(evaluation.ranking)} (paper P1 P3 P2 P4), F(P1) {evaluation.f_p1 or 0:.2f} '
              '(paper 51.4).',
              'Plausibility: ' + ('all values within the physical bounds' if plausible else
                                  'IMPLAUSIBLE: ' + why) + '.',
              'Every value without a note is as read (provenance in paper-as-read.yaml).',
              *(['Areas in 1e-5 m^2: `pneu fidelity --reading paper-fit` evaluates the L9 at this',
                 'unit; `pneu doe` and the level table (study/data/l9_levels.yaml) size in 1e-4 m^2.']
                if reading.area_scale != 1.0 else []),
              'Regenerate: python -m pneu_twin.study.fidelity_presets ' + reading.name, '']
    out.write_text(preset_text(at_optimum, header, notes))
    return evaluation.to_dict()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('reading', help='the reading to refit (the study\'s closest)')
    parser.add_argument('--out', type=Path, default=PRESET_DIR / 'paper-fit.yaml')
    parser.add_argument('--plausible', action='store_true',
                        help='only refit inside the plausible box and print the result '
                             '(the evidence for the paper preset); writes nothing')
    args = parser.parse_args(argv)
    if args.plausible:
        import json
        print(json.dumps(plausible_refit(select_readings([args.reading])[0]), indent=1))
        return 0
    evaluation = paper_fit_preset(args.reading, args.out)
    print(f'wrote {args.out}: RMSE {evaluation["rmse_s"]:.3f} s, optimum '
          f'{evaluation["optimum"]}, plausible {evaluation["plausible"]}: {evaluation["why"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
