# paper: the twin's default, the most plausible reading of the paper that `pneu fidelity`
# found with exact static friction (reading area-1e-4+seal-dissipative+rod-atmosphere), at
# the optimum sizes of its Taguchi study (P1, P2 level 3; P3 level 1; P4 level 2).
# SI units throughout; pressures absolute.  Write exponents with a sign (1.0e+5):
# YAML 1.1 reads 1.0e5 as a string, which validation then refuses.
#
# It differs from the values as read (paper-as-read.yaml, the base of every reading) in
# three choices and the three lost friction values, fitted to Table IV inside the physical
# bounds of the study's 56-90 mm bores (pneu_twin/study/fidelity_plausibility.py):
#   - areas in 1e-4 m^2: the level table's unit (study/data/l9_levels.yaml), and the only one
#     the printed 200 N break-away allows to move (a 1e-5 m^2 level-1 cylinder has 125 N of
#     full thrust); the 1e-5 m^2 readings are a little closer to Table IV (0.80 s against
#     0.88-0.91 s) but within the fit's own scatter (~0.05-0.1 s between searches);
#   - the seal term dissipative, k_p |P1 - P2| sgn(v): a seal force opposes motion; the
#     printed +k_p (P1 - P2) can deliver work (either way it is ~1.5 N);
#   - the atmosphere on the rod (rod_atmospheric_force: true).  The chamber pressures are
#     absolute (0.1 MPa exhaust), so a piston with both chambers vented feels
#     (A1 - A2) P_e = 190 N outward on A unless the atmosphere pushing on the rod's end is
#     counted.  The paper leaves it out; with its printed 230 N static friction that fiction
#     is hidden, but a plausible static friction (here 93 N) lets a vented A slide out by
#     itself (4.6 mm with the former fit: a motion no real cylinder makes).  The physics,
#     not the load, decides: a real rod end is in the atmosphere, so the force is counted
#     and the friction refitted with it (the former fit without it, viscous 175.5, Coulomb
#     59.37, break-away 66.74, gives 1.13 s with the force counted);
#   - friction fitted inside a box where every point is plausible: Coulomb >= 30 N and
#     break-away <= 60 N keep the break-away excess <= 2x Coulomb (a free fit in the study's
#     box went to 60 N on 23 N, static 3.6x kinetic: implausible, 0.90 s).
#
# Evidence from `pneu fidelity` (2 % band, 0 -> 100 mm, 5 s): every fitted reading whose
# values are all plausible lies between 0.80 and 3.04 s RMSE against Table IV; none beats
# predicting the table's mean (0.50 s), none gives the paper's optimum 3312; C = 1.462e-9
# (2.0 s), the gain in V/mm (no trial settles; V/cm 1.5 s), initial supply or mid pressure
# (2.3, 1.7 s) are further away.  `paper-fit` is the closest reproduction regardless of
# plausibility.
#
# As written (rounded values), `pneu fidelity --reading paper` gives RMSE 0.8755 s,
# settling times [s] 1.65, 2.81, 2.21, 2.55, 2.11, 1.99, 3.37, 2.53, 2.28 (all settle),
# optimum 1311, ranking P4 P3 P1 P2, F(P1) 1.94, P1 effect +0.50 s (larger A slower: the
# flow-limited approach), 470 stick intervals (many short rests of the low-viscous
# approach), plausible.  The study's own 12-start fit of this reading landed at 1.006 s.
#
# Provenance of each value:
#   [read]           printed in the paper and legible in the OCR
#   [reconstructed]  printed but damaged; the value chosen in shared/reference/paper-model.md
#   [assumed]        not in the paper (lost or never given); our choice, with the reason
#   [reading]        one of the readings of `pneu fidelity`, chosen by its evidence
#   [physics]        the paper's choice replaced by the physical one (reason in this header)
#   [fitted]         fitted to Table IV by the refit of the reading (rounded to 4 digits),
#                    inside the stated bounds
name: paper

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
    viscous_n_s_m: 28.94        # [fitted] to Table IV within [0, 564] N s/m (10 N s/m per mm of the 56 mm bore)
    coulomb_n: 46.25            # [fitted] within [30, 187.5] N (>= 30 N: break-away <= 2x Coulomb in the whole box; <= 15 % of the 56 mm full thrust)
    breakaway_n: 46.82          # [fitted] within [0, 60] N; the printed "200 N" makes static friction 7.7x Coulomb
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
    viscous_n_s_m: 28.94        # [fitted] as for A (one value for both, as the paper)
    coulomb_n: 46.25            # [fitted] as for A
    breakaway_n: 46.82          # [fitted] as for A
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
  rod_atmospheric_force: true   # [physics] the paper leaves it out; with absolute chamber pressures the atmosphere acts on the rod's end (header)
  atmospheric_pressure_pa: 1.0e+5  # [assumed] = exhaust pressure
  seal_term: dissipative        # [reading] k_p |P_1 - P_2| sgn(v), opposing motion (printed: +k_p (P_1 - P_2))

control:
  gain_v_per_m: 10.0            # [reconstructed] "gain 10"; unit not printed, read as V per m of error
  split_ratio_a: 0.9            # [read] 90 % of a move to A

initial:
  position_a_m: 0.0             # [read] Fig. 3 starts at 0 mm
  position_b_m: 0.0             # [read]
  pressure_pa: null             # [assumed] vented cylinders: all chambers at exhaust pressure
