"""Grouping by nearest leader (Sec. IV-B, Eq. 2-3) and one shortest-path tree per group.

Every robot is assigned the leader at the smallest shortest-path distance in ``A(0)``
(Eq. 2); ties go to the first leader in the given order (R11).  Group ``m`` is the set of
robots assigned to leader ``D_m`` (Eq. 3), and its tree ``T_m`` is the Dijkstra
shortest-path tree of the group's induced sub-graph rooted at ``D_m``, edge weight the
Euclidean distance (R11).

All members of a group lie on shortest paths that stay inside the group (if ``v`` lies on
a shortest path from ``u`` to ``D_m``, any leader at least as near to ``v`` is at least as
near to ``u``), so one multi-source Dijkstra on the graph with the inter-group edges
removed yields every group's tree at once.

Trees are ``parent`` int arrays with ``-1`` for roots; groups are ``root`` int arrays
holding the leader's robot index.

References
----------
Sec. IV-B, Eq. (2)-(3); SEMANTICS R11 (trees), R12 (regeneration), R18 (orphans).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .errors import DisconnectedGraphError, ScenarioError

__all__ = [
    "Forest",
    "nearest_leader",
    "group_graph",
    "shortest_path_forest",
    "build_forest",
    "regenerate_forest",
    "regenerate_groups",
    "elect_leader",
    "children_lists",
]


@dataclass(frozen=True)
class Forest:
    """One shortest-path tree per group.

    Attributes
    ----------
    leaders : (M,) int array
        ``D``, the leader (root) of each group, in the given order.
    root : (N,) int array
        ``R(u)``: the leader robot of each robot; ``-1`` for an orphan (R18).
    parent : (N,) int array
        ``p(u)`` in the group's tree; ``-1`` for leaders and orphans.
    distance : (N,) float array
        Tree distance ``d_{T_m}(u, D_m)`` (equal to the graph distance, Eq. 2); ``inf``
        for orphans.
    """

    leaders: np.ndarray
    root: np.ndarray
    parent: np.ndarray
    distance: np.ndarray

    @property
    def n_robots(self) -> int:
        return int(self.root.shape[0])

    @property
    def orphans(self) -> np.ndarray:
        """Robots with no reachable leader (R18)."""
        return np.flatnonzero(self.root < 0)

    def group_sizes(self) -> np.ndarray:
        """``|V_m|`` per leader, counting the leader (R21)."""
        return np.array([(self.root == d).sum() for d in self.leaders], dtype=int)

    def members(self, leader: int) -> np.ndarray:
        return np.flatnonzero(self.root == leader)

    def depth(self) -> np.ndarray:
        """Hops from each robot to its root (``-1`` for orphans)."""
        hops = np.zeros(self.n_robots, dtype=int)
        anc = self.parent.copy()
        while (anc >= 0).any():
            live = anc >= 0
            hops += live
            anc = np.where(live, self.parent[np.maximum(anc, 0)], -1)
        return np.where(self.root >= 0, hops, -1)


def nearest_leader(graph_or_table, leaders, active: np.ndarray | None = None):
    """Eq. (2): each robot's nearest leader by shortest-path distance.

    The one implementation of Eq. (2): the engine's grouping and regeneration pass the
    sensing graph, Algorithm 3 (:mod:`rendezvous.leaders`) passes its table ``T_b``.

    Parameters
    ----------
    graph_or_table : (N, N) scipy.sparse matrix or (N, N) float ndarray
        The weighted sensing graph (edge weight ``||q_i - q_j||``, undirected; Dijkstra
        runs from the leaders), or the shortest-path table ``T_b`` itself (dense; row =
        source robot, see :func:`rendezvous.leaders.shortest_path_table`).
    leaders : sequence of int
        ``D`` in order (distinct robot indices); ties go to the earlier leader (R11).
    active : (N,) bool array, optional
        Only these robots (and edges between them) are used; graphs only.

    Returns
    -------
    root : (N,) int array
        Leader robot of each robot, ``-1`` where no leader is reachable (or the robot is
        not active).  Every leader is its own root.
    distance : (N,) float array
        ``d_A(u, R(u))``, ``inf`` where unreachable.

    Raises
    ------
    ScenarioError
        No leader, a leader out of range or repeated, a table that is not square.

    References
    ----------
    Sec. IV-B, Eq. (2)-(3) of the paper; SEMANTICS R11, R23.

    Examples
    --------
    >>> from rendezvous.graph import disk_graph
    >>> g = disk_graph(np.array([[0.0, 0], [0.5, 0], [1.0, 0], [1.5, 0]]), 0.6)
    >>> nearest_leader(g, [0, 3])[0].tolist()
    [0, 0, 3, 3]

    The same from a table (a path 0-1-2-3-4 with unit spacing):

    >>> t = np.abs(np.subtract.outer(np.arange(5.0), np.arange(5.0)))
    >>> root, dist = nearest_leader(t, [3, 1])
    >>> root.tolist(), dist.tolist()
    ([1, 1, 3, 3, 3], [1.0, 0.0, 1.0, 0.0, 1.0])
    """
    if sp.issparse(graph_or_table):
        n = graph_or_table.shape[0]
        leaders = _leader_ids(leaders, n)
        g = _restrict(graph_or_table, active)
        dist = np.atleast_2d(csgraph.dijkstra(g, directed=False, indices=leaders))
    else:
        t = np.asarray(graph_or_table, dtype=float)
        if t.ndim != 2 or t.shape[0] != t.shape[1]:
            raise ScenarioError(f"table must be a square (N, N) array, got shape {t.shape}")
        if active is not None:
            raise ScenarioError("nearest_leader: 'active' restricts a graph, not a table")
        n = t.shape[0]
        leaders = _leader_ids(leaders, n)
        dist = t[leaders]
    k = np.argmin(dist, axis=0)  # first minimum -> earliest leader (R11)
    d = dist[k, np.arange(n)]
    root = np.where(np.isfinite(d), leaders[k], -1)
    # a leader is the root of its own group even if another leader is at distance 0
    root[leaders] = leaders
    d[leaders] = 0.0
    if active is not None:
        root = np.where(active, root, -1)
        d = np.where(active, d, np.inf)
    return root.astype(np.intp), d


def _leader_ids(leaders, n: int) -> np.ndarray:
    arr = np.asarray(list(leaders) if not isinstance(leaders, np.ndarray) else leaders)
    if arr.size and (arr.dtype.kind not in "iu" and not (
            arr.dtype.kind == "f" and np.all(np.isfinite(arr) & (np.mod(arr, 1) == 0)))):
        raise ScenarioError(f"leaders must be integer robot indices, got {arr.tolist()}")
    arr = arr.astype(np.intp).reshape(-1)
    check_leaders(arr, n)
    return arr


def _restrict(graph: sp.spmatrix, active: np.ndarray | None) -> sp.csr_matrix:
    g = sp.csr_matrix(graph)
    if active is None:
        return g
    active = np.asarray(active, dtype=bool)
    coo = g.tocoo()
    keep = active[coo.row] & active[coo.col]
    return sp.csr_matrix((coo.data[keep], (coo.row[keep], coo.col[keep])), shape=g.shape)


def group_graph(graph: sp.spmatrix, root: np.ndarray) -> sp.csr_matrix:
    """The union of the groups' induced sub-graphs ``A_m`` (edges inside a group only)."""
    coo = sp.coo_matrix(graph)
    root = np.asarray(root)
    keep = (root[coo.row] == root[coo.col]) & (root[coo.row] >= 0)
    return sp.csr_matrix((coo.data[keep], (coo.row[keep], coo.col[keep])), shape=graph.shape)


