"""The result of a run: plain arrays and numbers, saved and loaded without the simulator.

Plotting, reports and export read a :class:`RunResult`; they never run a simulation.  A
result is built from the engine's log record only (:meth:`RunResult.from_log`, from
:class:`rendezvous.sim.log.RunLog`), and is frozen: its arrays are read-only.

A result holds the run's header (sizes, parameters, ``k_stop``, seed, config, version)
and five sub-records:

=================  ===================================================================
``motion``         :class:`Motion`: positions, trajectory, per-step L and distances,
                   path lengths, the counted mask, group connectivity (R4-R6, R13)
``trees``          :class:`Trees`: leaders, groups and trees of ``A(0)``, hand-overs,
                   the parents and groups each regeneration changed (Algorithm 2, R12)
``faults``         :class:`Faults`: events, regenerations, leader changes, orphans,
                   Algorithm 1 figures (R15-R18, R20)
``herding``        :class:`HerdingFigures`: goals and completion steps (R14)
``obstacle_info``  :class:`ObstacleFigures`: polygons and robots inside (R19)
``physical``       :class:`Physical`: the dynamics, barrier and meeting rule, real
                   poses, both meeting steps, distances, arena exits (issue 9)
=================  ===================================================================

Every field of the sub-records is also readable under its flat name, as before the
grouping (``result.trajectory``, ``result.handover_k``, ``result.herding_goal_step``,
...; :data:`FLAT_NAMES`).  Result folders keep the flat names too (``run.json``,
``result.npz``, ``config.yaml``), so folders written before the grouping load unchanged.

The keys of :meth:`RunResult.to_dict` are the stable JSON output of
``rendezvous run --json`` (documented in the README).
"""

from __future__ import annotations

import json
import operator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .io import atomic_savez, atomic_write_json, atomic_write_text
from .obstacles import obstacle_fields, obstacle_summary
from .metrics import d_sum, group_connectivity_tree, parent_history, theorem3_ratio

__all__ = ["RunResult", "Motion", "Trees", "Faults", "HerdingFigures", "ObstacleFigures",
           "Physical", "FLAT_NAMES"]


