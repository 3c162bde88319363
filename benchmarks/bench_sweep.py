"""Benchmark of the sweep engine: the 50-trial Scenario 5 sweep with 1 and 2 jobs.

Run from the repository root::

    python benchmarks/bench_sweep.py            # scenario5 (optimal leaders), 50 trials
    python benchmarks/bench_sweep.py --both     # also leaders.selection=optimal,random

Each timing writes a fresh sweep folder (figures off) and checks that the tables of every
job count are byte-identical.  Target: under 10 s with 2 jobs on a 2-core machine.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from rendezvous.sweep import run_sweep

TRIALS = 50


def timed(sets, jobs, root):
    out = Path(root) / f"sweep-{len(sets)}-{jobs}"
    t0 = time.perf_counter()
    res = run_sweep("scenario5", TRIALS, out, sets=sets, jobs=jobs, figures=False)
    return time.perf_counter() - t0, res, (out / "results.csv").read_bytes()


def main() -> int:
    cases = [[]]
    if "--both" in sys.argv:
        cases.append(["leaders.selection=optimal,random"])
    ok = True
    with tempfile.TemporaryDirectory() as root:
        for sets in cases:
            label = " ".join(f"--set {s}" for s in sets) or "(optimal leaders)"
            tables = []
            for jobs in (1, 2):
                secs, res, table = timed(sets, jobs, root)
                tables.append(table)
                steps = sum(r["steps"] for r in res.rows if r["status"] == "ok")
                print(f"scenario5 {TRIALS} trials {label:<40} jobs={jobs}: {secs:6.2f} s "
                      f"({len(res.rows)} runs, {steps:,} steps, {steps / secs:,.0f} steps/s)")
            same = tables[0] == tables[1]
            ok &= same
            print(f"  tables identical with 1 and 2 jobs: {'yes' if same else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
