# The paper's reference tables, the one place their numbers are written down.
# `rendezvous compare` (Table I), `rendezvous sweep` (Table III) and docs/semantics.md
# (Tables I-III) read them from here; tests/test_tables.py checks the docs against this file.
# null: the paper prints "-" (not reached).

table_i:
  source: "Table I, Sec. V-D: Scenario 1, one deployment per N (Robotarium)"
  # the presets that are this table's set-ups, by robot count N
  presets: {10: scenario1_n10, 20: scenario1_n20, 30: scenario1_n30}
  d_sum:            # D_sum (m), Eq. 14
    hierarchical: {10: 9.31, 20: 23.11, 30: 39.45}   # "Ours", Algorithm 2
    circumcenter: {10: 12.76, 20: 30.69, 30: 58.7}   # [12]
    consensus: {10: 13.99, 20: 32.5, 30: 46.9}       # "Coordinates" [11]
  k_stop:           # k_stop (#), Eq. 15
    hierarchical: {10: 549, 20: 292, 30: 304}
    circumcenter: {10: 592, 20: 484, 30: 346}
    consensus: {10: 615, 20: 654, 30: null}

table_ii:
  source: "Table II, Sec. V-E: Scenario 2, Algorithm 2, N = 30; group sizes from the text"
  presets: {2: scenario2_m2, 3: scenario2_m3, 4: scenario2_m4}
  d_sum: {2: 29.51, 3: 21.81, 4: 15.62}
  k_stop: {2: 199, 3: 182, 4: 131}
  group_sizes: {2: [17, 13], 3: [16, 8, 6], 4: [10, 8, 6, 6]}

table_iii:
  source: "Table III, Sec. V-H: Scenario 5, mean and STD over 50 Monte-Carlo trials"
  # the presets whose set-up this table describes; a sweep shows the row of its grid
  # point's leaders.selection beside points that are this set-up
  presets: [scenario5, scenario5_random]
  rows:
    random: {d_sum_mean: 1747, d_sum_std: 584, k_stop_mean: 2316, k_stop_std: 751}
    optimal: {d_sum_mean: 1160, d_sum_std: 134, k_stop_mean: 1234, k_stop_std: 129}
