"""Benchmark of leader selection (Algorithm 3): brute force against the exact search.

Run from the repository root::

    PYTHONPATH=src python benchmarks/bench_leaders.py

Deployments are uniform random points in a square whose side gives an expected degree of
9.5 with ``S_R = 1`` (edge effects bring the realised mean degree down to ~7-8),
redrawn from a seeded generator until the disk graph is connected.  Where brute force runs,
the exact search is checked against it (leaders, cost, group sizes, ties).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from rendezvous.errors import RendezvousError
from rendezvous.graph import disk_graph, is_connected
from rendezvous.leaders import select_leaders

SENSING_RANGE = 1.0
DEGREE = 9.5  # nominal; the realised mean degree is ~7-8 because of edge effects
SEED = 2024


def deployment(n: int, seed: int) -> tuple:
    """A connected ``S_R``-disk graph on ``n`` uniform points; returns (graph, draws, degree)."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n * math.pi * SENSING_RANGE**2 / DEGREE)
    draws = 0
    while True:
        draws += 1
        q = rng.uniform(0.0, side, size=(n, 2))
        g = disk_graph(q, SENSING_RANGE)
        if is_connected(g):
            return g, draws, g.nnz / n


def same(a, b) -> bool:
    return (a.leaders, a.cost, a.group_sizes, a.ties) == (b.leaders, b.cost, b.group_sizes, b.ties)


def main() -> int:
    rows = []
    ok = True
    graphs = {}
    for n in (60, 100, 200):
        graphs[n] = deployment(n, SEED + n)
        g, draws, deg = graphs[n]
        print(f"N={n}: connected deployment after {draws} draw(s), mean degree {deg:.2f}")
    print()
    g60 = graphs[60][0]
    for m, bounds in ((2, {}), (3, {}), (4, {}), (4, {"min_group_size": 12, "max_group_size": 18})):
        bf = select_leaders(g60, m, method="brute_force", **bounds)
        ex = select_leaders(g60, m, method="exact", **bounds)
        match = same(bf, ex)
        ok &= match
        rows.append((bf, 60, m, bounds, "subsets", "-"))
        rows.append((ex, 60, m, bounds, "nodes", "yes" if match else "NO"))
    for n, bounds in ((100, {}), (200, {}), (200, {"min_group_size": 40, "max_group_size": 60})):
        ex = select_leaders(graphs[n][0], 4, method="exact", **bounds)
        rows.append((ex, n, 4, bounds, "nodes", "n/a"))

    header = (
        f"{'method':<12}{'N':>5}{'M':>3}{'L..U':>7}{'seconds':>10}{'evaluated':>12} {'unit':<8}"
        f"{'cost':>8}{'ties':>6}  {'leaders':<22}{'group sizes':<22}{'== brute':>8}"
    )
    print(header)
    print("-" * len(header))
    for sel, n, m, bounds, unit, match in rows:
        lu = f"{bounds['min_group_size']}..{bounds['max_group_size']}" if bounds else "-"
        print(
            f"{sel.method:<12}{n:>5}{m:>3}{lu:>7}{sel.seconds:>10.3f}{sel.evaluated:>12,} {unit:<8}"
            f"{sel.cost:>8.4f}{sel.ties:>6}  {str(sel.leaders):<22}{str(sel.group_sizes):<22}"
            f"{match:>8}"
        )
    print()
    print(f"C(200, 4) = {math.comb(200, 4):,} subsets for brute force at N=200, M=4")
    if not ok:
        print("MISMATCH: the exact search disagrees with brute force", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RendezvousError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
