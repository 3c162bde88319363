"""Algorithm 1's lossless summary at an engine's reset, from one hop-distance table.

Without message loss every figure of :meth:`GraphBuildResult.to_dict
<rendezvous.distributed.GraphBuildResult.to_dict>` is a function of the hop distances
(:func:`rendezvous.distributed.build_global_graph`, Notes): ``complete_round[i]`` is the
largest ``min(d(i, u), d(i, v))`` over the edges ``(u, v)`` of ``i``'s component,
``rounds_to_complete`` its maximum, ``rounds_to_detect`` one more quiet round (R20),
``messages = sum_i deg(i) (complete_round[i] + 1)`` over robots with neighbours and
``edge_records = sum_i deg(i) E_i``.  For the few tens of robots of a Monte-Carlo trial one
:func:`scipy.sparse.csgraph.shortest_path` call gives them all, several times faster than
simulating the message rounds; larger graphs go to the simulation.  The dicts are equal
(tests/test_batch_speed_paths.py).

References
----------
Sec. IV-A and Algorithm 1 of the paper; SEMANTICS R20.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

#: Largest ``N`` summarized from the dense ``N x N`` hop table (else the simulation runs).
DENSE_LIMIT = 512


def lossless_summary(graph) -> dict | None:
    """``build_global_graph(graph).to_dict()`` without ``seed``, or ``None`` if too large.

    Parameters
    ----------
    graph : (N, N) scipy.sparse matrix
        The engine's symmetric sensing graph (valid: no self-loops, finite weights >= 0;
        an explicitly stored entry is an edge, as in :func:`build_global_graph`).

    Returns
    -------
    dict or None
        The same keys, values and order as the simulated summary, or ``None`` when
        ``N > DENSE_LIMIT`` (the caller then runs :func:`build_global_graph`).
    """
    n = graph.shape[0]
    if n == 0 or n > DENSE_LIMIT:
        return None
    g = sp.csr_matrix(graph, dtype=np.float64, copy=True)
    g.sum_duplicates()
    indptr, cols = g.indptr, g.indices
    deg = np.diff(indptr).astype(np.int64)
    rows = np.repeat(np.arange(n), deg)
    hops = sp.csr_matrix((np.ones(cols.size), cols, indptr), shape=(n, n))
    n_comp, component = csgraph.connected_components(hops, directed=False)
    d = csgraph.shortest_path(hops, directed=False, unweighted=True)
    upper = rows < cols  # each undirected edge once
    u, v = rows[upper], cols[upper]
    n_edges = int(u.size)
    if n_edges:
        near = np.minimum(d[:, u], d[:, v])  # (N, E); inf for edges of other components
        near[~np.isfinite(near)] = -1
        complete = np.maximum(near.max(axis=1), 0).astype(np.int64)
    else:
        complete = np.zeros(n, dtype=np.int64)
    finite = np.isfinite(d)
    hop_diameter = int(d[finite].max()) if finite.any() else 0
    comp_edges = np.bincount(component[u], minlength=n_comp)
    has = deg > 0
    rounds = int(complete.max())
    return {
        "n_robots": int(n),
        "n_edges": n_edges,
        "n_components": int(n_comp),
        "hop_diameter": hop_diameter,
        "rounds_to_complete": rounds,
        "rounds_to_detect": rounds + 1,
        "messages": int((deg[has] * (complete[has] + 1)).sum()),
        "edge_records": int((deg * comp_edges[component]).sum()),
        "retransmissions": 0,
        "retransmitted_records": 0,
        "dropped_messages": 0,
        "loss_probability": 0.0,
    }
