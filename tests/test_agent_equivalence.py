"""The in-process agent runtime equals the vectorized engine (issue 10 item 3).

Every robot an agent that learnt the graph by Algorithm 1, computed its own place in the
forest and ran Algorithm 2 from its own sensing and messages: the trajectories, the stop
step, D_sum, the path lengths, L(k) and the hand-over logs equal those of
:class:`rendezvous.sim.engine.Simulation` with :class:`Hierarchical` to 1e-12, on the
Scenario 1, 2 and 3 presets (several seeds).  In Scenario 3 the world applies the
scheduled faults and the reconnection to the bodies (R15-R17); the agents learn of them
only from the concerned robot's notice, re-run Algorithm 1 and regenerate the affected
trees themselves (R12, R18): the trees they hold after each event equal the engine's
regeneration, and so do the regeneration and regrouping logs.
"""

import numpy as np
import pytest

from rendezvous.agent.runtime import agent_simulation
from rendezvous.api import setup
from rendezvous.scenarios import load_scenario

CASES = [("scenario1_n10", 0), ("scenario1_n10", 1), ("scenario1_n10", 2),
         ("scenario1_n20", 0), ("scenario2_m2", 0), ("scenario2_m2", 1),
         ("scenario2_m3", 0), ("scenario3", 0), ("scenario3", 1), ("scenario3", 2)]


def links_and_faults():
    """scenario2_m2 with link failures / recoveries inside a group and between groups,
    a communication fault and its reconnection, and a mobility fault."""
    d = load_scenario("scenario2_m2").resolved()
    d["name"] = "scenario2_m2_links"
    d["events"] = [
        {"t": 10, "kind": "link_failure", "link": [0, 5]},
        {"t": 10, "kind": "link_failure", "link": [0, 13]},
        {"t": 30, "kind": "comm_fault", "robot": 21, "label": "x"},
        {"t": 40, "kind": "link_recovery", "link": [0, 5]},
        {"t": 60, "kind": "mobility_fault", "robot": 27},
        {"t": 80, "kind": "reconnect", "robot_of": "x"},
        {"t": 90, "kind": "link_recovery", "link": [0, 13]},
    ]
    return load_scenario(d)


def _same_log(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x[0] == y[0]
        for u, v in zip(x[1:], y[1:]):
            np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("name,seed", CASES + [(None, 0), (None, 3)])
def test_agents_equal_engine(name, seed):
    s = setup(links_and_faults() if name is None else name, seed)
    ref_sim = s.simulation()
    ref = ref_sim.run()
    sim, transport = agent_simulation(s)
    res = sim.run()
    assert res.k_stop == ref.k_stop and res.k_stop is not None
    assert res.steps == ref.steps
    assert abs(res.d_sum - ref.d_sum) <= 1e-12
    np.testing.assert_allclose(res.trajectory, ref.trajectory, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.path_length, ref.path_length, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.lyapunov, ref.lyapunov, rtol=0, atol=1e-12)
    # hand-over logs: the same robots, old and new parents at the same steps
    assert len(sim.log.handovers) > 0
    _same_log(sim.log.handovers, ref_sim.log.handovers)
    np.testing.assert_array_equal(res.final_parent, ref.final_parent)
    np.testing.assert_array_equal(res.final_root, ref.final_root)
    assert transport.counts["HandOver"] == 2 * sum(len(r) for _, r, _, _ in ref_sim.log.handovers)
    # scheduled events: the agents' regenerated trees are the engine's, at every event
    assert transport.regen_mismatches == []
    _same_log(sim.log.regen_log, ref_sim.log.regen_log)
    _same_log(sim.log.regroup_log, ref_sim.log.regroup_log)
    ev_steps = sorted({int(e.step) for e in s.events.events}) if s.events is not None else []
    assert [k for k, _ in transport.regenerations] == ev_steps
    if ev_steps:
        assert len(ref_sim.log.regen_log) > 0
