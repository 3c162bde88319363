name: scenario4_t1
description: |
  Scenario 4 (Sec. V-G): herding with multi-point rendezvous, N = 20, M = 2, herding
  from t = 1. The deployment of scenario1_n20 for the same seed; the paper's leaders
  (its robots 1 and 13) belong to its own, unpublished deployment, so the leaders here
  are the Algorithm 3 optimum for M = 2 (L_m = 6, U_m = 45, R24) and the goals (1, 0) and
  (0, -1) go to the leaders by the shortest total distance (assign: nearest).
seed: 0
arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
robots:
  count: 20
  max_speed: 0.1
  sensing_range: 0.8
  deployment: {kind: uniform, min_separation: 0.15}
leaders: {count: 2, selection: optimal, min_group_size: 6, max_group_size: 45}
controller: {name: hierarchical, safe_range: 0.4}
merge_radius: 0.1
dt: 0.033
k_max: 1000
herding: {goals: [[1.0, 0.0], [0.0, -1.0]], start: 1, gain: 1.0, assign: nearest}
