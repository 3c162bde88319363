"""The robot agent (issue 10 items 1-2): messages, Algorithm 1 by flooding, each agent's
own place in the forest, Algorithm 2 from its own sensing, the runtime's refusals."""

import numpy as np
import pytest

from rendezvous.agent import AgentParams, RobotAgent, Sensing
from rendezvous.agent.messages import (BROADCAST, EdgeDelta, HandOver, Membership, Status,
                                       Topology, decode, encode, size_of)
from rendezvous.agent.runtime import agent_simulation, run_agents
from rendezvous.api import setup
from rendezvous.distributed import build_global_graph
from rendezvous.errors import ScenarioError


@pytest.mark.parametrize("msg,size", [
    (EdgeDelta(3, BROADCAST, 2, ((0, 3, 0.5), (3, 7, 0.25))), 17 + 32),
    (EdgeDelta(3, BROADCAST, 0, ()), 17),
    (Status(1, 4, 12, 0, Status.CHILDREN_WITHIN_SSR), 18),
    (HandOver(5, 2, 40, 2, 0), 21),
    (Membership(9, BROADCAST, 7, 4, 12), 21),
    (Topology(9, BROADCAST, 26, Topology.LINK_DOWN, 3, 15), 22),
])
def test_messages_round_trip_with_documented_sizes(msg, size):
    data = encode(msg)
    assert len(data) == size == size_of(msg)
    assert decode(data) == msg


def _started(name, seed=0):
    s = setup(name, seed)
    sim, tr = agent_simulation(s)
    sim.step()  # step 1 runs Algorithm 1 on A(0) first
    return s, sim, tr


@pytest.mark.parametrize("name", ["scenario1_n10", "scenario2_m2"])
def test_every_agent_learns_the_graph_and_its_place(name):
    s, sim, tr = _started(name)
    ref = build_global_graph(s.graph)
    g0 = s.graph
    for a in tr.agents:
        g = a.learnt_graph()
        # the same graph, bit for bit (weights, order): the same Dijkstra ties (R11)
        np.testing.assert_array_equal(g.indptr, g0.indptr)
        np.testing.assert_array_equal(g.indices, g0.indices)
        np.testing.assert_array_equal(g.data, g0.data)
        assert a.a1_complete_round == ref.complete_round[a.robot_id]
        # leaders by Algorithm 3 run by the agent itself, the same everywhere
        np.testing.assert_array_equal(a.leaders, s.forest.leaders)
        i = a.robot_id
        assert a.root == s.forest.root[i]
        assert a.is_leader == (i in s.forest.leaders)
    assert tr.algorithm1_rounds == ref.rounds_to_detect
    # Algorithm 1's records: one broadcast per robot per non-quiet round
    assert tr.counts["EdgeDelta"] == sum(a.a1_complete_round + 1 for a in tr.agents)


def test_initial_tree_is_the_library_forest():
    s = setup("scenario2_m2", 0)
    sim, tr = agent_simulation(s)
    # step 1's Algorithm 1 without the control: the agents' places before any hand-over
    from rendezvous.controllers.base import Observation

    sim.sensor.update(sim.q)
    obs = Observation(1, sim.sensor, sim.parent, sim.root, sim.active, sim.is_leader)
    tr._sense(obs)
    tr._algorithm1(1)
    parent = np.array([a.parent for a in tr.agents])
    np.testing.assert_array_equal(parent, s.forest.parent)
    for a in tr.agents:
        np.testing.assert_array_equal(sorted(a.children),
                                      np.flatnonzero(s.forest.parent == a.robot_id))
        gp = s.forest.parent[a.parent] if a.parent >= 0 else -1
        assert a.grandparent == gp


def _agent(i, parent, grandparent, children=()):
    p = AgentParams(n_robots=4, safe_range=0.4, gain=1.0, mode="proportional", dt=0.033,
                    max_speed=0.1, handover_radius=0.1)
    a = RobotAgent(i, p, leader_rule=None)
    a.parent, a.children = parent, set(children)
    if parent >= 0:
        a.parent_of[parent] = grandparent
    return a


