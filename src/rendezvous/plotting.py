"""Figures from result objects (never runs a simulation).

* :func:`plot_trajectories` – trajectories coloured by group with the initial trees drawn
  (the paper's Fig. 4 style);
* :func:`plot_convergence` – ``L(k)`` (Eq. 13) of one or more runs (Fig. 5 style);
* :func:`plot_fault_trajectories` – trajectories with the faulty robots marked (Fig. 6);
* :func:`plot_fault_convergence` – ``L(k)`` over counted robots with the events marked
  (Fig. 7);
* :func:`plot_snapshots` – herding runs at several steps, goals as stars (Fig. 8).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = [
    "plot_trajectories",
    "plot_convergence",
    "plot_obstacles",
    "plot_deployment",
    "plot_sweep_convergence",
    "plot_fault_trajectories",
    "plot_fault_convergence",
    "plot_snapshots",
    "save_figures",
]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg", force=False)
        except Exception:  # pragma: no cover
            pass
    import matplotlib.pyplot as plt

    return plt


def _colors(m: int):
    plt = _plt()
    cmap = plt.get_cmap("tab10" if m <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(m)]


def plot_trajectories(result, ax=None, show_trees: bool = True, title: str | None = None):
    """Trajectories, initial positions (hollow), leaders (filled) and initial trees."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5.5))
    q0 = result.initial_positions
    colors = _colors(len(result.leaders))
    group_of = {int(d): i for i, d in enumerate(result.leaders)}
    col = np.array([colors[group_of.get(int(r), 0)] if r >= 0 else (0.5, 0.5, 0.5, 1) for r in result.root])
    plot_obstacles(getattr(result, "obstacles", None), ax)
    if show_trees:
        kids = np.flatnonzero(result.initial_parent >= 0)
        for c in kids:
            p = result.initial_parent[c]
            ax.plot(*np.stack([q0[c], q0[p]]).T, color=col[c], lw=0.8, ls=":", alpha=0.7)
    if result.trajectory is not None:
        traj = result.trajectory
        for i in range(result.n_robots):
            ax.plot(traj[:, i, 0], traj[:, i, 1], color=col[i], lw=1.0, alpha=0.9)
    ax.scatter(q0[:, 0], q0[:, 1], facecolors="none", edgecolors=col, s=30, lw=1.0, zorder=3)
    lead = result.leaders
    ax.scatter(q0[lead, 0], q0[lead, 1], c=[colors[i] for i in range(len(lead))], s=90,
               marker="o", edgecolors="k", zorder=4, label="leaders")
    for i, d in enumerate(lead):
        ax.annotate(str(int(d)), q0[d], textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    status = f"k_stop = {result.k_stop}" if result.converged else f"not converged in {result.steps} steps"
    ax.set_title(title or f"N = {result.n_robots}, M = {len(lead)}: {status}")
    return ax


def plot_convergence(results, labels=None, ax=None, log: bool = False):
    """``L(k)`` (Eq. 13) against the step ``k`` for each result."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.8))
    if labels is None:
        labels = [f"M = {len(r.leaders)}" for r in results]
    for r, lab in zip(results, labels):
        ax.plot(np.arange(r.steps + 1), r.lyapunov, label=lab)
    ax.set_xlabel("iteration k")
    ax.set_ylabel("L (m), Eq. 13")
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def _fault_steps(result):
    """``{robot: (kind, step)}`` of the first fault of each robot, and reconnections."""
    faults, back = {}, {}
    for e in result.events:
        if e["kind"] in ("mobility_fault", "comm_fault"):
            faults.setdefault(e["robot"], (e["kind"], e["step"]))
        elif e["kind"] == "reconnect":
            back[e["robot"]] = e["step"]
    return faults, back


def plot_fault_trajectories(result, ax=None, title: str | None = None):
    """Fig. 6 style: trajectories by initial group; mobility faults (red, dashed after
    the fault, x where it began), communication faults (square where the robot was cut
    off; a triangle where it reconnected), orphans (grey ring)."""
    ax = plot_trajectories(result, ax=ax, title=title)
    traj = result.trajectory
    faults, back = _fault_steps(result)
    for r, (kind, k) in faults.items():
        k0 = min(k - 1, result.steps)
        where = traj[k0, r] if traj is not None else result.final_positions[r]
        if kind == "mobility_fault":
            if traj is not None:
                ax.plot(traj[k0:, r, 0], traj[k0:, r, 1], color="red", lw=1.0, ls="--")
            ax.scatter(*where, marker="x", color="red", s=70, zorder=5)
        else:
            ax.scatter(*where, marker="s", facecolors="none", edgecolors="red", s=70, zorder=5)
            if r in back and traj is not None:
                ax.scatter(*traj[min(back[r] - 1, result.steps), r], marker="^", color="red",
                           s=50, zorder=5)
        ax.annotate(f"{r}", where, textcoords="offset points", xytext=(6, -10), fontsize=8,
                    color="red")
    orphans = getattr(result, "final_orphans", [])
    if orphans:
        q = result.final_positions[orphans]
        ax.scatter(q[:, 0], q[:, 1], facecolors="none", edgecolors="0.4", s=120, lw=1.5,
                   zorder=5)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="red", marker="x", ls="--", label="mobility fault"),
               Line2D([], [], color="red", marker="s", mfc="none", ls="", label="comm. fault"),
               Line2D([], [], color="red", marker="^", ls="", label="reconnected")]
    ax.legend(handles=handles, loc="best", fontsize=7)
    return ax


_EVENT_STYLE = {
    "mobility_fault": ("tab:red", "--"),
    "comm_fault": ("tab:orange", ":"),
    "reconnect": ("tab:green", "-."),
    "link_failure": ("tab:purple", ":"),
    "link_recovery": ("tab:purple", "-."),
    "herding_start": ("tab:blue", "--"),
}


def plot_fault_convergence(result, ax=None, log: bool = False):
    """Fig. 7 style: ``L(k)`` over the counted (non-faulty) robots, events marked."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(np.arange(result.steps + 1), result.lyapunov, color="C0", label="L (counted robots)")
    seen = set()
    text: dict[int, list[str]] = {}
    for e in result.events:
        lab = e["kind"]
        color, ls = _EVENT_STYLE.get(lab, ("0.4", ":"))
        ax.axvline(e["step"], color=color, ls=ls, lw=1, label=None if lab in seen else lab)
        seen.add(lab)
        text.setdefault(e["step"], []).append(f"{lab.split('_')[0]} {e.get('robot', '')}".strip())
    for step, parts in text.items():
        ax.annotate(", ".join(parts), (step, ax.get_ylim()[1]), rotation=90, fontsize=7,
                    va="top", ha="right", color="0.3")
    ax.set_xlabel("iteration k")
    ax.set_ylabel("L (m), Eq. 13")
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return ax


def plot_snapshots(results, steps=(100, 200, 300), axes=None, labels=None):
    """Fig. 8 style: one row per result, one panel per step ``t`` (trajectories up to
    ``t``, initial positions hollow, leaders solid, goals as stars)."""
    plt = _plt()
    results = list(results)
    if axes is None:
        _, axes = plt.subplots(len(results), len(steps), figsize=(3.6 * len(steps),
                               3.6 * len(results)), squeeze=False)
    axes = np.atleast_2d(axes)
    for row, r in enumerate(results):
        colors = _colors(len(r.leaders))
        group_of = {int(d): i for i, d in enumerate(r.leaders)}
        col = [colors[group_of.get(int(x), 0)] if x >= 0 else (0.5, 0.5, 0.5, 1) for x in r.root]
        q0 = r.initial_positions
        for c, t in enumerate(steps):
            ax = axes[row, c]
            t_end = min(int(t), r.steps)
            if r.trajectory is not None:
                tr = r.trajectory[: t_end + 1]
                for i in range(r.n_robots):
                    ax.plot(tr[:, i, 0], tr[:, i, 1], color=col[i], lw=0.8)
                now = tr[-1]
                ax.scatter(now[:, 0], now[:, 1], c=col, s=12, zorder=3)
            else:
                now = q0
            ax.scatter(q0[:, 0], q0[:, 1], facecolors="none", edgecolors=col, s=25, lw=0.8)
            # leaders: hollow where they started, solid where they are at t
            lead_col = [colors[i] for i in range(len(r.leaders))]
            ax.scatter(q0[r.leaders, 0], q0[r.leaders, 1], facecolors="none",
                       edgecolors=lead_col, s=70, lw=1.5, zorder=4)
            ax.scatter(now[r.leaders, 0], now[r.leaders, 1], c=lead_col, s=70,
                       edgecolors="k", zorder=4)
            for i, g in enumerate(r.herding_goals or []):
                if g is not None:
                    ax.scatter(*g, marker="*", s=180, color=colors[i], edgecolors="k", zorder=5)
            ax.set_aspect("equal")
            lab = labels[row] if labels else r.config.get("name", "")
            ax.set_title(f"{lab}: t = {t}" + ("" if t <= r.steps else " (ended)"), fontsize=9)
    return axes


def plot_obstacles(obstacles, ax, **style):
    """Fill polygon obstacles (an :class:`~rendezvous.obstacles.Obstacles` or vertex lists)."""
    if not obstacles:
        return ax
    from matplotlib.patches import Polygon

    polys = obstacles.vertices if hasattr(obstacles, "vertices") else obstacles
    kw = {"facecolor": (0.85, 0.3, 0.3, 0.25), "edgecolor": "tab:red", "lw": 1.2, **style}
    for v in polys:
        ax.add_patch(Polygon(np.asarray(v, dtype=float), closed=True, **kw))
    return ax


def plot_deployment(positions, graph, obstacles=None, ax=None, arena=None, title=None,
                    leaders=None):
    """A deployment with its sensing links and obstacles (the paper's Fig. 9 style);
    ``leaders``, when given, are drawn solid."""
    import scipy.sparse as sp

    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5.5))
    q = np.asarray(positions, dtype=float)
    g = sp.triu(sp.coo_matrix(graph), k=1).tocoo()
    if g.nnz:
        from matplotlib.collections import LineCollection

        segs = np.stack([q[g.row], q[g.col]], axis=1)
        ax.add_collection(LineCollection(segs, colors="tab:green", linestyles=":", lw=0.8,
                                         label="sensing links"))
    plot_obstacles(obstacles, ax)
    ax.scatter(q[:, 0], q[:, 1], facecolors="none", edgecolors="tab:blue", s=22, lw=1.0,
               zorder=3, label="robots")
    if leaders is not None and len(leaders):
        lead = np.asarray(leaders, dtype=int)
        ax.scatter(q[lead, 0], q[lead, 1], c="tab:blue", edgecolors="k", s=70, zorder=4,
                   label="leaders")
    if arena is not None:
        ax.set_xlim(*arena[0])
        ax.set_ylim(*arena[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"N = {q.shape[0]}, {g.nnz} links")
    return ax


def save_deployment(positions, graph, obstacles, path, arena=None, title=None,
                    leaders=None) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 6))
    plot_deployment(positions, graph, obstacles, ax=ax, arena=arena, title=title,
                    leaders=leaders)
    save_figure(fig, path)
    plt.close(fig)


