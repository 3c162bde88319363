"""Issue 12 item 2: the tree-first (incremental) Theorem 2 check is exact, and the
large-N paths (deployment, Algorithm 1 figures without the knowledge matrix, leaders,
the scale pipeline) at small N."""

import numpy as np
import pytest

import rendezvous as rv
from rendezvous.controllers import Circumcenter, Consensus, Hierarchical
from rendezvous.deployment import random_connected
from rendezvous.graph import disk_graph
from rendezvous.grouping import build_forest
from rendezvous.metrics import (
    LiveConnectivity,
    _steps_to_check,
    connectivity_at,
    group_connectivity_segments,
    group_connectivity_tree,
    parent_history,
    tree_certificate,
)
from rendezvous.obstacles import Obstacles
from rendezvous.scenarios import load_scenario
from rendezvous.sim import Simulation

from conftest import PAPER

WALL = Obstacles([[[0.1, -0.05], [0.2, -0.05], [0.2, 0.6], [0.1, 0.6]]])


def _full_and_tree(sim):
    """Run ``sim`` (full record) and return the full check and the tree-first check."""
    sim.run()
    log = sim.log
    k = log.steps
    traj = log.trajectory[: k + 1]
    hist = parent_history(log.initial_parent, log.regen_log, log.handovers, k)
    assert np.array_equal(hist, sim.parent_history())
    full = group_connectivity_segments(traj, log.membership, log.sensing_range, log.obstacles)
    tree = group_connectivity_tree(traj, hist, log.membership, log.sensing_range,
                                   log.obstacles)
    k0, root, leaders = log.membership[0]
    k1 = log.membership[1][0] if len(log.membership) > 1 else k + 1
    uncertified = _steps_to_check(traj[k0:k1], hist[k0:k1], root, leaders,
                                  log.sensing_range, log.obstacles).size
    return full, tree, uncertified


CONTROLLERS = {
    "hierarchical": lambda: Hierarchical(0.4),
    "consensus": lambda: Consensus(),
    "circumcenter": lambda: Circumcenter(),
}


@pytest.mark.parametrize("obstacles", [None, WALL], ids=["open", "wall"])
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_tree_first_check_equals_full_check_on_random_runs(name, obstacles):
    broken = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        n = 8 + seed
        q = random_connected(n, (-1, 1), (-1, 1), 0.8, rng, min_separation=0.15,
                             obstacles=obstacles)
        g = disk_graph(q, 0.8, obstacles)
        leaders = [0] if seed % 2 else [0, n - 1]
        forest = build_forest(g, leaders)
        sim = Simulation(q, forest, CONTROLLERS[name](), k_max=400, obstacles=obstacles,
                         **PAPER)
        full, tree, uncertified = _full_and_tree(sim)
        assert np.array_equal(full, tree)
        broken += uncertified
    if name == "consensus":
        assert broken > 0  # consensus stretches parent links: the full count ran


@pytest.mark.parametrize("preset", ["scenario3", "scenario5", "scenario2_m3"])
def test_tree_first_check_equals_full_check_on_presets(preset):
    st = rv.setup(preset, seed=2)
    full, tree, _ = _full_and_tree(st.simulation())
    assert np.array_equal(full, tree)


def test_scenario5_consensus_breaks_links_and_checks_stay_equal():
    sc = load_scenario("scenario5", {"controller": {"name": "consensus"}, "k_max": 600})
    full, tree, uncertified = _full_and_tree(rv.setup(sc, seed=1).simulation())
    assert uncertified > 0 and not full.all()
    assert np.array_equal(full, tree)


@pytest.mark.parametrize("preset", ["scenario3", "scenario5"])
def test_live_check_equals_post_run_check(preset):
    full = rv.run(preset, seed=4)
    summ = rv.run(load_scenario(preset, {"output.record": "summary"}), seed=4)
    assert summ.trajectory is None
    assert np.array_equal(summ.group_connected, full.group_connected)


