"""Plans from a moving state (online): limit-timed cubic/quintic replans, lspb via points, and
the sampling of a plan for the planner node."""

import numpy as np
import pytest

from trajectory_planner.errors import InfeasibleError, PlanningError
from trajectory_planner.limits import check_limits
from trajectory_planner.multipoint import piecewise_quintic, plan_via
from trajectory_planner.online import (
    MAX_PLAN_SAMPLES,
    MeasuredState,
    plan_goal,
    poly_from_state,
    sample_plan,
    via_from_state,
)


def _dense_peaks(traj, n=200001):
    t = np.linspace(traj.t0, traj.tf, n)
    return np.abs(traj.velocity(t)).max(), np.abs(traj.acceleration(t)).max()


def _cubic_peak_v(T, v0, D):
    """Peak |qd| of the cubic from (0, v0) to rest at D in T (closed form: ends and vertex)."""
    c2 = (3 * D - 2 * v0 * T) / T ** 2
    c3 = (-2 * D + v0 * T) / T ** 3
    tv = -c2 / (3 * c3)
    vert = v0 - c2 ** 2 / (3 * c3) if 0 < tv < T else 0.0
    return max(abs(v0), abs(vert))


@pytest.mark.parametrize('kind', ['cubic', 'quintic'])
def test_replan_near_vmax_keeps_the_smooth_profile(kind):
    # issue 14 item 3: a start 5e-4 under vmax used to be refused (the 1e-3 margin counted the
    # start velocity) and plan_goal fell back to the trapezoid; T = 10 s fits the limits
    args = ([0.0], [0.9995], [0.0], [5.0], [1.0], [1.0])
    traj = poly_from_state(kind, *args)
    assert traj is not None
    _, note = plan_goal(kind, *args)
    assert note == ''
    np.testing.assert_allclose(traj.position([0.0, traj.tf]).ravel(), [0.0, 5.0], atol=1e-12)
    np.testing.assert_allclose(traj.velocity([0.0, traj.tf]).ravel(), [0.9995, 0.0], atol=1e-12)
    pv, pa = _dense_peaks(traj)
    assert pv <= 1.0 + 1e-9 and pa <= 1.0 + 1e-9
    assert traj.duration < 10.0
    if kind == 'cubic':
        # the shortest T: the closed-form vertex velocity reaches vmax there, and 1e-6 shorter
        # it is over (the velocity rises from 0.9995 to its vertex first)
        T = traj.duration
        assert _cubic_peak_v(T, 0.9995, 5.0) == pytest.approx(1.0, abs=1e-9)
        assert _cubic_peak_v(T * (1 - 1e-6), 0.9995, 5.0) > 1.0
    else:
        # 1e-6 shorter, the dense-sampled quintic is over a limit: the duration is the minimum
        T = traj.duration * (1 - 1e-6)
        other = piecewise_quintic([0.0, T], np.array([[0.0], [5.0]]), v0=0.9995)
        assert max(_dense_peaks(other)) > 1.0


def test_replan_at_the_velocity_limit():
    # a start exactly at vmax is allowed (it is the limit, not over it)
    traj = poly_from_state('cubic', [0.0], [1.0], [0.0], [5.0], [1.0], [1.0])
    assert traj is not None
    pv, _ = _dense_peaks(traj)
    assert pv <= 1.0 + 1e-9
    assert poly_from_state('cubic', [0.0], [1.01], [0.0], [5.0], [1.0], [1.0]) is None


@pytest.mark.parametrize('Q', [np.array([[0.0, 0.0], [0.6, -0.4], [1.0, 0.3], [0.2, 0.5]]),
                               np.array([[0.0, 0.0], [0.6, -0.4]])])
