"""Initial deployments: explicit positions, files, and seeded random connected ones.

References
----------
Sec. III-B (``A(0)`` is assumed connected); Sec. V (random initial positions forming a
connected graph, Scenario 5).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .errors import DisconnectedGraphError, ScenarioError
from .graph import disk_edges, edges_connected

__all__ = [
    "validate_positions",
    "load_positions",
    "uniform_positions",
    "random_connected",
    "jittered_grid",
]


def validate_positions(positions, *, min_separation: float = 0.0) -> np.ndarray:
    """Check an ``(N, 2)`` array: finite, no two robots at the same point.

    Raises
    ------
    ScenarioError
        Naming the first offending robot(s).
    """
    q = np.asarray(positions, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2:
        raise ScenarioError(f"positions must be an (N, 2) array, got shape {q.shape}")
    if q.shape[0] < 1:
        raise ScenarioError("a deployment needs at least one robot")
    bad = np.flatnonzero(~np.isfinite(q).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise ScenarioError(
            f"robot {i} has a non-finite position ({q[i, 0]}, {q[i, 1]}): "
            "positions must be real numbers (no NaN or inf)"
        )
    close = cKDTree(q).query_pairs(max(min_separation, 0.0), output_type="ndarray")
    if len(close):
        i, j = sorted(map(int, close[np.lexsort((close[:, 1], close[:, 0]))][0]))
        what = "share the position" if np.array_equal(q[i], q[j]) else (
            f"are closer than the minimum separation {min_separation}:"
        )
        raise ScenarioError(f"robots {i} and {j} {what} ({q[i, 0]}, {q[i, 1]})")
    return q


def load_positions(path) -> np.ndarray:
    """Read positions from a ``.npy`` file or a CSV with two columns ``x, y``.

    A CSV may have a header line (it is skipped when it is not numeric).
    """
    p = Path(path)
    if not p.exists():
        raise ScenarioError(f"positions file not found: {p}")
    try:
        if p.suffix == ".npy":
            q = np.load(p, allow_pickle=False)
        else:
            text = p.read_text().strip().splitlines()
            rows = [r for r in text if r.strip() and not r.lstrip().startswith("#")]
            try:
                float(rows[0].split(",")[0])
            except (ValueError, IndexError):
                rows = rows[1:]
            q = np.array([[float(v) for v in r.split(",")[:2]] for r in rows], dtype=float)
    except (ValueError, OSError) as exc:
        raise ScenarioError(f"cannot read positions from {p}: {exc}") from None
    return np.asarray(q, dtype=float)


def uniform_positions(n, x_range, y_range, rng, min_separation=0.0, obstacles=None,
                      max_rounds: int = 1000) -> np.ndarray:
    """``n`` uniform positions in a rectangle, at least ``min_separation`` apart.

    Robots that violate the separation (or fall inside an obstacle) are redrawn, in
    vectorized rounds, until none does.
    """
    lo = np.array([x_range[0], y_range[0]], dtype=float)
    hi = np.array([x_range[1], y_range[1]], dtype=float)
    q = rng.uniform(lo, hi, (n, 2))
    for _ in range(max_rounds):
        redo = np.zeros(n, dtype=bool)
        if obstacles is not None:
            redo |= obstacles.contains(q)
        if min_separation > 0 and n > 1:
            pairs = cKDTree(q).query_pairs(min_separation, output_type="ndarray")
            if len(pairs):
                redo[pairs[:, 1]] = True
        if not redo.any():
            return q
        q[redo] = rng.uniform(lo, hi, (int(redo.sum()), 2))
    raise ScenarioError(
        f"could not place {n} robots at least {min_separation} m apart in the arena "
        f"after {max_rounds} rounds: the arena is too small or the separation too large"
    )


def random_connected(n, x_range, y_range, sensing_range, rng, *, min_separation=0.0,
                     obstacles=None, max_tries: int = 10000, return_edges: bool = False):
    """Uniform deployment redrawn until its ``S_R``-disk graph is connected.

    Each draw's connectivity is decided on its edges (:func:`rendezvous.graph.disk_edges`,
    :func:`rendezvous.graph.edges_connected`), without a sparse matrix.
    ``return_edges``: also return the accepted draw's edges, ``(q, edges)``, from which
    :func:`rendezvous.graph.graph_from_edges` gives ``disk_graph(q, ...)`` again.

    Raises
    ------
    DisconnectedGraphError
        When no connected deployment was found in ``max_tries`` draws.
    """
    for _ in range(max_tries):
        q = uniform_positions(n, x_range, y_range, rng, min_separation, obstacles)
        edges = disk_edges(q, sensing_range, obstacles)
        if edges_connected(n, edges):
            return (q, edges) if return_edges else q
    raise DisconnectedGraphError(
        f"no connected deployment of {n} robots with sensing range {sensing_range} m in "
        f"{max_tries} draws: raise the sensing range, add robots or shrink the arena"
    )


def jittered_grid(n, spacing, jitter, rng, origin=(0.0, 0.0)) -> np.ndarray:
    """``n`` robots on a square grid of ``spacing`` with uniform jitter ``±jitter``.

    Connected whenever ``spacing + 2 sqrt(2) jitter <= S_R``; the choice for very large
    swarms, where a uniform draw is almost never connected.
    """
    side = int(np.ceil(np.sqrt(n)))
    i = np.arange(n)
    base = np.stack([i % side, i // side], axis=1) * float(spacing) + np.asarray(origin)
    return base + rng.uniform(-jitter, jitter, (n, 2))