def test_live_check_runs_full_count_only_where_a_link_is_long():
    q = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.5, 0.4]])
    root = np.zeros(4, dtype=np.intp)
    live = LiveConnectivity(0.8)
    parent = np.array([-1, 0, 1, 1])
    assert live.check(q, parent, root, np.array([0])).tolist() == [True]
    assert live.full_checks == 0
    # robot 2 hangs on a long link to 0 but is linked to 1: the full count says connected
    parent = np.array([-1, 0, 0, 1])
    assert live.check(q, parent, root, np.array([0])).tolist() == [True]
    assert live.full_checks == 1
    far = q.copy()
    far[2] = [2.0, 0.0]
    assert live.check(far, parent, root, np.array([0])).tolist() == [False]


def test_certificate_refuses_cycles_foreign_parents_and_links_at_the_range():
    q = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0]])
    leaders = np.array([0])
    root = np.zeros(4, dtype=np.intp)
    assert tree_certificate(q, [-1, 0, 1, 2], root, leaders, 0.8).tolist() == [True]
    # 2 and 3 point at each other: no chain reaches the leader
    assert tree_certificate(q, [-1, 0, 3, 2], root, leaders, 0.8).tolist() == [False]
    # 3's parent belongs to another group
    root2 = np.array([0, 0, 2, 0])
    assert tree_certificate(q, [-1, 0, -1, 2], root2, np.array([0, 2]), 0.8).tolist() == [
        False, True]
    # a link of exactly S_R is left to the full check (which links it)
    assert tree_certificate(q, [-1, 0, 1, 2], root, leaders, 0.5).tolist() == [False]
    assert connectivity_at(q, root, leaders, 0.5).tolist() == [True]
    # a wall between 1 and 2
    wall = Obstacles([[[0.7, -1], [0.8, -1], [0.8, 1], [0.7, 1]]])
    assert tree_certificate(q, [-1, 0, 1, 2], root, leaders, 0.8, wall).tolist() == [False]


@pytest.mark.parametrize("obstacles", [None, WALL], ids=["open", "wall"])
def test_tree_check_equals_full_check_on_random_trees_and_motion(obstacles):
    """Random forests (with cycles and foreign parents) on random walks: every step."""
    rng = np.random.default_rng(7)
    for trial in range(20):
        n = int(rng.integers(5, 30))
        k = 30
        q0 = rng.uniform(-1, 1, (n, 2))
        traj = q0 + np.cumsum(rng.normal(0, 0.03, (k, n, 2)), axis=0)
        traj[::3] = traj[1::3][: traj[::3].shape[0]] if trial % 2 else traj[::3]
        m = int(rng.integers(1, 4))
        leaders = rng.choice(n, m, replace=False)
        root = leaders[rng.integers(0, m, n)]
        root[leaders] = leaders
        if trial % 3 == 0:
            root[rng.integers(0, n)] = -1
            root[leaders] = leaders
        parents = np.empty((k, n), dtype=np.intp)
        for t in range(k):  # a test's loop over time
            same = [np.flatnonzero(root == root[i]) if root[i] >= 0 else [i] for i in range(n)]
            parents[t] = [rng.choice(s) if rng.random() < 0.9 else rng.integers(0, n)
                          for s in same]
            parents[t, leaders] = -1
            parents[t, root < 0] = -1
        segments = [(0, root, leaders)]
        full = group_connectivity_segments(traj, segments, 0.8, obstacles)
        tree = group_connectivity_tree(traj, parents, segments, 0.8, obstacles)
        assert np.array_equal(full, tree)
        for t in range(0, k, 7):  # the live check, step by step
            live = LiveConnectivity(0.8, obstacles)
            got = live.check(traj[t], parents[t], root, leaders)
            assert np.array_equal(got, connectivity_at(traj[t], root, leaders, 0.8, obstacles))


def test_tree_check_on_a_hierarchical_run_needs_no_full_count():
    st = rv.setup("scenario2_m3", seed=0)
    sim = st.simulation()
    sim.run()
    log = sim.log
    hist = sim.parent_history()
    need = _steps_to_check(log.trajectory[: log.steps + 1], hist, log.initial_root,
                           log.leaders, log.sensing_range, None)
    assert need.size == 0  # Theorem 2: every parent link stays an edge
