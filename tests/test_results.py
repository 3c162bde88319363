import numpy as np
import pytest

from rendezvous.api import run
from rendezvous.metrics import d_sum, lyapunov, path_lengths, stop_step, group_connectivity
from rendezvous.plotting import plot_convergence, plot_trajectories
from rendezvous.results import RunResult


@pytest.fixture(scope="module")
def result():
    return run("scenario2_m3", seed=0)


def test_save_load_round_trip(result, tmp_path):
    result.save(tmp_path, figures=False)
    back = RunResult.load(tmp_path)
    assert back.to_dict() == result.to_dict()
    assert np.array_equal(back.trajectory, result.trajectory)
    assert back.config == result.config
    for k in range(0, result.steps + 1, 50):
        assert np.array_equal(back.parent_at(k), result.parent_at(k))


def test_metrics_recomputed_from_the_trajectory_agree(result):
    r = result
    assert np.allclose(lyapunov(r.trajectory, r.root, r.counted), r.lyapunov)
    assert np.allclose(path_lengths(r.trajectory), r.path_length)
    assert d_sum(path_lengths(r.trajectory), r.counted) == pytest.approx(r.d_sum)
    assert stop_step(r.trajectory, r.root, r.counted, r.merge_radius) == r.k_stop
    # the sparse per-step connectivity path agrees with the batched dense one
    sparse = group_connectivity(r.trajectory, r.root, r.leaders, r.sensing_range, dense_limit=0)
    assert np.array_equal(sparse, r.group_connected)


def test_parent_at_replays_handovers(result):
    r = result
    assert r.handover_k.size and r.handover_k.min() >= 1  # hand-overs happen in steps
    assert np.array_equal(r.parent_at(0), r.initial_parent)
    assert np.array_equal(r.parent_at(r.steps), r.final_parent)
    k = int(r.handover_k[0])
    before, after = r.parent_at(k - 1), r.parent_at(k)
    moved = r.handover_robot[r.handover_k == k]
    assert (after[moved] == r.handover_new[r.handover_k == k]).all()
    assert (before[moved] == r.handover_old[r.handover_k == k]).all()


def test_to_pandas_and_plots(result):
    df = result.to_pandas()
    assert len(df) == result.steps + 1 and {"k", "t", "lyapunov"} <= set(df.columns)
    ax = plot_trajectories(result)
    n_kids = int((result.initial_parent >= 0).sum())
    assert len(ax.lines) == n_kids + result.n_robots  # tree links + one path per robot
    ax = plot_convergence([result])
    assert np.array_equal(ax.lines[0].get_ydata(), result.lyapunov)
    with pytest.raises(ValueError):
        result.plot("nope")
