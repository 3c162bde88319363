"""Benchmark of the sweep engine: the 50-trial Scenario 5 sweep with 1 and 2 jobs.

Run from the repository root::

    python benchmarks/bench_sweep.py            # scenario5 (optimal leaders), 50 trials
    python benchmarks/bench_sweep.py --both     # also leaders.selection=optimal,random
    python benchmarks/bench_sweep.py --repeat 3 # best of 3 of each (a shared machine)

Each timing writes a fresh sweep folder (figures off) and checks that the tables of every
job count are byte-identical.  It prints the machine (CPU model, cores, load average
before and after: other work on the machine slows every figure), the wall time of each
sweep, and the figures that carry from machine to machine better than seconds do: the
speed-up of 2 jobs over 1, and the sweep's time over the sum of its trials' own times
(the overhead of processes, files and tables).
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rendezvous import __version__
from rendezvous.sweep import run_sweep

TRIALS = 50
REPEAT = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 1


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{model}, {cores} cores available; Python {platform.python_version()}, "
            f"numpy {np.__version__}, rendezvous {__version__}")


def load() -> str:
    try:
        return "load average %.2f %.2f %.2f" % os.getloadavg()
    except OSError:  # pragma: no cover - not on Linux/macOS
        return "load average unknown"


def _cpu() -> float:
    t = os.times()  # this process and its finished children (the pool's workers)
    return t.user + t.system + t.children_user + t.children_system


def timed(sets, jobs, root):
    out = Path(root) / f"sweep-{len(sets)}-{jobs}"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    c0, t0 = _cpu(), time.perf_counter()
    res = run_sweep("scenario5", TRIALS, out, sets=sets, jobs=jobs, figures=False)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    return wall, cpu, trial_seconds(out), res, (out / "results.csv").read_bytes()


def trial_seconds(out: Path) -> float:
    """The sum of the trials' own wall times (each measured inside its process)."""
    import json

    return sum(json.loads(p.read_text())["wall_time"] for p in (out / "trials").glob("*.json"))


def main() -> int:
    cases = [[]]
    if "--both" in sys.argv:
        cases.append(["leaders.selection=optimal,random"])
    print(machine())
    print(f"before: {load()}")
    ok = True
    with tempfile.TemporaryDirectory() as root:
        for sets in cases:
            label = " ".join(f"--set {s}" for s in sets) or "(optimal leaders)"
            tables, secs = [], []
            for jobs in (1, 2):
                runs = [timed(sets, jobs, root) for _ in range(REPEAT)]
                s, cpu, own, res, table = min(runs, key=lambda r: r[0])  # least disturbed
                tables.append(table)
                secs.append(s)
                steps = sum(r["steps"] for r in res.rows if r["status"] == "ok")
                print(f"scenario5 {TRIALS} trials {label:<40} jobs={jobs}: {s:6.2f} s wall, "
                      f"{cpu:6.2f} s CPU ({len(res.rows)} runs, {steps:,} steps, "
                      f"{steps / s:,.0f} steps/s; wall x jobs / sum of trial times = "
                      f"{s * jobs / own:.2f})")
            same = tables[0] == tables[1]
            ok &= same
            print(f"  speed-up of 2 jobs over 1: {secs[0] / secs[1]:.2f}x; "
                  f"tables identical with 1 and 2 jobs: {'yes' if same else 'NO'}")
    print(f"after: {load()}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
