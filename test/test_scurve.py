"""Jerk-limited S-curves (profiles.scurve*) and jerk-limited via points (plan_via 'scurve').

Expected values are derived by hand from the 7-phase profile (three cases), from the limits
(exact peaks), from the waypoints and from plans built another way (stopping at every via);
the comparison of durations with Ruckig is test/reference/test_ref_ruckig_jerk.py.
"""

import math

import numpy as np
import pytest

from trajectory_planner import multipoint, profiles
from trajectory_planner.errors import InfeasibleError, LimitError, PlanningError
from trajectory_planner.limits import check_limits
from trajectory_planner.peaks import derivative_jumps, peak_abs


def _exact(traj, q0, qf, v0=0.0, vf=0.0, a0=0.0, af=0.0, rtol=1e-12):
    scale = max(1.0, float(np.max(np.abs(np.concatenate([np.ravel(q0), np.ravel(qf)])))))
    for order, (s, e) in enumerate(((q0, qf), (v0, vf), (a0, af))):
        got_s, got_e = traj.curve([traj.t0, traj.tf], order)
        np.testing.assert_allclose(got_s, s, rtol=0, atol=rtol * scale)
        np.testing.assert_allclose(got_e, e, rtol=0, atol=rtol * scale)


# -- rest to rest: the three cases of the 7-phase profile, by hand ------------------------------

@pytest.mark.parametrize('V, A, J, D, T, vp, ap', [
    # reaches vmax: tj = A/J = 0.5, ta = V/A - A/J = 0, way up and down d_V = V (2 tj + ta) = 1,
    # cruise (5 - 1)/1 = 4 s: T = 4 tj + 2 ta + tv = 6
    (1.0, 2.0, 4.0, 5.0, 6.0, 1.0, 2.0),
    # reaches amax only: vp (vp/A + A/J) = D -> vp^2 + vp - 10 = 0, T = 2 (vp/A + A/J)
    (10.0, 2.0, 4.0, 5.0, 2 * ((math.sqrt(41) - 1) / 4 + 0.5), (math.sqrt(41) - 1) / 2, 2.0),
    # reaches neither: tj = (D / 2J)^(1/3) = 0.5, T = 4 tj, peak a = J tj, peak v = J tj^2
    (10.0, 10.0, 4.0, 1.0, 2.0, 1.0, 2.0),
    # vmax before amax (V J < A^2): tj = sqrt(V/J) = 0.5, d_V = 2 V tj = 1, cruise 2 s
    (1.0, 10.0, 4.0, 3.0, 4.0, 1.0, 2.0),
])
def test_rest_to_rest_cases_by_hand(V, A, J, D, T, vp, ap):
    tr = profiles.scurve([0.5], [0.5 + D], V, A, J, t0=1.0)
    assert tr.duration == pytest.approx(T, rel=1e-14)
    assert profiles.scurve_min_times([0.5], [0.5 + D], V, A, J)[0] == pytest.approx(T, rel=1e-14)
    np.testing.assert_allclose(peak_abs(tr, 1), [vp], rtol=1e-13)
    np.testing.assert_allclose(peak_abs(tr, 2), [ap], rtol=1e-13)
    np.testing.assert_allclose(peak_abs(tr, 3), [J], rtol=1e-13)
    _exact(tr, [0.5], [0.5 + D])
    # the jerk is +-J or 0 on every piece, and q, qd, qdd are continuous
    t_mid = 0.5 * (tr.breakpoints[1:] + tr.breakpoints[:-1])
    j = np.abs(tr.jerk(t_mid)[:, 0])
    assert np.all((np.abs(j - J) < 1e-12 * J) | (j < 1e-12 * J))
    for order in (0, 1, 2):
        assert derivative_jumps(tr, order)[0][0] < 1e-12 * max(1, D)
    # the mirror move takes as long and is the mirror image
    back = profiles.scurve([0.5 + D], [0.5], V, A, J, t0=1.0)
    t = np.linspace(1.0, 1.0 + T, 41)
    np.testing.assert_allclose(back.position(t) - (0.5 + D), 0.5 - tr.position(t), atol=1e-12)


def test_synchronized_joints_phase_synchronized_on_a_straight_line():
    q0 = np.array([0.0, 1.0, -1.0])
    D = np.array([2.0, -1.0, 0.5])
    tr = profiles.scurve(q0, q0 + D, 1.0, 2.0, 10.0)
    T_own = profiles.scurve_min_times(q0, q0 + D, 1.0, 2.0, 10.0)
    assert tr.duration == T_own.max()
    t = np.linspace(tr.t0, tr.tf, 57)
    s = (tr.position(t) - q0) / D                 # every joint at the same fraction of its move
    np.testing.assert_allclose(s, np.repeat(s[:, :1], 3, axis=1), atol=1e-12)
    assert check_limits(tr, 1.0, 2.0, 10.0).ok
    b = profiles.scurve_batch(q0[None], (q0 + D)[None], 1.0, 2.0, 10.0)
    assert b.phase_sync[0]


