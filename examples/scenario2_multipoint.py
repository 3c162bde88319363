"""Scenario 2 (Sec. V-E): multi-point rendezvous, N = 30, M = 2, 3, 4 (Table II, Fig. 4-5).

    python examples/scenario2_multipoint.py [SEED] [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import rendezvous as rv  # noqa: E402
from rendezvous.plotting import plot_convergence, plot_trajectories  # noqa: E402

PAPER = {2: (29.51, 199), 3: (21.81, 182), 4: (15.62, 131)}  # Table II: D_sum, k_stop

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
results = [rv.run(f"scenario2_m{m}", seed=seed) for m in (2, 3, 4)]
print(f"{'M':>2} {'group sizes':>16} {'k_stop':>7} {'paper':>6} {'D_sum':>7} {'paper':>6}")
for m, r in zip((2, 3, 4), results):
    sizes = ", ".join(map(str, r.group_sizes))
    print(f"{m:>2} {sizes:>16} {r.k_stop:>7} {PAPER[m][1]:>6} {r.d_sum:>7.2f} {PAPER[m][0]:>6}")
fig, axes = plt.subplots(1, 4, figsize=(20, 4.8))
for r, ax in zip(results, axes):
    plot_trajectories(r, ax=ax)
plot_convergence(results, ax=axes[3])
fig.tight_layout()
out = sys.argv[2] if len(sys.argv) > 2 else "scenario2.png"
fig.savefig(out, dpi=100)
print(f"figure written to {out} (why k_stop differs from the paper: docs/semantics.md)")
