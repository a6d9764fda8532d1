# Default noise factors of `pneu robust` (the outer array; see study/robust_noise.py).
# Each factor lists 1-3 levels; with --outer L9 (default) every varied factor needs 3,
# a 2-level array (L4: at most 3 factors, L8: at most 7) uses the first and last.
# One level holds a factor fixed; a factor left out keeps the --params value.
factors:
  # load M_L on B's rod [kg]: the paper's 3 kg +- 1 kg
  load_mass_kg: [2.0, 3.0, 4.0]
  # supply pressure of both valves [Pa abs]: the paper's 0.6 MPa +- 0.1 MPa
  # (sign in the exponent: YAML 1.1 reads 5.0e5 as a string)
  supply_pressure_pa: [5.0e+5, 6.0e+5, 7.0e+5]
  # x viscous, Coulomb and break-away friction of both cylinders [-]: seals wear and vary
  friction_scale: [0.7, 1.0, 1.3]
  # the step X from 0 [m].  At most 0.111 m: the shortest stroke of A in Table II
  # (P2 level 1, 0.1 m) takes 90 % of the move, so 150 mm is out of reach for
  # three of the nine L9 trials; the paper's 100 mm is the longest move.
  move_m: [0.05, 0.075, 0.1]
