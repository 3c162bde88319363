"""Connectivity-preserving consensus of Ji and Egerstedt [4], adapted to a given root.

Each edge ``(i, j)`` carries the tension ``V_ij = ||l_ij||^2 / (Delta - ||l_ij||)``, with
``l_ij = q_i - q_j`` and ``Delta = S_R``; its gradient gives the weighted consensus law

    v_i = gain * sum_{j in E_i(k)} (2 Delta - ||l_ij||) / (Delta - ||l_ij||)^2 (q_j - q_i).

The weight grows without bound as an edge stretches toward ``Delta``, so in continuous
time no edge of the initial graph ever breaks.  Edges are kept with hysteresis (their
paper's ``Delta - epsilon`` rule): every robot remembers the neighbours it had at the start
and adds a newly sensed robot once it is within ``Delta - hysteresis``; a remembered edge
is never dropped.  That memory is the controller's state (each robot's own neighbour
list).  Roots have ``v = 0``; the engine bounds speeds to ``S_m`` (R2).

In discrete time with the speed bound, a remembered edge can still be stretched past
``Delta`` by a step; its weight is then evaluated at ``Delta (1 - 1e-9)``, the strongest
pull, and the edge is kept.  Under ``sensing.strict_range`` an edge whose robot is no
longer observable is dropped.

The paper implemented this variant and left it out of Table I because it converged more
slowly than [11].  At the paper's settings the weight at short range is about
``2 / Delta = 2.5`` per second, larger than [11]'s gain 1, so under the speed bound it is
not slower here; ``rendezvous compare --algorithms ...,connectivity`` shows it.

Vectorized over robots and edges.

References
----------
M. Ji, M. Egerstedt, "Distributed coordination control of multiagent systems while
preserving connectedness", IEEE Trans. Robotics 23(4), 2007 (the paper's [4]); Sec. V-D of
the paper; SEMANTICS R2, R25.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ._neighbors import group_neighbor_pairs, held_still
from .base import Command, Controller, Observation, Problem

__all__ = ["ConnectivityConsensus"]


class ConnectivityConsensus(Controller):
    """Ji and Egerstedt's weighted (edge-tension) consensus with edge memory.

    Parameters
    ----------
    gain : float
        Overall gain (1).
    hysteresis : float
        A newly sensed robot becomes a (remembered) neighbour when within
        ``Delta - hysteresis`` metres; their paper's ``epsilon``.
    delta : float, optional
        ``Delta``, the range at which the tension blows up (default ``S_R``).
    """

    name: ClassVar[str] = "connectivity"

    def __init__(self, gain: float = 1.0, hysteresis: float = 0.05, delta: float | None = None):
        if not gain > 0:
            raise ValueError(f"gain must be positive, got {gain}")
        if not hysteresis >= 0:
            raise ValueError(f"hysteresis must be non-negative, got {hysteresis}")
        if delta is not None and not delta > hysteresis:
            raise ValueError(f"delta must exceed hysteresis, got {delta}")
        self.gain = float(gain)
        self.hysteresis = float(hysteresis)
        self.delta = delta

    def reset(self, problem: Problem, rng: np.random.Generator) -> None:
        super().reset(problem, rng)
        self._delta = float(self.delta or problem.sensing_range)
        if not self._delta > self.hysteresis:
            raise ValueError("hysteresis must be smaller than the sensing range")
        self._edges: np.ndarray | None = None  # remembered directed edges, key o * N + t

    def step(self, obs: Observation) -> Command:
        n = obs.parent.shape[0]
        o, t = group_neighbor_pairs(obs)
        cur = o.astype(np.int64) * n + t
        old = self._edges
        cand = cur if old is None else np.union1d(old, cur)
        co, ct = np.divmod(cand, n)
        rel = obs.sensor.relative(co, ct)
        dist = np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2)
        delta = self._delta
        if old is None:
            keep = np.ones(cand.size, dtype=bool)  # the initial graph A(0)
        else:
            keep = np.isin(cand, old, assume_unique=True) | (dist <= delta - self.hysteresis)
        # robots that left the run, or a strict sensor lost them, drop out of the memory
        keep &= obs.active[co] & obs.active[ct] & np.isfinite(dist)
        self._edges = cand[keep]
        co, ct, rel, dist = co[keep], ct[keep], rel[keep], dist[keep]
        d = np.minimum(dist, delta * (1.0 - 1e-9))
        w = self.gain * (2.0 * delta - d) / (delta - d) ** 2
        v = np.empty((n, 2))
        v[:, 0] = np.bincount(co, weights=w * rel[:, 0], minlength=n)
        v[:, 1] = np.bincount(co, weights=w * rel[:, 1], minlength=n)
        v[held_still(obs)] = 0.0
        return Command(v)