def _sense(a, k, pos, me):
    ids = np.array([j for j in range(len(pos)) if j != me])
    rel = np.array([pos[j] - pos[me] for j in ids])
    a.sense(Sensing(k, ids, rel, np.empty(0, dtype=int)))


def test_handover_within_eps_to_the_grandparent_and_notices():
    pos = np.array([[0.0, 0.0], [0.3, 0.0], [0.35, 0.0]])  # 0 root, 1 <- 2
    a = _agent(2, parent=1, grandparent=0)
    _sense(a, 5, pos, 2)
    v, out = a.control(5)
    np.testing.assert_allclose(v, [-0.05, 0.0])  # Eq. 4 toward the parent
    assert a.parent == 0
    ho = [m for m in out if isinstance(m, HandOver)]
    assert {m.to for m in ho} == {1, 0}
    assert all((m.old_parent, m.new_parent) == (1, 0) for m in ho)
    # its status, to every robot: its parent in T(6)
    st = [m for m in out if isinstance(m, Status)]
    assert len(st) == 1 and st[0].to == BROADCAST and st[0].parent == 0 and st[0].step == 5
    # the old parent drops the child, the new one adopts it
    p1, p0 = _agent(1, 0, -1, children=[2]), _agent(0, -1, -1, children=[1])
    p1.receive(out)
    p0.receive(out)
    assert p1.children == set() and p0.children == {1, 2}
    # the new parent's status (a root: parent -1) is the child's new grandparent
    _sense(p0, 5, pos, 0)
    _, out0 = p0.control(5)
    a.receive(out0)
    assert a.grandparent == -1 and a.last_heard[0] == 5


def test_no_handover_past_a_root_and_blocking():
    pos = np.array([[0.0, 0.0], [0.05, 0.0], [0.6, 0.0]])
    a = _agent(1, parent=0, grandparent=-1)
    _sense(a, 1, pos, 1)
    v, out = a.control(1)
    assert [type(m) for m in out] == [Status] and a.parent == 0 and v[0] < 0  # R9
    b = _agent(1, parent=0, grandparent=-1, children=[2])  # child 0.55 > SSR away
    _sense(b, 1, pos, 1)
    v, out = b.control(1)
    assert np.all(v == 0) and [type(m) for m in out] == [Status]  # R8: blocked
    assert out[0].flags == 0 and out[0].parent == 0
    # an unknown grandparent (its parent's status not heard): no hand-over
    c = _agent(2, parent=1, grandparent=0)
    del c.parent_of[1]
    _sense(c, 5, np.array([[0.0, 0.0], [0.3, 0.0], [0.35, 0.0]]), 2)
    _, out = c.control(5)
    assert c.parent == 1 and [type(m) for m in out] == [Status]


def test_runtime_deterministic_and_counts():
    r1, s1 = run_agents("scenario1_n10", 1)
    r2, s2 = run_agents("scenario1_n10", 1)
    np.testing.assert_array_equal(r1.trajectory, r2.trajectory)
    assert s1["messages"] == s2["messages"] and s1["bytes"] == s2["bytes"]
    k, n = r1.steps, 10
    assert s1["messages"]["Status"] == n * k  # one per robot per step (the heartbeat)
    assert s1["bytes"]["Status"] == 18 * n * k
    assert s1["messages"]["HandOver"] % 2 == 0
    assert set(s1["messages"]) == {"EdgeDelta", "Status", "HandOver"}


def _with(name, **changes):
    from rendezvous.scenarios import load_scenario

    d = load_scenario(name).resolved()
    d.update(changes)
    return d


@pytest.mark.parametrize("scenario,what", [
    ("scenario4_t1", "herding_start events"),
    (_with("scenario3", faults={"leader_policy": "elect"}), "leader faults"),
    (_with("scenario1_n10", controller={"name": "consensus"}), "hierarchical"),
])
def test_runtime_refuses_what_it_does_not_implement(scenario, what):
    s = setup(scenario, 0)
    with pytest.raises(ScenarioError, match=what):
        agent_simulation(s)


