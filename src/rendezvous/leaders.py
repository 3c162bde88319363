"""Leader selection: Eq. (9)-(12) and Algorithm 3 of Sec. IV-D.

The leaders ``D`` (rendezvous points) are chosen among a candidate pool ``V_pl`` so that the
largest shortest-path distance from any robot to its nearest leader, Eq. (9), is smallest,
subject to the group-size bounds of Eq. (10) and the distance bound of Eq. (11).  Robots are
grouped by nearest leader, Eq. (2)-(3) (SEMANTICS R23), ties to the first leader in the
given order (R11); ``|V_m|`` counts the leader (R21); among tied optima the first subset in
lexicographic order of combinations wins, as the paper's strict ``<`` does, and the number
of tied subsets is reported (R22).

Three methods compute the same answer:

``eccentricity`` (``M = 1`` only)
    The graph center: the candidate of smallest eccentricity, from Dijkstra rows computed
    a few at a time, keeping only each row's maximum, so memory stays ``O(chunk N)``
    instead of the ``N x N`` table.
``brute_force``
    The paper's Algorithm 3: every ``M``-subset of the pool, in vectorized chunks: the
    Eq. (9) cost of each first, then the group sizes and Eq. (10)-(11) only of the
    cheapest, in increasing cost until a feasible one (the same optimum and ties).
``exact``
    A branch-and-bound search on the Eq. (9) cost read as a vertex ``M``-center cost on the
    graph metric.  For a radius ``r`` a subset has cost ``<= r`` iff every robot lies within
    ``r`` of one of its leaders; the search branches on the uncovered robot with the fewest
    candidates able to cover it, excludes earlier siblings so that every subset is reached
    at most once, prunes with a packing bound and with the lower group-size bound (group
    sizes only shrink as leaders are added), and finishes the last two levels in one
    vectorized bitset test.  The smallest covering radius is found by binary search over
    the distinct table values, then (only if Eq. 10 binds) the smallest radius with a
    feasible subset by galloping and bisection; all feasible subsets at that radius are
    enumerated to take the lexicographically first and count ties.  Its worst case is a
    tight or infeasible Eq. (10), when many covering subsets must be checked before one
    fits (or none is proved to).

Size: ``brute_force`` and ``exact`` need the ``N x N`` table ``T_b`` (``8 N^2`` bytes);
``select_leaders`` refuses, before any work, a table larger than :data:`TABLE_MEMORY_LIMIT`,
and a selection whose Dijkstra rows are estimated (from the first row, timed) to take
longer than :data:`TIME_LIMIT`, with one line of advice.  ``auto`` takes ``eccentricity``
for ``M = 1``.  Progress is reported as ``progress(done, total, phase="leaders")``.

Distances are read as ``table[leader, robot]`` (row = source robot, as the paper's ``T_b``);
for the symmetric table of an undirected graph the orientation does not matter.

References
----------
Sec. IV-B, Eq. (2)-(3) and Sec. IV-D, Eq. (9)-(12), Algorithm 3 of the paper;
SEMANTICS R11, R21, R22, R23.
"""

from __future__ import annotations

import itertools
import math
import numbers
import time
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .errors import (
    DisconnectedGraphError,
    InfeasibleLeadersError,
    ScenarioError,
    did_you_mean,
)
from .grouping import nearest_leader  # Eq. (2): one implementation, re-exported here

__all__ = [
    "LeaderSelection",
    "shortest_path_table",
    "nearest_leader",
    "leader_cost",
    "select_leaders",
    "center_leaders",
]

METHODS = ("auto", "brute_force", "exact", "eccentricity")
AUTO_BRUTE_FORCE_LIMIT = 200_000
#: Most bytes the ``N x N`` table of ``brute_force`` / ``exact`` may take (read at call time).
TABLE_MEMORY_LIMIT = 4 * 2**30
#: Longest estimated time (s) of the Dijkstra rows before a selection is refused up front.
TIME_LIMIT = 1800.0
_ROW_CHUNK_SECONDS = 0.25  # aim of one chunk of Dijkstra rows (progress granularity)
# Upper bound on the elements of one (S, N) work array of the brute force (~32 MB float64).
_CHUNK_ELEMENTS = 1 << 22


# --------------------------------------------------------------------------------------
# Eq. (2), (9): the table, nearest leader, cost
# --------------------------------------------------------------------------------------


def shortest_path_table(graph) -> np.ndarray:
    """All-pairs shortest-path distances ``T_b`` of Algorithm 3.

    Parameters
    ----------
    graph : (N, N) scipy.sparse matrix
        The weighted sensing graph ``A(0)`` (edge weight ``||q_i - q_j||``), treated as
        undirected.

    Returns
    -------
    (N, N) float ndarray
        ``T_b[i, j] = d_A(u_i, u_j)`` by Dijkstra from every source; ``inf`` where no path
        exists; zero diagonal.

    References
    ----------
    Sec. IV-D, Algorithm 3 (line 1) of the paper.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> g = sp.csr_matrix(np.array([[0, 1.0, 0], [1.0, 0, 2.0], [0, 2.0, 0]]))
    >>> shortest_path_table(g).tolist()
    [[0.0, 1.0, 3.0], [1.0, 0.0, 2.0], [3.0, 2.0, 0.0]]
    """
    if not sp.issparse(graph):
        raise ScenarioError(
            "shortest_path_table needs a scipy.sparse graph, got "
            f"{type(graph).__name__} (a dense array is read as a table, not a graph)"
        )
    return csgraph.dijkstra(sp.csr_matrix(graph), directed=False)


def _fmt_bytes(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.0f} {unit}" if unit == "B" else f"{b:.1f} {unit}"
        b /= 1024
    return f"{b:.1f} PiB"  # pragma: no cover


def _fmt_seconds(t: float) -> str:
    if t < 120:
        return f"{t:.0f} s"
    if t < 7200:
        return f"{t / 60:.0f} min"
    if t < 2 * 86400:
        return f"{t / 3600:.1f} h"
    return f"{t / 86400:.0f} days"


#: Tables of at most this many entries are computed in one Dijkstra call.
_SMALL_TABLE = 65_536