def test_joints_that_cannot_phase_synchronize_are_stretched_in_time():
    # joint 2 (own time 4 (0.25)^(1/3) = 2.52 s < 3.6 s) cannot take the leader's shape scaled
    # by 0.5/3 (jerk 10/6 > 1): its own profile is stretched to T (qd / s, qdd / s^2, jerk / s^3
    # with s = T / T_2)
    q0, qf = np.zeros(2), np.array([3.0, 0.5])
    vmax, amax, jmax = np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([10.0, 1.0])
    b = profiles.scurve_batch(q0[None], qf[None], vmax, amax, jmax)
    assert not b.phase_sync[0]
    tr = b.trajectory(0)
    own = profiles.scurve_min_times(q0, qf, vmax, amax, jmax)
    assert tr.duration == own.max()
    s = tr.duration / own[1]
    one = profiles.scurve([0.0], [0.5], 1.0, 2.0, 1.0)
    for order in (1, 2, 3):
        assert peak_abs(tr, order)[1] == pytest.approx(peak_abs(one, order)[0] / s ** order,
                                                       rel=1e-12)
    assert check_limits(tr, vmax, amax, jmax).ok
    _exact(tr, q0, qf)


def test_given_tf_is_kept_or_refused():
    q0, qf = [0.0, 1.0], [1.0, -1.0]
    T = profiles.scurve_min_times(q0, qf, 1.0, 2.0, 5.0).max()
    tr = profiles.scurve(q0, qf, 1.0, 2.0, 5.0, t0=2.0, tf=2.0 + 1.5 * T)
    assert tr.tf == 2.0 + 1.5 * T and tr.t0 == 2.0
    assert check_limits(tr, 1.0, 2.0, 5.0).ok
    _exact(tr, q0, qf)
    with pytest.raises(InfeasibleError, match='shorter than the minimum'):
        profiles.scurve(q0, qf, 1.0, 2.0, 5.0, tf=0.99 * T)
    # no motion: with tf the arm holds its position, without tf there is nothing to plan
    hold = profiles.scurve(q0, q0, 1.0, 2.0, 5.0, tf=1.0)
    np.testing.assert_array_equal(hold.position(np.linspace(0, 1, 7)), [q0] * 7)
    with pytest.raises(PlanningError, match='q0 equals qf'):
        profiles.scurve(q0, q0, 1.0, 2.0, 5.0)


def test_invalid_inputs_are_refused_by_name():
    with pytest.raises(LimitError, match=r'jmax\[1\]'):
        profiles.scurve([0, 0], [1, 1], 1.0, 1.0, [1.0, 0.0])
    with pytest.raises(LimitError, match='vf'):
        profiles.scurve_from_state([0], [0], [0], [1], 1.0, 1.0, 1.0, vf=2.0)
    with pytest.raises(PlanningError, match='qf'):
        profiles.scurve([0, 0], [1, np.nan], 1.0, 1.0, 1.0)
    with pytest.raises(LimitError, match='plan 1, joint 0'):
        profiles.scurve_batch(np.zeros((2, 2)), np.ones((2, 2)), [[1, 1], [-1, 1]], 1.0, 1.0)


# -- from a state ---------------------------------------------------------------------------

def test_from_state_at_rest_is_the_closed_form():
    q0, qf = np.array([0.2, -0.3]), np.array([1.0, 0.4])
    a = profiles.scurve_from_state(q0, 0.0, 0.0, qf, 1.0, 2.0, 8.0, t0=0.5)
    b = profiles.scurve(q0, qf, 1.0, 2.0, 8.0, t0=0.5)
    t = np.linspace(0.5, b.tf, 33)
    np.testing.assert_array_equal(a.position(t), b.position(t))


def test_from_a_moving_state_to_a_moving_target():
    rng = np.random.default_rng(4)
    n = 3
    vmax, amax, jmax = np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 3.0]), np.array([5, 8, 20.])
    for _ in range(20):
        q0, qf = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        v0 = rng.uniform(-0.5, 0.5, n) * vmax
        a0 = rng.uniform(-0.5, 0.5, n) * np.minimum(amax, np.sqrt(jmax * vmax))
        vf = rng.uniform(-0.5, 0.5, n) * vmax
        af = rng.uniform(-0.5, 0.5, n) * np.minimum(amax, np.sqrt(jmax * vmax))
        tr = profiles.scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, vf, af, t0=3.0,
                                        joint_names=['a', 'b', 'c'])
        assert tr.joint_names == ['a', 'b', 'c'] and tr.t0 == 3.0
        assert tr.brake_time == 0.0 and tr.note == ''
        rep = check_limits(tr, vmax, amax, jmax)
        assert rep.ok, rep.worst
        _exact(tr, q0, qf, v0, vf, a0, af)


