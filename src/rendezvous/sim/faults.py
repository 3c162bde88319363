"""The engine's side of events: what a fault, a reconnection or a link event does to the
graph, the trees and the groups.

:class:`EngineEventState` is the :class:`~rendezvous.sim.events.EventState` the engine
hands to the events of one step (:meth:`~rendezvous.sim.events.Event.apply`): it removes
and readmits robots, hands a faulty leader's group to a new leader or merges it (R18),
takes links down and up, starts herding, and collects the groups whose trees the step's
events touched.  After the step's last event the engine calls :meth:`regenerate`:
Algorithm 1 runs again on the new graph and the affected trees are rebuilt (R12,
:func:`rendezvous.grouping.regenerate_groups`), the change logged in the run's
:class:`~rendezvous.sim.log.RunLog`.

The loops here run over the (few) robots an event names, never over all robots.

References
----------
Sec. IV-C Remarks 2-3, Sec. V-F; SEMANTICS R12, R15-R18, R20.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..grouping import elect_leader, regenerate_groups

if TYPE_CHECKING:  # pragma: no cover
    from .engine import Simulation

__all__ = ["EngineEventState"]


class EngineEventState:
    """The narrow view of the engine the events of step ``k`` act through.

    Parameters
    ----------
    sim : Simulation
    k : int
        The step the events act on (R15).

    Attributes
    ----------
    affected : set of int
        Leaders of the groups whose trees must be regenerated (R12).
    """

    __slots__ = ("sim", "k", "affected")

    def __init__(self, sim: "Simulation", k: int):
        self.sim = sim
        self.k = k
        self.affected: set[int] = set()

    # --------------------------------------------------------------- the interface --
    def is_active(self, robot: int) -> bool:
        return bool(self.sim.active[robot])

    def is_disconnected(self, robot: int) -> bool:
        return bool(self.sim.comm_down[robot])

    def remove_robot(self, robot: int) -> None:
        sim = self.sim
        lead = int(sim.root[robot])
        sim.home_group[robot] = self._group_of(lead) if lead >= 0 else -1
        sim.active[robot] = False
        if sim.is_leader[robot]:
            self._leader_lost(robot)
        elif lead >= 0:
            self.affected.add(lead)

    def set_wandering(self, robot: int, t: int, omega, phase) -> None:
        sim = self.sim
        sim.mobile[robot] = True
        sim._mobile_idx = np.append(sim._mobile_idx, robot).astype(np.intp)
        sim._mobile_t = np.append(sim._mobile_t, float(t))
        sim._mobile_omega = np.vstack([sim._mobile_omega, omega])
        sim._mobile_phase = np.vstack([sim._mobile_phase, phase])

    def set_disconnected(self, robot: int) -> None:
        self.sim.comm_down[robot] = True

    def readmit_robot(self, robot: int) -> None:
        sim = self.sim
        sim.comm_down[robot] = False
        sim.active[robot] = True
        m = sim.home_group[robot]
        lead = int(sim.leaders_now[m]) if m >= 0 else -1
        sim.root[robot] = lead
        if lead >= 0:
            self.affected.add(lead)

    def set_link(self, i: int, j: int, up: bool) -> None:
        sim = self.sim
        if up:
            sim.failed_links.discard((i, j))
        else:
            sim.failed_links.add((i, j))
        sim.sensor.failed_links = (
            np.array(sorted(sim.failed_links), dtype=np.intp).reshape(-1, 2)
            if sim.failed_links else None
        )
        if sim.root[i] >= 0 and sim.root[i] == sim.root[j]:
            self.affected.add(int(sim.root[i]))

    def start_herding(self, leaders) -> None:
        sim = self.sim
        lead0 = sim.forest.leaders.tolist()
        groups = (sim.herding.groups if leaders is None
                  else np.array([lead0.index(x) for x in leaders]))
        sim.herding_on[groups] = True
        sim._herding_live = True

    # ------------------------------------------------------------------- internals --
    def _group_of(self, leader: int) -> int:
        hit = np.flatnonzero(self.sim.leaders_now == leader)
        return int(hit[0]) if hit.size else -1

    def _leader_lost(self, r: int) -> None:
        """A faulty leader: elect by Eq. (9) inside the group, or merge (policy, R18)."""
        sim = self.sim
        m = self._group_of(r)
        policy = sim.events.leader_policy
        members = np.flatnonzero((sim.root == r) & sim.active)
        members = members[members != r]
        new = -1
        if policy == "elect" and members.size:
            new = elect_leader(sim._current_graph(), members)  # r is already out
        is_leader = sim.is_leader.copy()
        is_leader[r] = False
        sim.root = sim.root.copy()
        if new >= 0:
            is_leader[new] = True
            sim.root[members] = new
            self.affected.add(new)
        else:
            sim.root[members] = -1  # members re-grouped by Eq. (2) (R18)
        sim.root[r] = -1
        sim.is_leader = is_leader
        sim.leaders_now = sim.leaders_now.copy()
        sim.leaders_now[m] = new
        sim.log.leader_changes.append(
            {"step": self.k, "group": m, "old_leader": r,
             "new_leader": None if new < 0 else new, "policy": policy}
        )

    def regenerate(self, causes: list, before) -> None:
        """Topology changed: Algorithm 1 again, then the affected trees (R12, R18).

        ``causes``: the indices of the step's topology events; ``before``: ``(root,
        parent)`` as they were before the step's events.
        """
        sim = self.sim
        k = self.k
        affected = self.affected
        graph = sim._current_graph()
        a1 = sim._run_algorithm1(graph) if sim.use_algorithm1 else None
        leaders = sim.leaders_now[sim.leaders_now >= 0]
        old_root, old_parent = before
        if leaders.size:
            forest, regrouped = regenerate_groups(graph, leaders, sim.root, sim.parent,
                                                  sim.active, affected)
            root, parent = forest.root, forest.parent
        else:  # every leader is lost: no group is left, every robot is an orphan (R18)
            n = sim.q.shape[0]
            root = np.full(n, -1, dtype=np.intp)
            parent = np.full(n, -1, dtype=np.intp)
            regrouped = np.zeros(n, dtype=bool)
        log = sim.log
        changed = np.flatnonzero(parent != old_parent)
        if changed.size:
            log.regen_log.append((k, changed, old_parent[changed], parent[changed]))
        moved = np.flatnonzero(root != old_root)
        if moved.size:
            log.regroup_log.append((k, moved, old_root[moved], root[moved]))
        sim.root = root
        sim.parent = parent
        orphans = np.flatnonzero(sim.active & ~sim.is_leader & (root < 0))
        since = log.orphan_open
        for u in orphans.tolist():  # bookkeeping over the (few) orphans
            since.setdefault(u, k)
        for u in list(since):
            if u not in set(orphans.tolist()):
                log.orphan_intervals.append(
                    {"robot": u, "from_step": since.pop(u), "to_step": k}
                )
        log.membership.append((k, root.copy(), sim.leaders_now.copy()))
        recv = np.unique(root[regrouped & (root >= 0)])
        log.regenerations.append({
            "step": k,
            "events": list(causes),
            "regenerated_groups": sorted(set(int(x) for x in affected if x in set(leaders.tolist()))
                                         | set(int(x) for x in recv)),
            "parents_changed": int(changed.size),
            "regrouped": np.flatnonzero(regrouped & (root >= 0)).tolist(),
            "orphans": orphans.tolist(),
            "leaders": [int(x) for x in sim.leaders_now],
            "algorithm1": a1,
        })