def shortest_path_forest(graph: sp.spmatrix, leaders, root: np.ndarray) -> Forest:
    """Dijkstra shortest-path tree of every group's induced sub-graph (R11).

    Robots of a group that its leader cannot reach inside the group become orphans
    (``root = parent = -1``).
    """
    leaders = np.asarray(leaders, dtype=np.intp).reshape(-1)
    n = graph.shape[0]
    gg = group_graph(graph, root)
    dist, pred, _src = csgraph.dijkstra(
        gg, directed=False, indices=leaders, min_only=True, return_predecessors=True
    )
    parent = np.where(pred < 0, -1, pred).astype(np.intp)
    root = np.asarray(root, dtype=np.intp).copy()
    reached = np.isfinite(dist)
    root[~reached] = -1
    parent[~reached] = -1
    parent[leaders] = -1
    dist = np.where(reached, dist, np.inf)
    if n:
        root[leaders] = leaders
    return Forest(leaders=leaders, root=root, parent=parent, distance=dist)


def build_forest(graph: sp.spmatrix, leaders, *, require_connected: bool = True) -> Forest:
    """Groups (Eq. 2-3) and trees (R11) from the initial graph ``A(0)``.

    Raises
    ------
    DisconnectedGraphError
        When ``require_connected`` and some robot cannot reach any leader.
    ScenarioError
        For a leader index out of range or repeated.
    """
    n = graph.shape[0]
    leaders = np.asarray(leaders, dtype=np.intp).reshape(-1)
    check_leaders(leaders, n)
    root, _ = nearest_leader(graph, leaders)
    if require_connected and (root < 0).any():
        lost = np.flatnonzero(root < 0)
        raise DisconnectedGraphError(
            f"{lost.size} robot(s) cannot reach any leader in the initial sensing graph "
            f"(first: robot {int(lost[0])}); the paper assumes A(0) connected"
        )
    return shortest_path_forest(graph, leaders, root)


