# paper-plausible: the most plausible reading of the paper that `pneu fidelity` found
# with exact static friction (reading area-1e-4+seal-dissipative), at the optimum sizes of
# its Taguchi study (P1, P2 level 3; P3 level 1; P4 level 2).  It differs from `paper` in
# the seal term and the three lost friction values, fitted to Table IV inside the physical
# bounds of the study's 56-90 mm bores (pneu_twin/study/fidelity_plausibility.py).
#
# Why this reading (evidence from `pneu fidelity`, 2 % band, 0 -> 100 mm, 5 s):
#   - every fitted reading whose values are all plausible lies between 0.80 and 3.04 s
#     RMSE against Table IV; none beats predicting the table's mean (0.50 s), none gives
#     the paper's optimum 3312;
#   - of the plausible readings at 1e-4 m^2 this is the closest (0.909 s in the study's
#     fit; all nine settle); the printed seal term gives 0.920 s: the seal force is
#     ~1.5 N either way, and the dissipative form is the physical one (a seal force
#     opposes motion; the printed +k_p (P1 - P2) can deliver work);
#   - the same reading at 1e-5 m^2 is a little closer (0.798 s) but the difference is
#     within the fit's own scatter (a larger refit of this reading landed at 0.960 s), and
#     the level table the L9 tools share (presets/l9_levels.yaml) is in 1e-4 m^2; the
#     paper's printed 200 N break-away also exceeds the 125 N full thrust of a 1e-5 m^2
#     level-1 cylinder, so 1e-5 contradicts a read value;
#   - the readings C = 1.462e-9 (valve too small, 2.0 s), gain in V/mm (no trial settles;
#     V/cm: 1.5 s), initial supply or mid pressure (2.3, 1.7 s) are further away.
# Not `paper` itself: the friction tests and the graph tests pin the paper preset's
# physics (its 230 N static friction holds a vented A against the 190 N rest force; here
# 126 N does not, so a vented A at rest slides out, as the paper's missing rod force implies);
# changing it is left to a decision on those tests.  `paper-fit` is the closest
# reproduction regardless of plausibility.
#
# As written (rounded values), `pneu fidelity --reading paper-plausible` gives RMSE 0.909 s,
# settling times [s] 1.55, 1.75, 3.82, 2.38, 1.80, 1.79, 3.26, 2.26, 1.93 (all settle),
# optimum 2211, ranking P4 P3 P2 P1, F(P1) 0.06, 84 stick intervals, plausible.
#
# Provenance tags as in paper.yaml; [fitted] = fitted by `pneu fidelity` (rounded to 4
# digits), with the bounds of the study's bores.
name: paper-plausible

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
    viscous_n_s_m: 175.5        # [fitted] to Table IV within [0, 564] N s/m (10 N s/m per mm of the 56 mm bore)
    coulomb_n: 59.37            # [fitted] within [16, 187.5] N (0.5-15 % of the 90/56 mm full thrust)
    breakaway_n: 66.74          # [fitted] within [0, 125] N; the printed "200 N" makes static friction 7.7x Coulomb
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
    viscous_n_s_m: 175.5        # [fitted] as for A (one value for both, as the paper)
    coulomb_n: 59.37            # [fitted] as for A
    breakaway_n: 66.74          # [fitted] as for A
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
  seal_term: dissipative        # [reading] k_p |P_1 - P_2| sgn(v), opposing motion (printed: +k_p (P_1 - P_2))

control:
  gain_v_per_m: 10.0            # [reconstructed] "gain 10"; unit not printed, read as V per m of error
  split_ratio_a: 0.9            # [read] 90 % of a move to A

initial:
  position_a_m: 0.0             # [read] Fig. 3 starts at 0 mm
  position_b_m: 0.0             # [read]
  pressure_pa: null             # [assumed] vented cylinders: all chambers at exhaust pressure
