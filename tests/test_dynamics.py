"""Dynamics models (issue 9 item 1): the single integrator (R1) and the GRITSbot unicycle."""

import math

import numpy as np
import pytest

from rendezvous.dynamics import (
    GRITSBOT,
    Dynamics,
    SingleIntegrator,
    Unicycle,
    integrate_unicycle,
    lookahead_points,
    make_dynamics,
    saturate_wheels,
    si_to_uni,
)
from rendezvous.errors import ScenarioError

DT = 0.033
R, L, WMAX = 0.016, 0.11, 12.5


# ----------------------------------------------------------------- single integrator --
def test_single_integrator_both_call_forms_are_q_plus_dt_v_bit_for_bit():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(7, 2))
    v = rng.normal(size=(7, 2)) * 0.1
    out = np.empty_like(q)
    si = SingleIntegrator()
    old = si.step(q, v, DT, out)
    assert old is out
    assert np.array_equal(old, q + DT * v)
    si.reset(q, None)
    new = si.step(v, DT)
    assert np.array_equal(new, q + DT * v)
    assert np.array_equal(si.positions, new) and si.heading is None
    assert np.allclose(si.speed, np.hypot(v[:, 0], v[:, 1]))


def test_single_integrator_previous_points_survive_the_next_step():
    si = SingleIntegrator()
    q0 = np.zeros((3, 2))
    si.reset(q0, None)
    v = np.ones((3, 2))
    first = si.step(v, 0.5)
    kept = first.copy()
    second = si.step(v, 0.5)
    assert np.array_equal(first, kept)  # documented: intact through the next call
    assert np.array_equal(second, np.ones((3, 2)))
    assert np.array_equal(q0, np.zeros((3, 2)))  # reset copied its input


def test_single_integrator_needs_reset_and_two_or_four_arguments():
    si = SingleIntegrator()
    with pytest.raises(RuntimeError, match="reset"):
        si.step(np.zeros((1, 2)), 0.1)
    si.reset(np.zeros((1, 2)), None)
    with pytest.raises(TypeError):
        si.step(np.zeros((1, 2)))


def test_models_follow_the_protocol():
    assert isinstance(SingleIntegrator(), Dynamics)
    assert isinstance(Unicycle(headings=0.0), Dynamics)


# ----------------------------------------------------------------- near-identity map --
def test_lookahead_point_tracks_the_command_up_to_second_order():
    """Exact bound: p(k+1) - p(k) - dt v = l (cos(th + dt w) - cos th + dt w sin th, ...),
    of norm <= l (dt w)^2 / 2 = (dt v_perp)^2 / (2 l) when no wheel saturates."""
    rng = np.random.default_rng(1)
    n = 50
    theta = rng.uniform(-np.pi, np.pi, n)
    uni = Unicycle(headings=theta)
    q0 = rng.uniform(-1, 1, (n, 2))
    uni.reset(q0, None)
    assert np.array_equal(uni.points, q0)
    v = rng.normal(size=(n, 2))
    v *= 0.05 / np.linalg.norm(v, axis=1, keepdims=True)  # 0.05 m/s: no wheel saturates
    p_before = uni.points.copy()
    th = uni.heading.copy()
    p_after = uni.step(v, DT)
    assert not uni.saturated.any()
    v_perp = -np.sin(th) * v[:, 0] + np.cos(th) * v[:, 1]
    err = np.linalg.norm(p_after - p_before - DT * v, axis=1)
    bound = (DT * v_perp) ** 2 / (2 * 0.05)
    assert np.all(err <= bound * (1 + 1e-9) + 1e-15)
    assert err.max() > 0  # the bound is not trivially met by a zero error
    # halving dt quarters the error: second order
    uni2 = Unicycle(headings=theta)
    uni2.reset(q0, None)
    err2 = np.linalg.norm(uni2.step(v, DT / 2) - p_before - DT / 2 * v, axis=1)
    ratio = err / err2
    big = err > 1e-12
    assert np.allclose(ratio[big], 4.0, rtol=1e-3)