def test_scenario3_faulty_robots_announce_and_stop():
    """Scenario 3: the faulty robots' last messages are their notices; the world moves
    them (a wanderer, R16) or holds them (R17); the reconnected one is back in its group."""
    r, st = run_agents("scenario3", 0)
    assert st["messages"]["Topology"] == 5  # 2 + 2 faults, 1 reconnection
    assert [k for k, _ in st["regenerations"]] == [26, 51, 101]
    s = setup("scenario3", 0)
    ev = {e.kind: [] for e in s.events.events}
    for e in s.events.events:
        ev[e.kind].append(e.robot)
    back = ev["reconnect"][0]
    for u in ev["comm_fault"]:
        if u != back:  # held still from its fault on
            np.testing.assert_array_equal(r.trajectory[25, u], r.trajectory[-1, u])
    assert int(r.final_root[back]) in set(int(x) for x in r.leaders)


def kill_victim(name, seed, step):
    """A non-leader whose loss at ``step`` leaves the survivors' sensing graph connected
    (the one with the most children in the reference run's tree, then the lowest id)."""
    from rendezvous.graph import disk_graph, is_connected

    s = setup(name, seed)
    sim = s.simulation()
    for _ in range(step - 1):
        sim.step()
    q, n = sim.q, s.positions.shape[0]
    best = None
    for r in range(n):
        if r in s.forest.leaders:
            continue
        keep = np.array([i for i in range(n) if i != r])
        if not is_connected(disk_graph(q[keep], s.scenario.robots.sensing_range)):
            continue
        kids = int((sim.parent == r).sum())
        if best is None or kids > best[0]:
            best = (kids, r)
    return best[1]


@pytest.mark.parametrize("name", ["scenario1_n10", "scenario2_m2"])
def test_killed_robot_detected_by_heartbeats_survivors_meet(name):
    step, timeout = 100, 3
    victim = kill_victim(name, 0, step)
    r, st = run_agents(name, 0, kill={victim: step}, heartbeat_timeout=timeout)
    # detected after `timeout` silent steps, Algorithm 1 re-run among the survivors
    assert [k for k, _, _ in st["rebuilds"]] == [step + timeout]
    assert st["rebuilds"][0][1] == [victim]
    assert r.k_stop is not None
    n = r.final_positions.shape[0]
    survivors = [i for i in range(n) if i != victim]
    leaders = set(int(x) for x in r.leaders)
    for i in survivors:
        lead = int(r.final_root[i])
        assert lead in leaders  # nobody orphaned
        d = np.linalg.norm(r.final_positions[i] - r.final_positions[lead])
        assert d <= 0.1 + 1e-12  # every survivor meets its leader (Eq. 15)
    assert int(r.final_root[victim]) == -1
    # the victim stood still from its death on
    np.testing.assert_array_equal(r.trajectory[step - 1, victim], r.trajectory[-1, victim])


def test_heartbeats_without_faults_change_nothing():
    r0, _ = run_agents("scenario1_n10", 0)
    r1, st = run_agents("scenario1_n10", 0, heartbeat_timeout=1)
    assert st["rebuilds"] == []
    np.testing.assert_array_equal(r0.trajectory, r1.trajectory)


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "rendezvous", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("args,text", [
    (["ros2", "scenario1_n10", "--realtime", "0"], "rate in Hz > 0"),
    (["ros2", "scenario1_n10", "--lockstep", "--realtime", "30"], "either --lockstep"),
    (["ros2", "scenario1_n10", "--kill", "3"], "ROBOT@STEP"),
    (["ros2", "scenario1_n10", "--heartbeat-timeout", "0"], "at least 1 step"),
])
def test_ros2_command_refusals_are_one_line(args, text):
    p = _cli(*args)
    assert p.returncode == 2
    assert p.stderr.startswith("error:") and text in p.stderr and "Traceback" not in p.stderr


def test_ros2_refuses_realtime_with_scheduled_events_before_starting_anything():
    p = _cli("ros2", "scenario3", "--realtime", "30")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    # with the extra installed it names lockstep; without it, the missing extra
    assert "lockstep only" in p.stderr or "pip install" in p.stderr
