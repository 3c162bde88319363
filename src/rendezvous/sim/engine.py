"""The simulation engine.

One object owns the clock, the random generator, the tree ``T(k)`` and the logs; the
algorithms it calls are pure array functions and a controller that sees only sensor
readings.  The loop is vectorized over robots: each step is a fixed number of numpy
operations whatever ``N`` is.

Step ``k`` (``k = 1..k_max``) maps ``q(k-1)`` to ``q(k)``.  After the update the engine
checks the stop condition (Eq. 15, R4) and records ``L`` (Eq. 13, R6), the largest
robot-to-parent distance (R13) and each robot's path length (Eq. 14, Theorem 3).

References
----------
SEMANTICS R1 (time), R2 (speed bound for every robot), R4 (stop), R5 (D_sum), R6 (L),
R7 (synchronous update), R13 (connectivity figures).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..controllers.base import Controller, Observation, Problem, saturate
from ..dynamics import SingleIntegrator
from ..grouping import Forest
from ..sensing import Frames, SensingModel, make_sensor

__all__ = ["Simulation", "StepInfo"]


@dataclass(frozen=True)
class StepInfo:
    k: int
    terminated: bool
    truncated: bool
    lyapunov: float


class Simulation:
    """A rendezvous run from initial positions, a forest and a controller.

    Parameters
    ----------
    positions : (N, 2) float array
        ``q(0)``.
    forest : Forest
        Groups and trees from ``A(0)`` (:func:`rendezvous.grouping.build_forest`).
    controller : Controller
    dt, max_speed, sensing_range, merge_radius, k_max : float / int
        ``dt`` (R1), ``S_m``, ``S_R``, ``eps``, ``k_max``.
    frames : Frames, optional
        Robots' local frames (default aligned with the world).
    record : {"full", "summary"}
        ``full`` keeps the trajectory ``(K+1, N, 2)``; ``summary`` only per-step scalars
        and the final positions (for very large swarms).
    seed : int or numpy SeedSequence, optional
        Seeds the run's generator (passed to the controller).
    sensing : SensingModel, optional
        The sensing model (default exact); ``noisy`` draws from a generator spawned from
        the run's generator.
    """

    def __init__(
        self,
        positions: np.ndarray,
        forest: Forest,
        controller: Controller,
        *,
        dt: float,
        max_speed: float,
        sensing_range: float,
        merge_radius: float,
        k_max: int,
        frames: Frames | None = None,
        strict_range: bool = False,
        record: str = "full",
        seed=None,
        sensing: SensingModel | None = None,
    ):
        if record not in ("full", "summary"):
            raise ValueError("record must be 'full' or 'summary'")
        self.q0 = np.array(positions, dtype=float, copy=True)
        self.forest = forest
        self.controller = controller
        self.dt = float(dt)
        self.max_speed = float(max_speed)
        self.sensing_range = float(sensing_range)
        self.merge_radius = float(merge_radius)
        self.k_max = int(k_max)
        self.frames = frames
        self.strict_range = strict_range
        self.record = record
        self.seed = seed
        self.sensing = sensing
        self.dynamics = SingleIntegrator()
        self.reset()

    # ------------------------------------------------------------------ life cycle --
    def reset(self) -> None:
        """Back to ``k = 0`` with a fresh generator from ``seed``."""
        n = self.q0.shape[0]
        self.rng = np.random.default_rng(self.seed)
        self.k = 0
        self.q = self.q0.copy()
        self._q_next = np.empty_like(self.q)
        self.parent = self.forest.parent.copy()
        self.root = self.forest.root.copy()
        self.active = np.ones(n, dtype=bool)
        self.is_leader = np.zeros(n, dtype=bool)
        self.is_leader[self.forest.leaders] = True
        self.sensor = make_sensor(
            self.sensing, self.sensing_range, self.frames, self.strict_range, self.rng
        )
        problem = Problem(
            n_robots=n,
            leaders=self.forest.leaders.copy(),
            dt=self.dt,
            max_speed=self.max_speed,
            sensing_range=self.sensing_range,
            merge_radius=self.merge_radius,
        )
        self.controller.reset(problem, self.rng)
        self._refresh_masks()
        k1 = self.k_max + 1
        self.trajectory = np.empty((k1, n, 2)) if self.record == "full" else None
        if self.trajectory is not None:
            self.trajectory[0] = self.q
        self.lyapunov = np.full(k1, np.nan)
        self.max_parent_distance = np.full(k1, np.nan)
        self.max_distance_to_leader = np.full(k1, np.nan)
        self.path_length = np.zeros(n)
        self.handovers: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        self.k_stop: int | None = None
        self.terminated = False
        self.truncated = False
        self._measure(0)

    def _refresh_masks(self) -> None:
        # robots that count in L, D_sum and the stop: active, non-leader, with a leader
        self._counted = self.active & ~self.is_leader & (self.root >= 0)
        self._counted_idx = np.flatnonzero(self._counted)
        self._counted_root = self.root[self._counted_idx]
        self._any_inactive = not self.active.all()

    def _measure(self, k: int) -> float:
        q = self.q
        d = np.take(q, self._counted_idx, axis=0) - np.take(q, self._counted_root, axis=0)
        x = d[:, 0]
        y = d[:, 1]
        dl = np.sqrt(x * x + y * y)
        self.lyapunov[k] = dl.sum()
        dmax = dl.max() if dl.size else 0.0
        self.max_distance_to_leader[k] = dmax
        if self.trajectory is None:
            # no trajectory to compute it from afterwards: measure it now (R13)
            self.max_parent_distance[k] = self._parent_distance(q, self.parent)
        return dmax

    @staticmethod
    def _parent_distance(q: np.ndarray, parent: np.ndarray) -> float:
        kids = np.flatnonzero(parent >= 0)
        if not kids.size:
            return 0.0
        e = np.take(q, kids, axis=0) - np.take(q, parent[kids], axis=0)
        return float(np.sqrt((e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]).max()))

    # ------------------------------------------------------------------------ step --
    def _advance(self) -> None:
        k = self.k + 1
        sensor = self.sensor
        sensor.update(self.q)
        cmd = self.controller.step(
            Observation(k, sensor, self.parent, self.root, self.active, self.is_leader)
        )
        v, speed = saturate(sensor.to_world(cmd.velocity), self.max_speed)  # R2
        if self._any_inactive:
            v[~self.active] = 0.0
            speed = np.where(self.active, speed, 0.0)
        q_next = self.dynamics.step(self.q, v, self.dt, self._q_next)
        self._q_next = self.q
        self.q = q_next
        self.path_length += self.dt * speed
        new_parent = cmd.new_parent
        if new_parent is not None:
            changed = np.flatnonzero(new_parent != self.parent)
            if changed.size:
                self.handovers.append(
                    (k, changed, self.parent[changed], new_parent[changed].astype(np.intp))
                )
                self.parent = np.array(new_parent, dtype=np.intp, copy=True)
        self.k = k
        if self.trajectory is not None:
            self.trajectory[k] = q_next
        if self._measure(k) <= self.merge_radius:  # Eq. 15 / R4
            self.terminated = True
            self.k_stop = k
        elif k >= self.k_max:
            self.truncated = True

    def step(self) -> StepInfo:
        """Advance one step ``k -> k + 1`` (Gymnasium-style terminated / truncated)."""
        if self.terminated or self.truncated:
            raise RuntimeError("the run has ended; call reset()")
        self._advance()
        return StepInfo(self.k, self.terminated, self.truncated, float(self.lyapunov[self.k]))

    def parent_history(self) -> np.ndarray:
        """``(K+1, N)`` tree in force after each step, rebuilt from the hand-over log."""
        n = self.q0.shape[0]
        hist = np.empty((self.k + 1, n), dtype=np.intp)
        hist[0] = self.forest.parent
        events = {k: (r, new) for k, r, _, new in self.handovers}
        for k in range(1, self.k + 1):  # a loop over time, outside the simulation step
            hist[k] = hist[k - 1]
            if k in events:
                r, new = events[k]
                hist[k, r] = new
        return hist

    def _finish(self) -> None:
        """Per-step figures computed from the trajectory, batched over time (R13)."""
        if self.trajectory is None:
            return
        traj = self.trajectory[: self.k + 1]
        hist = self.parent_history()
        has = hist >= 0
        par = np.where(has, hist, np.arange(hist.shape[1])[None, :])
        e = traj - np.take_along_axis(traj, par[:, :, None], axis=1)
        dist = np.sqrt(e[..., 0] ** 2 + e[..., 1] ** 2)
        self.max_parent_distance[: self.k + 1] = dist.max(axis=1) if dist.size else 0.0

    def run(self, progress=None, progress_every: int = 200, config=None, seed=None):
        """Run to the stop condition or ``k_max`` and return a :class:`RunResult`.

        ``progress(k, k_max)`` is called every ``progress_every`` steps; ``config`` and
        ``seed`` are stored in the result as given.
        """
        from ..results import RunResult

        t0 = time.perf_counter()
        advance = self._advance
        while not (self.terminated or self.truncated):
            advance()
            if progress is not None and self.k % progress_every == 0:
                progress(self.k, self.k_max)
        self._finish()
        wall = time.perf_counter() - t0
        if progress is not None:
            progress(self.k, self.k_max)
        return RunResult.from_simulation(self, wall_time=wall, config=config, seed=seed)