def check_leaders(leaders: np.ndarray, n: int) -> None:
    if leaders.size == 0:
        raise ScenarioError("at least one leader is needed")
    bad = leaders[(leaders < 0) | (leaders >= n)]
    if bad.size:
        raise ScenarioError(
            f"leader {int(bad[0])} does not exist: robots are numbered 0..{n - 1}"
        )
    if np.unique(leaders).size != leaders.size:
        raise ScenarioError(f"leaders are repeated: {leaders.tolist()}")


def regenerate_forest(
    graph: sp.spmatrix, leaders, root: np.ndarray, active: np.ndarray
) -> Forest:
    """Regenerate the trees after a topology change (R12, R18).

    Each group's tree is rebuilt from the current graph restricted to the group's active
    robots.  Robots their leader can no longer reach inside the group are re-grouped by
    Eq. (2) on the current graph of active robots; those that still reach no leader are
    orphans.  Inactive robots get ``root = parent = -1``.
    """
    active = np.asarray(active, dtype=bool)
    leaders = np.asarray(leaders, dtype=np.intp).reshape(-1)
    g = _restrict(graph, active)
    root = np.where(active, np.asarray(root, dtype=np.intp), -1)
    first = shortest_path_forest(g, leaders, root)
    cut = active & (first.root < 0)
    if not cut.any():
        return first
    new_root, _ = nearest_leader(g, leaders, active)
    root = np.where(cut, new_root, first.root)
    return shortest_path_forest(g, leaders, root)


