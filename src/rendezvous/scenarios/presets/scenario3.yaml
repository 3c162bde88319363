name: scenario3
description: |
  Scenario 3 (Sec. V-F): multi-point rendezvous with faults, N = 30, M = 2, the
  deployment and leaders of scenario2_m2 for the same seed. Mobility faults at t = 25
  and 50, communication faults at t = 25 and 50, reconnection at t = 100 (R15-R17); the
  faulty robots are drawn among non-leaders from the seed when the run is set up.
seed: 0
arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
robots:
  count: 30
  max_speed: 0.1
  sensing_range: 0.8
  deployment: {kind: uniform, min_separation: 0.15}
leaders: {count: 2, selection: optimal, min_group_size: 6, max_group_size: 45}
controller: {name: hierarchical, safe_range: 0.4}
merge_radius: 0.1
dt: 0.033
k_max: 1000
events:
  - {t: 25, kind: mobility_fault, robot: random}                     # paper's robot 9
  - {t: 25, kind: comm_fault, robot: random}                         # paper's robot 30
  - {t: 50, kind: mobility_fault, robot: random}                     # paper's robot 25
  - {t: 50, kind: comm_fault, robot: random, label: intermittent}    # paper's robot 11
  - {t: 100, kind: reconnect, robot_of: intermittent}
