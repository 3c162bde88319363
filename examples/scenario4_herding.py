"""Scenario 4 (Sec. V-G): herding with multi-point rendezvous, a figure like Fig. 8.

Runs the two presets (herding from t = 1 and from t = 100) and draws their snapshots at
t = 100, 200, 300 in two rows, as in the paper.

    python examples/scenario4_herding.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import rendezvous as rv  # noqa: E402
from rendezvous.plotting import plot_snapshots  # noqa: E402

results = [rv.run("scenario4_t1"), rv.run("scenario4_t100")]
for r in results:
    d = r.to_dict()
    print(f"{r.config['name']}: leaders at their goals at step {d['herding_goal_step']}, "
          f"herding complete at step {d['herding_complete_step']}")
axes = plot_snapshots(results, steps=(100, 200, 300),
                      labels=["herding from t = 1", "herding from t = 100"])
out = sys.argv[1] if len(sys.argv) > 1 else "scenario4_snapshots.png"
axes[0, 0].figure.tight_layout()
axes[0, 0].figure.savefig(out, dpi=110)
print(f"figure written to {out}")
plt.close("all")
