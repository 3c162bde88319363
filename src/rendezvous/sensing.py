"""What a robot senses: relative positions of other robots, in its own frame.

A controller never reads world coordinates.  It asks a :class:`Sensor` for the position
of a *target* robot relative to an *observer* robot, expressed in the observer's local
frame (Sec. III-B: "each robot is equipped with local onboard sensors to estimate the
relative positions or bearings of the neighboring robots"; Remark 1: coordinate-free).
Every query is vectorized over (observer, target) pairs.

A robot's local frame is its own position rotated by a heading ``theta_u`` that no other
robot knows (for a unicycle, its body frame).  With ``frames=None`` every frame is aligned
with the world; the result is the same up to floating point, which the frame-invariance
test checks.

References
----------
Sec. III-B, Remark 1; SEMANTICS R13 (the default sensor keeps reporting a tracked parent
beyond ``S_R``, as the paper's proof assumes; ``strict_range`` makes it unobservable).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Frames", "Sensor", "random_frames"]


@dataclass(frozen=True)
class Frames:
    """Per-robot local frames: heading ``theta`` (N,) and origin ``origin`` (N, 2).

    A world vector ``w`` is ``R(theta_u)^T w`` in robot ``u``'s frame.  The origin is the
    robot's odometry origin; only differences reach a controller, so it cancels (up to
    rounding), but the sensor really computes through it.
    """

    theta: np.ndarray
    origin: np.ndarray

    @property
    def cos(self) -> np.ndarray:
        return np.cos(self.theta)

    @property
    def sin(self) -> np.ndarray:
        return np.sin(self.theta)


def random_frames(n: int, rng: np.random.Generator, offset_scale: float = 10.0) -> Frames:
    """Random headings in ``[0, 2 pi)`` and origins in a square of side ``2 offset_scale``."""
    return Frames(
        theta=rng.uniform(0.0, 2.0 * np.pi, n),
        origin=rng.uniform(-offset_scale, offset_scale, (n, 2)),
    )


class Sensor:
    """Relative sensing for all robots at one instant.

    The engine owns the sensor and updates it every step; controllers only call its
    query methods.

    Parameters
    ----------
    sensing_range : float
        ``S_R``.
    frames : Frames or None
        Local frames; ``None`` = aligned with the world.
    strict_range : bool
        When true, a target beyond ``S_R`` is not observed (NaN).
    """

    def __init__(self, sensing_range: float, frames: Frames | None = None, strict_range=False):
        self.sensing_range = float(sensing_range)
        self.frames = frames
        self.strict_range = bool(strict_range)
        self._q = np.empty((0, 2))
        if frames is not None:
            self._c = np.cos(frames.theta)
            self._s = np.sin(frames.theta)

    # -- engine side -------------------------------------------------------------------
    def update(self, positions: np.ndarray) -> None:
        self._q = positions

    def to_world(self, velocity_local: np.ndarray) -> np.ndarray:
        """Rotate each robot's command from its own frame to the world frame."""
        if self.frames is None:
            return velocity_local
        c, s = self._c, self._s
        vx, vy = velocity_local[:, 0], velocity_local[:, 1]
        return np.stack([c * vx - s * vy, s * vx + c * vy], axis=1)

    # -- controller side ---------------------------------------------------------------
    @property
    def n_robots(self) -> int:
        return self._q.shape[0]

    def relative(self, observers: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Position of ``targets[e]`` in the frame of ``observers[e]``, shape ``(E, 2)``."""
        q = self._q
        if self.frames is None:
            rel = np.take(q, targets, axis=0) - np.take(q, observers, axis=0)
        else:
            o = self.frames.origin[observers]
            c = self._c[observers]
            s = self._s[observers]
            a = q[targets] - o  # target in observer's odometry frame (before rotation)
            b = q[observers] - o  # observer itself
            ax = c * a[:, 0] + s * a[:, 1]
            ay = -s * a[:, 0] + c * a[:, 1]
            bx = c * b[:, 0] + s * b[:, 1]
            by = -s * b[:, 0] + c * b[:, 1]
            rel = np.stack([ax - bx, ay - by], axis=1)
        if self.strict_range:
            far = np.einsum("ij,ij->i", rel, rel) > self.sensing_range**2
            if far.any():
                rel = rel.copy()
                rel[far] = np.nan
        return rel

    def mutual(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both ends of each link sense each other: ``(b in a's frame, a in b's frame)``.

        With exact sensing and aligned frames the two views are ``r`` and ``-r``, computed
        once; otherwise each is measured from its own end.
        """
        if self.frames is None and not self.strict_range:
            # np.take gathers rows several times faster than fancy indexing
            r = np.take(self._q, b, axis=0) - np.take(self._q, a, axis=0)
            return r, -r
        return self.relative(a, b), self.relative(b, a)

    def neighbors(self, obstacles=None):
        """Every robot's neighbours within ``S_R``: ``(observer, target, rel)``.

        Both directions of each edge are listed; ``rel[e]`` is in ``observer[e]``'s frame.
        """
        from .graph import disk_edges

        e = disk_edges(self._q, self.sensing_range, obstacles)
        obs = np.concatenate([e[:, 0], e[:, 1]])
        tgt = np.concatenate([e[:, 1], e[:, 0]])
        return obs, tgt, self.relative(obs, tgt)
