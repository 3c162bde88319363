"""Algorithm 2: the hierarchical rendezvous controller (Sec. IV-C).

Every non-root robot tracks its parent in its group's shortest-path tree.  A robot with
children waits (is *blocked*) while any child is farther than ``SSR``.  A robot that is
not blocked moves toward its parent (Eq. 4) and, once within ``eps`` of it, hands over to
its grandparent: ``p(u) <- p(p(u))``.  Roots stand still (R10); a herding root moves
toward its goal only while all its children are within ``SSR`` (R14).

Vectorized over robots; robot ``u`` reads only its own sensor (its parent's position in
its own frame) and its parent's view of each of its children, plus the parent ids it
holds as messages.

References
----------
Algorithm 2 and Eq. (4); SEMANTICS R3 (gain), R7 (synchronous update), R8 (blocking,
``>``), R9 (re-parenting, strict ``<``, never to a root's parent), R10 (roots), R13.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import Command, Controller, Observation, saturate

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
        ``proportional`` (R3 default): ``v = sat(gain (q_p - q_u))``.
        ``constant_speed``: ``v = S_m`` along the bearing to the parent, shortened so a
        step never overshoots the parent.
    """

    name: ClassVar[str] = "hierarchical"
    uses_tree: ClassVar[bool] = True

    def __init__(self, safe_range: float, gain: float = 1.0, mode: str = "proportional"):
        if mode not in ("proportional", "constant_speed"):
            raise ValueError(f"unknown mode {mode!r}")
        self.safe_range = float(safe_range)
        self.gain = float(gain)
        self.mode = mode

    def step(self, obs: Observation) -> Command:
        p = self.problem
        parent = obs.parent
        n = parent.shape[0]
        kids = np.flatnonzero(parent >= 0)
        par = parent[kids]
        # u's own view of its parent, in u's frame
        rel = obs.sensor.relative(kids, par)
        dist = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        # the parent's view of each child decides blocking (R8: strictly farther than SSR)
        child_rel = obs.sensor.relative(par, kids)
        far = np.einsum("ij,ij->i", child_rel, child_rel) > self.safe_range**2
        blocked = np.zeros(n, dtype=bool)
        blocked[par[far]] = True
        # a NaN (unobservable) parent under strict sensing: stand still
        go = ~blocked[kids] & np.isfinite(dist)
        if self.mode == "proportional":
            v_k = saturate(self.gain * rel, p.max_speed)
        else:
            speed = np.minimum(p.max_speed, dist / p.dt)
            v_k = rel * (speed / np.maximum(dist, 1e-300))[:, None]
        v_k[~go] = 0.0
        v = np.zeros((n, 2))
        v[kids] = v_k
        # R9: hand over within eps, unless the parent is a root (T(k) read, R7)
        grand = parent[par]
        hand = go & (dist < p.merge_radius) & (grand >= 0)
        new_parent = None
        if hand.any():
            new_parent = parent.copy()
            new_parent[kids[hand]] = grand[hand]
        return Command(v, new_parent)
