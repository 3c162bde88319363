"""One robot's program: Algorithm 1 by flooding, its own place in the forest (Eq. 2-3,
R11) and Algorithm 2 from its own sensing and the messages it receives.

A :class:`RobotAgent` holds only what one robot knows: its id, its Algorithm 1 edge
list, the leader set, its parent, its grandparent (learnt from its parent's
:class:`~rendezvous.agent.messages.Status`), its children (from the forest it computed and
the :class:`~rendezvous.agent.messages.HandOver` notices it receives) and its role
(leader / root).  It never sees world coordinates: its input is a :class:`Sensing`
record, the relative positions of the robots it senses in its own frame, and messages.

The grouping and the tree are computed by every agent from the graph it learnt, with the
library's own functions (:func:`rendezvous.grouping.build_forest`, the leader rule of
:func:`rendezvous.api.choose_leaders`: given ids, Algorithm 3, or the scenario's seeded
random draw), so every agent that learnt the same graph reaches the same forest, with the
same tie rules (R11), and no central planner is needed.

The control update is Algorithm 2 exactly as :class:`rendezvous.controllers.Hierarchical`
computes it for every robot at once (same floating-point operations, so the runtime's
trajectories equal the engine's, :mod:`rendezvous.agent.runtime`).

References
----------
Algorithm 1 (Sec. IV-A), Eq. (2)-(4), Algorithm 2 (Sec. IV-C); SEMANTICS R7 (the update
reads ``T(k)``: the grandparent of step ``k``), R8 (blocking, ``>``), R9 (hand-over,
strict ``<``, never past a root), R10 (roots stand still), R11 (trees), R20.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .messages import BROADCAST, EdgeDelta, HandOver, Heartbeat, Status

__all__ = ["Sensing", "AgentParams", "RobotAgent"]


@dataclass(frozen=True)
class Sensing:
    """What one robot senses at the start of a step.

    Attributes
    ----------
    step : int
        ``k``.
    ids : (E,) int array
        The robots measured.
    rel : (E, 2) float array
        Their positions in this robot's own frame (NaN: not observable, strict range).
    neighbors : (D,) int array
        The robots detected within ``S_R`` (line of sight, R19): the robot's links of the
        sensing graph, hence its Algorithm 1 local list.
    """

    step: int
    ids: np.ndarray
    rel: np.ndarray
    neighbors: np.ndarray

    def lookup(self, robot: int) -> np.ndarray | None:
        """The relative position of ``robot``, or ``None`` when it is not measured."""
        hit = np.flatnonzero(self.ids == robot)
        return self.rel[hit[0]] if hit.size else None


@dataclass(frozen=True)
class AgentParams:
    """Algorithm 2's parameters, the same for every robot (from the scenario).

    ``safe_range`` (SSR, R8), ``gain`` (Eq. 4, R3), ``mode`` (``proportional`` or
    ``constant_speed``), ``dt``, ``max_speed`` (``S_m``), ``handover_radius`` (``eps``,
    or the realizable rule's reach, R9), ``n_robots``, ``heartbeat_timeout`` (steps
    without a heartbeat after which a robot is treated as a communication fault;
    ``None``: never).
    """

    n_robots: int
    safe_range: float
    gain: float
    mode: str
    dt: float
    max_speed: float
    handover_radius: float
    heartbeat_timeout: int | None = None


@dataclass
class RobotAgent:
    """One robot.

    Parameters
    ----------
    robot_id : int
    params : AgentParams
    leader_rule : callable
        ``leader_rule(graph) -> leaders``: the scenario's leader rule applied to a graph
        (every agent applies it to the graph it learnt).

    The life of an agent: :meth:`sense` each step; Algorithm 1 by :meth:`start_algorithm1`
    then :meth:`algorithm1_round` until :attr:`a1_done`, after which it knows its place in
    the forest; then each step :meth:`receive` (hand-over notices), :meth:`status`
    (messages to its children), :meth:`receive` (its parent's status) and :meth:`control`
    (velocity and hand-over notices).
    """

    robot_id: int
    params: AgentParams
    leader_rule: object
    # --- what the robot knows -------------------------------------------------------
    edges: dict = field(default_factory=dict)  # Algorithm 1 list: (a, b) -> w, a < b
    leaders: np.ndarray | None = None
    parent: int = -1
    grandparent: int = -1
    root: int = -1
    children: set = field(default_factory=set)
    is_leader: bool = False
    a1_done: bool = False
    a1_round: int = 0
    a1_complete_round: int = 0  # the last round in which something new arrived
    last_heard: dict = field(default_factory=dict)  # robot -> step of its last heartbeat
    faulty: set = field(default_factory=set)  # robots this agent treats as faulty
    joined: int = 0  # the step before this agent's first Algorithm 1
    rebuilds: int = 0  # forests rebuilt after a fault
    sensing: Sensing | None = None
    _pending: list = field(default_factory=list)  # records learnt, to send next round

    # ------------------------------------------------------------------ sensing --
    def sense(self, sensing: Sensing) -> None:
        """Take this step's sensing."""
        self.sensing = sensing

    # -------------------------------------------------------------- Algorithm 1 --
    def start_algorithm1(self) -> EdgeDelta:
        """Round 0: the local list ``L_{i,0}`` (one record per sensed neighbour, weight the
        measured distance) sent whole to the neighbours (Algorithm 1, Step 1)."""
        s = self.sensing
        me = self.robot_id
        if self.leaders is None:
            self.joined = s.step - 1
        self.edges = {}
        self.a1_done = False
        self.a1_round = 0
        self.a1_complete_round = 0
        for j in s.neighbors:
            j = int(j)
            if j in self.faulty:
                continue
            r = s.lookup(j)
            # disk_graph's norm (np.linalg.norm along axis 1; the 1-D call takes another
            # path, a dot product, that can differ in the last bit): the same weight as A
            w = float(np.linalg.norm(r.reshape(1, 2), axis=1)[0])
            self.edges[(min(me, j), max(me, j))] = w
        recs = tuple((a, b, w) for (a, b), w in sorted(self.edges.items()))
        return EdgeDelta(me, BROADCAST, 0, recs)

    def algorithm1_round(self, inbox) -> EdgeDelta | None:
        """Merge the neighbours' changes of this round (Steps 2-4); return the changes to
        send in the next round, or ``None`` after a quiet round: then the agent is done
        (R20's local rule) and computes its place in the forest."""
        if self.a1_done:
            return None
        new = {}
        for m in inbox:
            if not isinstance(m, EdgeDelta):
                continue
            for a, b, w in m.edges:
                key = (int(a), int(b))
                old = self.edges.get(key)
                if old is None:
                    cur = new.get(key)
                    new[key] = w if cur is None else min(cur, w)
                elif w < old:  # the two ends measured it: keep the smaller, everywhere
                    self.edges[key] = w
        self.a1_round += 1
        if not new:
            self.a1_done = True
            self._place_in_forest()
            return None
        self.a1_complete_round = self.a1_round
        self.edges.update(new)
        recs = tuple((a, b, w) for (a, b), w in sorted(new.items()))
        return EdgeDelta(self.robot_id, BROADCAST, self.a1_round, recs)

    def learnt_graph(self):
        """The graph this agent learnt, built as :func:`rendezvous.graph.disk_graph` builds
        ``A``: edges sorted by ``(a, b)``, both directions."""
        from ..graph import _csr_from_edges

        n = self.params.n_robots
        if not self.edges:
            return _csr_from_edges(n, np.empty((0, 2), dtype=np.intp), np.empty(0))
        keys = sorted(self.edges)
        e = np.array(keys, dtype=np.intp)
        w = np.array([self.edges[k] for k in keys], dtype=float)
        return _csr_from_edges(n, e, w)

    def _place_in_forest(self) -> None:
        """Leaders, groups (Eq. 2-3) and trees (R11) from the learnt graph; keep only this
        robot's own place: parent, grandparent, children, root, role."""
        from ..grouping import build_forest

        graph = self.learnt_graph()
        if self.leaders is None:
            leaders = np.asarray(self.leader_rule(graph), dtype=np.intp)
        else:  # after a fault: the same leaders, less the faulty ones (R12)
            leaders = np.array([d for d in self.leaders if d not in self.faulty], dtype=np.intp)
            self.rebuilds += 1
        forest = build_forest(graph, leaders, require_connected=False)
        me = self.robot_id
        self.leaders = forest.leaders.copy()
        self.parent = int(forest.parent[me])
        self.grandparent = int(forest.parent[self.parent]) if self.parent >= 0 else -1
        self.root = int(forest.root[me])
        self.children = {int(c) for c in np.flatnonzero(forest.parent == me)}
        self.is_leader = bool(np.any(forest.leaders == me))

    # ----------------------------------------------------------------- messages --
    def receive(self, inbox) -> None:
        """Hand-over notices (children lists), parents' status (``p(p(u))``) and
        heartbeats."""
        me = self.robot_id
        for m in inbox:
            if isinstance(m, HandOver):
                if m.old_parent == me:
                    self.children.discard(m.sender)
                if m.new_parent == me:
                    self.children.add(m.sender)
            elif isinstance(m, Status):
                if m.sender == self.parent:
                    self.grandparent = m.parent
            elif isinstance(m, Heartbeat):
                self.last_heard[m.sender] = m.step

    def check_faults(self, k: int) -> set:
        """Robots newly treated as faulty at the start of step ``k``: no heartbeat for
        ``heartbeat_timeout`` steps (heartbeats reach every robot, so the silence of any
        robot is seen by all at the same step).  A non-empty answer starts Algorithm 1
        again among the survivors, then the forest is rebuilt from their graph."""
        t = self.params.heartbeat_timeout
        if t is None:
            return set()
        new = set()
        for j in range(self.params.n_robots):
            if j == self.robot_id or j in self.faulty:
                continue
            if (k - 1) - self.last_heard.get(j, self.joined) >= t:
                new.add(j)
        self.faulty |= new
        return new

    def heartbeat(self, k: int) -> Heartbeat:
        return Heartbeat(self.robot_id, BROADCAST, k)

    def blocked(self) -> bool:
        """R8: some child is strictly farther than SSR (measured by this robot)."""
        s = self.sensing
        ssr = self.params.safe_range
        for c in self.children:
            r = s.lookup(c)
            if r is not None and math.sqrt(r[0] * r[0] + r[1] * r[1]) > ssr:
                return True
        return False

    def status(self, k: int) -> list[Status]:
        """One :class:`Status` to each child: this robot's parent in ``T(k)`` (the child's
        grandparent, R7) and whether all its children are within SSR."""
        flags = 0 if self.blocked() else Status.CHILDREN_WITHIN_SSR
        return [Status(self.robot_id, c, k, self.parent, flags) for c in sorted(self.children)]

    # ------------------------------------------------------------------ control --
    def control(self, k: int) -> tuple[np.ndarray, list[HandOver]]:
        """Algorithm 2 for this robot at step ``k``: the velocity in its own frame
        (unbounded: the speed bound ``S_m`` is the world's, R2) and the hand-over notices.

        The arithmetic is :meth:`rendezvous.controllers.Hierarchical.step`'s for one row.
        """
        p = self.params
        if self.parent < 0:  # a root (or an orphan) stands still (R10)
            return np.zeros(2), []
        rel = self.sensing.lookup(self.parent)
        if rel is None:
            rel = np.array([np.nan, np.nan])
        dist = math.sqrt(rel[0] * rel[0] + rel[1] * rel[1])
        go = not self.blocked()
        if not math.isfinite(dist):  # an unobservable parent: stand still
            go = False
            rel = np.zeros(2)
        if p.mode == "proportional":
            factor = p.gain if go else 0.0
        else:
            speed = min(p.max_speed, dist / p.dt)
            factor = (speed / max(dist, 1e-300)) if go else 0.0
        v = rel * factor
        out = []
        if go and self.grandparent >= 0 and dist < p.handover_radius:  # R9
            old, new = self.parent, self.grandparent
            out = [HandOver(self.robot_id, old, k, old, new),
                   HandOver(self.robot_id, new, k, old, new)]
            self.parent = new
            self.grandparent = -2  # unknown until the new parent's status (step k + 1)
        return v, out
