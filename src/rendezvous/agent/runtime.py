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


def agent_params(setup, heartbeat_timeout=None) -> AgentParams:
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
        heartbeat_timeout=heartbeat_timeout,
    )


def make_agents(setup, rule=None, heartbeat_timeout=None) -> list[RobotAgent]:
    """One :class:`RobotAgent` per robot of the set-up."""
    params = agent_params(setup, heartbeat_timeout)
    rule = leader_rule(setup) if rule is None else rule
    return [RobotAgent(i, params, rule) for i in range(params.n_robots)]


class AgentTransport(Controller):
    """The in-process transport: plugged into the engine in place of a controller, it
    runs the agents' rounds (module docstring) and returns their commands.

    Parameters
    ----------
    agents : list of RobotAgent
    kill : dict, optional
        ``{robot: step}``: the robot's program stops at the start of that step (a crash,
        as SIGKILL over ROS 2): it sends nothing more and the world holds it still and
        stops counting it (a communication fault, R16-R17).  The survivors notice only
        through the missing heartbeats (``heartbeat_timeout``).

    Attributes
    ----------
    counts : Counter
        Messages sent per record kind; ``bytes`` the same in bytes (wire sizes,
        :mod:`rendezvous.agent.messages`).
    algorithm1_rounds : int
        Rounds of the first Algorithm 1 until every agent had its quiet round.
    rebuilds : list of (step, faulty robots, rounds)
        Algorithm 1 re-runs after a fault.
    """

    name = "hierarchical"

    def __init__(self, agents: list[RobotAgent], kill: dict | None = None):
        self.agents = agents
        self.kill = dict(kill or {})
        self.world = None  # the engine, set by agent_simulation (the world's bookkeeping)

    def reset(self, problem, rng) -> None:
        super().reset(problem, rng)
        self.counts = Counter()
        self.bytes = Counter()
        self.algorithm1_rounds = 0
        self.rebuilds: list = []
        self.dead: set[int] = set()
        self._mail: dict[int, list] = defaultdict(list)
        self._started = False
        self._neighbors: list[np.ndarray] = []

    # ---------------------------------------------------------------- delivery --
    def _post(self, msg, k: int) -> None:
        kind = type(msg).__name__
        self.counts[kind] += 1
        self.bytes[kind] += size_of(msg)
        if msg.to == BROADCAST:
            # heartbeats reach every robot; other broadcasts the sender's neighbours
            targets = (range(len(self.agents)) if kind == "Heartbeat"
                       else self._neighbors[msg.sender])
            for j in targets:
                j = int(j)
                if j != msg.sender and j not in self.dead:
                    self._mail[j].append(msg)
        elif msg.to not in self.dead:
            self._mail[msg.to].append(msg)

    def _take(self, i: int) -> list:
        return self._mail.pop(i, [])

    def _alive(self) -> list[RobotAgent]:
        return [a for a in self.agents if a.robot_id not in self.dead]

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

    def _algorithm1(self, k: int) -> int:
        agents = self._alive()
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
        return rounds

    def _die(self, k: int) -> None:
        for r, step in self.kill.items():
            if step == k and r not in self.dead:
                self.dead.add(r)
                self._mail.pop(r, None)
                w = self.world
                if w is not None:  # the world holds it still and stops counting it
                    w.active[r] = False
                    w.comm_down[r] = True
                    w._refresh_masks()

    def _rebuild(self, k: int, faulty: set) -> None:
        rounds = self._algorithm1(k)
        self.rebuilds.append((k, sorted(faulty), rounds))
        w = self.world
        if w is None:
            return
        parent = np.array([a.parent for a in self.agents], dtype=np.intp)
        root = np.array([a.root for a in self.agents], dtype=np.intp)
        for r in self.dead:  # the world's record of a dead robot: no tree, no group
            parent[r] = -1
            root[r] = -1
        changed = np.flatnonzero(parent != w.parent)
        if changed.size:  # a regeneration acts at the start of step k (R12)
            w.log.regen_log.append((k, changed, w.parent[changed], parent[changed]))
        w.parent = parent
        w.root = root
        w._refresh_masks()

    # -------------------------------------------------------------------- step --
    def step(self, obs: Observation) -> Command:
        k = obs.k
        self._die(k)
        self._sense(obs)
        if not self._started:
            self.algorithm1_rounds = self._algorithm1(k)
            self._started = True
        else:
            faulty = set()
            for a in self._alive():  # missed heartbeats (the phase before P0)
                faulty |= a.check_faults(k)
            if faulty:
                self._rebuild(k, faulty)
        agents = self._alive()
        for a in agents:  # P0: hand-over notices of step k - 1; heartbeat and status (R7)
            a.receive(self._take(a.robot_id))
            self._post(a.heartbeat(k), k)
            for m in a.status(k):
                self._post(m, k)
        v = np.zeros((len(self.agents), 2))
        for a in agents:  # P1: the parent's status, heartbeats; Algorithm 2
            a.receive(self._take(a.robot_id))
            v[a.robot_id], out = a.control(k)
            for m in out:
                self._post(m, k)
        parent = np.array([a.parent for a in self.agents], dtype=np.intp)
        for r in self.dead:
            parent[r] = -1 if self.world is None else self.world.parent[r]
        return Command(v, parent)


def agent_simulation(setup, agents=None, *, kill=None, heartbeat_timeout=None):
    """The engine with the agents in place of the controller: ``(simulation, transport)``.

    ``kill`` and ``heartbeat_timeout``: see :class:`AgentTransport` and
    :class:`~rendezvous.agent.agent.AgentParams`."""
    check_supported(setup)
    if agents is None:
        agents = make_agents(setup, heartbeat_timeout=heartbeat_timeout)
    transport = AgentTransport(agents, kill=kill)
    sim = setup.simulation()
    sim.controller = transport
    transport.world = sim
    sim.reset()
    return sim, transport


def run_agents(scenario, seed: int | None = None, progress=None, *, kill=None,
               heartbeat_timeout=None):
    """Run a scenario with every robot an agent (in-process): ``(RunResult, stats)``.

    ``stats`` holds the message counts and bytes per kind, the Algorithm 1 rounds and the
    messages and bytes per robot per step.
    """
    from ..api import setup as make_setup

    s = make_setup(scenario, seed)
    sim, transport = agent_simulation(s, kill=kill, heartbeat_timeout=heartbeat_timeout)
    t0 = time.perf_counter()
    result = sim.run(progress=progress, config=s.resolved_config(), seed=s.seed)
    wall = time.perf_counter() - t0
    n, k = s.positions.shape[0], max(result.steps, 1)
    stats = {
        "transport": "in-process",
        "messages": dict(transport.counts),
        "bytes": dict(transport.bytes),
        "algorithm1_rounds": transport.algorithm1_rounds,
        "rebuilds": [[k, f, r] for k, f, r in transport.rebuilds],
        "messages_per_robot_step": sum(transport.counts.values()) / (n * k),
        "bytes_per_robot_step": sum(transport.bytes.values()) / (n * k),
        "wall_time": wall,
    }
    return result, stats
