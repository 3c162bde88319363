import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rendezvous.graph import (
    connected_components,
    disk_edges,
    disk_graph,
    from_networkx,
    hop_diameter,
    is_connected,
    neighbors,
    to_networkx,
)


def test_three_robots_on_a_line():
    q = np.array([[0.0, 0.0], [0.6, 0.0], [1.2, 0.0]])
    g = disk_graph(q, 0.8)
    assert np.allclose(g.toarray(), [[0, 0.6, 0], [0.6, 0, 0.6], [0, 0.6, 0]])
    assert is_connected(g)
    assert hop_diameter(g) == 2
    assert neighbors(g, 1).tolist() == [0, 2]


def test_range_is_inclusive_and_graph_symmetric():
    q = np.array([[0.0, 0.0], [0.8, 0.0], [1.7, 0.0]])
    g = disk_graph(q, 0.8)
    assert g[0, 1] == pytest.approx(0.8)
    assert (g != g.T).nnz == 0
    n, labels = connected_components(g)
    assert n == 2 and labels[0] == labels[1] != labels[2]
    assert not is_connected(g)
    assert hop_diameter(g) == -1


def test_triangle_is_complete():
    q = np.array([[0.0, 0.0], [0.5, 0.0], [0.25, 0.4]])
    assert hop_diameter(disk_graph(q, 0.8)) == 1


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 40), st.integers(0, 10_000), st.floats(0.2, 1.5))
def test_matches_networkx_geometric_edges(n, seed, r):
    q = np.random.default_rng(seed).uniform(0, 3, (n, 2))
    g = nx.Graph()
    for i in range(n):
        g.add_node(i, pos=tuple(q[i]))
    expected = {tuple(sorted(e)) for e in nx.geometric_edges(g, r)}
    got = {tuple(e) for e in disk_edges(q, r).tolist()}
    assert got == expected


def test_networkx_round_trip():
    q = np.random.default_rng(1).uniform(0, 2, (15, 2))
    g = disk_graph(q, 0.8)
    G = to_networkx(g, q)
    assert G.number_of_edges() == g.nnz // 2
    back = from_networkx(G)
    assert np.allclose(back.toarray(), g.toarray())
    assert G.nodes[3]["pos"] == pytest.approx(tuple(q[3]))
