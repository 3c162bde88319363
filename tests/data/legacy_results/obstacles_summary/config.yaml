name: legacy_obstacles_summary
description: 'Scenario 5 (Sec. V-H): N = 60, M = 2 in a 50 m x 50 m field with six
  obstacles (10 % of

  the area), line of sight needed to sense (R19), leaders by Algorithm 3 (L_m = 6,
  U_m = 45,

  T_D unconstrained), SSR = eps, 10 Hz, k_max 10000 (R24). Each seed is a new random

  connected deployment in free space; Table III: `rendezvous sweep scenario5 --trials
  50

  --set leaders.selection=optimal,random`.

  '
seed: 0
arena:
  x:
  - 0.0
  - 50.0
  y:
  - 0.0
  - 50.0
robots:
  count: 60
  max_speed: 0.3
  sensing_range: 10.0
  deployment:
    kind: uniform
    positions: null
    file: null
    min_separation: 0.15
    spacing: null
    jitter: 0.0
    max_tries: 10000
leaders:
  ids: null
  count: 2
  selection: optimal
  method: auto
  min_group_size: 6
  max_group_size: 45
  max_tree_distance: null
  candidates: null
controller:
  name: hierarchical
  safe_range: 0.05
sensing:
  model: exact
  frames: aligned
  strict_range: false
  range_std: 0.0
  bearing_std: 0.0
  bearing_blocking: null
merge_radius: 0.05
dt: 0.1
k_max: 300
output:
  record: summary
  connectivity: auto
  figures: true
obstacles:
  polygons:
  - - - 7.0
      - 7.0
    - - 16.0
      - 7.0
    - - 16.0
      - 11.0
    - - 7.0
      - 11.0
  - - - 29.0
      - 4.0
    - - 40.0
      - 4.0
    - - 34.5
      - 12.0
  - - - 5.0
      - 29.0
    - - 15.0
      - 29.0
    - - 15.0
      - 32.0
    - - 8.0
      - 32.0
    - - 8.0
      - 42.0
    - - 5.0
      - 42.0
  - - - 25.0
      - 20.5
    - - 29.5
      - 25.0
    - - 25.0
      - 29.5
    - - 20.5
      - 25.0
  - - - 40.0
      - 31.0
    - - 43.8
      - 33.8
    - - 42.4
      - 38.2
    - - 37.6
      - 38.2
    - - 36.2
      - 33.8
  - - - 19.0
      - 41.0
    - - 35.0
      - 41.0
    - - 35.0
      - 43.0
    - - 19.0
      - 43.0
events: []
herding: null
faults:
  leader_policy: 'off'
algorithm1:
  enabled: auto
  max_robots: 5000
  loss_probability: 0.0