def test_near_identity_map_values():
    lin, ang = si_to_uni(np.array([[0.1, 0.0], [0.0, 0.1], [0.1, 0.1]]),
                         np.array([0.0, 0.0, np.pi / 2]), 0.05)
    assert np.allclose(lin, [0.1, 0.0, 0.1])
    assert np.allclose(ang, [0.0, 2.0, -2.0])
    p = lookahead_points(np.array([[1.0, 2.0]]), np.array([np.pi]), 0.05)
    assert np.allclose(p, [[0.95, 2.0]])


def test_long_run_tracks_the_single_integrator_at_paper_speeds():
    """At 0.1 m/s (the paper's S_m) a unicycle's look-ahead point stays within millimetres
    of the ideal single-integrator path when driving to a goal (ROBOTARIUM.md)."""
    rng = np.random.default_rng(2)
    n = 10
    q0 = rng.uniform(-1, 1, (n, 2))
    goal = rng.uniform(-1, 1, (n, 2))
    uni = Unicycle()
    uni.reset(q0, np.random.default_rng(3))
    p = uni.points.copy()
    gap = 0.0
    for _ in range(1500):
        d = goal - p
        nrm = np.linalg.norm(d, axis=1, keepdims=True)
        v = d * np.minimum(1.0, 0.1 / np.maximum(nrm, 1e-300))
        p_si = p + DT * v
        p = uni.step(v, DT).copy()
        gap = max(gap, np.abs(p - p_si).max())
    assert gap < 2e-3
    assert np.linalg.norm(p - goal, axis=1).max() < 1e-3


# ------------------------------------------------------------------ wheel saturation --
def test_one_wheel_over_the_limit_is_clipped_alone_hand_computed():
    # heading 0: look-ahead velocity (0.15, 0.1) -> v = 0.15 m/s, omega = 0.1 / 0.05 = 2 rad/s
    # wheels: left (0.3 - 0.22) / 0.032 = 2.5, right (0.3 + 0.22) / 0.032 = 16.25 -> 12.5
    # executed: v = 0.008 * (2.5 + 12.5) = 0.12, omega = (0.016 / 0.11) * 10 = 16 / 11
    uni = Unicycle(headings=0.0, initial="pose")
    uni.reset(np.zeros((1, 2)), None)
    uni.step(np.array([[0.15, 0.1]]), DT)
    assert uni.saturated.tolist() == [True] and uni.saturated_steps == 1
    assert uni.speed[0] == pytest.approx(0.12, abs=1e-15)
    assert uni.positions[0] == pytest.approx([DT * 0.12, 0.0], abs=1e-15)
    assert uni.heading[0] == pytest.approx(DT * 16 / 11, abs=1e-15)


def test_saturation_can_remove_forward_motion():
    # v = 0.1, omega = 5: left = (0.2 - 0.55) / 0.032 = -10.9375 (kept), right = 23.4375 -> 12.5
    lin, ang, ex = saturate_wheels(np.array([0.1]), np.array([5.0]), wheel_radius=R,
                                   axle_length=L, max_wheel_speed=WMAX)
    assert ex.tolist() == [True]
    assert lin[0] == pytest.approx(0.008 * (12.5 - 10.9375), abs=1e-15)
    assert ang[0] == pytest.approx(R / L * (12.5 + 10.9375), abs=1e-13)
    # both wheels over: straight line at 0.3 m/s -> 0.2 m/s (the linear limit)
    lin, ang, ex = saturate_wheels(np.array([0.3, -0.3]), np.zeros(2), wheel_radius=R,
                                   axle_length=L, max_wheel_speed=WMAX)
    assert lin.tolist() == [0.2, -0.2] and ang.tolist() == [0.0, 0.0]


