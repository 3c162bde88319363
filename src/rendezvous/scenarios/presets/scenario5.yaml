name: scenario5
description: |
  Scenario 5 (Sec. V-H): N = 60, M = 2 in a 50 m x 50 m field with six obstacles (10 % of
  the area), line of sight needed to sense (R19), leaders by Algorithm 3 (L_m = 6, U_m = 45,
  T_D unconstrained), SSR = eps, 10 Hz, k_max 10000 (R24). Each seed is a new random
  connected deployment in free space; Table III: `rendezvous sweep scenario5 --trials 50
  --set leaders.selection=optimal,random`.
seed: 0
arena: {x: [0.0, 50.0], y: [0.0, 50.0]}
robots:
  count: 60
  max_speed: 0.3            # S_m (m/s)
  sensing_range: 10.0       # S_R (m)
  deployment: {kind: uniform, min_separation: 0.15}
obstacles:
  polygons:                 # 250.4 m^2 of 2500 m^2; the paper's layout is not published
    - [[7, 7], [16, 7], [16, 11], [7, 11]]
    - [[29, 4], [40, 4], [34.5, 12]]
    - [[5, 29], [15, 29], [15, 32], [8, 32], [8, 42], [5, 42]]
    - [[25, 20.5], [29.5, 25], [25, 29.5], [20.5, 25]]
    - [[40, 31], [43.8, 33.8], [42.4, 38.2], [37.6, 38.2], [36.2, 33.8]]
    - [[19, 41], [35, 41], [35, 43], [19, 43]]
leaders: {count: 2, selection: optimal, min_group_size: 6, max_group_size: 45}
controller: {name: hierarchical, safe_range: 0.05}   # SSR = eps
merge_radius: 0.05          # eps (m)
dt: 0.1                     # s, 10 Hz (R1)
k_max: 10000                # R24
