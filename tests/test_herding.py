"""Herding (R14): the leader's task velocity, gated by Algorithm 2's root branch."""

import numpy as np
import pytest

import rendezvous as rv
from rendezvous.errors import ScenarioError

from conftest import tiny_scenario


def herd(positions, goal, start=1, **kw):
    data = tiny_scenario(**{"robots.deployment.positions": positions, **kw})
    data["herding"] = {"goals": [goal], "start": start}
    return data


@pytest.fixture(scope="module")
def s4():
    return rv.run("scenario4_t1", seed=0)


def test_herding_leader_never_leaves_a_child_outside_ssr(s4):
    r = s4
    ssr = r.config["controller"]["safe_range"]
    q = r.trajectory
    for lead in r.leaders:
        moved = np.flatnonzero(np.linalg.norm(np.diff(q[:, lead], axis=0), axis=1) > 0) + 1
        assert moved.size  # it herds
        for k in moved:
            parent = r.parent_at(k - 1)
            kids = np.flatnonzero(parent == lead)
            d = np.linalg.norm(q[k - 1, kids] - q[k - 1, lead], axis=1)
            assert (d <= ssr).all(), (lead, k)


def test_two_completion_figures(s4):
    d = s4.to_dict()
    assert d["converged"] and d["herding_goal_step"] <= d["herding_complete_step"] == d["k_stop"]
    goals = np.array(d["herding_goals"])
    dist = np.linalg.norm(s4.final_positions[s4.leaders] - goals, axis=1)
    assert (dist <= s4.merge_radius).all()


def test_leader_waits_for_a_far_child():
    # child 0.6 m away (> SSR 0.4): the leader is blocked until it comes within SSR
    r = rv.run(herd([[0, 0], [0.6, 0]], [-1.0, 0.0]))
    q = r.trajectory
    d = np.linalg.norm(q[:, 1] - q[:, 0], axis=1)
    first = int(np.flatnonzero(np.linalg.norm(np.diff(q[:, 0], axis=0), axis=1) > 0)[0]) + 1
    assert d[first - 1] <= 0.4 < d[first - 2]
    assert r.converged and r.herding_goal_step is not None


def test_start_step_is_r14_t0():
    r = rv.run(herd([[0, 0], [0.2, 0]], [-1.0, 0.0], start=50))
    q0 = r.trajectory[:, 0]
    assert np.array_equal(q0[49], q0[0]) and not np.array_equal(q0[50], q0[49])
    assert r.events[0]["kind"] == "herding_start" and r.events[0]["step"] == 50


def test_herding_in_random_frames_matches_aligned():
    a = rv.run(herd([[0, 0], [0.3, 0.1], [0.5, -0.2]], [-1.0, 0.5]))
    data = herd([[0, 0], [0.3, 0.1], [0.5, -0.2]], [-1.0, 0.5])
    data["sensing"] = {"frames": "random"}
    b = rv.run(data)
    assert a.steps == b.steps and np.allclose(a.trajectory, b.trajectory, atol=1e-9)


def test_t100_starts_later_than_t1():
    a = rv.run("scenario4_t1", seed=1)
    b = rv.run("scenario4_t100", seed=1)
    lead = a.leaders
    first = lambda r: [int(np.flatnonzero(np.linalg.norm(np.diff(r.trajectory[:, u], axis=0),
                                                          axis=1) > 0)[0]) + 1 for u in lead]
    assert min(first(b)) >= 100 and first(a) != first(b)


@pytest.mark.parametrize("herding, needle", [
    ({"goals": [[0, 0], [1, 1]], "start": 1}, "2 entries but there are 1 leaders"),
    ({"goals": [[5, 0]], "start": 1}, "outside the arena"),
    ({"goals": [[0, 0]], "start": 0}, "herding.start"),
    ({"goals": [None], "start": 1}, "at least one leader needs a goal"),
])
def test_bad_herding_sections(herding, needle):
    data = tiny_scenario()
    data["herding"] = herding
    with pytest.raises(ScenarioError, match=needle):
        rv.run(data)