def test_lspb_waypoint_replan_from_a_moving_state(Q):
    # the planner's docstring: lspb waypoint replans keep q and qd continuous (used to raise
    # 'rest to rest' for v0 != 0)
    v0 = np.array([0.5, -0.8])
    vmax, amax = np.array([1.0, 1.2]), np.array([2.0, 1.5])
    traj = via_from_state(Q, 'lspb', vmax, amax, v0, np.zeros(2), t0=3.0)
    assert traj.t0 == 3.0
    np.testing.assert_allclose(traj.position(3.0), Q[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.velocity(3.0), v0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.position(traj.tf), Q[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.velocity(traj.tf), 0.0, rtol=0, atol=1e-12)
    t = np.linspace(traj.t0, traj.tf, 100001)
    qd, qdd = traj.velocity(t), traj.acceleration(t)
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-9)) and np.all(np.abs(qdd) <= amax * (1 + 1e-9))
    # qd continuous everywhere (LSPB: piecewise linear velocity), by finite differences
    dt = t[1] - t[0]
    assert np.abs(np.diff(qd, axis=0)).max() <= amax.max() * dt * (1 + 1e-6)
    if len(Q) > 2:
        # a blend at each via point: the path comes within the blend's corner cut of each
        d = np.abs(traj.position(t)[:, None, :] - Q[None, 1:-1, :]).max(axis=2).min(axis=0)
        assert np.all(d < 0.2)


def test_sample_plan_samples_both_ends_at_the_rate():
    traj = plan_via([[0.0], [1.0]], [0.0, 2.0], method='cubic')
    t, q, qd, qdd = sample_plan(traj, 100.0)
    assert t.size == 201 and t[0] == 0.0 and t[-1] == 2.0
    np.testing.assert_allclose(q[:, 0], 3 * (t / 2) ** 2 - 2 * (t / 2) ** 3, atol=1e-12)


@pytest.mark.parametrize('tf', [1e5, 2147483647.0])
def test_a_plan_too_long_to_sample_is_refused_before_allocating(tf):
    # one waypoint at time_from_start.sec = 2^31 - 1 once asked for 1.56 TiB
    traj = plan_via([[0.0], [0.1]], [0.0, tf], method='cubic')
    with pytest.raises(PlanningError, match=r'more than a plan may have \(100,000\)'):
        sample_plan(traj, 200.0)
    ok = plan_via([[0.0], [0.1]], [0.0, (MAX_PLAN_SAMPLES - 1) / 200.0], method='cubic')
    assert sample_plan(ok, 200.0)[0].size == MAX_PLAN_SAMPLES


