"""Figures: every public figure function renders on Agg with labelled axes and titles that
fit; the fixes of issue 8 item 16; the user's backend is left alone (item 3).

The suite runs on Agg (conftest); conftest closes every pyplot figure after each test.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import rendezvous as rv
from rendezvous import plotting


@pytest.fixture(scope="module")
def plain():
    return rv.run("scenario2_m2", seed=0)


@pytest.fixture(scope="module")
def faulty():
    return rv.run("scenario3", seed=0)


@pytest.fixture(scope="module")
def herding():
    return rv.run("scenario4_t1")


@pytest.fixture(scope="module")
def comparison():
    from rendezvous.compare import compare

    small = {"name": "tiny_cmp", "arena": {"x": [0, 1.0], "y": [0, 1.0]},
             "robots": {"count": 6, "deployment": {"kind": "uniform", "min_separation": 0.1}},
             "leaders": {"count": 1, "selection": "optimal"},
             "controller": {"name": "hierarchical", "safe_range": 0.4}, "k_max": 1500}
    return compare([small], "hierarchical,consensus,circumcenter", deployments=1, seed=3)


def _drawn(fig):
    if not hasattr(fig.canvas, "get_renderer"):  # a plotting.figure(): not in pyplot
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def check_figure(fig):
    """Every axes labelled; every title inside the figure and clear of the others."""
    renderer = _drawn(fig)
    box = fig.bbox
    titles = []
    for ax in fig.axes:
        assert ax.get_xlabel().strip() and ax.get_ylabel().strip(), ax.get_title()
        t = ax.title
        if not t.get_text():
            continue
        bb = t.get_window_extent(renderer)
        assert box.x0 - 1 <= bb.x0 and bb.x1 <= box.x1 + 1, f"title clipped: {t.get_text()!r}"
        assert box.y0 - 1 <= bb.y0 and bb.y1 <= box.y1 + 1, f"title clipped: {t.get_text()!r}"
        titles.append((t.get_text(), bb))
    for i, (a, bba) in enumerate(titles):
        for b, bbb in titles[i + 1:]:
            assert not bba.overlaps(bbb), f"titles overlap: {a!r} and {b!r}"


def one_axes_figure(draw, figsize=(6, 4.5)):
    fig, axes = plotting.figure(figsize=figsize)
    draw(axes[0, 0])
    return fig


# -------------------------------------------------- every public figure function --
def test_plot_trajectories(plain):
    check_figure(one_axes_figure(lambda ax: plotting.plot_trajectories(plain, ax=ax)))
    ax = plotting.plot_trajectories(plain)  # on a new pyplot figure
    check_figure(ax.figure)


def test_plot_convergence(plain, faulty):
    check_figure(one_axes_figure(lambda ax: plotting.plot_convergence([plain, faulty], ax=ax)))
    check_figure(plotting.plot_convergence([plain], log=True).figure)


def test_plot_multipoint_titles_fit():
    results = [rv.run(f"scenario2_m{m}", seed=0) for m in (2, 3, 4)]
    fig, axes = plotting.figure(1, 4, figsize=(18.4, 4.8))
    plotting.plot_multipoint(results, axes=axes)
    check_figure(fig)
    assert [ax.get_title() for ax in axes[0, :3]] == [
        f"M = {len(r.leaders)}: k_stop = {r.k_stop}" for r in results]
    axes = plotting.plot_multipoint(results[:2])  # its own pyplot figure
    check_figure(axes[0].figure)


def test_plot_fault_trajectories(faulty):
    check_figure(one_axes_figure(lambda ax: plotting.plot_fault_trajectories(faulty, ax=ax),
                                 (6, 6)))


def test_fault_convergence_labels_clear_of_the_curve_and_of_each_other(faulty):
    fig = one_axes_figure(lambda ax: plotting.plot_fault_convergence(faulty, ax=ax), (6.5, 4.2))
    check_figure(fig)
    ax = fig.axes[0]
    renderer = _drawn(fig)
    plot_box = ax.get_window_extent(renderer)
    notes = [c for c in ax.texts if c.get_text().startswith("k = ")]
    steps = sorted({int(e["step"]) for e in faulty.events})
    assert notes and sum(n.get_text().count("k = ") for n in notes) == len(steps)
    boxes = [n.get_window_extent(renderer) for n in notes]
    for bb in boxes:
        assert bb.y0 >= plot_box.y1 - 1, "an event label covers the plot"
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), "two event labels overlap"
    # two events at one step: each keeps its own part of the line, in its own colour
    same = [s for s in steps if sum(int(e["step"]) == s for e in faulty.events) > 1]
    assert same, "scenario3 has a mobility and a communication fault at the same step"
    for s in same:
        lines = [ln for ln in ax.lines if np.allclose(ln.get_xdata(), s)]
        spans = sorted((min(ln.get_ydata()), max(ln.get_ydata())) for ln in lines)
        assert len(spans) == sum(int(e["step"]) == s for e in faulty.events)
        assert all(hi <= lo2 + 1e-12 for (_, hi), (lo2, _) in zip(spans, spans[1:]))
        assert len({ln.get_color() for ln in lines}) == len(lines)


def test_plot_snapshots_have_axis_labels(herding):
    fig, axes = plotting.figure(2, 3, figsize=(10.8, 7.4))
    plotting.plot_snapshots([herding, herding], steps=(100, 200, 300), axes=axes,
                            labels=["herding from t = 1", "again"])
    check_figure(fig)
    axes = plotting.plot_snapshots([herding], steps=(50, 5000))
    check_figure(axes[0, 0].figure)
    assert axes[0, 1].get_title().endswith("(ended)")


def test_plot_obstacles_and_deployment():
    s = rv.setup("scenario5", seed=0)
    fig = one_axes_figure(lambda ax: plotting.plot_deployment(
        s.positions, s.graph, s.obstacles, ax=ax, arena=((0, 50), (0, 50)),
        leaders=s.forest.leaders), (6, 6))
    check_figure(fig)
    ax = fig.axes[0]
    assert len(ax.patches) == 6  # the obstacles
    links = ax.collections[0].get_segments()
    assert len(links) == s.graph.nnz // 2
    # the same figure from a trial record's links
    import scipy.sparse as sp

    g = sp.triu(sp.coo_matrix(s.graph), k=1).tocoo()
    ax2 = plotting.plot_deployment(s.positions, links=np.stack([g.row, g.col], axis=1))
    assert len(ax2.collections[0].get_segments()) == len(links)
    check_figure(ax2.figure)


def test_plot_sweep_convergence():
    k = np.arange(0, 101, 10)
    curves = [({"leaders.selection": "optimal"}, k, np.linspace(30, 0, k.size)),
              ({"leaders.selection": "random"}, k, np.linspace(40, 1, k.size))]
    fig = one_axes_figure(lambda ax: plotting.plot_sweep_convergence(
        curves, ax=ax, trials=50, title="scenario5: mean L(k)"))
    check_figure(fig)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["selection = optimal", "selection = random"]


def test_comparison_panels_mark_final_positions(comparison):
    fig, axes = plotting.figure(1, 3, figsize=(11.7, 4.2))
    plotting.plot_comparison(comparison, axes=axes)
    check_figure(fig)
    for ax, a in zip(axes[0], comparison.algorithms):
        res = comparison.examples[(comparison.scenarios[0], a)]
        finals = [c for c in ax.collections if c.get_label() == "final positions"]
        assert len(finals) == 1, a
        assert np.allclose(finals[0].get_offsets(), res.final_positions)
    fig, axes = plotting.figure(1, 1, figsize=(4.2, 3.4))
    plotting.plot_comparison_convergence(comparison, axes=axes)
    check_figure(fig)
    assert len(axes[0, 0].lines) == 3


# ---------------------------------------------------------------- the files --
def test_save_figures_writes_every_file(faulty, herding, tmp_path):
    (tmp_path / "f").mkdir()
    paths = plotting.save_figures(faulty, tmp_path / "f")
    assert [p.name for p in paths] == ["trajectories.png", "convergence.png",
                                       "fault_trajectories.png", "fault_convergence.png"]
    (tmp_path / "h").mkdir()
    seen = []
    paths = plotting.save_figures(herding, tmp_path / "h",
                                  progress=lambda d, t, phase=None: seen.append((d, t, phase)))
    assert paths[-1].name == "snapshots.png" and all(p.stat().st_size > 5000 for p in paths)
    assert seen[-1] == (len(paths), len(paths), "figures")
    assert not list(tmp_path.rglob(".*.png"))  # atomic: no temporary file left


def test_save_comparison_and_sweep_figures(comparison, tmp_path):
    paths = plotting.save_comparison_figures(comparison, tmp_path)
    assert [p.name for p in paths] == ["trajectories.png", "convergence.png"]
    k = np.arange(0, 11)
    dep = {"positions": [[0, 0], [1, 0], [1, 1]], "leaders": [0], "links": [[0, 1], [1, 2]]}
    paths = plotting.save_sweep_figures(tmp_path / "", [({}, k, 10.0 - k)], dep, trials=2,
                                        arena=((0, 2), (0, 2)), name="s", point="a = 1", seed=5)
    assert [p.name for p in paths] == ["convergence.png", "deployment.png"]
    assert plotting.save_sweep_figures(tmp_path, [], None) == []


# ------------------------------------------------------------- the backends --
def _python(code: str, env: dict) -> dict:
    full = {k: v for k, v in os.environ.items()
            if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    full.update(env)
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, timeout=180, env=full)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_saving_keeps_the_users_interactive_backend(tmp_path):
    # a display exists and the user chose TkAgg: writing files must not switch it to Agg
    # (it did: plotting called matplotlib.use("Agg") for any backend but Agg)
    out = _python(f"""
        import json, sys, matplotlib
        import rendezvous as rv
        from rendezvous import plotting
        r = rv.run("scenario3", seed=0)
        paths = plotting.save_figures(r, {str(tmp_path)!r})
        print(json.dumps({{"backend": matplotlib.rcParams._get_backend_or_none(),
                          "pyplot": "matplotlib.pyplot" in sys.modules,
                          "files": [p.name for p in paths]}}))
    """, {"MPLBACKEND": "TkAgg", "DISPLAY": ":99"})
    assert out["backend"].lower() == "tkagg"
    assert not out["pyplot"], "writing files imported pyplot"
    assert len(out["files"]) == 4 and all((tmp_path / f).stat().st_size > 5000
                                           for f in out["files"])


def test_import_does_not_choose_a_backend():
    out = _python("""
        import json, matplotlib
        calls = []
        matplotlib.use = lambda *a, **k: calls.append(a)
        import rendezvous, rendezvous.plotting, rendezvous.compare, rendezvous.sweep
        print(json.dumps({"calls": calls}))
    """, {"MPLBACKEND": "TkAgg", "DISPLAY": ":99"})
    assert out["calls"] == []


def test_no_display_falls_back_to_agg(tmp_path):
    # an interactive backend named, no display: drawing on a new pyplot figure works
    out = _python("""
        import json, matplotlib
        import rendezvous as rv
        from rendezvous import plotting
        ax = plotting.plot_trajectories(rv.run("scenario2_m2", seed=0))
        print(json.dumps({"backend": matplotlib.get_backend().lower(),
                          "xlabel": ax.get_xlabel()}))
    """, {"MPLBACKEND": "TkAgg"})
    assert out == {"backend": "agg", "xlabel": "x (m)"}


def test_a_display_keeps_the_backend_for_pyplot(monkeypatch):
    import matplotlib

    calls = []
    monkeypatch.setattr(matplotlib, "use", lambda *a, **k: calls.append(a))
    monkeypatch.setenv("DISPLAY", ":99")
    plotting._plt()
    assert calls == []
