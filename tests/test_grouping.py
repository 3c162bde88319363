import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.sparse import csgraph

from rendezvous.deployment import random_connected
from rendezvous.errors import DisconnectedGraphError, ScenarioError
from rendezvous.graph import disk_graph, to_networkx
from rendezvous.grouping import (
    build_forest,
    children_lists,
    nearest_leader,
    regenerate_forest,
)

LINE = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [2.0, 0.0]])


def test_path_two_leaders():
    g = disk_graph(LINE, 0.6)
    f = build_forest(g, [0, 4])
    assert f.root.tolist() == [0, 0, 0, 4, 4]  # robot 2 is tied: first leader wins (R11)
    assert f.parent.tolist() == [-1, 0, 1, 4, -1]
    assert f.distance == pytest.approx([0, 0.5, 1.0, 0.5, 0])
    assert f.group_sizes().tolist() == [3, 2]
    assert f.depth().tolist() == [0, 1, 2, 1, 0]
    f2 = build_forest(g, [4, 0])  # the tie follows the given order
    assert f2.root[2] == 4


def test_star_tree():
    q = np.array([[0, 0], [0.5, 0], [-0.5, 0], [0, 0.5], [0, -0.5]], dtype=float)
    f = build_forest(disk_graph(q, 0.6), [0])
    assert f.parent.tolist() == [-1, 0, 0, 0, 0]
    assert [c.tolist() for c in children_lists(f.parent)] == [[1, 2, 3, 4], [], [], [], []]


def test_errors():
    g = disk_graph(LINE, 0.6)
    with pytest.raises(ScenarioError, match="leader 7 does not exist"):
        build_forest(g, [7])
    with pytest.raises(ScenarioError, match="repeated"):
        build_forest(g, [1, 1])
    with pytest.raises(DisconnectedGraphError):
        build_forest(disk_graph(LINE, 0.4), [0])


def _random_case(seed, n, m):
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / 3.3)
    q = random_connected(n, (0, side), (0, side), 0.8, rng)
    leaders = rng.choice(n, m, replace=False)
    return q, disk_graph(q, 0.8), leaders


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(4, 40), st.integers(1, 4))
def test_forest_properties(seed, n, m):
    q, g, leaders = _random_case(seed, n, m)
    f = build_forest(g, leaders)
    # groups partition the robots; each leader is its own root
    assert set(f.root.tolist()) <= set(leaders.tolist())
    assert f.group_sizes().sum() == n
    assert (f.root[leaders] == leaders).all()
    # every parent lies in its child's group and is a graph neighbour
    kids = np.flatnonzero(f.parent >= 0)
    assert (f.root[f.parent[kids]] == f.root[kids]).all()
    dense = g.toarray()
    assert (dense[kids, f.parent[kids]] > 0).all()
    # tree distance = graph distance to the nearest leader (Eq. 2)
    d = csgraph.dijkstra(g, indices=leaders).min(axis=0)
    assert np.allclose(f.distance, d)
    tree_len = f.distance[f.parent[kids]] + dense[kids, f.parent[kids]]
    assert np.allclose(tree_len, f.distance[kids])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.integers(4, 30), st.integers(1, 4))
def test_grouping_matches_networkx_voronoi_cells(seed, n, m):
    q, g, leaders = _random_case(seed, n, m)
    root, _ = nearest_leader(g, leaders)
    cells = nx.voronoi_cells(to_networkx(g), set(leaders.tolist()), weight="weight")
    for leader, members in cells.items():
        if leader == "unreachable":
            assert not members
            continue
        # networkx breaks exact ties arbitrarily; random positions have none
        assert set(np.flatnonzero(root == leader).tolist()) == set(members)


def test_regeneration_regroups_cut_off_robots_and_reports_orphans():
    # 0 - 1 - 2 - 3 - 4 on a line, leaders 0 and 4; robot 1 drops out
    g = disk_graph(LINE, 0.6)
    f = build_forest(g, [0, 4])
    active = np.ones(5, dtype=bool)
    active[1] = False
    r = regenerate_forest(g, f.leaders, f.root, active)
    assert r.root.tolist() == [0, -1, 4, 4, 4]  # robot 2 re-grouped to leader 4 (R18)
    assert r.parent.tolist() == [-1, -1, 3, 4, -1]
    # with only leader 0, robots 2-4 become orphans
    f0 = build_forest(g, [0])
    r0 = regenerate_forest(g, f0.leaders, f0.root, active)
    assert r0.orphans.tolist() == [1, 2, 3, 4]


def test_one_nearest_leader_for_graphs_and_tables():
    import rendezvous.leaders as leaders_mod
    from rendezvous.leaders import shortest_path_table

    assert leaders_mod.nearest_leader is nearest_leader  # one implementation of Eq. (2)
    rng = np.random.default_rng(3)
    q = rng.uniform(0, 3, size=(60, 2))
    g = disk_graph(q, 0.9)
    t = shortest_path_table(g)
    for lead in ([5], [7, 2, 40], [0, 59, 30, 12]):
        r1, d1 = nearest_leader(g, lead)
        r2, d2 = nearest_leader(t, lead)
        assert np.array_equal(r1, r2) and np.array_equal(d1, d2)
    # unreachable robots have no leader in both forms
    g2 = disk_graph(np.array([[0.0, 0], [0.5, 0], [3.0, 0]]), 0.6)
    for form in (g2, shortest_path_table(g2)):
        root, dist = nearest_leader(form, [0])
        assert root.tolist() == [0, 0, -1] and dist[2] == np.inf


def test_nearest_leader_refuses_bad_leaders():
    g = disk_graph(np.array([[0.0, 0], [0.5, 0]]), 0.6)
    with pytest.raises(ScenarioError, match="leader 5 does not exist"):
        nearest_leader(g, [5])
    with pytest.raises(ScenarioError, match="repeated"):
        nearest_leader(g.toarray(), [1, 1])
    with pytest.raises(ScenarioError, match="at least one leader"):
        nearest_leader(g, [])
    with pytest.raises(ScenarioError, match="square"):
        nearest_leader(np.zeros((2, 3)), [0])
