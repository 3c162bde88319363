"""The result of a run: plain arrays and numbers, saved and loaded without the simulator.

Plotting, reports and export read a :class:`RunResult`; they never run a simulation.

The keys of :meth:`RunResult.to_dict` are the stable JSON output of
``rendezvous run --json`` (documented in the README).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .io import atomic_savez, atomic_write_json, atomic_write_text
from .obstacles import obstacle_fields, obstacle_summary
from .metrics import d_sum, group_connectivity, group_connectivity_segments, theorem3_ratio

__all__ = ["RunResult"]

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
)


def _log_arrays(log):
    """Concatenate a ``[(k, robots, old, new), ...]`` log into four int arrays."""
    if not log:
        e = np.empty(0, dtype=np.intp)
        return e, e, e, e
    k = np.concatenate([np.full(r.size, kk) for kk, r, _, _ in log])
    return tuple(
        np.asarray(a, dtype=np.intp)
        for a in (k, np.concatenate([r for _, r, _, _ in log]),
                  np.concatenate([o for _, _, o, _ in log]),
                  np.concatenate([n for _, _, _, n in log]))
    )


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything a run produced.

    Arrays are indexed by step ``k = 0..K`` (``K = k_stop`` or ``k_max``) and robot.

    Attributes
    ----------
    trajectory : (K+1, N, 2) float array or None
        Positions at every step (``None`` when recorded in summary mode).
    lyapunov : (K+1,) float array
        ``L`` (Eq. 13) over counted robots.
    max_parent_distance : (K+1,) float array
        Largest robot-to-parent distance in the tree in force after step ``k`` (R13).
    group_connected : (K+1, M) bool array or None
        Whether each group's induced sensing graph is connected at step ``k`` (R13).
    path_length : (N,) float array
        Distance travelled by each robot up to ``K``.
    handover_k, handover_robot, handover_old, handover_new : int arrays
        One row per hand-over ``p(u) <- p(p(u))``: step, robot, old and new parent.
    k_stop : int or None
        Eq. (15); ``None`` when the run was truncated at ``k_max``.
    obstacles : list or None
        The obstacles' vertex lists (R19), ``None`` without obstacles.
    inside_obstacle : (K+1,) int array or None
        Robots inside an obstacle after each step (from the trajectory, after the run);
        ``None`` without obstacles or in summary recording.
    inside_obstacle_final : int or None
        Robots inside an obstacle at the final positions.
    events, regenerations, leader_changes, orphan_intervals : lists of dicts
        Every event applied (R15-R17), every topology change with its Algorithm 1
        figures and regenerated trees (R12), every leader change, every orphan spell
        (R18).  ``regen_*`` / ``regroup_*`` arrays log the parents and groups each
        regeneration changed (step, robot, old, new).
    counted_path_length : (N,) float array or None
        Distance travelled while counted in ``L`` and the stop (Eq. 14 under faults);
        ``None`` in runs without events (then ``path_length`` of the counted robots).
    algorithm1 : dict or None
        Algorithm 1 figures on ``A(0)`` (R20).
    herding_goal_step, herding_complete_step : int or None
        R14's two completion figures.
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
    initial_positions: np.ndarray
    final_positions: np.ndarray
    trajectory: np.ndarray | None
    leaders: np.ndarray
    root: np.ndarray
    initial_parent: np.ndarray
    final_parent: np.ndarray
    tree_distance: np.ndarray
    lyapunov: np.ndarray
    max_parent_distance: np.ndarray
    max_distance_to_leader: np.ndarray
    path_length: np.ndarray
    counted: np.ndarray
    handover_k: np.ndarray
    handover_robot: np.ndarray
    handover_old: np.ndarray
    handover_new: np.ndarray
    group_connected: np.ndarray | None
    controller: str = "hierarchical"
    seed: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    version: str = __version__
    wall_time: float = float("nan")
    obstacles: list | None = None
    inside_obstacle: np.ndarray | None = None
    inside_obstacle_final: int | None = None
    final_root: np.ndarray | None = None
    counted_path_length: np.ndarray | None = None
    regen_k: np.ndarray | None = None
    regen_robot: np.ndarray | None = None
    regen_old: np.ndarray | None = None
    regen_new: np.ndarray | None = None
    regroup_k: np.ndarray | None = None
    regroup_robot: np.ndarray | None = None
    regroup_old: np.ndarray | None = None
    regroup_new: np.ndarray | None = None
    events: list = field(default_factory=list)
    regenerations: list = field(default_factory=list)
    leader_changes: list = field(default_factory=list)
    orphan_intervals: list = field(default_factory=list)
    final_orphans: list = field(default_factory=list)
    mobility_faulty: list = field(default_factory=list)
    disconnected: list = field(default_factory=list)
    final_leaders: list | None = None
    algorithm1: dict | None = None
    herding_goals: list | None = None
    herding_goal_step: int | None = None
    herding_complete_step: int | None = None

    # ---------------------------------------------------------------- construction --
    @classmethod
    def from_simulation(cls, sim, wall_time: float = float("nan"), config=None, seed=None):
        k_end = sim.k
        traj = None if sim.trajectory is None else sim.trajectory[: k_end + 1].copy()
        if sim.handovers:
            hk = np.concatenate([np.full(r.size, k) for k, r, _, _ in sim.handovers])
            hr = np.concatenate([r for _, r, _, _ in sim.handovers])
            ho = np.concatenate([o for _, _, o, _ in sim.handovers])
            hn = np.concatenate([n for _, _, _, n in sim.handovers])
        else:
            hk = hr = ho = hn = np.empty(0, dtype=np.intp)
        forest = sim.forest
        obstacles = getattr(sim, "obstacles", None)
        connected = None
        membership = getattr(sim, "membership", None)
        if getattr(sim, "connectivity", "auto") == "off":
            pass
        elif traj is None:
            live = getattr(sim, "group_connected_live", None)
            connected = None if live is None else live[: k_end + 1].copy()
        else:
            if membership is not None and len(membership) > 1:
                connected = group_connectivity_segments(traj, membership, sim.sensing_range,
                                                        obstacles=obstacles)
            else:
                connected = group_connectivity(traj, forest.root, forest.leaders, sim.sensing_range,
                                               obstacles=obstacles)
        counted = sim._counted.copy()
        ev = {}
        if hasattr(sim, "event_log"):
            rk, rr, ro, rn = _log_arrays(sim.regen_log)
            gk, gr, go, gn = _log_arrays(sim.regroup_log)
            orphan_iv = list(sim.orphan_intervals) + [
                {"robot": u, "from_step": s0, "to_step": None}
                for u, s0 in sorted(sim._orphan_since.items())
            ]
            herd = sim.herding
            ev = dict(
                final_root=sim.root.copy(),
                counted_path_length=None if sim.counted_path is None else sim.counted_path.copy(),
                regen_k=rk, regen_robot=rr, regen_old=ro, regen_new=rn,
                regroup_k=gk, regroup_robot=gr, regroup_old=go, regroup_new=gn,
                events=list(sim.event_log),
                regenerations=list(sim.regenerations),
                leader_changes=list(sim.leader_changes),
                orphan_intervals=orphan_iv,
                final_orphans=np.flatnonzero(
                    sim.active & ~sim.is_leader & (sim.root < 0)).tolist(),
                mobility_faulty=np.flatnonzero(sim.mobile).tolist(),
                disconnected=np.flatnonzero(sim.comm_down).tolist(),
                final_leaders=[int(x) for x in sim.leaders_now],
                algorithm1=sim.algorithm1,
                herding_goals=None if herd is None else [
                    None if not np.isfinite(g).all() else [float(g[0]), float(g[1])]
                    for g in herd.goals],
                herding_goal_step=sim.herding_goal_step,
                herding_complete_step=sim.herding_complete_step,
            )
        return cls(
            n_robots=int(sim.q0.shape[0]),
            dt=sim.dt,
            sensing_range=sim.sensing_range,
            merge_radius=sim.merge_radius,
            max_speed=sim.max_speed,
            k_max=sim.k_max,
            steps=int(k_end),
            k_stop=sim.k_stop,
            converged=bool(sim.terminated),
            truncated=bool(sim.truncated),
            initial_positions=sim.q0.copy(),
            final_positions=sim.q.copy(),
            trajectory=traj,
            leaders=forest.leaders.copy(),
            root=forest.root.copy(),
            initial_parent=forest.parent.copy(),
            final_parent=sim.parent.copy(),
            tree_distance=forest.distance.copy(),
            lyapunov=sim.lyapunov[: k_end + 1].copy(),
            max_parent_distance=sim.max_parent_distance[: k_end + 1].copy(),
            max_distance_to_leader=sim.max_distance_to_leader[: k_end + 1].copy(),
            path_length=sim.path_length.copy(),
            counted=counted,
            handover_k=hk.astype(np.intp),
            handover_robot=hr.astype(np.intp),
            handover_old=ho.astype(np.intp),
            handover_new=hn.astype(np.intp),
            group_connected=connected,
            controller=getattr(sim.controller, "name", type(sim.controller).__name__),
            seed=seed if seed is not None else (sim.seed if isinstance(sim.seed, int) else None),
            config=dict(config or {}),
            wall_time=wall_time,
            **obstacle_fields(obstacles, traj, sim.q,
                              counted=None if getattr(sim, "inside_obstacle", None) is None
                              else sim.inside_obstacle[: k_end + 1].copy()),
            **ev,
        )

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
        """Write ``metrics.json``, ``config.yaml``, ``result.npz`` and the figures."""
        import yaml

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for name in _ARRAYS:
            value = getattr(self, name)
            if value is not None:
                arrays[name] = np.asarray(value)
        atomic_savez(d / "result.npz", **arrays)
        meta = {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name not in _ARRAYS and f.name != "config"
        }
        atomic_write_json(d / "run.json", meta)
        atomic_write_json(d / "metrics.json", self.to_dict())
        atomic_write_text(d / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))
        if figures:
            from . import plotting

            plotting.save_figures(self, d)
        return d

    @classmethod
    def load(cls, directory) -> "RunResult":
        import yaml

        d = Path(directory)
        meta = json.loads((d / "run.json").read_text())
        with np.load(d / "result.npz") as z:
            arrays = {name: (z[name] if name in z.files else None) for name in _ARRAYS}
        config = yaml.safe_load((d / "config.yaml").read_text()) or {}
        return cls(**meta, **arrays, config=config)

    def plot(self, kind: str = "trajectories", ax=None):
        """Plot ``"trajectories"`` (Fig. 4 style) or ``"convergence"`` (Fig. 5 style)."""
        from . import plotting

        if kind == "trajectories":
            return plotting.plot_trajectories(self, ax=ax)
        if kind == "convergence":
            return plotting.plot_convergence([self], ax=ax)
        raise ValueError(f"unknown plot kind {kind!r}: use 'trajectories' or 'convergence'")