def test_saturation_matches_a_per_robot_reading_of_the_testbed():
    """The testbed's _threshold written per robot (uni -> wheels, clip each, back)."""
    rng = np.random.default_rng(4)
    lin = rng.uniform(-0.4, 0.4, 200)
    ang = rng.uniform(-8, 8, 200)
    got_l, got_a, got_x = saturate_wheels(lin, ang, wheel_radius=R, axle_length=L,
                                          max_wheel_speed=WMAX)
    for i in range(200):
        wl = (1 / (2 * R)) * (2 * lin[i] - L * ang[i])
        wr = (1 / (2 * R)) * (2 * lin[i] + L * ang[i])
        over = abs(wl) > WMAX or abs(wr) > WMAX
        wl = math.copysign(WMAX, wl) if abs(wl) > WMAX else wl
        wr = math.copysign(WMAX, wr) if abs(wr) > WMAX else wr
        assert got_l[i] == pytest.approx((R / 2) * (wl + wr), abs=1e-15)
        assert got_a[i] == pytest.approx((R / L) * (wr - wl), abs=1e-13)
        assert got_x[i] == over
    assert got_x.any() and not got_x.all()


def test_saturation_starts_near_0_134_m_per_s_for_sideways_commands():
    """ROBOTARIUM.md: with l = 0.05 the mapped command saturates near 0.134 m/s
    (a look-ahead velocity perpendicular to the heading, the worst direction)."""
    # worst case over directions at speed s: wheel (2 v + L w) / (2r) with
    # v = s cos a, w = s sin a / l -> max = s sqrt(1 + (L / (2 l))^2) / r
    s_star = WMAX * R / math.sqrt(1 + (L / 0.1) ** 2)
    assert s_star == pytest.approx(0.1346, abs=1e-4)
    dirs = np.linspace(-np.pi, np.pi, 721)
    v_ok = 0.999 * s_star * np.column_stack([np.cos(dirs), np.sin(dirs)])
    v_bad = 1.01 * s_star * np.column_stack([np.cos(dirs), np.sin(dirs)])
    uni = Unicycle(headings=np.zeros(721))
    uni.reset(np.zeros((721, 2)), None)
    assert not uni.commands(v_ok)[2].any()
    assert uni.commands(v_bad)[2].any()


def test_smaller_linear_limit_clips_after_the_wheels():
    uni = Unicycle(headings=0.0, max_linear_speed=0.1, initial="pose")
    uni.reset(np.zeros((1, 2)), None)
    uni.step(np.array([[0.15, 0.0]]), 1.0)
    assert uni.positions[0] == pytest.approx([0.1, 0.0]) and not uni.saturated[0]


# ------------------------------------------------------------- rotation, zero, headings --
def test_pure_rotation_turns_in_place():
    # lateral look-ahead velocity 0.05 at heading 0: v = 0, omega = 1 rad/s
    uni = Unicycle(headings=0.0, initial="pose")
    uni.reset(np.array([[0.3, -0.2]]), None)
    p = uni.step(np.array([[0.0, 0.05]]), DT)
    assert uni.positions[0].tolist() == [0.3, -0.2]
    assert uni.heading[0] == pytest.approx(DT, abs=1e-15)
    assert p[0] == pytest.approx([0.3 + 0.05 * math.cos(DT), -0.2 + 0.05 * math.sin(DT)])
    assert uni.speed[0] == 0.0


def test_heading_wraps_as_the_testbed_does():
    xy, th = np.zeros((2, 2)), np.array([3.0, -3.0])
    integrate_unicycle(xy, th, np.zeros(2), np.array([1.0, -1.0]), 0.5)
    assert np.allclose(th, [3.5 - 2 * np.pi, -3.5 + 2 * np.pi])
    assert np.all(np.abs(th) <= np.pi)


