"""The paper's metrics (Eq. 13-15) and the per-step figures of Theorems 2 and 3 (R13).

All functions are pure and vectorized over robots and, where they take a trajectory, over
time.

References
----------
Sec. V-B, Eq. (13) ``L``, Eq. (14) ``D_sum``, Eq. (15) ``k_stop``; Theorem 2 and 3;
SEMANTICS R4-R6, R13.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csgraph
import scipy.sparse as sp

from .graph import disk_edges

__all__ = [
    "lyapunov",
    "d_sum",
    "stop_step",
    "path_lengths",
    "group_connectivity",
    "connectivity_at",
    "group_connectivity_segments",
    "theorem3_ratio",
    "min_pair_distance",
    "min_pair_distance_over",
    "COLLISION_OFFSET",
    "COLLISION_DISTANCE",
]

#: The testbed's collision centres sit this far ahead of the axle (m, ROBOTARIUM.md).
COLLISION_OFFSET = 0.025
#: Two GRITSbots collide when their collision centres are closer than this (m).
COLLISION_DISTANCE = 0.135

_PAIRWISE_MAX_N = 256  # above this the nearest neighbours come from a k-d tree


def min_pair_distance(points: np.ndarray) -> float:
    """Smallest distance between two of the points ``(N, 2)`` (``inf`` for ``N < 2``).

    All pairs for small ``N``, a k-d tree nearest-neighbour query beyond 256 points.

    Examples
    --------
    >>> min_pair_distance(np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]]))
    1.0
    """
    n = points.shape[0]
    if n < 2:
        return float("inf")
    if n > _PAIRWISE_MAX_N:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(points).query(points, k=2)
        return float(d[:, 1].min())
    i, j = np.triu_indices(n, 1)
    e = points[i] - points[j]
    return float(np.sqrt((e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]).min()))


def min_pair_distance_over(trajectory: np.ndarray, chunk_pairs: int = 4_000_000) -> float:
    """Smallest distance between two robots over a trajectory ``(K+1, N, 2)``, batched
    over time (``inf`` for ``N < 2``)."""
    k1, n = trajectory.shape[:2]
    if n < 2:
        return float("inf")
    if n > _PAIRWISE_MAX_N:
        return min(min_pair_distance(q) for q in trajectory)  # a loop over time
    i, j = np.triu_indices(n, 1)
    step = max(1, chunk_pairs // i.size)
    best = np.inf
    for a in range(0, k1, step):  # a loop over time chunks
        t = trajectory[a:a + step]
        e = t[:, i] - t[:, j]
        best = min(best, float((e[..., 0] * e[..., 0] + e[..., 1] * e[..., 1]).min()))
    return float(np.sqrt(best))


def lyapunov(positions: np.ndarray, root: np.ndarray, counted: np.ndarray) -> np.ndarray:
    """Eq. (13): ``L = sum_{u in U} ||q_u - q_R(u)||`` for positions ``(..., N, 2)``."""
    q = np.asarray(positions, dtype=float)
    idx = np.flatnonzero(counted)
    d = q[..., idx, :] - q[..., root[idx], :]
    return np.sqrt((d**2).sum(-1)).sum(-1)


def path_lengths(trajectory: np.ndarray) -> np.ndarray:
    """Each robot's travelled distance ``sum_k ||q(k) - q(k-1)||`` over a trajectory."""
    steps = np.diff(np.asarray(trajectory, dtype=float), axis=0)
    return np.sqrt((steps**2).sum(-1)).sum(0)


def d_sum(path_length: np.ndarray, counted: np.ndarray) -> float:
    """Eq. (14) (R5): total distance travelled by the counted non-leaders."""
    return float(np.asarray(path_length)[np.asarray(counted, dtype=bool)].sum())


def stop_step(trajectory: np.ndarray, root: np.ndarray, counted: np.ndarray, eps: float):
    """Eq. (15) (R4): first ``k >= 1`` with every counted robot within ``eps`` of its leader.

    Returns ``None`` when the trajectory never meets the condition.
    """
    q = np.asarray(trajectory, dtype=float)
    idx = np.flatnonzero(counted)
    d = np.sqrt(((q[:, idx, :] - q[:, root[idx], :]) ** 2).sum(-1))
    ok = np.flatnonzero((d <= eps).all(axis=1)[1:])
    return int(ok[0]) + 1 if ok.size else None


