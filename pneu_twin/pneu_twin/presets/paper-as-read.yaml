# paper-as-read: the paper's simulation parameters (Table I) as read, at the optimum
# sizes of its Taguchi study (Table II: P1 and P2 at level 3, P3 at level 1, P4 at level 2).
# SI units throughout; pressures absolute.  Write exponents with a sign (1.0e+5):
# YAML 1.1 reads 1.0e5 as a string, which validation then refuses.
#
# Provenance of each value:
#   [read]           printed in the paper and legible in the OCR
#   [reconstructed]  printed but damaged; the value chosen in shared/reference/paper-model.md
#   [assumed]        not in the paper (lost or never given); our choice, with the reason
#
# This is the base of every reading of `pneu fidelity` (README, "The twin beside the
# paper"): each reading is a set of changes on these values.  It is not the default:
# its 200 N break-away on 30 N Coulomb is implausible (7.7x static/kinetic) and, as the
# paper, it leaves out the atmosphere on the rod (a vented cylinder A feels 190 N
# outward at rest; its 230 N static friction happens to hold it).  `paper` is the most
# plausible reading found; `paper-fit` the closest reproduction regardless of plausibility.
name: paper-as-read

cylinder_a:
  area_cap_m2: 64.0e-4          # [reconstructed] Table II P1 level 3 "64"; exponent lost, 1e-4 m^2 (90 mm bore)
  area_rod_m2: 45.0e-4          # [reconstructed] Table II P1 level 3 "45"
  stroke_m: 0.3                 # [read] Table II P2 level 3
  dead_length_m: 0.02           # [read] l_a0
  piston_mass_kg: 0.05          # [read] m_a
  supply_pressure_pa: 6.0e+5    # [read] 0.6 MPa, taken as absolute
  exhaust_pressure_pa: 1.0e+5   # [read] 0.1 MPa
  valve:
    sonic_conductance_m3_s_pa: 1.462e-8  # [reconstructed] "1.462 x 10^?": 1e-8 fits a 1/8" proportional valve (~350 l/min)
    critical_pressure_ratio: 0.28        # [read] b
    laminar_pressure_ratio: 0.0          # [assumed] off: the paper uses plain ISO 6358
    spool_time_constant_s: 0.0           # [read] "valve dynamics sufficiently faster": instantaneous
    dead_zone_v: 0.0                     # [assumed] none; the introduction names a dead zone, its width is not given
  friction:
    viscous_n_s_m: 100.0        # [assumed] lost in the OCR; order of published identifications for 25-80 mm bores (10^2 N s/m); calibrate (pneu calibrate)
    coulomb_n: 30.0             # [assumed] lost in the OCR; tens of N as published for such bores; calibrate
    breakaway_n: 200.0          # [reconstructed] "200 N", label partly read
    stribeck_velocity_m_s: 0.1  # [read] v_sa
    seal_coefficient_m2: 3.0e-6 # [reconstructed] printed "3 N/Pa" (impossible); read as 3 N/MPa

cylinder_b:
  area_cap_m2: 25.0e-4          # [reconstructed] Table II P3 level 1 "25" (56 mm bore)
  area_rod_m2: 18.0e-4          # [reconstructed] Table II P3 level 1 "18"
  stroke_m: 0.2                 # [read] Table II P4 level 2
  dead_length_m: 0.02           # [read] l_b0
  piston_mass_kg: 0.05          # [read] m_b
  supply_pressure_pa: 6.0e+5    # [read] one supply pressure in Table I for both
  exhaust_pressure_pa: 1.0e+5   # [read]
  valve:
    sonic_conductance_m3_s_pa: 1.462e-8  # [reconstructed] as for A
    critical_pressure_ratio: 0.28        # [read]
    laminar_pressure_ratio: 0.0          # [assumed] off, as for A
    spool_time_constant_s: 0.0           # [read] as for A
    dead_zone_v: 0.0                     # [assumed] as for A
  friction:
    viscous_n_s_m: 100.0        # [assumed] as for A
    coulomb_n: 30.0             # [assumed] as for A
    breakaway_n: 200.0          # [reconstructed] as for A
    stribeck_velocity_m_s: 0.1  # [read] v_sb
    seal_coefficient_m2: 3.0e-6 # [reconstructed] as for A

body_mass_b_kg: 0.4             # [read] M_b
load_mass_kg: 3.0               # [read] M_L

gas:
  kappa: 1.4                    # [read]
  gas_constant_j_kg_k: 288.0    # [read] R
  temperature_k: 298.0          # [read] T_0 = T_s = T_e
  reference_density_kg_m3: 1.225  # [read] rho_0

options:
  dynamics: paper               # [read] eqs. (5)-(6) as printed: decoupled axes
  rod_atmospheric_force: false  # [read] the paper leaves it out
  atmospheric_pressure_pa: 1.0e+5  # [assumed] = exhaust pressure
  seal_term: printed            # [read] +k_p (P_1 - P_2) as eqs. (15)-(16) print it

control:
  gain_v_per_m: 10.0            # [reconstructed] "gain 10"; unit not printed, read as V per m of error
  split_ratio_a: 0.9            # [read] 90 % of a move to A

initial:
  position_a_m: 0.0             # [read] Fig. 3 starts at 0 mm
  position_b_m: 0.0             # [read]
  pressure_pa: null             # [assumed] vented cylinders: all chambers at exhaust pressure
