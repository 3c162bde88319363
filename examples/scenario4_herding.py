"""Scenario 4 (Sec. V-G): herding with multi-point rendezvous, a figure like Fig. 8.

Runs the two presets (herding from t = 1 and from t = 100) and draws their snapshots at
t = 100, 200, 300 in two rows, as in the paper.

    python examples/scenario4_herding.py [OUT.png]
"""

import sys

import rendezvous as rv
from rendezvous.plotting import figure, plot_snapshots, save_figure

results = [rv.run("scenario4_t1"), rv.run("scenario4_t100")]
for r in results:
    d = r.to_dict()
    print(f"{r.config['name']}: leaders at their goals at step {d['herding_goal_step']}, "
          f"herding complete at step {d['herding_complete_step']}")
fig, axes = figure(2, 3, figsize=(10.8, 7.4))
plot_snapshots(results, steps=(100, 200, 300), axes=axes,
               labels=["herding from t = 1", "herding from t = 100"])
out = sys.argv[1] if len(sys.argv) > 1 else "scenario4_snapshots.png"
save_figure(fig, out)
print(f"figure written to {out}")
