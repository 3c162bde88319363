"""Figures from result objects (never runs a simulation).

* :func:`plot_trajectories` – trajectories coloured by group with the initial trees drawn
  (the paper's Fig. 4 style);
* :func:`plot_convergence` – ``L(k)`` (Eq. 13) of one or more runs (Fig. 5 style).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_trajectories", "plot_convergence", "save_figures"]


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


def save_figure(fig, path) -> None:
    """Save atomically (temporary file, then rename)."""
    import os
    import tempfile

    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=130, bbox_inches="tight")
        os.replace(tmp, path)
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
    return out