def test_a_start_at_amax_up_to_rounding_plans_without_a_note():
    # a plan's own setpoint at the acceleration limit, evaluated one ulp over it: planned from
    # there (the brake is a rounding's worth), and not reported as a start outside the limits
    vmax, amax, jmax = 1.8, 3.6, 36.0
    a0 = np.nextafter(amax, np.inf)
    tr = profiles.scurve_from_state([0.0], [0.5], [a0], [2.0], vmax, amax, jmax)
    assert tr.brake_time < 1e-9 and tr.note == ''
    _exact(tr, [0.0], [2.0], [0.5], [0.0], [a0], [0.0])


def test_a_start_over_the_limits_is_brought_inside_and_says_so():
    vmax, amax, jmax = 1.0, 2.0, 10.0
    q0, v0, a0, qf = [0.0, 0.0], [1.8, 0.2], [0.0, 0.0], [3.0, 0.5]
    tr = profiles.scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, joint_names=['s', 'e'])
    assert tr.brake_time > 0
    assert 's: |v0| 1.8 over vmax 1' in tr.note and 'e:' not in tr.note
    # from brake_time on every joint is inside: sample the velocity there and just before
    t_in = tr.t0 + tr.brake_time
    t = np.linspace(t_in, tr.tf, 2001)
    assert np.all(np.abs(tr.velocity(t)) <= vmax * (1 + 1e-9))
    assert abs(tr.velocity(t_in - 1e-3)[0]) > vmax
    # braking is as hard as the limits allow: the acceleration falls at jmax to -amax at once
    assert tr.acceleration(tr.t0 + amax / jmax)[0] == pytest.approx(-amax, rel=1e-9)
    assert np.all(peak_abs(tr, 3) <= jmax * (1 + 1e-9))
    assert np.all(peak_abs(tr, 2) <= amax * (1 + 1e-9))
    _exact(tr, q0, qf, v0, 0.0, a0, 0.0)


def test_batch_with_moving_starts_equals_single_plans():
    rng = np.random.default_rng(8)
    N, n = 12, 3
    q0, qf = rng.uniform(-1, 1, (N, n)), rng.uniform(-1, 1, (N, n))
    v0 = np.zeros((N, n))
    v0[::3] = rng.uniform(-0.5, 0.5, (4, n))
    b = profiles.scurve_batch(q0, qf, 1.0, 2.0, 6.0, v0=v0, t0=1.0)
    assert len(b) == N
    for i in range(N):
        single = profiles.scurve_from_state(q0[i], v0[i], 0.0, qf[i], 1.0, 2.0, 6.0, t0=1.0)
        assert b.duration[i] == pytest.approx(single.duration, rel=1e-14)
        t = np.linspace(single.t0, single.tf, 17)
        np.testing.assert_allclose(b.trajectory(i).position(t), single.position(t), atol=1e-14)
    assert not b.phase_sync[::3].any()


# -- via points -----------------------------------------------------------------------------

VMAX = np.array([2.0, 1.5, 2.5, 3.0])
AMAX = np.array([4.0, 3.0, 5.0, 8.0])
JMAX = 5.0 * AMAX


def _walk(N, seed):
    return np.cumsum(np.random.default_rng(seed).uniform(-1, 1, (N, VMAX.size)), axis=0)


def _stopping(q):
    return sum(profiles.scurve(q[k], q[k + 1], VMAX, AMAX, JMAX).duration
               for k in range(len(q) - 1))


def test_via_points_jerk_limited_exact_and_shorter_than_stopping():
    q = _walk(12, 3)
    tr = multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX, t0=0.5,
                             joint_names=list('abcd'))
    assert tr.joint_names == list('abcd') and tr.t0 == 0.5
    # waypoints met exactly, at the times it reports
    np.testing.assert_allclose(tr.position(tr.waypoint_times), q, rtol=0, atol=1e-12)
    assert tr.waypoint_times[0] == 0.5 and tr.waypoint_times[-1] == tr.tf
    # C2 with bounded jerk: a step of q, qd or qdd would be an infinite peak
    rep = check_limits(tr, VMAX, AMAX, JMAX)
    assert rep.ok, rep.worst
    assert np.all(np.isfinite(peak_abs(tr, 3)))
    _exact(tr, q[0], q[-1])
    # it does not stop at the vias: far shorter than stopping at every one
    assert tr.duration < 0.8 * _stopping(q)
    assert np.abs(tr.velocity(tr.waypoint_times[1:-1])).max() > 0.1


