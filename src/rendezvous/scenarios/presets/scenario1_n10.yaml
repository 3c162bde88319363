name: scenario1_n10
description: |
  Scenario 1 (Sec. V-D): single-point rendezvous, N = 10, M = 1, Robotarium settings.
  The paper's Fig. 2 positions are not published: a seeded uniform deployment in the
  paper's 3 m x 3 m arena, redrawn until connected. The root is the Algorithm 3 optimum
  for M = 1 (R24).
seed: 0
arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
robots:
  count: 10
  max_speed: 0.1          # S_m, m/s
  sensing_range: 0.8      # S_R, m
  deployment: {kind: uniform, min_separation: 0.15}
leaders: {count: 1, selection: optimal}
controller: {name: hierarchical, safe_range: 0.4}   # SSR = 0.5 S_R
merge_radius: 0.1         # eps, m
dt: 0.033                 # s, Robotarium step (R1)
k_max: 1000
