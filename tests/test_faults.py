"""Faults (R16-R18): cut vertices and orphans, reconnection, metrics over active robots,
leader faults, and convergence after any single non-leader fault (property test)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import rendezvous as rv
from rendezvous.deployment import random_connected
from rendezvous.errors import ScenarioError
from rendezvous.graph import disk_graph, is_connected
from rendezvous.metrics import lyapunov

from conftest import tiny_scenario

# 0 is the leader; 1 is a cut vertex between {0, 4} and {2, 3}
PATH = [[0, 0], [0.5, 0], [1.0, 0], [1.5, 0], [-0.5, 0]]


def scen(events, positions=PATH, **kw):
    data = tiny_scenario(**{"robots.deployment.positions": positions, **kw})
    data["events"] = events
    return data


def test_fault_on_a_cut_vertex_leaves_orphans():
    r = rv.run(scen([{"t": 20, "kind": "comm_fault", "robot": 1}]))
    d = r.to_dict()
    assert d["regenerations"][0]["orphans"] == [2, 3]
    assert d["orphans"] == [2, 3] and d["final_orphans"] == [2, 3]
    # orphans stand still from the fault on and are not counted
    assert np.array_equal(r.trajectory[-1, [2, 3]], r.trajectory[20, [2, 3]])
    assert r.counted.tolist() == [False, False, False, False, True]
    assert r.converged and np.linalg.norm(r.final_positions[4]) <= r.merge_radius


def test_reconnection_with_no_neighbour_in_reach_is_an_orphan():
    q = [[0, 0], [0.5, 0], [1.0, 0], [1.7, 0]]
    ev = [{"t": 0, "kind": "comm_fault", "robot": 3, "label": "c"},
          {"t": 500, "kind": "reconnect", "robot_of": "c"}]
    r = rv.run(scen(ev, positions=q, **{"arena.x": [-1.5, 2.0]}))  # robot 3 in the arena
    last = r.regenerations[-1]
    assert last["step"] == 501 and last["orphans"] == [3]
    assert r.final_orphans == [3] and r.disconnected == []
    assert np.array_equal(r.final_positions[3], q[3])
    assert r.converged and r.k_stop >= 501


def test_reconnection_rejoins_and_converges():
    ev = [{"t": 30, "kind": "comm_fault", "robot": 3, "label": "c"},
          {"t": 60, "kind": "reconnect", "robot_of": "c"}]
    r = rv.run(scen(ev))
    assert r.orphans == [] and r.converged
    assert np.linalg.norm(r.final_positions[3] - r.final_positions[0]) <= r.merge_radius


def test_mobility_faulty_robot_is_never_counted_in_the_stop():
    r = rv.run(scen([{"t": 10, "kind": "mobility_fault", "robot": 4}]))
    assert r.converged and r.mobility_faulty == [4] and not r.counted[4]
    # it wandered off: far from the leader at the stop, and it kept moving
    assert np.linalg.norm(r.final_positions[4]) > r.merge_radius
    assert np.linalg.norm(r.trajectory[-1, 4] - r.trajectory[11, 4]) > 0
    # L after the fault is over the other robots only
    assert np.allclose(r.lyapunov[11:], lyapunov(r.trajectory[11:], r.root, r.counted))
    # D_sum counts robot 4 only up to the fault (R16)
    steps = np.linalg.norm(np.diff(r.trajectory, axis=0), axis=2)
    want = steps[:, [1, 2, 3]].sum() + steps[:10, 4].sum()
    assert r.d_sum == pytest.approx(want, rel=1e-9)
    # the wandering robot stays inside the arena (R16)
    assert (np.abs(r.trajectory[:, 4]) <= 1.5 + 1e-9).all()


@pytest.mark.parametrize("policy", ["elect", "merge"])
def test_leader_fault_policies_still_converge(policy):
    data = rv.load_scenario("scenario2_m2").resolved()
    data["faults"] = {"leader_policy": policy}
    st0 = rv.setup(data, seed=0)
    lead = int(st0.forest.leaders[0])
    data["events"] = [{"t": 40, "kind": "comm_fault", "robot": lead}]
    r = rv.run(data, seed=0)
    (change,) = r.leader_changes
    assert change["old_leader"] == lead and change["policy"] == policy
    if policy == "elect":
        assert change["new_leader"] in r.groups[0]
        assert r.final_leaders[0] == change["new_leader"]
    else:
        assert change["new_leader"] is None and r.final_leaders[0] == -1
    assert r.converged and r.final_orphans == []
    d = np.linalg.norm(r.final_positions - r.final_positions[np.maximum(r.final_root, 0)], axis=1)
    assert (d[r.counted] <= r.merge_radius).all()


def test_leader_fault_refused_by_default():
    data = rv.load_scenario("scenario2_m2").resolved()
    lead = int(rv.setup(data, seed=0).forest.leaders[1])
    data["events"] = [{"t": 40, "kind": "mobility_fault", "robot": lead}]
    with pytest.raises(ScenarioError, match=f"robot {lead} is a leader"):
        rv.setup(data, seed=0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n=st.integers(6, 10), kind=st.sampled_from(
    ["mobility_fault", "comm_fault"]), pick=st.integers(0, 10_000))
def test_every_robot_converges_after_any_single_non_leader_fault(seed, n, kind, pick):
    rng = np.random.default_rng(seed)
    q = random_connected(n, (-1, 1), (-1, 1), 0.8, rng, min_separation=0.15)
    # the fault acts at step 1 on A(0); keep deployments that stay connected without it
    keep = [u for u in range(1, n)
            if is_connected(disk_graph(np.delete(q, u, axis=0), 0.8))]
    if not keep:
        return
    robot = keep[pick % len(keep)]
    data = scen([{"t": 0, "kind": kind, "robot": robot}], positions=q.tolist(), k_max=4000)
    data["arena"] = {"x": [-1, 1], "y": [-1, 1]}
    r = rv.run(data)
    assert r.converged and r.final_orphans == []
    others = [u for u in range(1, n) if u != robot]
    assert r.counted[others].all() and not r.counted[robot]
    d = np.linalg.norm(r.final_positions[others] - r.final_positions[0], axis=1)
    assert (d <= r.merge_radius).all()


def test_summary_recording_measures_connectivity_through_regenerations():
    import rendezvous as rv
    from rendezvous.scenarios import load_scenario

    full = rv.run("scenario3", seed=3)
    summ = rv.run(load_scenario("scenario3", {"output.record": "summary"}), seed=3)
    assert summ.trajectory is None
    assert np.array_equal(summ.group_connected, full.group_connected)
    assert summ.to_dict()["group_graph_connected_every_step"] == \
        full.to_dict()["group_graph_connected_every_step"]


def test_connectivity_diagnostic_can_be_switched_off():
    import rendezvous as rv
    from rendezvous.scenarios import load_scenario

    r = rv.run(load_scenario("scenario2_m2", {"output.connectivity": "off"}), seed=0)
    assert r.group_connected is None
    assert r.to_dict()["group_graph_connected_every_step"] is None
    assert r.k_stop == rv.run("scenario2_m2", seed=0).k_stop


@pytest.mark.parametrize("policy", ["merge", "elect"])
def test_losing_every_leader_leaves_orphans_not_an_error(policy):
    # the only leader fails: with merge there is no group to join, with elect its group
    # elects one (a group is left); before the fix, merge stopped the run with
    # "at least one leader is needed" (a ValueError from argmin before that)
    data = tiny_scenario(k_max=3000, **{"faults.leader_policy": policy})
    data["events"] = [{"t": 10, "kind": "comm_fault", "robot": 0, "label": "L"},
                      {"t": 50, "kind": "reconnect", "robot_of": "L"}]
    r = rv.run(data)
    assert r.leader_changes[0]["old_leader"] == 0
    if policy == "merge":
        assert r.final_leaders == [-1] and r.leader_changes[0]["new_leader"] is None
        assert sorted(r.final_orphans) == [0, 1, 2, 3]  # the old leader comes back leaderless
        assert r.counted_robots == 0 and r.converged and r.k_stop == 51  # nothing left to gather
        assert np.array_equal(r.trajectory[r.steps, 1:], r.trajectory[11, 1:])  # orphans stand still
    else:
        new = r.leader_changes[0]["new_leader"]
        assert new in (1, 2, 3) and r.final_leaders == [new] and r.converged
