"""One trial of a sweep: a run of ``(config, overrides, seed)`` reduced to a small record.

The record is JSON-friendly and is all the tables and figures ever read: the scalar
metrics of :data:`TRIAL_KEYS` (copied from ``RunResult.to_dict()``), the fault figures of
:data:`FAULT_KEYS` (counts, so a faults study aggregates), ``L(k)`` every ``lyapunov_every``
steps (about :data:`CURVE_POINTS` points), and, for the trial that the sweep's deployment
figure shows, the deployment itself (``q(0)``, the leaders and the links of ``A(0)``), so
that no set-up is ever run again to draw it.

References
----------
Eq. (13) ``L(k)``, Eq. (14) ``D_sum``, Eq. (15) ``k_stop``; SEMANTICS R5 (a truncated
trial's ``D_sum``), R18 (orphans), R19 (line of sight).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from .. import __version__
from ..errors import RendezvousError

__all__ = ["run_trial", "TRIAL_KEYS", "FAULT_KEYS", "CURVE_POINTS"]

CURVE_POINTS = 1000  # L(k) is stored at about this many steps per trial

#: per-trial scalars copied from ``RunResult.to_dict()`` into the record and the table
TRIAL_KEYS = (
    "converged", "k_stop", "steps", "d_sum", "final_lyapunov", "final_max_distance_to_leader",
    "group_graph_connected_every_step", "max_parent_distance", "max_path_over_tree_distance",
    "handovers", "leaders", "group_sizes", "n_obstacles", "inside_obstacle_checked",
    "max_robots_inside_obstacle", "steps_with_robot_inside_obstacle",
)


def _count(key):
    return lambda d: None if d.get(key) is None else len(d[key])


#: fault figures of a trial (events, faults, R18 orphans), each a number to aggregate:
#: robots ever orphaned, robots counted in the metrics at the end, robots orphaned at the
#: end, Algorithm 1 re-runs after events, tree regenerations
FAULT_KEYS = {
    "n_orphans": _count("orphans"),
    "counted_robots": lambda d: d.get("counted_robots"),
    "n_final_orphans": _count("final_orphans"),
    "algorithm1_reruns": lambda d: d.get("algorithm1_reruns"),
    "n_regenerations": _count("regenerations"),
}


def _curve(lyapunov: np.ndarray, k_max: int) -> tuple[int, list[float]]:
    every = max(1, math.ceil(k_max / CURVE_POINTS))
    pts = np.asarray(lyapunov, dtype=float)
    idx = np.arange(0, pts.size, every)
    if idx[-1] != pts.size - 1:
        idx = np.append(idx, pts.size - 1)
    return every, [float(v) for v in pts[idx]]


def _deployment(scenario, result) -> dict:
    """What the deployment figure (Fig. 9 style) needs: ``q(0)``, leaders, ``A(0)``'s links.

    The links are those of the run's own ``q(0)`` under the scenario's sensing range and
    obstacles (R19), the same pure function the set-up used; nothing is drawn again.
    """
    import scipy.sparse as sp

    from ..graph import disk_graph
    from ..obstacles import Obstacles

    q = np.asarray(result.initial_positions, dtype=float)
    g = disk_graph(q, scenario.robots.sensing_range, Obstacles.from_config(scenario.obstacles))
    links = sp.triu(sp.coo_matrix(g), k=1).tocoo()
    return {
        "positions": q.tolist(),
        "leaders": [int(x) for x in result.leaders],
        "links": np.stack([links.row, links.col], axis=1).astype(int).tolist(),
    }


def run_trial(config: dict, overrides: dict, seed: int, deployment: bool = False) -> dict:
    """Run one trial and return its record (JSON-friendly).

    Parameters
    ----------
    config : dict
        The sweep's resolved base config.
    overrides : dict
        The grid point, ``{dotted key: value}``.
    seed : int
        The trial's seed (see :func:`rendezvous.sweep.trial_seeds`).
    deployment : bool
        Also keep the deployment (``q(0)``, leaders, links) for the sweep's figure.

    Returns
    -------
    dict
        ``status: "ok"`` with the metrics, or ``status: "error"`` with the message of the
        :class:`~rendezvous.errors.RendezvousError` a set-up raised (say, infeasible leader
        bounds on that deployment): the sweep goes on.
    """
    from ..api import run
    from ..scenarios import load_scenario

    t0 = time.perf_counter()
    record: dict[str, Any] = {"overrides": overrides, "seed": int(seed), "version": __version__}
    try:
        scenario = load_scenario(config, overrides)
        result = run(scenario, seed=int(seed))
    except RendezvousError as exc:
        record.update(status="error", error=str(exc), wall_time=time.perf_counter() - t0)
        return record
    d = result.to_dict()
    every, curve = _curve(result.lyapunov, result.k_max)
    record.update(status="ok", **{k: d.get(k) for k in TRIAL_KEYS})
    record.update({k: f(d) for k, f in FAULT_KEYS.items()})
    record.update(lyapunov_every=every, lyapunov=curve)
    if deployment:
        record["deployment"] = _deployment(scenario, result)
    record["wall_time"] = time.perf_counter() - t0
    return record


def run_task(task) -> tuple[str, dict]:
    """``(file name, record)`` of a task ``(file name, config, overrides, seed, deployment)``."""
    name, config, overrides, seed, deployment = task
    return name, run_trial(config, overrides, seed, deployment)
