"""Algorithm 2: the hierarchical rendezvous controller (Sec. IV-C).

Every non-root robot tracks its parent in its group's shortest-path tree.  A robot with
children waits (is *blocked*) while any child is farther than ``SSR``.  A robot that is
not blocked moves toward its parent (Eq. 4) and, once within ``eps`` of it, hands over to
its grandparent: ``p(u) <- p(p(u))``.  Under the realizable meeting rule (issue 9 item 4,
:mod:`rendezvous.sim.meeting`) the hand-over distance is ``Problem.reach`` instead.  Roots stand still (R10); a herding root moves
toward its goal only while all its children are within ``SSR`` (R14).  The speed bound
``S_m`` (the "Bounding" line) is applied by the engine to every robot (R2).

Vectorized over robots; robot ``u`` reads only its own sensor (its parent's position in
its own frame), its parent's view of each of its children, and the parent ids it holds
as messages (``p(p(u))`` comes from its parent).

References
----------
Algorithm 2 and Eq. (4); SEMANTICS R2 (speed bound), R3 (gain), R7 (synchronous
update), R8 (blocking, ``>``), R9 (re-parenting, strict ``<``, never past a root), R10
(roots), R13, R14 (herding: the engine's ``task_velocity``, gated by the root branch).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import Command, Controller, Observation, row_norm

__all__ = ["Hierarchical"]


class Hierarchical(Controller):
    """Algorithm 2.

    Parameters
    ----------
    safe_range : float
        ``SSR``: a parent moves only while every child is within this distance (R8).
    gain : float
        Eq. (4) gain in 1/s (R3: 1).
    mode : {"proportional", "constant_speed"}
        ``proportional`` (R3 default): ``v = gain (q_p - q_u)``, bounded to ``S_m`` by the
        engine.  ``constant_speed``: ``v = S_m`` along the bearing to the parent,
        shortened so that a step never overshoots the parent.
    """

    name: ClassVar[str] = "hierarchical"

    def __init__(self, safe_range: float, gain: float = 1.0, mode: str = "proportional"):
        if mode not in ("proportional", "constant_speed"):
            raise ValueError(f"unknown mode {mode!r}: use 'proportional' or 'constant_speed'")
        if not safe_range > 0:
            raise ValueError(f"safe_range must be positive, got {safe_range}")
        if not gain > 0:
            raise ValueError(f"gain must be positive, got {gain}")
        self.safe_range = float(safe_range)
        self.gain = float(gain)
        self.mode = mode
        self._tree = None

    def _links(self, parent: np.ndarray):
        # The tree changes only at hand-overs and regenerations, when the engine hands
        # over a new parent array; cache the link arrays per array object.  A robot
        # without a parent (a root) is linked to itself, so it senses a zero vector.
        if self._tree is None or self._tree[0] is not parent:
            me = np.arange(parent.shape[0])
            has = parent >= 0
            ps = np.where(has, parent, me)
            self._tree = (parent, me, ps, has, np.where(has, parent[ps], -1) >= 0)
        return self._tree[1:]

    def step(self, obs: Observation) -> Command:
        if obs.sensor.model == "bearing_only":
            return self._step_bearing_only(obs)
        p = self.problem
        parent = obs.parent
        me, ps, has, has_grand = self._links(parent)
        # each robot's view of its parent and the parent's view of the robot
        rel, child_view = obs.sensor.mutual(me, ps)
        dist = row_norm(rel)
        far = row_norm(child_view) > self.safe_range  # R8: strictly farther than SSR
        blocked = np.zeros(parent.shape[0], dtype=bool)
        blocked[ps[far]] = True
        go = has & ~blocked
        if obs.sensor.strict_range:
            go &= np.isfinite(dist)  # an unobservable parent: stand still
            rel = np.where(go[:, None], rel, 0.0)
        if self.mode == "proportional":
            factor = go * self.gain
        else:
            speed = np.minimum(p.max_speed, dist / p.dt)
            factor = go * (speed / np.maximum(dist, 1e-300))
        v = rel * factor[:, None]
        task = obs.task_velocity
        if task is not None:
            # Algorithm 2, root branch (R14): a root's own task velocity (herding) applies
            # only while every child is within SSR; other robots get zero from the engine
            v = v + task * (~has & ~blocked)[:, None]
        # R9: hand over within eps (the realizable rule: within reach), unless the parent
        # is a root (T(k) is read, R7)
        hand = go & has_grand & (dist < p.handover_radius)
        new_parent = None
        if hand.any():
            new_parent = parent.copy()
            new_parent[hand] = parent[ps[hand]]
        return Command(v, new_parent)

    def _step_bearing_only(self, obs: Observation) -> Command:
        """Algorithm 2 with bearings and a proximity detector (``sensing.model:
        bearing_only``).

        A robot that may move goes at ``S_m`` along the bearing to its parent; range is
        used only through the sensor's binary detector: to detect an ``eps``-meeting
        (R9, strict ``<``) and for the blocking test (R8), whose radius is the sensor's
        named choice ``bearing_blocking``: ``wait_for_merge`` (children must be within
        ``eps``) or ``ssr_proximity`` (within ``SSR``, as R8).  A child of a root that has
        met it holds still (it cannot hand over, and without a range it cannot slow down).
        ``gain`` and ``mode`` are not used.
        """
        p = self.problem
        s = obs.sensor
        parent = obs.parent
        me, ps, has, has_grand = self._links(parent)
        bearing = s.bearing(me, ps)
        met = s.within(me, ps, p.handover_radius, strict=True)
        radius = p.handover_radius if s.bearing_blocking == "wait_for_merge" else self.safe_range
        far = ~s.within(ps, me, radius)  # the parent's detector, on each of its children
        blocked = np.zeros(parent.shape[0], dtype=bool)
        blocked[ps[far & has]] = True
        go = has & ~blocked
        hold = met & ~has_grand  # met a root parent: nothing left to do
        v = bearing * ((go & ~hold) * p.max_speed)[:, None]
        if obs.task_velocity is not None:  # a root's own task (herding), gated as above
            v = v + obs.task_velocity * (~has & ~blocked)[:, None]
        hand = go & has_grand & met
        new_parent = None
        if hand.any():
            new_parent = parent.copy()
            new_parent[hand] = parent[ps[hand]]
        return Command(v, new_parent)
