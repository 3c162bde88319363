name: legacy_faults
description: Scenario 3 shortened (k_max 130) with a link failure and recovery, a
  legacy-result fixture.
seed: 0
arena:
  x:
  - -1.5
  - 1.5
  y:
  - -1.5
  - 1.5
robots:
  count: 30
  max_speed: 0.1
  sensing_range: 0.8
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
  safe_range: 0.4
sensing:
  model: exact
  frames: aligned
  strict_range: false
  range_std: 0.0
  bearing_std: 0.0
  bearing_blocking: null
merge_radius: 0.1
dt: 0.033
k_max: 130
output:
  record: full
  connectivity: auto
  figures: true
obstacles:
  polygons: []
events:
- t: 10
  kind: link_failure
  robot: null
  robot_of: null
  link:
  - 3
  - 7
  leaders: null
  label: null
- t: 25
  kind: mobility_fault
  robot: random
  robot_of: null
  link: null
  leaders: null
  label: null
- t: 25
  kind: comm_fault
  robot: random
  robot_of: null
  link: null
  leaders: null
  label: null
- t: 50
  kind: mobility_fault
  robot: random
  robot_of: null
  link: null
  leaders: null
  label: null
- t: 50
  kind: comm_fault
  robot: random
  robot_of: null
  link: null
  leaders: null
  label: intermittent
- t: 60
  kind: link_recovery
  robot: null
  robot_of: null
  link:
  - 3
  - 7
  leaders: null
  label: null
- t: 100
  kind: reconnect
  robot: null
  robot_of: intermittent
  link: null
  leaders: null
  label: null
herding: null
faults:
  leader_policy: 'off'
algorithm1:
  enabled: auto
  max_robots: 5000
  loss_probability: 0.0
