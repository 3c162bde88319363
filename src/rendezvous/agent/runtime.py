"""The in-process runtime: every robot an agent, synchronous rounds on the simulated clock.

The world (the environment) is the engine itself, :class:`rendezvous.sim.engine.Simulation`,
with its controller replaced by :class:`AgentTransport`: the engine integrates the
dynamics (unicycles included), applies the speed bound (R2), records the run and checks
the stop exactly as for ``rendezvous run``; at each step the transport hands every agent
its own :class:`~rendezvous.agent.agent.Sensing` (relative positions in the robot's own
frame, taken from the engine's sensor) and delivers the agents' messages.  Nothing global
reaches an agent: the tree ``T(k)`` the engine logs is the one the agents hold.

The exchange at step ``k`` (synchronous rounds, deterministic):

1. at ``k = 1`` only: Algorithm 1 by flooding (rounds of :class:`EdgeDelta` between
   sensing neighbours until every agent has had its quiet round, R20); then each agent
   computes its leaders, group and tree from the graph it learnt;
2. delivery of the hand-over notices sent at the end of step ``k - 1`` and of the
   heartbeats;
3. the status round: each robot tells its children its parent in ``T(k)`` (R7: the
   update reads ``p(p(u))`` of step ``k``);
4. the control update of every agent (Algorithm 2), giving the velocities and the next
   hand-over notices.

The agents are a Python loop over robots: that is the point of this runtime (the engine
stays vectorized).  Supported: the ``hierarchical`` controller with exact sensing and no
events or herding (Scenarios 1 and 2); others are refused with a clear error.

References
----------
Algorithm 1 (Sec. IV-A), Algorithm 2 (Sec. IV-C); SEMANTICS R2, R7, R20.
"""

from __future__ import annotations

import time
from collections import Counter, defaultdict

import numpy as np

from ..controllers.base import Command, Controller, Observation
from ..errors import ScenarioError
from .agent import AgentParams, RobotAgent, Sensing
from .messages import BROADCAST, size_of

__all__ = ["AgentTransport", "make_agents", "agent_simulation", "run_agents", "check_supported",
           "leader_rule"]


def check_supported(setup) -> None:
    """Refuse, with one clear line, what the agent runtime does not implement."""
    s = setup.scenario
    if s.controller.name != "hierarchical":
        raise ScenarioError(
            f"the agent runtime runs Algorithm 2 only (controller 'hierarchical'), not "
            f"{s.controller.name!r}")
    if s.sensing.model != "exact":
        raise ScenarioError("the agent runtime needs exact sensing (sensing.model: exact)")
    if setup.events is not None and len(setup.events):
        raise ScenarioError(
            "the agent runtime does not replay scheduled events (faults, reconnections): "
            "run a scenario without 'events'")
    if setup.herding is not None:
        raise ScenarioError("the agent runtime does not implement herding")


def leader_rule(setup):
    """``graph -> leaders``: the scenario's leader rule (given ids, Algorithm 3, or the
    seeded random draw) as :func:`rendezvous.api.choose_leaders` applies it; every agent
    applies it to the graph it learnt."""
    from ..api import choose_leaders, seed_streams

    scenario, seed = setup.scenario, setup.seed

    def rule(graph):
        leaders, _ = choose_leaders(scenario, graph, seed_streams(seed)["leaders"])
        return leaders

    return rule


def agent_params(setup) -> AgentParams:
    s = setup.scenario
    ctrl = setup.make_controller()
    meeting = setup.meeting_rule()
    return AgentParams(
        n_robots=setup.positions.shape[0],
        safe_range=ctrl.safe_range,
        gain=ctrl.gain,
        mode=ctrl.mode,
        dt=s.dt,
        max_speed=s.robots.max_speed,
        handover_radius=meeting.reach if meeting.realizable else s.merge_radius,
    )


def make_agents(setup, rule=None) -> list[RobotAgent]:
    """One :class:`RobotAgent` per robot of the set-up."""
    params = agent_params(setup)
    rule = leader_rule(setup) if rule is None else rule
    return [RobotAgent(i, params, rule) for i in range(params.n_robots)]


