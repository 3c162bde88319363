"""`rendezvous replay` and `run --animate`: per-frame trees and states from the saved logs,
GIF and MP4 files, old result folders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

import rendezvous as rv
from rendezvous.cli import app
from rendezvous.replay import (STATUS, ReplayError, frame_steps, parents_at_steps, replay,
                               roots_at_steps, status_at_steps)
from rendezvous.results import RunResult

LEGACY = Path(__file__).parent / "data" / "legacy_results"


@pytest.fixture(scope="module")
def faulty():
    """Scenario 3, seed 2: hand-overs, regenerations, regrouping and an orphan (robot 5)."""
    return rv.run("scenario3", seed=2)


@pytest.fixture(scope="module")
def saved(tmp_path_factory, faulty):
    d = tmp_path_factory.mktemp("run") / "scenario3"
    faulty.save(d, figures=False)
    return d


def test_parent_and_group_history_equal_the_per_step_reconstruction(faulty):
    assert faulty.regen_k.size and faulty.handover_k.size and faulty.regroup_k.size
    steps = np.arange(faulty.steps + 1)
    P = parents_at_steps(faulty, steps)
    R = roots_at_steps(faulty, steps)
    for k in steps:
        np.testing.assert_array_equal(P[k], faulty.parent_at(int(k)))
        np.testing.assert_array_equal(R[k], faulty.root_at(int(k)))
    assert (P[-1] == faulty.final_parent).all()
    # unsorted, repeated frames give the same rows
    pick = np.array([400, 3, 26, 26, 101])
    np.testing.assert_array_equal(parents_at_steps(faulty, pick), P[pick])


def test_hand_overs_only_run_reconstructs_too():
    r = rv.run("scenario2_m2", seed=0)
    steps = frame_steps(r.steps, 37)
    P = parents_at_steps(r, steps)
    for f, k in enumerate(steps):
        np.testing.assert_array_equal(P[f], r.parent_at(int(k)))
    assert (P[0] != P[-1]).any()  # hand-overs happened


def test_robot_states_follow_the_events(faulty):
    steps = np.arange(faulty.steps + 1)
    st = status_at_steps(faulty, steps)
    ev = {(e["kind"], e["robot"]): e["step"] for e in faulty.events if "robot" in e}
    for (kind, robot), k in ev.items():
        if kind == "mobility_fault":
            assert (st[k:, robot] == STATUS["mobility_fault"]).all()
            assert (st[:k, robot] == 0).all()
    orphan = faulty.orphan_intervals[0]
    assert (st[orphan["from_step"]:, orphan["robot"]] == STATUS["orphan"]).all()
    back = {e["robot"]: e["step"] for e in faulty.events if e["kind"] == "reconnect"}
    cut = {e["robot"]: e["step"] for e in faulty.events if e["kind"] == "comm_fault"}
    for robot, k in back.items():
        assert (st[cut[robot]:k, robot] == STATUS["disconnected"]).all()
        assert (st[k:, robot] == 0).all()


def test_frame_steps_subsample_to_the_limit():
    s = frame_steps(10_000, 200)
    assert s.size <= 200 and s[0] == 0 and s[-1] == 10_000 and (np.diff(s) > 0).all()
    assert frame_steps(5, 200).tolist() == list(range(6))
    with pytest.raises(ReplayError):
        frame_steps(100, 1)


def test_gif_from_a_saved_folder(saved, faulty):
    gif = saved / "small.gif"
    paths = replay(saved, gif=gif, max_frames=12, size=(3, 3), dpi=50)
    assert paths == [gif]
    im = Image.open(gif)
    assert im.n_frames == 12 and im.size == (150, 150)
    im.seek(0)
    first = np.asarray(im.convert("RGB"), dtype=int)
    im.seek(11)
    last = np.asarray(im.convert("RGB"), dtype=int)
    assert np.abs(first - last).sum() > 0  # the robots moved


def test_mp4_through_the_video_extra(saved):
    imageio = pytest.importorskip("imageio.v2")
    mp4 = saved / "small.mp4"
    replay(saved, mp4=mp4, max_frames=8, size=(3, 3), dpi=50, fps=8)
    with imageio.get_reader(mp4) as reader:
        assert reader.count_frames() == 8
        assert reader.get_data(0).shape == (150, 150, 3)
    assert not list(saved.glob(".*partial*"))


def test_old_result_folders_replay():
    for name in ("faults", "herding", "obstacles"):
        r = RunResult.load(LEGACY / name)
        st = frame_steps(r.steps, 5)
        P = parents_at_steps(r, st)
        assert P.shape == (st.size, r.n_robots)
        for f, k in enumerate(st):
            np.testing.assert_array_equal(P[f], r.parent_at(int(k)))


def test_summary_runs_and_bad_folders_are_refused(tmp_path):
    with pytest.raises(ReplayError, match="summary mode"):
        replay(RunResult.load(LEGACY / "obstacles_summary"), gif=tmp_path / "x.gif")
    r = CliRunner().invoke(app, ["replay", str(tmp_path)])
    assert r.exit_code == 2 and "holds no saved run" in r.output


def test_cli_replay_and_run_animate(tmp_path, saved):
    r = CliRunner().invoke(app, ["replay", str(saved), "--gif", str(tmp_path / "a.gif"),
                                 "--max-frames", "5", "--no-progress"])
    assert r.exit_code == 0, r.output
    assert Image.open(tmp_path / "a.gif").n_frames == 5
    r = CliRunner().invoke(app, ["run", "scenario1_n10", "--animate"])
    assert r.exit_code == 2 and "--out" in r.output


def test_run_animate_writes_run_gif(tmp_path):
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["run", "scenario1_n10", "--out", str(out), "--animate",
                                 "--no-progress"])
    assert r.exit_code == 0, r.output
    im = Image.open(out / "run.gif")
    assert im.n_frames == 200  # 612 steps subsampled to the default limit
    assert (out / "run.json").exists()


def test_changed_links_stay_highlighted_for_half_a_second(faulty):
    from rendezvous.replay import hold_steps, recent_changes

    steps = np.arange(faulty.steps + 1)
    P = parents_at_steps(faulty, steps)
    hold = hold_steps(faulty, steps)
    assert hold == round(0.5 / faulty.dt)
    R = recent_changes(P, steps, hold)
    for k in (0, 26, 27, 26 + hold, 27 + hold, 101, 200, faulty.steps):
        lo = max(k - hold, 1)
        want = (P[lo:k + 1] != P[lo - 1:k]).any(axis=0) if k >= 1 else np.zeros(faulty.n_robots, bool)
        np.testing.assert_array_equal(R[k], want, err_msg=str(k))
    hk = int(faulty.handover_k[0])  # a hand-over acts at the end of its step: seen from k
    assert R[hk, faulty.handover_robot[0]] and not R[hk - 1, faulty.handover_robot[0]]