def test_zero_command_gives_no_nan_and_no_motion():
    uni = Unicycle()
    q0 = np.array([[0.0, 0.0], [0.5, 0.5]])
    uni.reset(q0, np.random.default_rng(0))
    pos, th = uni.positions.copy(), uni.heading.copy()
    p = uni.step(np.zeros((2, 2)), DT)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(uni.pose))
    assert np.allclose(p, q0, atol=1e-15) and np.array_equal(uni.positions, pos)
    assert np.allclose(uni.heading, th, atol=1e-15) and not uni.saturated.any()


def test_nan_command_gives_nan_pose_as_on_the_testbed():
    uni = Unicycle(headings=0.0)
    uni.reset(np.zeros((2, 2)), None)
    uni.step(np.array([[np.nan, 0.0], [0.0, 0.0]]), DT)
    assert np.isnan(uni.pose[0]).all() and np.isfinite(uni.pose[1]).all()


def test_seeded_headings_are_reproducible_and_uniform():
    q0 = np.zeros((200, 2))
    a, b, c = Unicycle(), Unicycle(), Unicycle()
    a.reset(q0, np.random.default_rng(11))
    b.reset(q0, np.random.default_rng(11))
    c.reset(q0, np.random.default_rng(12))
    assert np.array_equal(a.heading, b.heading)
    assert not np.array_equal(a.heading, c.heading)
    assert np.all((a.heading >= -np.pi) & (a.heading < np.pi))
    assert np.array_equal(a.heading, np.random.default_rng(11).uniform(-np.pi, np.pi, 200))
    with pytest.raises(ValueError, match="rng"):
        Unicycle().reset(q0, None)


def test_given_headings_and_initial_reading():
    q0 = np.array([[0.0, 0.0], [1.0, 0.0]])
    uni = Unicycle(headings=[0.0, np.pi / 2])
    uni.reset(q0, None)
    assert np.allclose(uni.points, q0)  # q(0) are the look-ahead points
    assert np.allclose(uni.positions, [[-0.05, 0.0], [1.0, -0.05]])
    pose = Unicycle(headings=[0.0, np.pi / 2], initial="pose")
    pose.reset(q0, None)
    assert np.array_equal(pose.positions, q0)
    assert np.allclose(pose.points, [[0.05, 0.0], [1.0, 0.05]])
    with pytest.raises(ScenarioError, match="2 given for 3 robots"):
        Unicycle(headings=[0.0, 1.0]).reset(np.zeros((3, 2)), None)


def test_unicycle_previous_points_survive_the_next_step():
    uni = Unicycle(headings=0.0)
    uni.reset(np.zeros((1, 2)), None)
    first = uni.step(np.array([[0.1, 0.0]]), 1.0)
    kept = first.copy()
    uni.step(np.array([[0.1, 0.0]]), 1.0)
    assert np.array_equal(first, kept)


def test_testbed_defaults():
    uni = Unicycle()
    assert (uni.max_linear_speed, uni.max_wheel_speed, uni.wheel_radius, uni.axle_length,
            uni.projection_distance) == (0.2, 12.5, 0.016, 0.11, 0.05)
    assert GRITSBOT["max_wheel_speed"] == 0.2 / 0.016


@pytest.mark.parametrize("key, value", [("wheel_radius", 0.0), ("axle_length", -1.0),
                                        ("projection_distance", float("nan")),
                                        ("max_wheel_speed", True)])
def test_bad_parameters_are_refused(key, value):
    with pytest.raises(ScenarioError, match=key):
        Unicycle(**{key: value})


def test_make_dynamics():
    assert isinstance(make_dynamics(), SingleIntegrator)
    uni = make_dynamics("unicycle", headings=0.5, axle_length=0.1)
    assert isinstance(uni, Unicycle) and uni.axle_length == 0.1
    with pytest.raises(ScenarioError, match="did you mean 'unicycle'"):
        make_dynamics("unicylce")
    with pytest.raises(ScenarioError, match="did you mean 'wheel_radius'"):
        make_dynamics("unicycle", wheel_radus=0.02)
    with pytest.raises(ScenarioError, match="unknown single_integrator parameter"):
        make_dynamics("single_integrator", headings=0.0)
