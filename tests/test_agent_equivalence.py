"""The in-process agent runtime equals the vectorized engine (issue 10 item 3).

Every robot an agent that learnt the graph by Algorithm 1, computed its own place in the
forest and ran Algorithm 2 from its own sensing and messages: the trajectories, the stop
step, D_sum, the path lengths, L(k) and the hand-over logs equal those of
:class:`rendezvous.sim.engine.Simulation` with :class:`Hierarchical` to 1e-12.

Scenario 3 (scheduled faults and reconnection) is not covered: the runtime refuses
scenarios with events (tests/test_agent.py checks the refusal).
"""

import numpy as np
import pytest

from rendezvous.agent.runtime import agent_simulation
from rendezvous.api import setup

CASES = [("scenario1_n10", 0), ("scenario1_n10", 1), ("scenario1_n10", 2),
         ("scenario1_n20", 0), ("scenario2_m2", 0), ("scenario2_m2", 1),
         ("scenario2_m3", 0)]


@pytest.mark.parametrize("name,seed", CASES)
def test_agents_equal_engine(name, seed):
    s = setup(name, seed)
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
    assert len(sim.log.handovers) == len(ref_sim.log.handovers) > 0
    for (k1, r1, o1, n1), (k2, r2, o2, n2) in zip(sim.log.handovers, ref_sim.log.handovers):
        assert k1 == k2
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(n1, n2)
    np.testing.assert_array_equal(res.final_parent, ref.final_parent)
    assert transport.counts["HandOver"] == 2 * sum(len(r) for _, r, _, _ in ref_sim.log.handovers)