class _Record:
    """Base of the frozen records: arrays are made read-only, also after unpickling."""

    def __post_init__(self):
        self._lock()

    def _lock(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v.flags.writeable = False

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._lock()


@dataclass(frozen=True, eq=False)
class Motion(_Record):
    """Where the robots went and the per-step figures.

    Attributes
    ----------
    initial_positions, final_positions : (N, 2) float arrays
        ``q(0)`` and ``q(K)``.
    trajectory : (K+1, N, 2) float array or None
        Positions at every step (``None`` when recorded in summary mode).  With
        ``output.every: K`` only the kept steps' rows (``trajectory_steps``); with
        ``output.store: disk`` a read-only memory map of the run folder's
        ``trajectory.npy`` (:mod:`rendezvous.store`).
    lyapunov : (K+1,) float array
        ``L`` (Eq. 13, R6) over counted robots.
    max_parent_distance : (K+1,) float array
        Largest robot-to-parent distance in the tree in force after step ``k`` (R13).
    max_distance_to_leader : (K+1,) float array
        Largest distance of a counted robot to its leader (the stop, Eq. 15).
    path_length : (N,) float array
        Distance travelled by each robot up to ``K``.
    counted : (N,) bool array
        Robots counted in ``L``, ``D_sum`` and the stop at the end (active non-leaders
        with a leader).
    counted_path_length : (N,) float array or None
        Distance travelled while counted (Eq. 14 under faults, R16-R17); ``None`` in runs
        without events (then ``path_length`` of the counted robots).
    group_connected : (K+1, M) bool array or None
        Whether each group's induced sensing graph is connected at step ``k`` (R13).
    trajectory_steps : (F,) int array or None
        The step of each row of ``trajectory`` (and ``poses``) when not every step was
        kept (``output.every > 1``: 0, the multiples of ``every`` and ``K``,
        :func:`rendezvous.store.kept_steps`); ``None``: row ``k`` is step ``k``.
    """

    initial_positions: np.ndarray
    final_positions: np.ndarray
    trajectory: np.ndarray | None
    lyapunov: np.ndarray
    max_parent_distance: np.ndarray
    max_distance_to_leader: np.ndarray
    path_length: np.ndarray
    counted: np.ndarray
    counted_path_length: np.ndarray | None = None
    group_connected: np.ndarray | None = None
    trajectory_steps: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Trees(_Record):
    """Groups and trees: those of ``A(0)`` and every change to them.

    Attributes
    ----------
    leaders : (M,) int array
        The initial leaders ``D``, in group order.
    root : (N,) int array
        The group (leader) of each robot in ``A(0)`` (Eq. 2).
    initial_parent, final_parent : (N,) int arrays
        The trees ``T(0)`` and ``T(K)`` (``-1``: root).
    tree_distance : (N,) float array
        Each robot's distance to its leader along ``T(0)`` (Theorem 3).
    handover_k, handover_robot, handover_old, handover_new : int arrays
        One row per hand-over ``p(u) <- p(p(u))`` (Algorithm 2): step, robot, old and new
        parent; a hand-over acts at the end of its step.
    final_root : (N,) int array or None
        The group of each robot at the end (``-1``: none).
    final_leaders : list of int or None
        The leader of each group at the end (``-1``: dissolved, R18).
    regen_k, regen_robot, regen_old, regen_new : int arrays or None
        Parents changed by each regeneration (R12), acting at the start of its step.
    regroup_k, regroup_robot, regroup_old, regroup_new : int arrays or None
        Groups changed by each regeneration (R18).
    """

    leaders: np.ndarray
    root: np.ndarray
    initial_parent: np.ndarray
    final_parent: np.ndarray
    tree_distance: np.ndarray
    handover_k: np.ndarray
    handover_robot: np.ndarray
    handover_old: np.ndarray
    handover_new: np.ndarray
    final_root: np.ndarray | None = None
    final_leaders: list | None = None
    regen_k: np.ndarray | None = None
    regen_robot: np.ndarray | None = None
    regen_old: np.ndarray | None = None
    regen_new: np.ndarray | None = None
    regroup_k: np.ndarray | None = None
    regroup_robot: np.ndarray | None = None
    regroup_old: np.ndarray | None = None
    regroup_new: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Faults(_Record):
    """Events, faults and Algorithm 1 (R15-R18, R20).

    Attributes
    ----------
    events, regenerations, leader_changes, orphan_intervals : lists of dicts
        Every event applied (R15-R17), every topology change with its Algorithm 1
        figures and regenerated trees (R12), every leader change, every orphan spell
        (R18; ``to_step`` ``None`` while still open at the end).
    final_orphans, mobility_faulty, disconnected : lists of int
        Robots orphaned, mobility-faulty and disconnected at the end.
    algorithm1 : dict or None
        Algorithm 1 figures on ``A(0)`` (R20).
    """

    events: list = field(default_factory=list)
    regenerations: list = field(default_factory=list)
    leader_changes: list = field(default_factory=list)
    orphan_intervals: list = field(default_factory=list)
    final_orphans: list = field(default_factory=list)
    mobility_faulty: list = field(default_factory=list)
    disconnected: list = field(default_factory=list)
    algorithm1: dict | None = None


@dataclass(frozen=True, eq=False)
class HerdingFigures(_Record):
    """Herding (R14): ``goals`` (one ``[x, y]`` or ``None`` per group, or ``None`` without
    herding) and its two completion figures, ``goal_step`` (every herding leader within
    ``eps`` of its goal) and ``complete_step`` (that and Eq. 15)."""

    goals: list | None = None
    goal_step: int | None = None
    complete_step: int | None = None


@dataclass(frozen=True, eq=False)
class ObstacleFigures(_Record):
    """Obstacles (R19): ``polygons`` (vertex lists, ``None`` without obstacles),
    ``inside`` ``(K+1,)`` robots inside an obstacle after each step (``None`` when not
    known per step), ``inside_final`` (at the final positions)."""

    polygons: list | None = None
    inside: np.ndarray | None = None
    inside_final: int | None = None


@dataclass(frozen=True, eq=False)
class Physical(_Record):
    """Real robots (issue 9): the motion model, collision avoidance and meeting rule.

    Attributes
    ----------
    dynamics : str
        The motion model (``single_integrator``, ``unicycle``).
    barrier : bool
        Whether a barrier certificate filtered the commands.
    meeting_rule : str
        ``paper`` (Eq. 15, R4) or ``realizable`` (:mod:`rendezvous.sim.meeting`): the
        rule that stops the run.
    k_meet_paper, k_meet_realizable : int or None
        First step at which Eq. (15) held / the realizable condition held (with the
        R4/R17 conditions), up to the end of the run; ``None``: not within the run.
    poses : (K+1, N, 3) float array or None
        Real ``(x, y, theta)`` of the axle centres (unicycles, full recording).
    final_real_positions : (N, 2) float array or None
        The robots' real positions at the end (the axle centres of unicycles).
    min_pair_distance : float or None
        Smallest distance between two robots' real positions over the run.
    min_collision_center_distance : float or None
        Unicycles: the same for the testbed's collision centres, 0.025 m ahead of the
        axle (they collide below 0.135 m).
    arena_exits : int or None
        Robots outside the arena at some step (real positions).
    wheel_saturated_steps : int or None
        Unicycles: steps in which some robot's command needed a wheel over its limit.
    barrier_infeasible_steps, barrier_solved_steps : int or None
        With a barrier: steps whose QP had no solution (zero velocities) / needed a QP.
    """

    dynamics: str = "single_integrator"
    barrier: bool = False
    meeting_rule: str = "paper"
    k_meet_paper: int | None = None
    k_meet_realizable: int | None = None
    poses: np.ndarray | None = None
    final_real_positions: np.ndarray | None = None
    min_pair_distance: float | None = None
    min_collision_center_distance: float | None = None
    arena_exits: int | None = None
    wheel_saturated_steps: int | None = None
    barrier_infeasible_steps: int | None = None
    barrier_solved_steps: int | None = None


_PHYSICAL_META = ("dynamics", "barrier", "meeting_rule", "k_meet_paper", "k_meet_realizable",
                  "min_pair_distance", "min_collision_center_distance", "arena_exits",
                  "wheel_saturated_steps", "barrier_infeasible_steps", "barrier_solved_steps")

# flat name (the result's fields before the grouping; run.json / result.npz names) ->
# (sub-record, attribute), in the order of the flat fields
FLAT_NAMES: dict[str, tuple[str, str]] = {
    **{n: ("motion", n) for n in (
        "initial_positions", "final_positions", "trajectory", "lyapunov",
        "max_parent_distance", "max_distance_to_leader", "path_length", "counted",
        "counted_path_length", "group_connected", "trajectory_steps")},
    **{n: ("trees", n) for n in (
        "leaders", "root", "initial_parent", "final_parent", "tree_distance", "handover_k",
        "handover_robot", "handover_old", "handover_new", "final_root", "final_leaders",
        "regen_k", "regen_robot", "regen_old", "regen_new", "regroup_k", "regroup_robot",
        "regroup_old", "regroup_new")},
    **{n: ("faults", n) for n in (
        "events", "regenerations", "leader_changes", "orphan_intervals", "final_orphans",
        "mobility_faulty", "disconnected", "algorithm1")},
    "herding_goals": ("herding", "goals"),
    "herding_goal_step": ("herding", "goal_step"),
    "herding_complete_step": ("herding", "complete_step"),
    "obstacles": ("obstacle_info", "polygons"),
    "inside_obstacle": ("obstacle_info", "inside"),
    "inside_obstacle_final": ("obstacle_info", "inside_final"),
    **{n: ("physical", n) for n in _PHYSICAL_META + ("poses", "final_real_positions")},
}
_SUB = {"motion": Motion, "trees": Trees, "faults": Faults, "herding": HerdingFigures,
        "obstacle_info": ObstacleFigures, "physical": Physical}
# the header fields, stored as they are
_HEADER = ("n_robots", "dt", "sensing_range", "merge_radius", "max_speed", "k_max", "steps",
           "k_stop", "converged", "truncated", "controller", "seed", "version", "wall_time")

_ARRAYS = (
    "initial_positions",
    "final_positions",
    "trajectory",
    "leaders",
    "root",
    "initial_parent",
    "final_parent",
    "tree_distance",
    "lyapunov",
    "max_parent_distance",
    "max_distance_to_leader",
    "path_length",
    "counted",
    "handover_k",
    "handover_robot",
    "handover_old",
    "handover_new",
    "group_connected",
    "inside_obstacle",
    "final_root",
    "counted_path_length",
    "regen_k",
    "regen_robot",
    "regen_old",
    "regen_new",
    "regroup_k",
    "regroup_robot",
    "regroup_old",
    "regroup_new",
    "poses",
    "final_real_positions",
    "trajectory_steps",
)
# run.json keys in the order the flat result wrote them
_META = (
    "n_robots", "dt", "sensing_range", "merge_radius", "max_speed", "k_max", "steps",
    "k_stop", "converged", "truncated", "controller", "seed", "version", "wall_time",
    "obstacles", "inside_obstacle_final", "events", "regenerations", "leader_changes",
    "orphan_intervals", "final_orphans", "mobility_faulty", "disconnected",
    "final_leaders", "algorithm1", "herding_goals", "herding_goal_step",
    "herding_complete_step",
    *_PHYSICAL_META,
)


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything a run produced: a header and five sub-records.

    Arrays are indexed by step ``k = 0..K`` (``K = k_stop`` or ``k_max``) and robot, and
    are read-only.  Every sub-record field is also an attribute of the result under its
    flat name (:data:`FLAT_NAMES`): ``result.trajectory`` is
    ``result.motion.trajectory``, ``result.herding_goal_step`` is
    ``result.herding.goal_step``, ``result.obstacles`` is
    ``result.obstacle_info.polygons``.

    Attributes
    ----------
    n_robots, dt, sensing_range, merge_radius, max_speed, k_max : int / float
        ``N``, ``dt`` (R1), ``S_R``, ``eps``, ``S_m``, ``k_max``.
    steps : int
        ``K``, the steps run.
    k_stop : int or None
        Eq. (15); ``None`` when the run was truncated at ``k_max``.
    converged, truncated : bool
        Stopped by Eq. (15) / at ``k_max``.
    motion : Motion
    trees : Trees
    faults : Faults
    herding : HerdingFigures
    obstacle_info : ObstacleFigures
    physical : Physical
    controller : str
    seed : int or None
    config : dict
        The resolved scenario.
    version : str
        The package version that ran it.
    wall_time : float
        Seconds the run took.
    """

    n_robots: int
    dt: float
    sensing_range: float
    merge_radius: float
    max_speed: float
    k_max: int
    steps: int
    k_stop: int | None
    converged: bool
    truncated: bool
    motion: Motion
    trees: Trees
    faults: Faults = field(default_factory=Faults)
    herding: HerdingFigures = field(default_factory=HerdingFigures)
    obstacle_info: ObstacleFigures = field(default_factory=ObstacleFigures)
    physical: Physical = field(default_factory=Physical)
    controller: str = "hierarchical"
    seed: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    version: str = __version__
    wall_time: float = float("nan")

    # ---------------------------------------------------------------- construction --
    @classmethod
    def from_flat(cls, **values) -> "RunResult":
        """A result from its flat fields (the names of ``run.json`` and ``result.npz``,
        :data:`FLAT_NAMES` plus the header and ``config``); absent optional fields take
        their defaults."""
        head = {}
        parts: dict[str, dict] = {name: {} for name in _SUB}
        for key, value in values.items():
            if key in FLAT_NAMES:
                sub, attr = FLAT_NAMES[key]
                parts[sub][attr] = value
            elif key in _HEADER or key == "config":
                head[key] = value
            else:
                raise TypeError(f"RunResult has no field {key!r}")
        return cls(**head, **{sub: _SUB[sub](**kw) for sub, kw in parts.items()})

    @classmethod
    def from_log(cls, log, wall_time: float = float("nan"), config=None, seed=None,
                 progress=None) -> "RunResult":
        """The result of a finished run, from the engine's log record only.

        Parameters
        ----------
        log : rendezvous.sim.log.RunLog
            Filled and finished by the engine
            (:meth:`rendezvous.sim.engine.Simulation.finish`).
        wall_time : float
        config : dict, optional
            Stored as given.
        seed : int, optional
            Stored as given (default: the engine's seed when it is an int).
        progress : callable, optional
            ``progress(done, total, phase="connectivity")`` around the post-run group
            connectivity figures (R13).

        Notes
        -----
        The figures computed here from the log, after the run: each group's
        connectivity at every step (R13, from the trajectory, following group membership
        over time; or as measured during a summary run) and the robots inside obstacles
        at every step (R19).
        """
        from .sim.log import change_arrays

        if log.final_positions is None:
            raise ValueError("the run's log is not finished: call Simulation.finish() first")
        k_end = int(log.steps)
        if log.record_every is None:
            traj = None if log.trajectory is None else log.trajectory[: k_end + 1].copy()
            poses = None if log.poses is None else log.poses[: k_end + 1].copy()
        else:  # the recorder's kept rows; a memory map of a streamed file is not copied
            traj, poses = (None if a is None else a if isinstance(a, np.memmap) else a.copy()
                           for a in (log.trajectory, log.poses))
        hk, hr, ho, hn = change_arrays(log.handovers)
        connected = None
        if log.connectivity == "off":
            pass
        elif log.measured_live:  # summary or recorded (issue 12): measured every step
            live = log.group_connected_live
            connected = None if live is None else live[: k_end + 1].copy()
        else:
            if progress is not None:
                progress(0, 1, phase="connectivity")
            # tree first (issue 12): the full component count only on the steps where
            # some parent link is not a sensing edge; equal to the full check
            segments = log.membership if len(log.membership) > 1 else [
                (0, log.initial_root, log.leaders)]
            parents = parent_history(log.initial_parent, log.regen_log, log.handovers, k_end)
            connected = group_connectivity_tree(traj, parents, segments, log.sensing_range,
                                                obstacles=log.obstacles)
            if progress is not None:
                progress(1, 1, phase="connectivity")
        rk, rr, ro, rn = change_arrays(log.regen_log)
        gk, gr, go, gn = change_arrays(log.regroup_log)
        goals = log.herding_goals
        obst = obstacle_fields(log.obstacles, None if log.measured_live else traj,
                               log.final_positions,
                               counted=None if log.inside_obstacle is None
                               else log.inside_obstacle[: k_end + 1].copy())
        return cls(
            n_robots=int(log.n_robots),
            dt=log.dt,
            sensing_range=log.sensing_range,
            merge_radius=log.merge_radius,
            max_speed=log.max_speed,
            k_max=log.k_max,
            steps=k_end,
            k_stop=log.k_stop,
            converged=bool(log.terminated),
            truncated=bool(log.truncated),
            motion=Motion(
                initial_positions=log.initial_positions.copy(),
                final_positions=log.final_positions.copy(),
                trajectory=traj,
                lyapunov=log.lyapunov[: k_end + 1].copy(),
                max_parent_distance=log.max_parent_distance[: k_end + 1].copy(),
                max_distance_to_leader=log.max_distance_to_leader[: k_end + 1].copy(),
                path_length=log.path_length.copy(),
                counted=log.counted.copy(),
                counted_path_length=None if log.counted_path is None else log.counted_path.copy(),
                group_connected=connected,
                trajectory_steps=(None if log.record_every in (None, 1)
                                  else np.asarray(log.trajectory_steps, dtype=np.intp).copy()),
            ),
            trees=Trees(
                leaders=log.leaders.copy(),
                root=log.initial_root.copy(),
                initial_parent=log.initial_parent.copy(),
                final_parent=log.final_parent.copy(),
                tree_distance=log.tree_distance.copy(),
                handover_k=hk, handover_robot=hr, handover_old=ho, handover_new=hn,
                final_root=log.final_root.copy(),
                final_leaders=list(log.final_leaders),
                regen_k=rk, regen_robot=rr, regen_old=ro, regen_new=rn,
                regroup_k=gk, regroup_robot=gr, regroup_old=go, regroup_new=gn,
            ),
            faults=Faults(
                events=list(log.events),
                regenerations=list(log.regenerations),
                leader_changes=list(log.leader_changes),
                orphan_intervals=log.orphan_spells(),
                final_orphans=list(log.final_orphans),
                mobility_faulty=list(log.mobility_faulty),
                disconnected=list(log.disconnected),
                algorithm1=log.algorithm1,
            ),
            herding=HerdingFigures(
                goals=None if goals is None else [
                    None if not np.isfinite(g).all() else [float(g[0]), float(g[1])]
                    for g in goals],
                goal_step=log.herding_goal_step,
                complete_step=log.herding_complete_step,
            ),
            obstacle_info=ObstacleFigures(
                polygons=obst.get("obstacles"),
                inside=obst.get("inside_obstacle"),
                inside_final=obst.get("inside_obstacle_final"),
            ),
            physical=Physical(
                dynamics=log.dynamics,
                barrier=bool(log.barrier),
                meeting_rule=log.meeting_rule,
                k_meet_paper=log.k_meet_paper,
                k_meet_realizable=log.k_meet_realizable,
                poses=poses,
                final_real_positions=(None if log.final_real_positions is None
                                      else log.final_real_positions.copy()),
                min_pair_distance=log.min_pair_distance,
                min_collision_center_distance=log.min_collision_center_distance,
                arena_exits=log.arena_exits,
                wheel_saturated_steps=log.wheel_saturated_steps,
                barrier_infeasible_steps=log.barrier_infeasible_steps,
                barrier_solved_steps=log.barrier_solved_steps,
            ),
            controller=log.controller,
            seed=seed if seed is not None else (log.seed if isinstance(log.seed, int) else None),
            config=dict(config or {}),
            wall_time=wall_time,
        )

    def flat(self) -> dict[str, Any]:
        """Every field under its flat name (header, :data:`FLAT_NAMES`, ``config``)."""
        out = {name: getattr(self, name) for name in _HEADER}
        out.update({name: getattr(self, name) for name in FLAT_NAMES})
        out["config"] = self.config
        return out

    # -------------------------------------------------------------------- metrics --
    @property
    def d_sum(self) -> float:
        """Eq. (14), R5: total distance of the counted non-leaders up to ``K``.

        Under faults (R16-R17) a robot's steps count only while it is counted.
        """
        if self.counted_path_length is not None:
            return float(self.counted_path_length.sum())
        return d_sum(self.path_length, self.counted)

    @property
    def real_trajectory(self) -> np.ndarray | None:
        """``(K+1, N, 2)`` real positions: the axle centres (``poses[..., :2]``) of
        unicycles, else the trajectory (the controlled points are the robots); ``None``
        in summary recording.  Figures draw these (issue 9 item 2)."""
        poses = self.physical.poses
        return self.trajectory if poses is None else poses[..., :2]

    @property
    def recorded_steps(self) -> np.ndarray | None:
        """The step of each row of :attr:`trajectory` (``0..K`` unless ``output.every``
        kept fewer, :attr:`trajectory_steps`); ``None`` in summary recording."""
        if self.trajectory is None:
            return None
        kept = self.motion.trajectory_steps
        return np.arange(self.steps + 1) if kept is None else kept

    def trajectory_rows(self, steps) -> np.ndarray:
        """The rows of :attr:`trajectory` that hold ``steps`` (each a kept step: with
        ``output.every > 1`` other steps have no row, ``ValueError``)."""
        steps = np.asarray(steps, dtype=np.intp)
        kept = self.motion.trajectory_steps
        if kept is None:
            return steps
        rows = np.searchsorted(kept, steps)
        bad = (rows >= kept.size) | (kept[np.minimum(rows, kept.size - 1)] != steps)
        if bad.any():
            raise ValueError(f"step {int(steps[bad].flat[0])} was not kept (output.every: "
                             f"rows are steps {kept[:3].tolist()}...)")
        return rows

    def pair_distance_min(self) -> float | None:
        """:attr:`min_pair_distance`, or, when the run did not measure it, computed from
        the real trajectory (``None`` in summary recording or for one robot)."""
        d = self.physical.min_pair_distance
        if d is None:
            traj = self.real_trajectory
            if traj is None:
                return None
            from .metrics import min_pair_distance_over

            d = min_pair_distance_over(traj)
        return float(d) if np.isfinite(d) else None

    @property
    def orphans(self) -> list[int]:
        """Robots that were orphans (R18) at some time in the run."""
        return sorted({o["robot"] for o in self.orphan_intervals})

    @property
    def counted_robots(self) -> int:
        """Robots counted in ``L`` and the stop at the end of the run."""
        return int(np.asarray(self.counted).sum())

    @property
    def groups(self) -> list[list[int]]:
        """Members of each group (leader included), in the order of ``leaders``."""
        return [np.flatnonzero(self.root == d).tolist() for d in self.leaders]

    @property
    def group_sizes(self) -> list[int]:
        return [len(g) for g in self.groups]

    def parent_at(self, k: int) -> np.ndarray:
        """The tree ``T`` in force after step ``k`` (hand-over and regeneration logs)."""
        parent = self.initial_parent.copy()
        if self.regen_k is None or not self.regen_k.size:
            sel = self.handover_k <= k
            parent[self.handover_robot[sel]] = self.handover_new[sel]
            return parent
        # a regeneration acts at the start of its step, a hand-over at its end
        kk = np.concatenate([self.regen_k, self.handover_k])
        kind = np.concatenate([np.zeros(self.regen_k.size), np.ones(self.handover_k.size)])
        robot = np.concatenate([self.regen_robot, self.handover_robot])
        new = np.concatenate([self.regen_new, self.handover_new])
        order = np.lexsort((kind, kk))
        order = order[kk[order] <= k]
        for r, p in zip(robot[order].tolist(), new[order].tolist()):  # in time order
            parent[r] = p
        return parent

    def root_at(self, k: int) -> np.ndarray:
        """The group (leader) of each robot after step ``k`` (``-1``: none)."""
        root = self.root.copy()
        if self.regroup_k is not None and self.regroup_k.size:
            sel = self.regroup_k <= k
            root[self.regroup_robot[sel]] = self.regroup_new[sel]
        return root

    def to_dict(self) -> dict[str, Any]:
        """The stable JSON summary (see the README for every key)."""
        gc = self.group_connected
        return {
            "converged": self.converged,
            "truncated": self.truncated,
            "k_stop": self.k_stop,
            "steps": self.steps,
            "d_sum": self.d_sum,
            "n_robots": self.n_robots,
            "leaders": self.leaders.tolist(),
            "groups": self.groups,
            "group_sizes": self.group_sizes,
            "initial_parent": self.initial_parent.tolist(),
            "final_max_distance_to_leader": float(self.max_distance_to_leader[-1]),
            "final_lyapunov": float(self.lyapunov[-1]),
            "group_graph_connected_every_step": None if gc is None else bool(gc.all()),
            "group_graph_connected_fraction": None if gc is None else float(gc.mean()),
            "max_parent_distance": float(np.nanmax(self.max_parent_distance)),
            "max_parent_distance_over_sensing_range": float(
                np.nanmax(self.max_parent_distance) / self.sensing_range
            ),
            "max_path_over_tree_distance": theorem3_ratio(
                self.path_length, self.tree_distance, self.counted
            ),
            "handovers": int(self.handover_k.size),
            "controller": self.controller,
            "seed": self.seed,
            "version": self.version,
            **obstacle_summary(self),
            **self._event_keys(),
            **self._physical_keys(),
        }

    def _physical_keys(self) -> dict[str, Any]:
        """Keys for dynamics, barrier and meeting rule (issue 9); stable, always set."""
        ph = self.physical
        centre = ph.min_collision_center_distance
        return {
            "dynamics": ph.dynamics,
            "barrier": bool(ph.barrier),
            "meeting_rule": ph.meeting_rule,
            "k_meet_paper": ph.k_meet_paper,
            "k_meet_realizable": ph.k_meet_realizable,
            "min_pair_distance": self.pair_distance_min(),
            "min_collision_center_distance": (
                None if centre is None or not np.isfinite(centre) else float(centre)),
            "arena_exits": ph.arena_exits,
            "wheel_saturated_steps": ph.wheel_saturated_steps,
        }

    def _event_keys(self) -> dict[str, Any]:
        """Keys for Algorithm 1, events, faults and herding (issue 4); stable, always set."""
        a1 = [self.algorithm1] if self.algorithm1 else []
        a1 += [g["algorithm1"] for g in self.regenerations if g.get("algorithm1")]
        total = {key: int(sum(a[key] for a in a1)) for key in
                 ("rounds_to_complete", "rounds_to_detect", "messages", "edge_records",
                  "retransmissions")}
        return {
            "algorithm1": self.algorithm1,
            "algorithm1_reruns": sum(1 for g in self.regenerations if g.get("algorithm1")),
            "algorithm1_total": {"runs": len(a1), **total} if a1 else None,
            "events": list(self.events),
            "regenerations": list(self.regenerations),
            "leader_changes": list(self.leader_changes),
            "orphans": self.orphans,
            "orphan_intervals": list(self.orphan_intervals),
            "final_orphans": list(self.final_orphans),
            "mobility_faulty": list(self.mobility_faulty),
            "disconnected": list(self.disconnected),
            "counted_robots": self.counted_robots,
            "final_leaders": (self.leaders.tolist() if self.final_leaders is None
                              else list(self.final_leaders)),
            "herding_goals": self.herding_goals,
            "herding_goal_step": self.herding_goal_step,
            "herding_complete_step": self.herding_complete_step,
        }

    def to_pandas(self):
        """Per-step table (``k``, ``t``, ``lyapunov``, ...) as a pandas DataFrame."""
        from .errors import require

        pd = require("pandas", "pandas")
        k = np.arange(self.steps + 1)
        data = {
            "k": k,
            "t": k * self.dt,
            "lyapunov": self.lyapunov,
            "max_distance_to_leader": self.max_distance_to_leader,
            "max_parent_distance": self.max_parent_distance,
        }
        if self.group_connected is not None:
            data["all_groups_connected"] = self.group_connected.all(axis=1)
        return pd.DataFrame(data)

    # ------------------------------------------------------------------ save/load --
    def save(self, directory, figures: bool = True) -> Path:
        """Write ``metrics.json``, ``config.yaml``, ``result.npz`` and the figures.

        ``run.json`` and ``result.npz`` hold the flat fields (:data:`FLAT_NAMES`), the
        same files as before the sub-records.  A streamed trajectory (and poses, a
        memory map, ``output.store: disk``) stays in ``trajectory.npy`` (``poses.npy``)
        beside them: nothing is done when it is already that folder's file, otherwise it
        is copied chunk by chunk (:mod:`rendezvous.store`); ``trajectory_steps`` (in
        ``result.npz``) gives each row's step when ``output.every`` kept fewer.
        """
        import yaml

        from .store import STORE_FILES, copy_array

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for name in _ARRAYS:
            value = getattr(self, name)
            if value is None:
                continue
            if name in STORE_FILES and isinstance(value, np.memmap):
                copy_array(value, d / STORE_FILES[name])
                continue
            arrays[name] = np.asarray(value)
        for name, file in STORE_FILES.items():  # no stale stream beside an in-memory array
            if name in arrays and (d / file).exists():
                (d / file).unlink()
        atomic_savez(d / "result.npz", **arrays)
        meta = {name: getattr(self, name) for name in _META}
        atomic_write_json(d / "run.json", meta)
        atomic_write_json(d / "metrics.json", self.to_dict())
        atomic_write_text(d / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))
        if figures:
            from . import plotting

            plotting.save_figures(self, d)
        return d

    @classmethod
    def load(cls, directory) -> "RunResult":
        """Read a folder written by :meth:`save` (also by versions before the
        sub-records: the files are the same).  A streamed trajectory and poses
        (``trajectory.npy``, ``poses.npy``) are opened as read-only memory maps: nothing
        of them is read until used."""
        import yaml

        from .store import STORE_FILES, open_array

        d = Path(directory)
        meta = json.loads((d / "run.json").read_text())
        with np.load(d / "result.npz") as z:
            arrays = {name: z[name] for name in _ARRAYS if name in z.files}
        for name, file in STORE_FILES.items():  # streamed: read lazily (a memory map)
            if name not in arrays and (d / file).exists():
                arrays[name] = open_array(d / file)
        config = yaml.safe_load((d / "config.yaml").read_text()) or {}
        for name in _ARRAYS:  # absent optional arrays (written as missing) stay None
            arrays.setdefault(name, None)
        return cls.from_flat(**meta, **arrays, config=config)

    def plot(self, kind: str = "trajectories", ax=None):
        """Plot ``"trajectories"`` (Fig. 4 style) or ``"convergence"`` (Fig. 5 style)."""
        from . import plotting

        if kind == "trajectories":
            return plotting.plot_trajectories(self, ax=ax)
        if kind == "convergence":
            return plotting.plot_convergence([self], ax=ax)
        raise ValueError(f"unknown plot kind {kind!r}: use 'trajectories' or 'convergence'")


def _forward(name: str, sub: str, attr: str) -> property:
    get = operator.attrgetter(f"{sub}.{attr}")
    return property(get, doc=f"``{sub}.{attr}`` (the flat name kept for convenience).")


for _name, (_sub, _attr) in FLAT_NAMES.items():
    setattr(RunResult, _name, _forward(_name, _sub, _attr))
del _name, _sub, _attr
