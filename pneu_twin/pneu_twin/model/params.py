"""Plant parameters as frozen dataclasses in SI units, validated on construction.

Every field is named with its unit.  Invalid sets are refused with a message that
names the field and the allowed range; nothing is clamped.  Presets live as YAML in
``pneu_twin/presets`` (``paper.yaml`` carries the provenance of each value).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from pneu_control.contract import GAIN_V_PER_M, SPLIT_RATIO_A
from pneu_control.logic import GAIN_RANGE, SPLIT_RATIO_RANGE, STROKE_RANGE, SetpointSplitter

from .param_checks import (FORCE_COEFFICIENT, MASS, POSITIVE, PRESSURE, Checked,
                           ParameterError, Range, check_range, chosen, ranged)

PRESET_DIR = Path(__file__).resolve().parents[1] / 'presets'

DYNAMICS_CHOICES = ('paper', 'coupled')
SEAL_TERM_CHOICES = ('printed', 'dissipative')


@dataclass(frozen=True)
class GasParams(Checked):
    """Air properties.

    :param kappa: adiabatic exponent [-], in [1, 2]; 1 gives isothermal chambers.
    :param gas_constant_j_kg_k: specific gas constant R [J/(kg K)], > 0.
    :param temperature_k: air temperature T (supply, chambers, exhaust) [K], > 0.
    :param reference_density_kg_m3: ISO 6358 reference density rho_0 [kg/m^3], > 0.
    """

    kappa: float = ranged(1.4, within=Range(1.0, 2.0))
    gas_constant_j_kg_k: float = ranged(288.0, within=POSITIVE)
    temperature_k: float = ranged(298.0, within=POSITIVE)
    reference_density_kg_m3: float = ranged(1.225, within=POSITIVE)


@dataclass(frozen=True)
class ValveParams(Checked):
    """Proportional 5/3 valve, ISO 6358 flow on all four paths.

    :param sonic_conductance_m3_s_pa: C [m^3/(s Pa)] at full spool opening, > 0.
    :param critical_pressure_ratio: b [-], in (0, 1).
    :param laminar_pressure_ratio: above this pressure ratio the flow function is
        linear in (1 - r) down to 0 at r = 1 (removes the infinite slope of ISO 6358 at
        r -> 1); in (b, 1), or 0 for off (the paper's plain ISO 6358).
    :param spool_time_constant_s: first-order lag of the spool [s], >= 0; 0 =
        instantaneous (the paper's assumption).
    :param dead_zone_v: half-width d of the valve's dead zone around the 5 V centre
        [V], in [0, 5): the spool stays closed for |u - 5| <= d and opens
        ``sign(u - 5) (|u - 5| - d) / (5 - d)`` beyond; 0 = none.
    """

    sonic_conductance_m3_s_pa: float = ranged(1.462e-8, within=Range(0.0, 1e-5, low_open=True))
    critical_pressure_ratio: float = ranged(0.28, within=Range(0.0, 1.0, True, True))
    laminar_pressure_ratio: float = 0.0
    spool_time_constant_s: float = ranged(0.0, within=Range(0.0, 10.0))
    dead_zone_v: float = ranged(0.0, within=Range(0.0, 5.0, high_open=True))

    def validate(self, path: str) -> None:
        super().validate(path)
        if self.laminar_pressure_ratio != 0.0:
            check_range(f'{path}.laminar_pressure_ratio (0 = off)', self.laminar_pressure_ratio,
                        self.critical_pressure_ratio, 1.0, high_open=True)


@dataclass(frozen=True)
class FrictionParams(Checked):
    """Stribeck plus seal friction, eqs. (15)-(16), with exact static friction.

    ``F_f = f v + (F_c + F_br exp(-(v/v_s)^2)) Sign(v) + seal term``, where ``Sign``
    is set-valued at rest: a piston at rest stays at rest while the net applied force
    is within the static friction ``F_c + F_br`` (plus ``k_p |P_1 - P_2|`` with the
    dissipative seal term), and starts when it exceeds it (:mod:`.stick_slip`).

    :param viscous_n_s_m: viscous coefficient f [N s/m], >= 0.
    :param coulomb_n: Coulomb (kinetic) force F_c [N], >= 0.
    :param breakaway_n: break-away excess F_br over Coulomb [N], >= 0.
    :param stribeck_velocity_m_s: v_s [m/s], > 0.
    :param seal_coefficient_m2: k_p [N/Pa = m^2], >= 0.
    """

    viscous_n_s_m: float = ranged(100.0, within=FORCE_COEFFICIENT)
    coulomb_n: float = ranged(30.0, within=FORCE_COEFFICIENT)
    breakaway_n: float = ranged(200.0, within=FORCE_COEFFICIENT)
    stribeck_velocity_m_s: float = ranged(0.1, within=Range(0.0, 100.0, low_open=True))
    seal_coefficient_m2: float = ranged(3e-6, within=Range(0.0, 1.0))


@dataclass(frozen=True)
class CylinderParams(Checked):
    """One double-acting cylinder with its valve and friction.

    :param area_cap_m2: piston area on the cap side A_1 [m^2], > 0.
    :param area_rod_m2: annulus area on the rod side A_2 [m^2], in (0, A_1).
    :param stroke_m: stroke l [m], > 0.
    :param dead_length_m: dead length l_0 of each chamber [m], > 0 (keeps volumes > 0).
    :param piston_mass_kg: piston and rod mass m [kg], > 0.
    :param supply_pressure_pa: valve supply pressure P_s [Pa abs], > exhaust.
    :param exhaust_pressure_pa: valve exhaust pressure P_e [Pa abs], > 0.
    """

    area_cap_m2: float = ranged(within=Range(0.0, 1.0, low_open=True))
    area_rod_m2: float = field()      # in (0, area_cap_m2): checked in validate
    stroke_m: float = ranged(within=STROKE_RANGE)
    dead_length_m: float = ranged(0.02, within=Range(0.0, 10.0, low_open=True))
    piston_mass_kg: float = ranged(0.05, within=MASS)
    supply_pressure_pa: float = 6.0e5   # in (exhaust, 1e8]: checked in validate
    exhaust_pressure_pa: float = ranged(1.0e5, within=PRESSURE)
    valve: ValveParams = field(default_factory=ValveParams)
    friction: FrictionParams = field(default_factory=FrictionParams)

    def validate(self, path: str) -> None:
        super().validate(path)
        check_range(f'{path}.area_rod_m2', self.area_rod_m2, 0.0, self.area_cap_m2,
                    high_open=True)
        check_range(f'{path}.supply_pressure_pa', self.supply_pressure_pa,
                    self.exhaust_pressure_pa, 1e8)
        self.valve.validate(f'{path}.valve')
        self.friction.validate(f'{path}.friction')


@dataclass(frozen=True)
class ModelOptions(Checked):
    """Modelling choices; the defaults are the paper's where it made one.

    :param dynamics: ``paper`` (eqs. 5-6 as printed: two decoupled axes) or
        ``coupled`` (Newton on the two moving bodies).
    :param rod_atmospheric_force: add the atmospheric force ``-p_atm (A_1 - A_2)`` on
        each rod (the paper leaves it out).
    :param atmospheric_pressure_pa: ambient pressure [Pa abs] for that force, > 0.
    :param seal_term: ``printed`` (``+k_p (P_1 - P_2)`` as eqs. 15-16 print it) or
        ``dissipative`` (``k_p |P_1 - P_2| sgn(v)``, opposing motion).
    """

    dynamics: str = chosen('paper', DYNAMICS_CHOICES)
    rod_atmospheric_force: bool = False
    atmospheric_pressure_pa: float = ranged(1.0e5, within=PRESSURE)
    seal_term: str = chosen('printed', SEAL_TERM_CHOICES)

    def validate(self, path: str) -> None:
        if not isinstance(self.rod_atmospheric_force, bool):
            raise ParameterError(f'{path}.rod_atmospheric_force = '
                                 f'{self.rod_atmospheric_force!r} must be true or false')
        super().validate(path)


@dataclass(frozen=True)
class ControlParams(Checked):
    """Controller and splitter settings used by the offline closed loop and the nodes.

    :param gain_v_per_m: P gain of both controllers [V/m], in
        :data:`pneu_control.logic.GAIN_RANGE` (the controller node's range).
    :param split_ratio_a: share of a move given to cylinder A, in
        :data:`pneu_control.logic.SPLIT_RATIO_RANGE` (the splitter node's).
    """

    gain_v_per_m: float = ranged(GAIN_V_PER_M, within=GAIN_RANGE)
    split_ratio_a: float = ranged(SPLIT_RATIO_A, within=SPLIT_RATIO_RANGE)


@dataclass(frozen=True)
class InitialState:
    """Initial condition of both cylinders.

    :param position_a_m: x_a(0) [m], in [0, stroke_a].
    :param position_b_m: x_b(0) [m], in [0, stroke_b].
    :param pressure_pa: all four chamber pressures at t = 0 [Pa abs], or ``None`` for
        the exhaust pressure (vented cylinders).
    """

    position_a_m: float = 0.0
    position_b_m: float = 0.0
    pressure_pa: float | None = None


@dataclass(frozen=True)
class PlantParams(Checked):
    """The whole plant: two cylinders, the moving masses, gas, options, control.

    :param cylinder_a: the coarse cylinder, fixed to the frame.
    :param cylinder_b: the fine cylinder, its body on A's rod.
    :param body_mass_b_kg: mass of cylinder B's body M_b [kg], > 0.
    :param load_mass_kg: external load M_L on B's rod [kg], > 0.
    """

    cylinder_a: CylinderParams
    cylinder_b: CylinderParams
    body_mass_b_kg: float = ranged(0.4, within=MASS)
    load_mass_kg: float = ranged(3.0, within=MASS)
    gas: GasParams = field(default_factory=GasParams)
    options: ModelOptions = field(default_factory=ModelOptions)
    control: ControlParams = field(default_factory=ControlParams)
    initial: InitialState = field(default_factory=InitialState)
    name: str = ''

    def __post_init__(self) -> None:
        self.validate()

    def validate(self, path: str = '') -> None:
        """Check every field; raises :class:`ParameterError` naming the first bad one."""
        self.cylinder_a.validate('cylinder_a')
        self.cylinder_b.validate('cylinder_b')
        Checked.validate(self, '')
        self.gas.validate('gas')
        self.options.validate('options')
        self.control.validate('control')
        init = self.initial
        check_range('initial.position_a_m', init.position_a_m, 0.0, self.cylinder_a.stroke_m,
                    low_open=False)
        check_range('initial.position_b_m', init.position_b_m, 0.0, self.cylinder_b.stroke_m,
                    low_open=False)
        if init.pressure_pa is not None:
            low = max(self.cylinder_a.exhaust_pressure_pa, self.cylinder_b.exhaust_pressure_pa)
            high = min(self.cylinder_a.supply_pressure_pa, self.cylinder_b.supply_pressure_pa)
            check_range('initial.pressure_pa', init.pressure_pa, low, high, low_open=False)

    def splitter(self) -> SetpointSplitter:
        """The setpoint split of these parameters (ratio and both strokes), as the splitter
        node runs it: what bounds a total setpoint."""
        return SetpointSplitter(self.control.split_ratio_a, self.cylinder_a.stroke_m,
                                self.cylinder_b.stroke_m)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _build(cls: type, data: Any, path: str) -> Any:
    """Build a (nested) dataclass from a mapping, refusing unknown or missing keys."""
    if not isinstance(data, dict):
        raise ParameterError(f'{path or "parameters"}: expected a mapping, got {data!r}')
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ParameterError(f'{path + "." if path else ""}{unknown[0]}: unknown parameter '
                             f'(allowed: {", ".join(known)})')
    kwargs = {}
    for name, value in data.items():
        sub_type = known[name].type
        sub_cls = _DATACLASSES.get(sub_type if isinstance(sub_type, str) else sub_type.__name__)
        where = f'{path}.{name}' if path else name
        kwargs[name] = _build(sub_cls, value, where) if sub_cls else value
    try:
        return cls(**kwargs)
    except TypeError as error:   # a required field is missing
        raise ParameterError(f'{path or "parameters"}: {error}') from None


_DATACLASSES = {c.__name__: c for c in (GasParams, ValveParams, FrictionParams, CylinderParams,
                                         ModelOptions, ControlParams, InitialState)}


def params_from_dict(data: dict[str, Any]) -> PlantParams:
    """Build and validate :class:`PlantParams` from a nested mapping (e.g. parsed YAML)."""
    return _build(PlantParams, data, '')


def load_params(source: str | Path = 'paper') -> PlantParams:
    """Load a preset by name (``paper``) or a YAML parameter file by path.

    :raises ParameterError: one line for every way a source can be wrong: a missing
        preset or file, a folder, a file that is not text or not YAML, YAML that is
        not a mapping of the parameter sections, or an impossible value.
    """
    path = Path(source)
    if path.is_dir():
        raise ParameterError(f'{path} is a folder, not a parameter file (give a preset name '
                             f'or a YAML file such as {PRESET_DIR / "paper.yaml"})')
    if not path.suffix and not path.exists():
        path = PRESET_DIR / f'{source}.yaml'
        if not path.is_file():
            names = sorted(p.stem for p in PRESET_DIR.glob('*.yaml'))
            raise ParameterError(f'preset {source!r} does not exist (presets: {", ".join(names)})')
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except UnicodeDecodeError:
        raise ParameterError(f'{path}: not a YAML parameter file (not UTF-8 text)') from None
    except (OSError, yaml.YAMLError) as error:
        reason = ' '.join(str(error).split())
        raise ParameterError(f'{path}: cannot read parameters: {reason}') from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: parameters must be a YAML mapping of sections '
                             f'(cylinder_a, cylinder_b, ...), not a {type(data).__name__}')
    data = dict(data)
    data.setdefault('name', path.stem)
    return params_from_dict(data)