def test_time_optimal_waypoints_from_a_state_the_path_cannot_stop_brake_first():
    # moving at 1 rad/s straight at a waypoint 0.1 rad ahead, amax 1: stopping takes 0.5 rad,
    # so no motion along the path through the waypoint can absorb v0. The arm brakes (1 s, to
    # q = 0.5) and then goes back to 0.1 as the time-optimal triangle 2 sqrt(0.4 / 1) s.
    vmax, amax = np.array([1.0, 1.0]), np.array([1.0, 1.0])
    Q = np.array([[0.0, 0.0], [0.1, 0.0]])
    v0 = np.array([1.0, 0.0])
    with pytest.raises(InfeasibleError):
        plan_via(Q, None, 'time_optimal', vmax, amax, v0=v0)
    traj = via_from_state(Q, 'time_optimal', vmax, amax, v0, np.zeros(2), t0=2.0)
    assert traj.t0 == 2.0
    assert traj.duration == pytest.approx(1.0 + 2.0 * np.sqrt(0.4), rel=1e-9)
    q, qd, _ = traj.state(2.0)
    np.testing.assert_allclose(q, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(qd, v0, atol=1e-15)
    np.testing.assert_allclose(traj.position(3.0), [0.5, 0.0], atol=1e-12)
    q, qd, _ = traj.state(traj.tf)
    np.testing.assert_allclose(q, Q[-1], atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    t = np.linspace(2.0, traj.tf, 20001)
    assert np.abs(np.diff(traj.position(t), axis=0)).max() < 1e-3     # q continuous
    assert np.abs(np.diff(traj.velocity(t), axis=0)).max() < 1e-3     # qd continuous
    assert check_limits(traj, vmax, amax).ok


# -- the measured state the planner plans from -------------------------------------------------
def _monitor(**kw):
    lim = np.array([[-1.0, 1.0], [-2.0, 2.0]])
    return MeasuredState(['a', 'b'], lim, np.array([1.0, 2.0]), **kw)


def test_measured_state_refuses_samples_outside_the_limits_with_the_reason():
    m = _monitor(position_margin=0.05, velocity_margin=0.1)
    assert m.update(0.0, np.array([1.04, 0.0]), np.zeros(2)) == ('ok', '')   # within the margin
    status, text = m.update(0.01, np.array([0.0, 2.06]), np.zeros(2))
    assert status == 'refused' and 'b = 2.06' in text and '[-2, 2]' in text
    status, text = m.update(0.02, np.array([1.0, 0.0]), np.array([0.0, 1e300]))
    assert status == 'refused' and 'velocity' in text and 'b = 1e+300' in text
    status, text = m.update(0.03, np.array([np.nan, 0.0]), np.zeros(2))
    assert status == 'refused' and 'a = nan is not finite' in text
    assert m.update(0.04, np.array([1.0, 0.0]), np.array([1.1, 0.0]))[0] == 'ok'  # 10 % over


def test_measured_state_ignores_one_spoofed_sample_and_keeps_the_state():
    m = _monitor(jump_tolerance=0.05)
    q = np.array([0.2, -0.3])
    assert m.update(0.0, q, np.zeros(2))[0] == 'ok'
    # 10 ms later a joint moving at its limit (1 rad/s) covers 0.01 rad (+ 0.05 tolerance)
    assert m.update(0.01, q + [0.059, 0.0], np.zeros(2))[0] == 'ok'
    status, text = m.update(0.02, q - [1.0, 0.0], np.zeros(2))
    assert status == 'refused' and 'a jumped' in text
    assert m.update(0.03, q + [0.06, 0.0], np.zeros(2))[0] == 'ok'
    np.testing.assert_array_equal(m.last[1], q + [0.06, 0.0])


def test_measured_state_takes_a_confirmed_jump_as_a_restart():
    m = _monitor(confirm=2)
    assert m.update(0.0, np.array([0.9, 1.5]), np.zeros(2))[0] == 'ok'
    fresh = np.array([0.0, 0.0])
    assert m.update(0.01, fresh, np.zeros(2))[0] == 'refused'
    assert m.update(0.02, fresh, np.zeros(2))[0] == 'refused'
    status, text = m.update(0.03, fresh, np.zeros(2))
    assert status == 'restart' and 'restarted or reset' in text and 'b 1.5 -> 0' in text
    np.testing.assert_array_equal(m.last[1], fresh)
    assert m.update(0.04, fresh, np.zeros(2))[0] == 'ok'


def test_measured_state_refuses_an_older_stamp_unless_the_clock_stays_set_back():
    m = _monitor(confirm=1)
    q = np.array([0.1, 0.1])
    assert m.update(10.0, q, np.zeros(2))[0] == 'ok'
    status, text = m.update(9.0, q, np.zeros(2))
    assert status == 'refused' and 'before the previous sample' in text
    assert m.update(9.01, q, np.zeros(2))[0] == 'restart'
    assert m.update(9.02, q, np.zeros(2))[0] == 'ok'


def test_measured_state_after_a_silence_is_taken_as_a_restart():
    m = _monitor(timeout=0.5)
    assert m.update(0.0, np.array([0.9, 1.5]), np.zeros(2))[0] == 'ok'
    # 1 s later at q = 0: within what the velocity limits allow in 1 s, but the arm was silent
    status, text = m.update(1.0, np.zeros(2), np.zeros(2))
    assert status == 'resumed' and 'resumed after 1.000 s' in text
    assert m.update(1.01, np.zeros(2), np.zeros(2))[0] == 'ok'
    assert m.update(1.4, np.zeros(2), np.zeros(2))[0] == 'ok'          # a gap under the timeout
