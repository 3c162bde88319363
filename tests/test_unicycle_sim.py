"""Unicycles and barriers in the simulator (issue 9 items 1-4, engine side): real poses
and paths, collision-free gathering by the realizable rule, the stop of every algorithm,
the paper's stop under barriers, determinism, save / load."""

import warnings

import numpy as np
import pytest

import rendezvous as rv
from rendezvous.metrics import COLLISION_DISTANCE, COLLISION_OFFSET
from rendezvous.results import RunResult
from rendezvous.scenarios import load_scenario

ARENA = {"x": [-1.6, 1.6], "y": [-1.0, 1.0]}  # the testbed's


def on_testbed(preset="scenario1_n10", controller=None, rule="realizable", barrier=True,
            k_max=3000, **meeting):
    """A preset re-laid on the testbed: its arena, unicycles, barrier, meeting rule."""
    s = load_scenario(preset).resolved()
    s["arena"] = dict(ARENA)
    s["robots"]["deployment"]["min_separation"] = 0.25
    s["dynamics"] = {"model": "unicycle"}
    s["safety"] = {"barrier": barrier}
    s["meeting"] = {"rule": rule, **meeting}
    s["k_max"] = k_max
    if controller is not None:
        s["controller"] = controller
    return s


def run(data, seed=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rv.run(data, seed=seed)


def collision_centres(poses):
    th = poses[..., 2]
    return poses[..., :2] + COLLISION_OFFSET * np.stack([np.cos(th), np.sin(th)], axis=-1)


def pair_min(points):
    # (K+1, N, 2) -> smallest distance between two robots at any step (all pairs)
    e = points[:, :, None, :] - points[:, None, :, :]
    d = np.sqrt((e ** 2).sum(-1))
    d[:, np.arange(points.shape[1]), np.arange(points.shape[1])] = np.inf
    return d.min()


@pytest.fixture(scope="module")
def s2():
    return run(on_testbed("scenario2_m3"))


def test_unicycle_barrier_run_gathers_by_the_realizable_rule_without_a_collision(s2):
    r = s2
    d = r.to_dict()
    assert r.converged and d["k_stop"] == d["k_meet_realizable"] < r.k_max
    assert (d["dynamics"], d["barrier"], d["meeting_rule"]) == ("unicycle", True, "realizable")
    poses = r.physical.poses
    assert poses.shape == (r.steps + 1, r.n_robots, 3)
    centres = collision_centres(poses)
    # never two collision centres within the testbed's collision distance
    assert pair_min(centres) > COLLISION_DISTANCE
    assert d["min_collision_center_distance"] == pytest.approx(pair_min(centres), rel=1e-12)
    assert d["min_pair_distance"] == pytest.approx(pair_min(poses[..., :2]), rel=1e-12)
    # no robot (axle centre) ever leaves the arena
    xy = poses[..., :2]
    assert d["arena_exits"] == 0
    assert xy[..., 0].min() >= -1.6 and xy[..., 0].max() <= 1.6
    assert xy[..., 1].min() >= -1.0 and xy[..., 1].max() <= 1.0
    # the controlled points keep the barrier's distance (up to its discrete-time slack)
    assert pair_min(r.trajectory) > 0.2 - 1e-3
    assert r.physical.barrier_infeasible_steps == 0


def test_controlled_points_lead_the_axles_and_paths_are_the_real_ones(s2):
    r = s2
    poses = r.physical.poses
    th = poses[..., 2]
    ahead = poses[..., :2] + 0.05 * np.stack([np.cos(th), np.sin(th)], axis=-1)
    assert np.allclose(ahead[1:], r.trajectory[1:], rtol=0, atol=1e-12)
    assert np.array_equal(r.trajectory[0], r.initial_positions)
    # D_sum: the axle centres move straight by dt |v| each step (forward Euler)
    steps = np.linalg.norm(np.diff(poses[..., :2], axis=0), axis=2)
    assert np.allclose(r.path_length, steps.sum(axis=0), rtol=1e-12, atol=1e-12)
    assert r.d_sum == pytest.approx(steps.sum(axis=0)[r.counted].sum(), rel=1e-12)
    # and not the look-ahead points' path
    look = np.linalg.norm(np.diff(r.trajectory, axis=0), axis=2).sum(axis=0)
    assert not np.allclose(look, r.path_length)
    assert np.array_equal(r.real_trajectory, poses[..., :2])
    assert np.array_equal(r.physical.final_real_positions, poses[-1, :, :2])
    assert r.physical.wheel_saturated_steps == 0  # S_m = 0.1 m/s, half the wheels' top


def touching(q, members, lead, contact):
    """Breadth-first search from the leader over members strictly closer than contact."""
    reached, todo = {lead}, [lead]
    while todo:
        i = todo.pop()
        near = [j for j in members if j not in reached and np.hypot(*(q[i] - q[j])) < contact]
        reached.update(near)
        todo.extend(near)
    return set(members) <= reached


@pytest.mark.parametrize("controller", ["hierarchical", "consensus", "circumcenter"])
def test_every_algorithm_terminates_on_the_robotarium_preset(controller):
    # the cluster stop (the default, contact r_s + 0.03 = 0.23 m); the disk stop does not
    # stop these runs (docs/semantics.md, the measurement in "The realizable meeting rule")
    s = load_scenario("robotarium_s1_n10").resolved()
    if controller != "hierarchical":
        s["controller"] = {"name": controller}
    r = run(s)
    assert r.converged and r.k_stop == r.physical.k_meet_realizable < r.k_max
    assert r.to_dict()["min_collision_center_distance"] > COLLISION_DISTANCE
    assert r.physical.arena_exits == 0
    lead = int(r.leaders[0])
    members = [i for i in range(r.n_robots) if i != lead]
    assert touching(r.trajectory[r.k_stop], members, lead, 0.23)
    assert not touching(r.trajectory[r.k_stop - 1], members, lead, 0.23)


def test_the_disk_stop_is_the_old_rule():
    # spacing 0.4 m: every counted robot within R(9) = 2 x 0.4 m of the leader
    r = run(on_testbed("scenario1_n10", None, spacing=0.4, stop="disk"))
    assert r.converged and r.k_stop == r.physical.k_meet_realizable
    lead = r.leaders[0]
    assert np.linalg.norm(r.trajectory[r.k_stop] - r.trajectory[r.k_stop][lead], axis=1).max() <= 0.8
    q = r.trajectory[r.k_stop - 1]
    assert np.linalg.norm(q - q[lead], axis=1).max() > 0.8


def test_paper_rule_with_barriers_is_never_met():
    # eps = 0.1 m < r_s = 0.2 m: the barrier keeps every robot farther than eps from its
    # leader, so Eq. 15 never holds and the run is truncated at k_max (documented)
    r = run(on_testbed("scenario2_m3", rule="paper", k_max=1500))
    d = r.to_dict()
    assert r.truncated and d["k_stop"] is None and d["k_meet_paper"] is None
    assert np.nanmin(r.max_distance_to_leader) > r.merge_radius
    # the realizable condition is still recorded
    assert d["k_meet_realizable"] is not None


def test_unicycle_runs_are_deterministic_and_seeded(s2):
    again = run(on_testbed("scenario2_m3"))
    assert np.array_equal(again.physical.poses, s2.physical.poses)
    assert np.array_equal(again.trajectory, s2.trajectory)
    assert again.to_dict() == s2.to_dict()
    # headings are drawn from the run's seed (dynamics stream), the same every time
    other = run(on_testbed("scenario2_m3"), seed=1)
    assert not np.array_equal(other.physical.poses[0, :, 2], s2.physical.poses[0, :, 2])


def test_given_headings_are_the_initial_poses():
    data = on_testbed("scenario1_n10", k_max=5)
    data["dynamics"]["headings"] = [0.1 * i for i in range(10)]
    r = run(data)
    assert np.array_equal(r.physical.poses[0, :, 2], 0.1 * np.arange(10))
    assert np.array_equal(r.trajectory[0], r.initial_positions)


def test_a_unicycle_result_saves_and_loads_its_poses(s2, tmp_path):
    s2.save(tmp_path, figures=False)
    back = RunResult.load(tmp_path)
    assert np.array_equal(back.physical.poses, s2.physical.poses)
    assert back.to_dict() == s2.to_dict()
    assert np.array_equal(back.real_trajectory, s2.real_trajectory)


def test_barrier_keeps_single_integrators_apart():
    data = on_testbed("scenario2_m3")
    data["dynamics"] = {"model": "single_integrator"}
    r = run(data)
    assert r.physical.poses is None
    assert r.to_dict()["min_pair_distance"] >= 0.2 - 1e-3
    assert r.to_dict()["min_collision_center_distance"] is None
    assert r.to_dict()["wheel_saturated_steps"] is None
    # path lengths are the filtered velocities' (dt |v| per step)
    steps = np.linalg.norm(np.diff(r.trajectory, axis=0), axis=2).sum(axis=0)
    assert np.allclose(r.path_length, steps, rtol=1e-12, atol=1e-12)


def test_the_default_sections_change_no_number():
    base = load_scenario("scenario2_m3").resolved()
    explicit = dict(base, dynamics={"model": "single_integrator"}, safety={"barrier": False},
                    meeting={"rule": "paper"})
    a, b = run(base), run(explicit)
    assert np.array_equal(a.trajectory, b.trajectory) and a.k_stop == b.k_stop
    assert a.to_dict()["k_meet_paper"] == a.k_stop


def test_trajectory_figure_draws_the_real_paths(s2):
    from rendezvous.plotting import plot_trajectories

    ax = plot_trajectories(s2)
    paths = ax.lines[-s2.n_robots:]
    for i, line in enumerate(paths):
        assert np.array_equal(line.get_xdata(), s2.physical.poses[:, i, 0])
        assert np.array_equal(line.get_ydata(), s2.physical.poses[:, i, 1])


def test_summary_recording_measures_the_same_figures(s2):
    data = on_testbed("scenario2_m3")
    data["output"] = {"record": "summary"}
    r = run(data)
    assert r.trajectory is None and r.physical.poses is None and r.real_trajectory is None
    a, b = r.to_dict(), s2.to_dict()
    for key in ("k_stop", "k_meet_realizable", "min_pair_distance",
                "min_collision_center_distance", "arena_exits", "wheel_saturated_steps"):
        assert a[key] == b[key], key
    assert r.d_sum == s2.d_sum
    assert np.array_equal(r.physical.final_real_positions, s2.physical.final_real_positions)