def test_via_points_from_and_to_moving_states():
    q = _walk(6, 5)
    v0, a0 = np.array([0.5, -0.2, 0.0, 1.0]), np.array([0.5, 0.0, -1.0, 0.0])
    vf, af = np.array([0.0, 0.3, 0.0, 0.0]), np.array([0.0, 0.0, 0.5, 0.0])
    tr = multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX, v0=v0, a0=a0,
                             vf=vf, af=af)
    _exact(tr, q[0], q[-1], v0, vf, a0, af)
    assert check_limits(tr, VMAX, AMAX, JMAX).ok
    np.testing.assert_allclose(tr.position(tr.waypoint_times), q, rtol=0, atol=1e-12)


def test_via_points_on_given_times_kept_or_refused():
    q = _walk(5, 7)
    free = multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX)
    times = 1.0 + 1.6 * (free.waypoint_times - free.t0)
    tr = multipoint.plan_via(q, times, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX)
    np.testing.assert_array_equal(tr.waypoint_times, times)
    np.testing.assert_allclose(tr.position(times), q, rtol=0, atol=1e-12)
    assert check_limits(tr, VMAX, AMAX, JMAX).ok
    # each segment lasts its given time (its via states: the C2 spline's on those times)
    spline = multipoint.cubic_spline(times, q)
    np.testing.assert_allclose(tr.velocity(times[1:-1]), spline.velocity(times[1:-1]),
                               atol=1e-12)
    fast = free.t0 + 0.5 * (free.waypoint_times - free.t0)
    with pytest.raises(InfeasibleError, match='lengthen the times'):
        multipoint.plan_via(q, fast, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX)


def test_via_points_errors():
    q = _walk(4, 1)
    with pytest.raises(LimitError, match='needs vmax, amax and jmax'):
        multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX)
    with pytest.raises(LimitError, match='start state of joint 0'):
        multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX, v0=[2.5, 0, 0, 0])
    with pytest.raises(PlanningError, match='waypoint 2 repeats waypoint 1'):
        multipoint.plan_via(q[[0, 1, 1, 2]], method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX)
    with pytest.raises(PlanningError, match='unexpected arguments: resolution'):
        multipoint.plan_via(q, method='scurve', vmax=VMAX, amax=AMAX, jmax=JMAX, resolution=1)


def test_jmax_with_another_via_method_is_a_check():
    q = _walk(4, 2)
    tr = multipoint.plan_via(q, method='spline', vmax=VMAX, amax=AMAX)
    J = peak_abs(tr, 3)                            # a C2 spline: finite, piecewise constant jerk
    ok = multipoint.plan_via(q, method='spline', vmax=VMAX, amax=AMAX, jmax=J * 1.01)
    assert ok.duration == tr.duration
    with pytest.raises(LimitError, match="exceeds the jerk limit.*method 'scurve'"):
        multipoint.plan_via(q, method='spline', vmax=VMAX, amax=AMAX, jmax=J * 0.5)


def test_via_points_on_stretched_times_find_their_via_states():
    # times 1.3x those the limits chose are feasible (the chain slowed down is a witness), even
    # where the C2 spline's via states on them are outside the limits: the search finds others
    rng = np.random.default_rng(42)
    outside = 0
    for _ in range(8):
        n, N = rng.integers(1, 7), rng.integers(2, 15)
        vmax, amax = 10 ** rng.uniform(-1, 1, n), 10 ** rng.uniform(-1, 1.5, n)
        jmax = 10 ** rng.uniform(-0.5, 2.5, n)
        q = np.cumsum(rng.uniform(-1, 1, (N, n)) * rng.choice([1e-3, 1, 3]), axis=0)
        free = multipoint.plan_via(q, method='scurve', vmax=vmax, amax=amax, jmax=jmax)
        times = 1.3 * free.waypoint_times
        tr = multipoint.plan_via(q, times, method='scurve', vmax=vmax, amax=amax, jmax=jmax)
        np.testing.assert_array_equal(tr.waypoint_times, times)
        np.testing.assert_allclose(tr.position(times), q, rtol=0, atol=1e-12 * np.abs(q).max())
        assert check_limits(tr, vmax, amax, jmax).ok
        sp = multipoint.cubic_spline(times, q)
        v, a = sp.velocity(times)[1:-1], sp.acceleration(times)[1:-1]
        outside += bool(np.any(np.abs(v) + a * a / (2 * jmax) > vmax) or np.any(np.abs(a) > amax))
    assert outside >= 1
