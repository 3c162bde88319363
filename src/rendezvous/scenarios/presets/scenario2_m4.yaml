name: scenario2_m4
description: |
  Scenario 2 (Sec. V-E): multi-point rendezvous, N = 30, M = 4, leaders by Algorithm 3
  with L_m = 6, U_m = 45 (R24). Same deployment as scenario1_n30 for the same seed.
seed: 0
arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
robots:
  count: 30
  max_speed: 0.1
  sensing_range: 0.8
  deployment: {kind: uniform, min_separation: 0.15}
leaders: {count: 4, selection: optimal, min_group_size: 6, max_group_size: 45}
controller: {name: hierarchical, safe_range: 0.4}
merge_radius: 0.1
dt: 0.033
k_max: 1000
