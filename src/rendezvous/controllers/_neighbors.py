"""Neighbour lists for the baseline controllers: who each robot senses, as flat edge
arrays sorted by observer, and padded per-robot views for set-valued rules.

Private helpers of :mod:`consensus`, :mod:`circumcenter` and :mod:`connectivity`; every
function is vectorized over robots.
"""

from __future__ import annotations

import numpy as np

from .base import Observation

__all__ = ["group_neighbor_pairs", "slots", "held_still"]


def group_neighbor_pairs(obs: Observation) -> tuple[np.ndarray, np.ndarray]:
    """Sensed pairs ``(observer, target)`` between active robots of the same group.

    Both directions are listed, sorted by observer then target.  With one group (Scenario
    1) this is exactly the current ``S_R``-disk graph of R25/R26.  A robot knows its
    group (its leader's id) as a message, like its parent in Algorithm 2.
    """
    o, t = obs.sensor.neighbor_pairs()
    keep = (obs.root[o] == obs.root[t]) & obs.active[o] & obs.active[t]
    if not keep.all():
        o, t = o[keep], t[keep]
    return o, t


def slots(observers: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """Column of each edge in its observer's row, for edges sorted by observer.

    Returns ``(column (E,), width)`` with ``width`` = the largest degree.
    """
    deg = np.bincount(observers, minlength=n)
    start = np.concatenate([[0], np.cumsum(deg)[:-1]])
    col = np.arange(observers.size) - start[observers]
    return col, int(deg.max()) if n else 0


def held_still(obs: Observation) -> np.ndarray:
    """Robots a baseline must not move: roots (R10, R25, R26) and inactive robots."""
    return obs.is_leader | ~obs.active
