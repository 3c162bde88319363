"""When robots have met: the paper's stop rule and the realizable one (issue 9 item 4).

The paper (Algorithm 2, Eq. 15) hands a robot over to its grandparent once it is within
``eps`` of its parent (R9) and stops the run when every counted robot is within ``eps``
of its leader (R4).  Real robots cannot do that: two GRITSbots closer than 0.135 m
collide, and barrier certificates keep the controlled points ``r_s`` (0.2 m) apart, so
with ``eps = 0.1 m`` Eq. (15) is never met.

The *realizable* rule (``meeting: {rule: realizable}``) keeps Algorithm 2's structure and
sizes both distances for robots that keep a spacing:

* hand-over (R9 with ``reach`` for ``eps``): a robot that is not blocked, whose parent is
  not a root, hands over ``p(u) <- p(p(u))`` when ``||q_u - q_p(u)|| < reach``
  (default ``r_s + 0.05`` m: a robot held off by the barrier at ``r_s`` still reaches);
* stop: a group with ``n`` counted members (besides its leader) has met when each of them
  is within ``R(n) = d K(n)`` of the leader, ``K(n) = min {K >= 1 : 3 K (K + 1) >= n}``:
  the hexagonal rings around the leader at spacing ``d`` (default ``1.25 r_s``) hold 6,
  12, 18, ... robots, so ``K(n)`` rings hold ``n``.  The run stops (terminated) at the
  first step ``k >= 1`` at which every group has met, with R4/R17's other conditions
  (no pending event, herding leaders at their goals).

Whatever rule stops the run, the engine records the first step each condition held
(``k_meet_paper``, ``k_meet_realizable``).  Both conditions depend only on positions and
groups, so the baselines stop by them as well.

References
----------
Eq. (15); SEMANTICS R4 (stop), R9 (hand-over, strict ``<``), R17 (pending events);
docs/semantics.md, "The realizable meeting rule".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ring_count", "realizable_radius", "MeetingRule", "MEETING_RULES"]

MEETING_RULES = ("paper", "realizable")


def ring_count(n) -> np.ndarray:
    """``K(n) = min {K >= 1 : 3 K (K + 1) >= n}``, vectorized over integer ``n >= 0``.

    Examples
    --------
    >>> ring_count([0, 1, 6, 7, 18, 19, 36, 37]).tolist()
    [1, 1, 1, 2, 2, 3, 3, 4]
    """
    n = np.asarray(n, dtype=np.int64)
    # the root of 3 K^2 + 3 K - n = 0, then one integer correction for rounding
    k0 = np.floor((np.sqrt(9.0 + 12.0 * n) - 3.0) / 6.0).astype(np.int64)
    k = k0 + (3 * k0 * (k0 + 1) < n)
    return np.maximum(k, 1)


def realizable_radius(n, spacing: float) -> np.ndarray:
    """The realizable stop radius ``R(n) = spacing * K(n)`` of a group of ``n`` counted
    members (:func:`ring_count`).

    Examples
    --------
    >>> realizable_radius([1, 6, 7, 18, 19], 0.25).tolist()
    [0.25, 0.25, 0.5, 0.5, 0.75]
    """
    return float(spacing) * ring_count(n)


@dataclass(frozen=True)
class MeetingRule:
    """The meeting rule of a run.

    Parameters
    ----------
    rule : {"paper", "realizable"}
        Which condition stops the run (the other is still recorded).
    reach : float or None
        Realizable hand-over distance (m); ``None`` under the paper rule (``eps``).
    spacing : float
        Ring spacing ``d`` of the realizable stop radius (m); used under both rules for
        ``k_meet_realizable``.
    """

    rule: str = "paper"
    reach: float | None = None
    spacing: float = 0.25

    def __post_init__(self):
        if self.rule not in MEETING_RULES:
            raise ValueError(f"unknown meeting rule {self.rule!r}: use paper or realizable")
        if self.rule == "realizable" and not (self.reach is not None and self.reach > 0):
            raise ValueError("the realizable meeting rule needs a positive reach")
        if not self.spacing > 0:
            raise ValueError(f"meeting spacing must be positive, got {self.spacing}")

    @property
    def realizable(self) -> bool:
        return self.rule == "realizable"

    def handover_radius(self, merge_radius: float) -> float:
        """The hand-over distance of Algorithm 2 (R9): ``eps``, or ``reach``."""
        return float(self.reach) if self.realizable else float(merge_radius)

    def radii(self, counted_root: np.ndarray, n_robots: int) -> np.ndarray:
        """Per counted robot, the realizable radius of its group (``counted_root[i]`` is
        its leader; groups sized by counting)."""
        sizes = np.bincount(counted_root, minlength=n_robots)
        return realizable_radius(sizes.take(counted_root), self.spacing).astype(float)

    def to_dict(self) -> dict:
        return {"rule": self.rule, "reach": self.reach, "spacing": self.spacing}