class AgentTransport(Controller):
    """The in-process transport: plugged into the engine in place of a controller, it
    runs the agents' rounds (module docstring) and returns their commands.

    Attributes
    ----------
    counts : Counter
        Messages sent per record kind; ``bytes`` the same in bytes (wire sizes,
        :mod:`rendezvous.agent.messages`).
    algorithm1_rounds : int
        Rounds until every agent had its quiet round.
    """

    name = "hierarchical"

    def __init__(self, agents: list[RobotAgent]):
        self.agents = agents

    def reset(self, problem, rng) -> None:
        super().reset(problem, rng)
        self.counts = Counter()
        self.bytes = Counter()
        self.algorithm1_rounds = 0
        self._mail: dict[int, list] = defaultdict(list)
        self._started = False
        self._neighbors: list[np.ndarray] = []

    # ---------------------------------------------------------------- delivery --
    def _post(self, msg, k: int) -> None:
        kind = type(msg).__name__
        self.counts[kind] += 1
        self.bytes[kind] += size_of(msg)
        if msg.to == BROADCAST:
            for j in self._neighbors[msg.sender]:
                self._mail[int(j)].append(msg)
        else:
            self._mail[msg.to].append(msg)

    def _take(self, i: int) -> list:
        return self._mail.pop(i, [])

    def _sense(self, obs: Observation) -> None:
        sensor = obs.sensor
        n = len(self.agents)
        obs_i, tgt = sensor.neighbor_pairs()
        cut = np.searchsorted(obs_i, np.arange(n + 1))
        self._neighbors = [tgt[cut[i]:cut[i + 1]] for i in range(n)]
        # every robot measured by every robot (the simulator's sensor, not range-limited
        # unless strict_range): one vectorized query, then each robot's own row
        me = np.repeat(np.arange(n), n)
        other = np.tile(np.arange(n), n)
        keep = me != other
        rel = sensor.relative(me[keep], other[keep]).reshape(n, n - 1, 2)
        ids = other[keep].reshape(n, n - 1)
        for i, a in enumerate(self.agents):
            a.sense(Sensing(obs.k, ids[i], rel[i], self._neighbors[i]))

    def _algorithm1(self, k: int) -> None:
        agents = self.agents
        for a in agents:
            self._post(a.start_algorithm1(), k)
        rounds = 0
        while not all(a.a1_done for a in agents):
            rounds += 1
            inboxes = [self._take(a.robot_id) for a in agents]
            for a, box in zip(agents, inboxes):
                out = a.algorithm1_round(box)
                if out is not None:
                    self._post(out, k)
        self._mail.clear()  # deltas to robots already done carry nothing new
        self.algorithm1_rounds = rounds

    # -------------------------------------------------------------------- step --
    def step(self, obs: Observation) -> Command:
        k = obs.k
        agents = self.agents
        self._sense(obs)
        if not self._started:
            self._algorithm1(k)
            self._started = True
        for a in agents:  # hand-over notices of step k - 1, heartbeats
            self._post(a.heartbeat(k), k)
        for a in agents:
            a.receive(self._take(a.robot_id))
        for a in agents:  # the status round (R7)
            for m in a.status(k):
                self._post(m, k)
        for a in agents:
            a.receive(self._take(a.robot_id))
        v = np.empty((len(agents), 2))
        for a in agents:
            v[a.robot_id], out = a.control(k)
            for m in out:
                self._post(m, k)
        parent = np.array([a.parent for a in agents], dtype=np.intp)
        return Command(v, parent)


def agent_simulation(setup, agents=None):
    """The engine with the agents in place of the controller: ``(simulation, transport)``."""
    check_supported(setup)
    transport = AgentTransport(make_agents(setup) if agents is None else agents)
    sim = setup.simulation()
    sim.controller = transport
    sim.reset()
    return sim, transport


def run_agents(scenario, seed: int | None = None, progress=None):
    """Run a scenario with every robot an agent (in-process): ``(RunResult, stats)``.

    ``stats`` holds the message counts and bytes per kind, the Algorithm 1 rounds and the
    messages and bytes per robot per step.
    """
    from ..api import setup as make_setup

    s = make_setup(scenario, seed)
    sim, transport = agent_simulation(s)
    t0 = time.perf_counter()
    result = sim.run(progress=progress, config=s.resolved_config(), seed=s.seed)
    wall = time.perf_counter() - t0
    n, k = s.positions.shape[0], max(result.steps, 1)
    stats = {
        "transport": "in-process",
        "messages": dict(transport.counts),
        "bytes": dict(transport.bytes),
        "algorithm1_rounds": transport.algorithm1_rounds,
        "messages_per_robot_step": sum(transport.counts.values()) / (n * k),
        "bytes_per_robot_step": sum(transport.bytes.values()) / (n * k),
        "wall_time": wall,
    }
    return result, stats