def theorem3_ratio(path_length: np.ndarray, tree_distance: np.ndarray, counted) -> float:
    """Largest ``path length / initial tree distance`` over counted robots (Theorem 3).

    Theorem 3 bounds it by 1.  Robots already at their leader (distance 0) are skipped.
    """
    pl = np.asarray(path_length)[counted]
    td = np.asarray(tree_distance)[counted]
    ok = td > 0
    return float((pl[ok] / td[ok]).max()) if ok.any() else 0.0


def group_connectivity(
    trajectory: np.ndarray,
    root: np.ndarray,
    leaders: np.ndarray,
    sensing_range: float,
    obstacles=None,
    dense_limit: int = 400,
) -> np.ndarray:
    """Whether each group's induced sensing graph is connected, at every step (R13).

    Parameters
    ----------
    trajectory : (K+1, N, 2) float array
    root : (N,) int array
        Group (leader) of each robot; robots with ``root < 0`` are ignored.
    leaders : (M,) int array
    sensing_range : float
    obstacles : Obstacles, optional
        Line of sight (R19): pairs whose segment touches an obstacle are not linked.
    dense_limit : int
        Up to this many robots the check is batched over time with dense adjacency
        (boolean matrix products); above it, one sparse disk graph per step.

    Returns
    -------
    (K+1, M) bool array
    """
    traj = np.asarray(trajectory, dtype=float)
    root = np.asarray(root)
    leaders = np.asarray(leaders)
    t_count, n, _ = traj.shape
    if n <= dense_limit:
        return _connectivity_dense(traj, root, leaders, sensing_range, obstacles)
    out = np.empty((t_count, leaders.size), dtype=bool)
    for t in range(t_count):  # loop over time, not robots
        out[t] = _connectivity_sparse(traj[t], root, leaders, sensing_range, obstacles)
    return out