def regenerate_groups(
    graph: sp.spmatrix,
    leaders,
    root: np.ndarray,
    parent: np.ndarray,
    active: np.ndarray,
    affected,
) -> tuple[Forest, np.ndarray]:
    """Regenerate only the affected groups' trees after a topology change (R12, R18).

    Unlike :func:`regenerate_forest`, the trees of groups the change did not touch are
    kept as they are (with the hand-overs made so far).

    Parameters
    ----------
    graph : (N, N) sparse matrix
        The current sensing graph ``A(k)`` (failed links already removed).
    leaders : (M',) int array
        The current (active) leaders.
    root, parent : (N,) int arrays
        The current groups and trees; ``root = -1`` marks a robot without a group
        (orphan, reconnected robot, member of a dissolved group).
    active : (N,) bool array
        Robots in the graph.
    affected : iterable of int
        Leaders whose groups changed; their trees are rebuilt from the current graph
        restricted to the group's active robots.

    Returns
    -------
    forest : Forest
        ``root`` and ``parent`` after regeneration; ``distance`` is the new tree distance
        for regenerated robots and NaN for robots of untouched groups.
    regrouped : (N,) bool array
        Robots that were re-grouped by Eq. (2) on the current graph (R18): robots their
        own leader no longer reaches inside the group, and active robots without a
        group.  Those that reach no leader end with ``root = -1`` (orphans).

    Notes
    -----
    A group that receives re-grouped robots is regenerated too.  A re-grouped robot
    whose shortest path to its new leader leaves the new group stays an orphan until
    the next topology change (the trees live inside the groups, Sec. IV-B).

    Examples
    --------
    A path 0-1-2-3 with leader 0; robot 1 fails, so 2 and 3 reach no leader.

    >>> from rendezvous.graph import disk_graph
    >>> q = np.array([[0.0, 0], [0.5, 0], [1.0, 0], [1.5, 0]])
    >>> g = disk_graph(q, 0.6)
    >>> f = build_forest(g, [0])
    >>> act = np.array([True, False, True, True])
    >>> new, regrouped = regenerate_groups(g, [0], f.root, f.parent, act, [0])
    >>> new.root.tolist(), new.parent.tolist(), regrouped.tolist()
    ([0, -1, -1, -1], [-1, -1, -1, -1], [False, False, True, True])
    """
    active = np.asarray(active, dtype=bool)
    leaders = np.asarray(leaders, dtype=np.intp).reshape(-1)
    n = graph.shape[0]
    g = _restrict(graph, active)
    is_leader = np.zeros(n, dtype=bool)
    is_leader[leaders] = True
    root = np.where(active, np.asarray(root, dtype=np.intp), -1)
    # a robot whose leader is gone has no group
    root = np.where(np.isin(root, leaders), root, -1)
    root[leaders] = leaders
    parent = np.where(active & (root >= 0), np.asarray(parent, dtype=np.intp), -1)
    parent[leaders] = -1
    distance = np.full(n, np.nan)
    distance[leaders] = 0.0
    aff = np.intersect1d(np.asarray(list(affected), dtype=np.intp), leaders)
    loose = active & ~is_leader & (root < 0)
    cut = np.zeros(n, dtype=bool)
    if aff.size:
        members = np.isin(root, aff)
        f1 = shortest_path_forest(g, aff, np.where(members, root, -1))
        parent = np.where(members, f1.parent, parent)
        distance = np.where(members, f1.distance, distance)
        cut = members & (f1.root < 0)
        root = np.where(cut, -1, root)
    need = cut | loose
    if need.any():
        new_root, _ = nearest_leader(g, leaders, active)
        target = np.where(need, new_root, -1)
        recv = np.unique(target[target >= 0])
        if recv.size:
            root = np.where(need, new_root, root)
            members = np.isin(root, recv)
            f2 = shortest_path_forest(g, recv, np.where(members, root, -1))
            parent = np.where(members, f2.parent, parent)
            distance = np.where(members, f2.distance, distance)
            root = np.where(members, f2.root, root)
        parent = np.where(root >= 0, parent, -1)
    distance = np.where(root >= 0, distance, np.inf)
    forest = Forest(leaders=leaders, root=root.astype(np.intp), parent=parent.astype(np.intp),
                    distance=distance)
    return forest, need


def elect_leader(graph: sp.spmatrix, members, active: np.ndarray | None = None) -> int:
    """A new leader for a group that lost its own: Eq. (9) with ``M = 1`` inside the group.

    Among the group's active ``members``, take the largest connected component of their
    induced sub-graph (ties: the one with the smallest robot id) and return its member
    with the smallest eccentricity (largest shortest-path distance to another member);
    ties go to the smallest id (R22's first-in-order rule).  ``-1`` when no member is
    left.

    Examples
    --------
    >>> from rendezvous.graph import disk_graph
    >>> g = disk_graph(np.array([[0.0, 0], [0.5, 0], [1.0, 0], [1.5, 0], [2.0, 0]]), 0.6)
    >>> elect_leader(g, [1, 2, 3, 4])
    2
    """
    members = np.asarray(members, dtype=np.intp).reshape(-1)
    if active is not None:
        members = members[np.asarray(active, dtype=bool)[members]]
    if members.size == 0:
        return -1
    members = np.sort(members)
    sub = sp.csr_matrix(graph)[members][:, members]
    ncomp, labels = csgraph.connected_components(sub, directed=False)
    sizes = np.bincount(labels)
    best = int(np.flatnonzero(sizes == sizes.max())[0])  # labels follow the first member
    comp = np.flatnonzero(labels == best)
    d = csgraph.dijkstra(sub[comp][:, comp], directed=False)
    ecc = d.max(axis=1) if d.size else np.zeros(1)
    return int(members[comp[int(np.argmin(ecc))]])


def children_lists(parent: np.ndarray) -> list[np.ndarray]:
    """``c(u)`` for every robot (for inspection and plotting, not for the engine)."""
    n = parent.shape[0]
    kids = np.flatnonzero(parent >= 0)
    order = np.argsort(parent[kids], kind="stable")
    kids = kids[order]
    bounds = np.searchsorted(parent[kids], np.arange(n + 1))
    return [kids[bounds[i] : bounds[i + 1]] for i in range(n)]