def _dijkstra_rows(graph, sources: np.ndarray, *, progress=None, time_limit: float,
                   what: str, advice: str):
    """Yield ``(start, rows)`` chunks of Dijkstra rows from ``sources``, in order.

    The first row is timed alone; when the estimate for all rows exceeds ``time_limit``
    a :class:`ScenarioError` naming ``what`` and ``advice`` is raised before the rest.
    Chunks then aim at :data:`_ROW_CHUNK_SECONDS` each, within ``_CHUNK_ELEMENTS``.  A
    table of at most :data:`_SMALL_TABLE` entries comes in one call, and its measured
    time is held against ``time_limit`` in the same way.
    """
    g = sp.csr_matrix(graph)
    n = g.shape[0]
    k = len(sources)
    cap = max(1, _CHUNK_ELEMENTS // max(n, 1))
    # a small table in one call (timed as a whole, against the same limit): the first
    # row alone would cost a call of its own for every trial of a Monte-Carlo sweep
    done, size = 0, (k if k * n <= _SMALL_TABLE else 1)
    if progress is not None:
        progress(0, k, phase="leaders")
    while done < k:
        t0 = time.perf_counter()
        idx = sources[done : done + size]
        rows = np.atleast_2d(csgraph.dijkstra(g, directed=False, indices=idx))
        per_row = max((time.perf_counter() - t0) / len(idx), 1e-9)
        if done == 0:
            estimate = per_row * k  # measured, when all rows came at once
            if estimate > time_limit:
                raise ScenarioError(
                    f"{what} needs {k:,} Dijkstra runs on N = {n:,} robots, about "
                    f"{_fmt_seconds(estimate)} here ({per_row:.2g} s each), over the "
                    f"{_fmt_seconds(time_limit)} limit: {advice}"
                )
        yield done, rows
        done += len(idx)
        size = int(min(cap, max(1, _ROW_CHUNK_SECONDS / per_row)))
        if progress is not None:
            progress(done, k, phase="leaders")


def _assign(table: np.ndarray, subsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest leader for a batch of leader sets.

    ``subsets`` is ``(S, M)`` robot ids; returns ``slot (S, N)`` (column of ``subsets``
    holding each robot's nearest leader, ties to the lowest column) and ``dist (S, N)``.
    A loop over the ``M`` leader slots, not over subsets, keeps memory at ``O(S N)``.
    """
    s, m = subsets.shape
    dist = table[subsets[:, 0]]
    slot = np.zeros(dist.shape, dtype=np.int8 if m < 127 else np.intp)
    for j in range(1, m):
        d = table[subsets[:, j]]
        closer = d < dist  # strict: ties stay with the earlier leader (R11)
        np.copyto(dist, d, where=closer)
        slot[closer] = j
    # A leader is the root of its own group even if another leader is at distance 0.
    slot[np.arange(s)[:, None], subsets] = np.arange(m, dtype=slot.dtype)
    return slot, dist


def _group_sizes(slot: np.ndarray, m: int) -> np.ndarray:
    """``(S, M)`` group sizes ``|V_m|`` (leader included, R21) from ``_assign`` slots."""
    return np.stack([np.count_nonzero(slot == j, axis=1) for j in range(m)], axis=1)


def _leader_array(leaders, n: int, what: str = "leaders") -> np.ndarray:
    arr = np.asarray(list(leaders) if not isinstance(leaders, np.ndarray) else leaders)
    if arr.ndim != 1:
        raise ScenarioError(f"{what} must be a 1-D sequence of robot indices")
    integral = arr.dtype.kind in "iu" or (
        arr.dtype.kind == "f" and bool(np.all(np.isfinite(arr) & (np.mod(arr, 1) == 0)))
    )
    if arr.size and not integral:
        raise ScenarioError(f"{what} must be integer robot indices, got {arr.tolist()}")
    arr = arr.astype(np.intp)
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise ScenarioError(
            f"{what} {bad.tolist()} out of range: robots are numbered 0..{n - 1}"
        )
    uniq, counts = np.unique(arr, return_counts=True)
    if np.any(counts > 1):
        raise ScenarioError(f"{what} contain duplicates: {uniq[counts > 1].tolist()}")
    return arr


def leader_cost(table: np.ndarray, leaders) -> float:
    """Eq. (9): the largest distance from any robot to its nearest leader.

    Parameters
    ----------
    table : (N, N) float ndarray
        Shortest-path distances ``T_b``.
    leaders : sequence of int
        Leader robots ``D``.

    Returns
    -------
    float
        ``C(D) = max_m max_{u in V_m} d(u, D_m)``; ``inf`` if some robot is unreachable.

    References
    ----------
    Sec. IV-D, Eq. (9) of the paper.

    Examples
    --------
    >>> t = np.abs(np.subtract.outer(np.arange(5.0), np.arange(5.0)))
    >>> leader_cost(t, [2]), leader_cost(t, [0, 4])
    (2.0, 2.0)
    """
    _, dist = nearest_leader(table, leaders)
    return float(dist.max())


# --------------------------------------------------------------------------------------
# Result object
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LeaderSelection:
    """The outcome of :func:`select_leaders` (Algorithm 3).

    Attributes
    ----------
    leaders : tuple of int
        The optimal leaders ``D*``, ascending; the first optimum in lexicographic order of
        combinations (R22).
    cost : float
        Its Eq. (9) cost.
    group_sizes : tuple of int
        ``|V_m|`` of each leader's nearest-leader group, in the order of ``leaders``,
        the leader included (R21, R23).
    ties : int
        How many feasible subsets have exactly this cost (R22).  Costs are entries of the
        same table, so exact float equality is the right test.
    evaluated : int
        Subsets evaluated (``brute_force``) or search nodes visited plus leaf subsets
        checked, over every radius tried (``exact``).
    method : str
        ``"brute_force"`` or ``"exact"`` (``"auto"`` resolved).
    seconds : float
        Wall time of the selection, including the table when a graph was given.
    """

    leaders: tuple[int, ...]
    cost: float
    group_sizes: tuple[int, ...]
    ties: int
    evaluated: int
    method: str
    seconds: float

    def to_dict(self) -> dict:
        """JSON-friendly ``dict`` (lists instead of tuples, plain Python numbers)."""
        d = asdict(self)
        d["leaders"] = [int(x) for x in self.leaders]
        d["group_sizes"] = [int(x) for x in self.group_sizes]
        d["cost"] = float(self.cost)
        d["ties"] = int(self.ties)
        d["evaluated"] = int(self.evaluated)
        d["seconds"] = float(self.seconds)
        return d


# --------------------------------------------------------------------------------------
# Validation and messages
# --------------------------------------------------------------------------------------


def _as_table(table) -> np.ndarray:
    """A given (dense) table ``T_b``, checked (a graph goes through :func:`_check_graph`)."""
    t = np.asarray(table, dtype=float)
    if t.ndim != 2 or t.shape[0] != t.shape[1]:
        raise ScenarioError(
            f"the table must be a square (N, N) array, got shape {t.shape}"
        )
    if np.isnan(t).any():
        raise ScenarioError("the table contains NaN distances")
    if (t < 0).any():
        raise ScenarioError("the table contains negative distances")
    if np.any(np.diag(t) != 0):
        i = int(np.flatnonzero(np.diag(t) != 0)[0])
        raise ScenarioError(
            f"the table's diagonal must be zero (T_b(i, i) = 0), but T_b({i}, {i}) = "
            f"{t[i, i]:g}"
        )
    if t.shape[0] == 0:
        raise ScenarioError("no robots: the graph or table is empty")
    if np.isinf(t).any():
        i, j = (int(x) for x in np.argwhere(np.isinf(t))[0])
        n_comp = csgraph.connected_components(
            sp.csr_matrix(np.isfinite(t).astype(np.int8)), directed=False
        )[0]
        raise DisconnectedGraphError(
            f"the sensing graph is not connected ({n_comp} components; e.g. no path from "
            f"robot {i} to robot {j}); Algorithm 3 needs a connected A(0)"
        )
    return t


def _check_graph(graph) -> None:
    """The checks :func:`_as_table` makes on a graph, without computing the table."""
    if graph.ndim != 2 or graph.shape[0] != graph.shape[1]:
        raise ScenarioError(f"the graph must be a square (N, N) matrix, got shape {graph.shape}")
    if graph.shape[0] == 0:
        raise ScenarioError("no robots: the graph or table is empty")
    n_comp, labels = csgraph.connected_components(sp.csr_matrix(graph), directed=False)
    if n_comp > 1:
        j = int(np.flatnonzero(labels != labels[0])[0])
        raise DisconnectedGraphError(
            f"the sensing graph is not connected ({n_comp} components; e.g. no path from "
            f"robot 0 to robot {j}); Algorithm 3 needs a connected A(0)"
        )


def _eccentricity(graph, table, pool, low, high, max_dist, progress, time_limit, what, advice):
    """``M = 1``: the candidate of smallest eccentricity (Eq. 9 with one leader).

    The same answer, ties and count as :func:`_brute_force` with ``M = 1`` (every robot
    is in the one group, so Eq. 10 is settled by the cheap checks), with memory
    ``O(chunk N)``: each Dijkstra row is reduced to its maximum as soon as it is made.
    """
    n = graph.shape[0] if table is None else table.shape[0]
    if table is None:
        ecc = np.empty(len(pool))
        for at, rows in _dijkstra_rows(graph, pool, progress=progress, time_limit=time_limit,
                                       what=what, advice=advice):
            ecc[at : at + len(rows)] = rows.max(axis=1)
    else:
        ecc = table[pool].max(axis=1)
    feasible = np.ones(len(pool), dtype=bool) if max_dist is None else ecc <= max_dist
    if not feasible.any():
        raise InfeasibleLeadersError(
            _infeasible_message(n, 1, len(pool), low, high, max_dist, float(ecc.min()))
        )
    best = float(ecc[feasible].min())
    hits = np.flatnonzero(feasible & (ecc == best))
    return pool[hits[:1]], best, np.array([n]), len(hits), len(pool)


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ScenarioError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise ScenarioError(f"{name} must be >= {low}, got {value}")
    return int(value)


def _bounds_text(low: int, high: int | None) -> str:
    return f"{low} <= |V_m| <= {high if high is not None else 'N'}"


def _infeasible_message(
    n: int,
    m: int,
    k: int,
    low: int,
    high: int | None,
    max_dist: float | None,
    min_cost: float,
) -> str:
    """The message when no subset is feasible, naming the constraint that fails."""
    head = f"no set of M={m} leaders among {k} candidates (N={n} robots) is feasible: "
    if max_dist is not None and min_cost > max_dist:
        return head + (
            f"Eq. 11 cannot hold, the smallest Eq. 9 cost of any subset is {min_cost:g} "
            f"> max_tree_distance={max_dist:g}"
        )
    tail = f" together with Eq. 11 (max_tree_distance={max_dist:g})" if max_dist is not None else ""
    return head + (
        f"no subset's nearest-leader groups satisfy Eq. 10 ({_bounds_text(low, high)}){tail}"
    )


def _cheap_infeasibility(n: int, m: int, low: int, high: int | None) -> str | None:
    if high is not None and low > high:
        return f"min_group_size={low} > max_group_size={high}: no group size satisfies Eq. 10"
    if m * low > n:
        return (
            f"Eq. 10 cannot hold: M * min_group_size = {m} * {low} = {m * low} > N = {n} "
            "robots"
        )
    if high is not None and m * high < n:
        return (
            f"Eq. 10 cannot hold: M * max_group_size = {m} * {high} = {m * high} < N = {n} "
            "robots"
        )
    return None


# --------------------------------------------------------------------------------------
# Algorithm 3: brute force
# --------------------------------------------------------------------------------------


def _chunk_rows(chunk_size: int, n: int) -> int:
    return max(1, min(chunk_size, _CHUNK_ELEMENTS // max(n, 1)))


def _evaluate(table, subsets, low, high, max_dist):
    """Cost, group sizes and the two constraint masks of a chunk of subsets.

    The same figures as :func:`_assign` + :func:`_group_sizes` (ties to the earlier
    leader by the strict ``<``, R11; a leader in its own group), computed in the
    ``(N, S)`` layout, where gathering a leader's column of ``T_b`` for every subset and
    reducing over robots run on contiguous rows (about twice as fast for Scenario 2's
    ``C(30, 3)`` subsets).  Every value is a copy or comparison of a table entry, so the
    result is bit-identical to the ``(S, N)`` version (tests/test_batch_speed_paths.py).
    """
    s, m = subsets.shape
    cols = np.ascontiguousarray(table.T)  # cols[robot, leader] = table[leader, robot]
    dist = cols.take(subsets[:, 0], axis=1)  # (N, S)
    slot = np.zeros(dist.shape, dtype=np.int8 if m < 127 else np.intp)
    for j in range(1, m):
        d = cols.take(subsets[:, j], axis=1)
        closer = d < dist  # strict: ties stay with the earlier leader (R11)
        dist = np.where(closer, d, dist)
        slot += closer * (slot.dtype.type(j) - slot)
    # A leader is the root of its own group even if another leader is at distance 0.
    slot[subsets.T, np.arange(s)] = np.arange(m, dtype=slot.dtype)[:, None]
    cost = dist.max(axis=0)
    sizes = np.stack([np.count_nonzero(slot == j, axis=0) for j in range(m)], axis=1)
    eq10 = sizes.min(axis=1) >= low
    if high is not None:
        eq10 &= sizes.max(axis=1) <= high
    # Leaders are at distance 0, so Eq. (11) over V - D is the same as cost <= T_D.
    eq11 = cost <= max_dist if max_dist is not None else np.ones(len(cost), dtype=bool)
    return cost, sizes, eq10, eq11


class _CoverBits:
    """Each subset's Eq. (9) cost by bit masks, for tables of at most 64 robots.

    The cost of a subset, the largest distance from a robot to its nearest leader, is an
    entry of the table.  With the distinct entries ``v_0 < v_1 < ...`` and
    ``cover[l, t]``, the bit mask of the robots within ``v_t`` of leader ``l``, a subset
    costs at most ``v_t`` exactly when its leaders' masks together cover every robot:
    one OR per leader on a 64-bit word instead of a minimum over ``N`` robots.  Every
    subset's cost is then found by a binary search over ``t`` (about ``log2`` of the
    number of distinct entries; all subsets at once), and it is that entry itself, so
    the costs equal the maximum-of-minimum values bit for bit
    (tests/test_batch_speed_paths.py).
    """

    def __init__(self, table: np.ndarray):
        rows, n = table.shape
        self.values = np.unique(table)  # sorted, distinct
        level = np.searchsorted(self.values, table)  # each entry's own index, exact
        cover = np.zeros((rows, self.values.size), dtype=np.uint64)
        bit = np.left_shift(np.uint64(1), np.arange(n, dtype=np.uint64))
        np.bitwise_or.at(cover, (np.repeat(np.arange(rows), n), level.ravel()),
                         np.tile(bit, rows))
        self.cover = np.bitwise_or.accumulate(cover, axis=1)  # within v_t, not only at it
        self.full = np.uint64((1 << n) - 1) if n < 64 else np.uint64(0xFFFFFFFFFFFFFFFF)

    @staticmethod
    def applies(table: np.ndarray) -> bool:
        """At most 64 robots, finite entries and no ``-0.0`` (a cost read from
        ``np.unique`` is then the very entry the maximum-of-minimum would give)."""
        return (table.shape[1] <= 64 and table.size > 0 and bool(np.isfinite(table).all()) and not bool(np.signbit(table).any()))

    def levels(self, subsets: np.ndarray) -> np.ndarray:
        """``(S,)`` int16: each ``(S, M)`` subset's cost as its index into ``values``
        (the subsets are rows of the table; at most 4,096 distinct values)."""
        v = self.values.size
        flat = self.cover.ravel()
        base = [np.ascontiguousarray(subsets[:, j]) * v for j in range(subsets.shape[1])]
        # the number of levels that do not cover (the cost's level), bit by bit from the
        # top: a loop over the bits of v, not over subsets
        pos = np.zeros(subsets.shape[0], dtype=np.intp)
        top = v - 1
        step = 1 << max(0, top.bit_length() - 1) if top else 0
        while step:
            t = np.minimum(pos + (step - 1), top)
            acc = flat.take(base[0] + t)
            for b in base[1:]:  # a loop over the M leaders
                acc |= flat.take(b + t)
            pos += (acc != self.full) * step
            step >>= 1
        return np.minimum(pos, top).astype(np.int16)

    def costs(self, subsets: np.ndarray) -> np.ndarray:
        """``(S,)`` costs of the ``(S, M)`` subsets."""
        return self.values[self.levels(subsets)]


def _chunk_best(table, subsets, low, high, max_dist, bound, bits=None):
    """The best feasible subsets of a chunk, evaluating only the cheapest in full.

    Costs first, for every subset (the maximum over robots of the minimum over leaders,
    the same values as :func:`_evaluate`'s; by :class:`_CoverBits` when ``bits`` is
    given); then :func:`_evaluate` runs on the subsets in
    increasing cost, in blocks that never split a cost level, up to ``bound`` (the best
    cost of the earlier chunks) and ``T_D``.  The first block holding a feasible subset
    holds every subset of cost below its best (none of the earlier blocks was feasible)
    and every subset of that best cost, so its feasible subsets of least cost are the
    chunk's, in lexicographic order: the same choice, ties and error message as
    evaluating the whole chunk (tests/test_batch_speed_paths.py).

    Returns ``(chunk's least cost, best feasible cost or inf, positions in the chunk of
    the feasible subsets of that cost or None, group sizes of the first of them)``.
    """
    if bits is not None:  # small tables: bit masks (the same values)
        level = bits.levels(subsets)
        cost = bits.values[level]
        # the same order as a stable sort of the costs (levels are in cost order), by
        # the radix sort numpy uses for 16-bit keys
        order = np.argsort(level, kind="stable")
    else:
        cols = np.ascontiguousarray(table.T)  # cols[robot, leader] = table[leader, robot]
        dist = cols.take(subsets[:, 0], axis=1)  # (N, S)
        for j in range(1, subsets.shape[1]):
            np.minimum(dist, cols.take(subsets[:, j], axis=1), out=dist)
        cost = dist.max(axis=0)
        order = np.argsort(cost, kind="stable")
    chunk_min = float(cost.min())
    limit = bound if max_dist is None else min(bound, max_dist)
    ranked = cost[order]
    stop = int(np.searchsorted(ranked, limit, side="right"))  # cost <= limit
    start, size = 0, 64
    while start < stop:
        end = min(stop, start + size)
        end = int(np.searchsorted(ranked, ranked[end - 1], side="right"))  # whole level
        idx = np.sort(order[start:end])
        cst, sizes, eq10, eq11 = _evaluate(table, subsets[idx], low, high, max_dist)
        feasible = eq10 & eq11
        if feasible.any():
            c = float(cst[feasible].min())
            hit = np.flatnonzero(feasible & (cst == c))
            return chunk_min, c, idx[hit], sizes[hit[0]]
        start, size = end, size * 4
    return chunk_min, math.inf, None, None


#: Most combination entries (``C(P, M) * M``) kept in :data:`_COMBINATIONS` per shape.
_COMBINATION_CACHE_LIMIT = 1 << 20
_COMBINATIONS: dict[tuple[int, int], np.ndarray] = {}


def _combination_positions(p: int, m: int) -> np.ndarray | None:
    """All ``M``-subsets of ``range(p)`` in lexicographic order, ``(C(p, m), m)``, cached.

    A Monte-Carlo sweep selects leaders for every trial over the same pool size, so the
    positions are enumerated once per process instead of once per trial; ``None`` when
    the array would exceed :data:`_COMBINATION_CACHE_LIMIT` entries (then the caller
    streams ``itertools.combinations``, in the same order).
    """
    key = (p, m)
    got = _COMBINATIONS.get(key)
    if got is None:
        if math.comb(p, m) * m > _COMBINATION_CACHE_LIMIT:
            return None
        got = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(p), m)),
                          dtype=np.intp).reshape(-1, m)
        got.setflags(write=False)
        _COMBINATIONS[key] = got
    return got


def _brute_force(table, pool, m, low, high, max_dist, chunk_size, progress=None):
    n = table.shape[0]
    rows = _chunk_rows(chunk_size, n)
    total = math.comb(len(pool), m)
    positions = _combination_positions(len(pool), m)
    combos = None if positions is not None else itertools.combinations(pool.tolist(), m)
    best_cost = math.inf
    best = None
    ties = 0
    evaluated = 0
    min_cost = math.inf
    bits = _CoverBits(table) if m > 1 and _CoverBits.applies(table) else None
    while True:
        if positions is not None:  # the same subsets in the same order, from the cache
            subsets = pool[positions[evaluated : evaluated + rows]]
            if len(subsets) == 0:
                break
        else:
            flat = np.fromiter(
                itertools.chain.from_iterable(itertools.islice(combos, rows)), dtype=np.intp
            )
            if flat.size == 0:
                break
            subsets = flat.reshape(-1, m)
        evaluated += len(subsets)
        if progress is not None:
            progress(evaluated, total, phase="leaders")
        chunk_min, c, hits, sizes = _chunk_best(table, subsets, low, high, max_dist,
                                                best_cost, bits)
        min_cost = min(min_cost, chunk_min)
        if hits is None or c > best_cost:
            continue
        if c < best_cost:  # the paper's strict '<': the first subset of the best cost stays
            best_cost, ties = c, 0
            best = (subsets[hits[0]].copy(), sizes.copy())
        ties += len(hits)
    if best is None:
        raise InfeasibleLeadersError(
            _infeasible_message(n, m, len(pool), low, high, max_dist, min_cost)
        )
    return best[0], best_cost, best[1], ties, evaluated


# --------------------------------------------------------------------------------------
# Exact search
# --------------------------------------------------------------------------------------


class _Stop(Exception):
    """Raised inside the search to stop at the first feasible subset."""


class _CoverSearch:
    """Enumerate the ``M``-subsets of the pool whose cost is ``<= r``.

    State per radius: ``cover[c, u] = table[pool[c], u] <= r``.  Nodes carry the chosen
    pool positions, the ``allowed`` pool positions (not chosen, not excluded by an earlier
    sibling) and the ``uncovered`` robots.  Every subset with cost ``<= r`` is reached by
    exactly one path, so the leaves need no deduplication.
    """

    def __init__(self, table, pool, m, low, high, max_dist, chunk_size):
        self.table = table
        self.pool = pool
        self.m = m
        self.low = low
        self.high = high
        self.max_dist = max_dist
        self.rows = _chunk_rows(chunk_size, table.shape[0])
        self.dist = table[pool]  # (K, N)
        self.evaluated = 0

    # -- one radius ---------------------------------------------------------------------

    def run(self, r: float, *, sizes: bool, first: bool):
        """Search radius ``r``.

        ``sizes``: check Eq. (10) at the leaves (and prune with the lower bound);
        ``first``: stop at the first feasible leaf and return ``True``/``False``; otherwise
        return the list of ``(subsets, cost, group_sizes)`` batches of feasible leaves.
        """
        self.cover = self.dist <= r
        self.not_cover_bits = _pack_bits(~self.cover)
        self.check_sizes = sizes
        self.first = first
        self.found = []
        k = len(self.pool)
        try:
            self._node([], np.ones(k, dtype=bool), np.ones(self.table.shape[0], bool), self.m)
        except _Stop:
            return True
        return False if first else self.found

    def _emit(self, chosen: list[int], tails: np.ndarray) -> None:
        """Leaves ``chosen + tail`` for each row of ``tails`` (pool positions)."""
        if len(tails) == 0:
            return
        for start in range(0, len(tails), self.rows):
            part = tails[start : start + self.rows]
            pos = np.concatenate(
                [np.broadcast_to(np.asarray(chosen, np.intp), (len(part), len(chosen))), part],
                axis=1,
            )
            subsets = np.sort(self.pool[pos], axis=1)
            self.evaluated += len(subsets)
            if not self.check_sizes and self.first:
                raise _Stop  # every leaf is a cover of cost <= r
            cost, sizes, eq10, eq11 = _evaluate(
                self.table, subsets, self.low, self.high, self.max_dist
            )
            ok = eq10 & eq11 if self.check_sizes else np.ones(len(subsets), dtype=bool)
            if ok.any():
                if self.first:
                    raise _Stop
                self.found.append((subsets[ok], cost[ok], sizes[ok]))

    def _too_small(self, chosen: list[int]) -> bool:
        # Adding a leader only moves robots into the new leader's group, so a partial
        # group already below min_group_size can never recover.
        if not self.check_sizes or self.low <= 1 or not chosen:
            return False
        ids = np.sort(self.pool[np.asarray(chosen, np.intp)])[None, :]
        slot, _ = _assign(self.table, ids)
        return bool(_group_sizes(slot, ids.shape[1]).min() < self.low)

    def _node(self, chosen, allowed, uncovered, k):
        self.evaluated += 1
        n_allowed = int(allowed.sum())
        if n_allowed < k or self._too_small(chosen):
            return
        if not uncovered.any():
            # Covered with fewer leaders: any k further allowed candidates complete it.
            free = np.flatnonzero(allowed)
            combos = itertools.combinations(free.tolist(), k)
            while True:
                flat = np.fromiter(
                    itertools.chain.from_iterable(itertools.islice(combos, self.rows)),
                    dtype=np.intp,
                )
                if flat.size == 0:
                    return
                self._emit(chosen, flat.reshape(-1, k))
        cols = np.flatnonzero(uncovered)
        if k == 1:
            xs = np.flatnonzero(allowed & self.cover[:, cols].all(axis=1))
            self._emit(chosen, xs[:, None])
            return
        sub = self.cover[:, cols] & allowed[:, None]  # (K, |U|)
        counts = sub.sum(axis=0)
        if counts.min() == 0:
            return
        if k >= 3 and self._packing_exceeds(sub, counts, k):
            return
        u = int(np.argmin(counts))
        branch = np.flatnonzero(sub[:, u])  # ascending pool positions
        if k == 2:
            self._last_two(chosen, allowed, cols, branch)
            return
        child_allowed = allowed.copy()
        for a in branch.tolist():
            child_allowed[a] = False  # a is chosen here and excluded from later siblings
            self._node(chosen + [a], child_allowed.copy(), uncovered & ~self.cover[a], k - 1)

    def _packing_exceeds(self, sub, counts, k) -> bool:
        """Whether ``k + 1`` uncovered robots have pairwise disjoint candidate sets."""
        used = np.zeros(sub.shape[0], dtype=bool)
        found = 0
        for j in np.argsort(counts, kind="stable").tolist():
            col = sub[:, j]
            if not (col & used).any():
                used |= col
                found += 1
                if found > k:
                    return True
        return False

    def _last_two(self, chosen, allowed, cols, branch):
        """Both remaining leaders at once: ``a`` from ``branch``, then any completing ``x``.

        Robots are packed 64 to a word, and ``x`` completes ``a`` iff no uncovered robot is
        missed by both.  (A float matrix product would do the same, but multithreaded BLAS
        on many small products is slow and erratic on a busy machine.)
        """
        self.evaluated += len(branch)
        uncovered = np.zeros((1, self.cover.shape[1]), dtype=bool)
        uncovered[0, cols] = True
        residual = _pack_bits(uncovered) & self.not_cover_bits[branch]  # (B, W)
        xs = np.flatnonzero(allowed)
        not_x = self.not_cover_bits[xs]  # (X, W)
        rank = np.full(len(allowed), len(branch), dtype=np.intp)
        rank[branch] = np.arange(len(branch))
        step = max(1, _CHUNK_ELEMENTS // max(1, len(xs) * residual.shape[1]))
        for start in range(0, len(branch), step):
            res = residual[start : start + step]
            both = res[:, None, 0] & not_x[None, :, 0]
            for w in range(1, res.shape[1]):
                both |= res[:, None, w] & not_x[None, :, w]
            fits = both == 0
            # x must not be this branch's a nor an earlier sibling (each subset once)
            fits &= rank[xs][None, :] > np.arange(start, start + len(res))[:, None]
            ii, jj = np.nonzero(fits)
            if len(ii):
                self._emit(chosen, np.stack([branch[start + ii], xs[jj]], axis=1))


def _pack_bits(mask: np.ndarray) -> np.ndarray:
    """``(R, N)`` bool -> ``(R, ceil(N / 64))`` uint64 bitsets."""
    rows, n = mask.shape
    padded = np.zeros((rows, -(-n // 64) * 64), dtype=bool)
    padded[:, :n] = mask
    return np.packbits(padded, axis=1).view(np.uint64)


def _exact(table, pool, m, low, high, max_dist, chunk_size, progress=None,
           time_limit=math.inf):
    n = table.shape[0]
    search = _CoverSearch(table, pool, m, low, high, max_dist, chunk_size)
    dist = table[pool]
    radii = np.unique(dist)
    # Every robot needs a candidate within r: a lower bound on any cost.
    lo = int(np.searchsorted(radii, dist.min(axis=0).max()))
    hi = len(radii) - 1  # at the largest radius every subset covers
    # One tick per radius searched: the bisection's steps and the final enumeration (a
    # binding Eq. 10 adds steps, so the total is an estimate).  The first search, timed,
    # estimates the rest; beyond the time limit the selection stops there.
    plan = [0, int(np.ceil(np.log2(max(hi - lo + 1, 1)))) + 1]
    inner = search.run

    def run_counted(*args, **kwargs):
        t0 = time.perf_counter()
        out = inner(*args, **kwargs)
        plan[0] += 1
        plan[1] = max(plan[1], plan[0] + 1)
        if plan[0] == 1:
            estimate = (time.perf_counter() - t0) * plan[1]
            if estimate > time_limit:
                raise ScenarioError(
                    f"Algorithm 3 (exact) for M = {m} among {len(pool):,} candidates is "
                    f"estimated at {_fmt_seconds(estimate)} here, over the "
                    f"{_fmt_seconds(time_limit)} limit: give leaders.ids, restrict "
                    "leaders.candidates or use selection: random"
                )
        if progress is not None:
            progress(plan[0], plan[1], phase="leaders")
        return out

    search.run = run_counted
    while lo < hi:  # smallest radius with a cover of M leaders (Eq. 10 ignored)
        mid = (lo + hi) // 2
        if search.run(float(radii[mid]), sizes=False, first=True):
            hi = mid
        else:
            lo = mid + 1
    r0 = lo
    top = len(radii) - 1
    if max_dist is not None:
        top = int(np.searchsorted(radii, max_dist, side="right")) - 1
    if r0 > top:
        raise InfeasibleLeadersError(
            _infeasible_message(n, m, len(pool), low, high, max_dist, float(radii[r0]))
        )
    sizes_bind = low > 1 or (high is not None and high < n)
    best = r0
    if sizes_bind and not search.run(float(radii[r0]), sizes=True, first=True):
        # Gallop up from r0, then bisect, on "a feasible subset of cost <= r exists".
        below, step, at = r0, 1, r0
        while True:
            at = min(at + step, top)
            if search.run(float(radii[at]), sizes=True, first=True):
                break
            if at == top:
                raise InfeasibleLeadersError(
                    _infeasible_message(n, m, len(pool), low, high, max_dist, float(radii[r0]))
                )
            below, step = at, step * 2
        lo, hi = below + 1, at
        while lo < hi:
            mid = (lo + hi) // 2
            if search.run(float(radii[mid]), sizes=True, first=True):
                hi = mid
            else:
                lo = mid + 1
        best = lo
    batches = search.run(float(radii[best]), sizes=True, first=False)
    subsets = np.concatenate([b[0] for b in batches])
    cost = np.concatenate([b[1] for b in batches])
    sizes = np.concatenate([b[2] for b in batches])
    c = cost.min()  # == radii[best]; taking the min keeps this correct regardless
    hits = np.flatnonzero(cost == c)
    subsets, sizes = subsets[hits], sizes[hits]
    first = np.lexsort(subsets.T[::-1])[0]
    return subsets[first], float(c), sizes[first], len(hits), search.evaluated


# --------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------


def select_leaders(
    graph_or_table,
    m: int,
    *,
    min_group_size: int = 1,
    max_group_size: int | None = None,
    max_tree_distance: float | None = None,
    candidates=None,
    method: str = "auto",
    chunk_size: int = 65536,
    progress=None,
    time_limit: float | None = None,
    memory_limit: float | None = None,
) -> LeaderSelection:
    """Choose ``M`` leaders minimizing Eq. (9) under Eq. (10)-(11): Algorithm 3.

    Parameters
    ----------
    graph_or_table : (N, N) scipy.sparse matrix or (N, N) float ndarray
        The initial sensing graph ``A(0)`` (sparse; the table ``T_b`` is computed with
        :func:`shortest_path_table`), or the table itself (dense).
    m : int
        ``M``, the number of leaders, ``1 <= m <= len(candidates)``.
    min_group_size, max_group_size : int, optional
        ``L_m`` and ``U_m`` of Eq. (10); ``|V_m|`` counts the leader (R21).  ``None`` for
        ``max_group_size`` means no upper bound.
    max_tree_distance : float, optional
        ``T_D`` of Eq. (11): every non-leader must be within this shortest-path distance of
        its nearest leader.  ``None`` means unconstrained.
    candidates : sequence of int, optional
        The pool ``V_pl``; all robots by default.  Order does not matter: subsets are
        formed over the sorted pool.
    method : {"auto", "brute_force", "exact", "eccentricity"}
        ``"brute_force"`` is the paper's Algorithm 3; ``"exact"`` a branch-and-bound
        search with the same result; ``"eccentricity"`` (``M = 1``) the graph center from
        Dijkstra rows in chunks, without the ``N x N`` table, with the same result;
        ``"auto"`` takes ``eccentricity`` for ``M = 1``, else brute force when
        ``C(len(candidates), m) <= 200_000``, else ``exact``.
    chunk_size : int
        Most subsets evaluated in one vectorized chunk; also capped so one ``(S, N)`` work
        array stays near 32 MB.
    progress : callable, optional
        ``progress(done, total, phase="leaders")`` while the Dijkstra rows are computed.
    time_limit, memory_limit : float, optional
        Seconds the Dijkstra rows may be estimated to take (from the first row, timed)
        and bytes the ``N x N`` table may take; ``None``: :data:`TIME_LIMIT` and
        :data:`TABLE_MEMORY_LIMIT`.  Beyond them the selection is refused up front.

    Returns
    -------
    LeaderSelection
        The optimum ``D*`` of Eq. (12): minimum cost, first in lexicographic order of
        combinations among ties (R22), grouping by nearest leader with ties to the
        lowest-index leader (R11, R23).

    Raises
    ------
    ScenarioError
        Bad arguments (``m`` out of range, unknown method, bad candidates or table), or
        a selection too large for the time or memory limits (the message says which and
        what to do instead).
    DisconnectedGraphError
        The graph is not connected (the table has ``inf`` entries).
    InfeasibleLeadersError
        No subset satisfies Eq. (10)-(11); the message names the failing constraint.

    References
    ----------
    Sec. IV-D, Eq. (9)-(12), Algorithm 3 of the paper; Sec. IV-B, Eq. (2)-(3);
    SEMANTICS R21, R22, R23.

    Examples
    --------
    A path of five robots with unit spacing: one leader goes in the middle.

    >>> import scipy.sparse as sp
    >>> path = sp.diags([np.ones(4), np.ones(4)], [-1, 1], format="csr")
    >>> sel = select_leaders(path, 1)
    >>> sel.leaders, sel.cost, sel.group_sizes, sel.ties
    ((2,), 2.0, (5,), 1)
    >>> select_leaders(path, 2, method="exact").leaders
    (0, 3)
    """
    start = time.perf_counter()
    if method not in METHODS:
        raise ScenarioError(f"unknown method '{method}'{did_you_mean(method, METHODS)}; "
                            f"choose one of {', '.join(METHODS)}")
    chunk_size = _check_int("chunk_size", chunk_size, 1)
    graph = graph_or_table if sp.issparse(graph_or_table) else None
    if graph is not None:
        _check_graph(graph)
        table = None
        n = graph.shape[0]
    else:
        table = _as_table(graph_or_table)
        n = table.shape[0]
    if candidates is None:
        pool = np.arange(n, dtype=np.intp)
    else:
        pool = np.sort(_leader_array(candidates, n, "candidates"))
    if isinstance(m, bool) or not isinstance(m, numbers.Integral) or not 1 <= m <= len(pool):
        raise ScenarioError(
            f"m (the number of leaders) must be an integer from 1 to the number of "
            f"candidates ({len(pool)}), got m={m!r}"
        )
    m = int(m)
    low = _check_int("min_group_size", min_group_size, 0)
    high = None if max_group_size is None else _check_int("max_group_size", max_group_size, 0)
    if max_tree_distance is not None:
        max_tree_distance = float(max_tree_distance)
        if not max_tree_distance >= 0:
            raise ScenarioError(
                f"max_tree_distance must be a distance >= 0 (or None), got {max_tree_distance}"
            )
    reason = _cheap_infeasibility(n, m, low, high)
    if reason is not None:
        raise InfeasibleLeadersError(reason)
    if method == "auto":
        if m == 1:
            method = "eccentricity"
        else:
            method = "brute_force" if math.comb(len(pool), m) <= AUTO_BRUTE_FORCE_LIMIT else "exact"
    if method == "eccentricity" and m != 1:
        raise ScenarioError(f"method 'eccentricity' chooses one leader (M = 1), not M = {m}")
    limit = TIME_LIMIT if time_limit is None else float(time_limit)
    what = f"Algorithm 3 ({method}) for M = {m}"
    if method == "eccentricity":
        leaders, cost, sizes, ties, evaluated = _eccentricity(
            graph, table, pool, low, high, max_tree_distance, progress, limit,
            what, "give leaders.ids, restrict leaders.candidates or use selection: random",
        )
    else:
        if table is None:
            mem = TABLE_MEMORY_LIMIT if memory_limit is None else float(memory_limit)
            need = 8.0 * n * n
            advice = "give leaders.ids or use selection: random"
            if need > mem:
                raise ScenarioError(
                    f"{what} needs the {n:,} x {n:,} shortest-path table T_b "
                    f"({_fmt_bytes(need)}), more than the {_fmt_bytes(mem)} allowed: {advice}"
                )
            table = np.empty((n, n))
            for at, rows in _dijkstra_rows(graph, np.arange(n, dtype=np.intp),
                                           progress=progress, time_limit=limit, what=what,
                                           advice=advice):
                table[at : at + len(rows)] = rows
        if method == "brute_force":
            found = _brute_force(table, pool, m, low, high, max_tree_distance, chunk_size,
                                 progress)
        else:
            found = _exact(table, pool, m, low, high, max_tree_distance, chunk_size, progress,
                           limit)
        leaders, cost, sizes, ties, evaluated = found
    return LeaderSelection(
        leaders=tuple(int(x) for x in leaders),
        cost=float(cost),
        group_sizes=tuple(int(x) for x in sizes),
        ties=int(ties),
        evaluated=int(evaluated),
        method=method,
        seconds=time.perf_counter() - start,
    )


def center_leaders(positions, m: int, seed=0, iterations: int = 10) -> np.ndarray:
    """``M`` leaders near the centres of ``M`` compact clusters (issue 12, large swarms).

    A cheap stand-in for Eq. (9) where the exact search cannot run (its ``N x N`` table
    is 80 GB at ``N = 10^5``): ``iterations`` Lloyd (k-means) steps on the positions from
    ``M`` robots drawn with ``seed``, then the robot nearest each centre (distinct robots;
    a centre whose nearest robot is taken gets the nearest free one).  Euclidean, not
    graph, distances; no optimality claim -- groups come out compact, so Algorithm 2's
    trees are short.  Vectorized (a k-d tree on the centres), ``O(N M)`` memory never.

    Parameters
    ----------
    positions : (N, 2) float array
    m : int
        Number of leaders, ``1 <= M <= N``.
    seed : int or numpy Generator
    iterations : int

    Returns
    -------
    (M,) int array
        Leader robots, sorted by cluster index.

    Examples
    --------
    >>> q = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [5.0, 5.0], [5.1, 5.0]])
    >>> sorted(center_leaders(q, 2).tolist())
    [1, 3]
    """
    from scipy.spatial import cKDTree

    q = np.asarray(positions, dtype=float)
    n = q.shape[0]
    m = _check_int("m", m, 1)
    if m > n:
        raise ScenarioError(f"cannot choose {m} leaders among {n} robots")
    rng = np.random.default_rng(seed)
    centres = q[np.sort(rng.choice(n, m, replace=False))].copy()
    for _ in range(iterations):  # a loop over Lloyd iterations, not robots
        _, cell = cKDTree(centres).query(q)
        counts = np.bincount(cell, minlength=m)
        sums = np.stack([np.bincount(cell, q[:, k], minlength=m) for k in (0, 1)], axis=1)
        keep = counts > 0
        centres[keep] = sums[keep] / counts[keep, None]
    tree = cKDTree(q)
    k = min(n, m + 1)
    _, near = tree.query(centres, k=k)
    near = np.asarray(near).reshape(m, k)
    out = np.full(m, -1, dtype=np.intp)
    taken = np.zeros(n, dtype=bool)
    for c in range(m):  # a loop over the M centres
        free = near[c][~taken[near[c]]]
        pick = int(free[0]) if free.size else int(np.flatnonzero(~taken)[0])
        out[c] = pick
        taken[pick] = True
    return out
