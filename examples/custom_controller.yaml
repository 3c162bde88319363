# A Scenario 1 set-up (N = 10) driven by the user controller in custom_controller.py.
# The controller is named by import path: module 'custom_controller' (this folder must be
# on the Python path) and class 'CentroidPursuit'; its parameters sit beside the name.
# It does not preserve connectivity: with seed 0 it loses it and does not converge
# (see docs/controllers.md); try --seed 2.
name: custom_controller_n10
description: Scenario 1, N = 10, with a user-defined centroid-pursuit controller.
seed: 0
arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
robots:
  count: 10
  max_speed: 0.1
  sensing_range: 0.8
  deployment: {kind: uniform, min_separation: 0.15}
leaders: {count: 1, selection: optimal}
controller: {name: "custom_controller:CentroidPursuit", gain: 1.0}
merge_radius: 0.1
dt: 0.033
k_max: 3000