def _connectivity_dense(traj, root, leaders, r, obstacles=None):
    """Batched over time on the same-group pairs only (edges never cross groups)."""
    t_count, n, _ = traj.shape
    same = (root[:, None] == root[None, :]) & (root[:, None] >= 0)
    pi, pj = np.nonzero(np.triu(same, k=1))
    member = root[None, :] == leaders[:, None]  # (M, N)
    out = np.empty((t_count, leaders.size), dtype=bool)
    chunk = max(1, int(4_000_000 // max(n * n, 1)))
    seed = np.zeros(n, dtype=np.float32)
    seed[leaders] = 1.0
    pairs = (pi, pj, n, seed, member)
    for s in range(0, t_count, chunk):
        q = traj[s : s + chunk]
        d = q.take(pi, axis=1) - q.take(pj, axis=1)  # (T, P, 2)
        linked = (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) <= r * r  # (T, P)
        if obstacles is not None:
            out[s : s + chunk] = _connected_line_of_sight(q, linked, pairs, obstacles)
        else:
            out[s : s + chunk] = _connected_pairs(linked, pairs)
    return out


def _connected_line_of_sight(q, linked, pairs, obstacles):
    """:func:`_connected_pairs` with line of sight (R19), batched over the chunk.

    Links whose bounding box misses every obstacle's are clear.  A step whose groups are
    connected by clear links alone is connected; only the other steps test their
    remaining links against the obstacles (one shapely batch) and are checked again.
    """
    pi, pj = pairs[0], pairs[1]
    t, p = np.nonzero(linked)
    i, j = pi[p], pj[p]
    near = obstacles.near_segments(q[t, i], q[t, j])
    clear = linked.copy()
    clear[t[near], p[near]] = False
    ok = _connected_pairs(clear, pairs)
    hard = ~ok.all(axis=1)
    if hard.any():
        sel = np.flatnonzero(near & hard[t])
        # a link whose two robots stood still since the previous step (waiting parents,
        # merged robots) keeps its line of sight: test each unchanged run once
        order = sel[np.lexsort((t[sel], p[sel]))]
        ts, ps, is_, js = t[order], p[order], i[order], j[order]
        moved = np.ones(q.shape[:2], dtype=bool)
        moved[1:] = (q[1:] != q[:-1]).any(axis=2)
        fresh = np.ones(order.size, dtype=bool)
        fresh[1:] = (ps[1:] != ps[:-1]) | (ts[1:] != ts[:-1] + 1)
        fresh |= moved[ts, is_] | moved[ts, js]
        first = np.flatnonzero(fresh)
        vis_first = obstacles.visible_segments(q[ts[first], is_[first]], q[ts[first], js[first]])
        vis = vis_first[np.cumsum(fresh) - 1]
        clear[ts[vis], ps[vis]] = True
        steps = np.flatnonzero(hard)
        ok[steps] = _connected_pairs(clear[steps], pairs)
    return ok


def _connected_pairs(linked, pairs):
    """``(T, M)``: each group connected, from which same-group pairs are linked ``(T, P)``.

    The graph changes only when a pair crosses ``S_R`` (or line of sight), so runs of
    identical consecutive steps are solved once.
    """
    pi, pj, n, seed, member = pairs
    t_count = linked.shape[0]
    new = np.ones(t_count, dtype=bool)
    new[1:] = (linked[1:] != linked[:-1]).any(axis=1)
    rows = linked[new]
    adj = np.zeros((rows.shape[0], n, n), dtype=bool)
    adj[:, pi, pj] = rows
    adj[:, pj, pi] = rows
    solved = _reachable_groups(adj, seed, member)
    return solved[np.cumsum(new) - 1]


def _reachable_groups(adj, seed, member):
    n = adj.shape[1]
    a = adj.astype(np.float32)
    reach = np.broadcast_to(seed, (adj.shape[0], n)).copy()
    while True:
        nxt = np.minimum(1.0, reach + np.einsum("tij,tj->ti", a, reach))
        if np.array_equal(nxt, reach):
            break
        reach = nxt
    hit = reach > 0.5  # (T, N)
    # a group is connected when every member is reached (from its own leader only,
    # since edges never cross groups)
    missed = (~hit).astype(np.int32) @ member.T.astype(np.int32)  # (T, M)
    return missed == 0


def connectivity_at(q, root, leaders, sensing_range, obstacles=None) -> np.ndarray:
    """``(M,)``: each group's induced sensing graph connected at positions ``q`` (R13)."""
    return _connectivity_sparse(q, np.asarray(root), np.asarray(leaders), sensing_range,
                                obstacles)


def _connectivity_sparse(q, root, leaders, r, obstacles):
    n = q.shape[0]
    e = disk_edges(q, r, obstacles)
    keep = (root[e[:, 0]] == root[e[:, 1]]) & (root[e[:, 0]] >= 0)
    e = e[keep]
    g = sp.csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = csgraph.connected_components(g, directed=False)
    valid = root >= 0
    bad = valid & (labels != labels[np.where(valid, root, 0)])
    bad_per_root = np.zeros(n, dtype=bool)
    bad_per_root[root[bad]] = True
    return ~bad_per_root[leaders]


def group_connectivity_segments(
    trajectory: np.ndarray,
    segments,
    sensing_range: float,
    obstacles=None,
    dense_limit: int = 400,
) -> np.ndarray:
    """:func:`group_connectivity` following group membership over time (R12, R13).

    Parameters
    ----------
    trajectory : (K+1, N, 2) float array
    segments : sequence of ``(k_start, root, leaders)``
        Membership in force from step ``k_start`` (the first one at 0) to the next
        segment: ``root`` (N,) the leader of each robot (``-1``: no group, e.g. faulty or
        orphan), ``leaders`` (M,) the leader of each group (``-1``: dissolved).

    Returns
    -------
    (K+1, M) bool array
        Column ``m`` is group ``m`` whoever leads it; a dissolved group counts as
        connected.
    """
    traj = np.asarray(trajectory, dtype=float)
    t_count = traj.shape[0]
    m = len(segments[0][2])
    out = np.ones((t_count, m), dtype=bool)
    for i, (k0, root, leaders) in enumerate(segments):  # loop over segments (events)
        k1 = segments[i + 1][0] if i + 1 < len(segments) else t_count
        k0, k1 = min(int(k0), t_count), min(int(k1), t_count)
        if k1 <= k0:
            continue
        leaders = np.asarray(leaders)
        alive = np.flatnonzero(leaders >= 0)
        if alive.size:
            out[k0:k1, alive] = group_connectivity(
                traj[k0:k1], np.asarray(root), leaders[alive], sensing_range, obstacles,
                dense_limit,
            )
    return out
