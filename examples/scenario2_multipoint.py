"""Scenario 2 (Sec. V-E): multi-point rendezvous, N = 30, M = 2, 3, 4 (Table II, Fig. 4-5).

    python examples/scenario2_multipoint.py [SEED] [OUT.png]
"""

import sys

import rendezvous as rv
from rendezvous.plotting import figure, plot_multipoint, save_figure
from rendezvous.tables import paper_tables

PAPER = paper_tables()["table_ii"]  # Table II: D_sum, k_stop by M

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
results = [rv.run(f"scenario2_m{m}", seed=seed) for m in (2, 3, 4)]
print(f"{'M':>2} {'group sizes':>16} {'k_stop':>7} {'paper':>6} {'D_sum':>7} {'paper':>6}")
for m, r in zip((2, 3, 4), results):
    sizes = ", ".join(map(str, r.group_sizes))
    print(f"{m:>2} {sizes:>16} {r.k_stop:>7} {PAPER['k_stop'][m]:>6} {r.d_sum:>7.2f} "
          f"{PAPER['d_sum'][m]:>6}")
fig, axes = figure(1, 4, figsize=(18.4, 4.8))
plot_multipoint(results, axes=axes)
out = sys.argv[2] if len(sys.argv) > 2 else "scenario2.png"
save_figure(fig, out)
print(f"figure written to {out} (why k_stop differs from the paper: docs/semantics.md)")
