# The four size parameters of the paper's Taguchi study, Table II, at levels 1-3.
# Areas [m^2]: the printed "x 10^? m^2" lost its exponent; 1e-4 is the reading of
# shared/reference/paper-model.md (bores 56-90 mm). Strokes [m] read.
# The L9 trial rows (Table III) are built from pyDOE3's orthogonal array by the study
# code; this file only says what each level means.
P1:   # cylinder A areas (cap, rod)
  1: {area_cap_m2: 25.0e-4, area_rod_m2: 18.0e-4}
  2: {area_cap_m2: 49.0e-4, area_rod_m2: 30.0e-4}
  3: {area_cap_m2: 64.0e-4, area_rod_m2: 45.0e-4}
P2:   # cylinder A stroke
  1: {stroke_m: 0.1}
  2: {stroke_m: 0.2}
  3: {stroke_m: 0.3}
P3:   # cylinder B areas (cap, rod)
  1: {area_cap_m2: 25.0e-4, area_rod_m2: 18.0e-4}
  2: {area_cap_m2: 49.0e-4, area_rod_m2: 30.0e-4}
  3: {area_cap_m2: 64.0e-4, area_rod_m2: 45.0e-4}
P4:   # cylinder B stroke
  1: {stroke_m: 0.1}
  2: {stroke_m: 0.2}
  3: {stroke_m: 0.3}
# Table III, the paper's trial order (levels of P1..P4), checked against pyDOE3 in tests.
paper_trials:
  - [1, 1, 1, 1]
  - [1, 2, 2, 2]
  - [1, 3, 3, 3]
  - [2, 1, 2, 3]
  - [2, 2, 3, 1]
  - [2, 3, 1, 2]
  - [3, 1, 3, 2]
  - [3, 2, 1, 3]
  - [3, 3, 2, 1]
