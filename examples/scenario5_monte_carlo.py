"""Scenario 5 (Sec. V-H): optimized against random leaders in an obstacle field (Table III).

A sweep over ``leaders.selection`` with per-trial seeds; resumable (run it again after an
interruption and it continues).  The paper uses 50 trials.

    python examples/scenario5_monte_carlo.py [TRIALS] [OUT]
"""

import sys

from rendezvous.sweep import run_sweep

trials = int(sys.argv[1]) if len(sys.argv) > 1 else 10
out = sys.argv[2] if len(sys.argv) > 2 else "scenario5_sweep"
res = run_sweep("scenario5", trials, out, sets=["leaders.selection=optimal,random"], jobs=2)
print(open(f"{out}/aggregate.md").read())
print(f"{res.ran} trials run, {res.skipped} already done; figures in {out}/")
