# paper-fit: the closest reproduction of the paper's Table IV found by `pneu fidelity`,
# regardless of physical plausibility (do not read its values as a real rig's).
# From reading area-1e-5+seal-dissipative (areas x 1e-5 m^2; seal force k_p |P1 - P2| sgn(v), opposing motion),
# refitted with wide bounds: friction.viscous_n_s_m, friction.coulomb_n, friction.breakaway_n, control.gain_v_per_m, valve.sonic_conductance_m3_s_pa.
# Sizes: the paper's optimum (P1, P2 level 3; P3 level 1; P4 level 2), areas x 1e-05 m^2.
# Against Table IV: RMSE 0.796 s; settling times [s]: 0.60, 1.93, 2.71, 1.04, 1.99, 1.85, 1.05, 1.13, 1.27;
# Taguchi optimum 3111 (paper 3312), ranking P2 P3 P1 P4 (paper P1 P3 P2 P4), F(P1) 7.36 (paper 51.4).
# Plausibility: IMPLAUSIBLE: Coulomb 18.79 N outside 1.6-18.8 N (0.5-15 % of the 29/18 mm thrust); static friction 31.65 N > 25 % of the 18 mm bore's 125 N thrust.
# Every value without a note is as read (provenance in paper-as-read.yaml).
# Areas in 1e-5 m^2: `pneu fidelity --reading paper-fit` evaluates the L9 at this
# unit; `pneu doe` and the level table (study/data/l9_levels.yaml) size in 1e-4 m^2.
# Regenerate: python -m pneu_twin.study.fidelity_presets area-1e-5+seal-dissipative
#
cylinder_a:
  area_cap_m2: 0.00064                      # [reading area-1e-5+seal-dissipative] Table II level at the optimum x 1e-05 m^2
  area_rod_m2: 0.00045                      # [reading area-1e-5+seal-dissipative] Table II level x 1e-05 m^2
  stroke_m: 0.3
  dead_length_m: 0.02
  piston_mass_kg: 0.05
  supply_pressure_pa: 600000.0
  exhaust_pressure_pa: 100000.0
  valve:
    sonic_conductance_m3_s_pa: 1.4617905731548351e-08 # [fitted] to Table IV within [1e-09, 1e-07] m^3/(s Pa)
    critical_pressure_ratio: 0.28
    laminar_pressure_ratio: 0.0
    spool_time_constant_s: 0.0
    dead_zone_v: 0.0
  friction:
    viscous_n_s_m: 103.16932791037706       # [fitted] to Table IV within [0, 5000] N s/m
    coulomb_n: 18.78930315547309            # [fitted] to Table IV within [0, 300] N; IMPLAUSIBLE: Coulomb 18.79 N outside 1.6-18.8 N (0.5-15 % of the 29/18 mm thrust)
    breakaway_n: 12.860295260746659         # [fitted] to Table IV within [0, 500] N; IMPLAUSIBLE: static friction 31.65 N > 25 % of the 18 mm bore's 125 N thrust
    stribeck_velocity_m_s: 0.1
    seal_coefficient_m2: 3.0e-06
cylinder_b:
  area_cap_m2: 0.00025                      # [reading area-1e-5+seal-dissipative] Table II level at the optimum x 1e-05 m^2
  area_rod_m2: 0.00018                      # [reading area-1e-5+seal-dissipative] Table II level x 1e-05 m^2
  stroke_m: 0.2
  dead_length_m: 0.02
  piston_mass_kg: 0.05
  supply_pressure_pa: 600000.0
  exhaust_pressure_pa: 100000.0
  valve:
    sonic_conductance_m3_s_pa: 1.4617905731548351e-08 # [fitted] to Table IV within [1e-09, 1e-07] m^3/(s Pa)
    critical_pressure_ratio: 0.28
    laminar_pressure_ratio: 0.0
    spool_time_constant_s: 0.0
    dead_zone_v: 0.0
  friction:
    viscous_n_s_m: 103.16932791037706       # [fitted] to Table IV within [0, 5000] N s/m
    coulomb_n: 18.78930315547309            # [fitted] to Table IV within [0, 300] N; IMPLAUSIBLE: Coulomb 18.79 N outside 1.6-18.8 N (0.5-15 % of the 29/18 mm thrust)
    breakaway_n: 12.860295260746659         # [fitted] to Table IV within [0, 500] N; IMPLAUSIBLE: static friction 31.65 N > 25 % of the 18 mm bore's 125 N thrust
    stribeck_velocity_m_s: 0.1
    seal_coefficient_m2: 3.0e-06
body_mass_b_kg: 0.4
load_mass_kg: 3.0
gas:
  kappa: 1.4
  gas_constant_j_kg_k: 288.0
  temperature_k: 298.0
  reference_density_kg_m3: 1.225
options:
  dynamics: paper
  rod_atmospheric_force: false
  atmospheric_pressure_pa: 100000.0
  seal_term: dissipative
control:
  gain_v_per_m: 10.000703886960695          # [fitted] to Table IV within [1, 10000] V/m
  split_ratio_a: 0.9
initial:
  position_a_m: 0.0
  position_b_m: 0.0
  pressure_pa: null
name: paper-fit