def plot_sweep_convergence(curves, ax=None, trials=None, title=None):
    """Mean ``L(k)`` per grid point of a sweep (the paper's Fig. 10 style).

    ``curves`` is :func:`rendezvous.sweep.mean_curves`' list of ``(point, k, mean_L)``.
    """
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 4))
    for point, k, mean in curves:
        label = ", ".join(f"{key.split('.')[-1]} = {v}" for key, v in point.items()) or "all"
        ax.plot(k, mean, label=label)
    ax.set_xlabel("iteration k")
    ax.set_ylabel("mean L (m), Eq. 13" + (f", {trials} trials" if trials else ""))
    ax.grid(alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return ax


def save_sweep_convergence(curves, path, trials=None, title=None) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    plot_sweep_convergence(curves, ax=ax, trials=trials, title=title)
    save_figure(fig, path)
    plt.close(fig)


def save_figure(fig, path) -> None:
    """Save atomically (temporary file, then rename)."""
    import os
    import tempfile

    from .io import publish

    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=130, bbox_inches="tight")
        publish(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_figures(result, directory) -> list[Path]:
    """``trajectories.png`` and ``convergence.png`` in ``directory``."""
    plt = _plt()
    d = Path(directory)
    out = []
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    plot_trajectories(result, ax=ax)
    save_figure(fig, d / "trajectories.png")
    plt.close(fig)
    out.append(d / "trajectories.png")
    fig, ax = plt.subplots(figsize=(6, 3.8))
    plot_convergence([result], ax=ax)
    save_figure(fig, d / "convergence.png")
    plt.close(fig)
    out.append(d / "convergence.png")
    if getattr(result, "events", None) and any(e["kind"] != "herding_start" for e in result.events):
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        plot_fault_trajectories(result, ax=ax)
        save_figure(fig, d / "fault_trajectories.png")
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(6, 3.8))
        plot_fault_convergence(result, ax=ax)
        save_figure(fig, d / "fault_convergence.png")
        plt.close(fig)
        out += [d / "fault_trajectories.png", d / "fault_convergence.png"]
    if getattr(result, "herding_goals", None):
        axes = plot_snapshots([result])
        fig = axes[0, 0].figure
        save_figure(fig, d / "snapshots.png")
        plt.close(fig)
        out.append(d / "snapshots.png")
    return out
