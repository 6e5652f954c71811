"""Via-point methods and limit-driven via timing (trajectory_planner.multipoint).

Expected numbers come from closed forms derived by hand (see the comments), from the data itself
(slopes, lines through via points) or from dense sampling -- never from the code under test.
"""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from trajectory_planner import multipoint as mp
from trajectory_planner.errors import InfeasibleError, LimitError, PlanningError
from trajectory_planner.timing import peak_abs

PI = np.pi
TASK_B_T = np.array([0.0, 2.5, 5.0])
TASK_B_Q = np.array([[0.0, 0.0, 0.0], [-PI / 4, PI / 2, 0.0], [-PI / 2, PI / 4, 0.0]])


def ascending(traj, seg):
    """Ascending local power coefficients (k+1, n) of segment ``seg``."""
    return traj.curve.c[::-1, seg, :]


def one_sided(traj, order):
    """Left and right limits of the order-th derivative at the interior breakpoints, computed
    from the segment polynomials themselves (left: segment k-1 at its end; right: segment k at
    its start)."""
    pp = traj.curve
    c = pp.c                                        # (k+1, m, n) descending
    k1, m, _ = c.shape
    h = np.diff(pp.x)
    powers = np.arange(k1 - 1, -1, -1)
    out_l, out_r = [], []
    for s in range(1, m):
        coef_l, coef_r = c[:, s - 1, :], c[:, s, :]
        fac = np.array([np.prod(np.arange(p, p - order, -1)) if p >= order else 0.0
                        for p in powers])
        pw = np.array([h[s - 1] ** (p - order) if p >= order else 0.0 for p in powers])
        out_l.append((fac[:, None] * pw[:, None] * coef_l).sum(axis=0))
        out_r.append(coef_r[k1 - 1 - order] * (fac[k1 - 1 - order] if order <= k1 - 1 else 0))
    return np.array(out_l), np.array(out_r)


def dense_peaks(traj, n=100_001):
    t = np.union1d(np.linspace(traj.t0, traj.tf, n), traj.breakpoints)
    return (np.abs(traj.velocity(t)).max(axis=0), np.abs(traj.acceleration(t)).max(axis=0))


def binding(traj, vmax, amax):
    """max(peak|qd|/vmax, sqrt(peak|qdd|/amax)) from the exact peaks of timing.peak_abs."""
    return max(np.max(peak_abs(traj, 1) / vmax), np.sqrt(np.max(peak_abs(traj, 2) / amax)))


# -- the lab report's Task B --------------------------------------------------------------------
def test_task_b_heuristic_via_velocity():
    # joint 1: slopes -pi/10 and -pi/10 -> mean -pi/10; joint 2: +pi/5 then -pi/10 (sign change)
    # -> 0; joint 3: both slopes zero -> 0
    v = mp.heuristic_velocities(TASK_B_T, TASK_B_Q)
    np.testing.assert_allclose(v[1], [-PI / 10, 0.0, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(v[[0, 2]], 0.0)


def test_task_b_coefficients_exact():
    # Hand-verified Hermite cubic coefficients (h = 2.5):
    #   a2 = 3 dq/h^2 - (2 v0 + v1)/h, a3 = -2 dq/h^3 + (v0 + v1)/h^2
    # q_ab: dq = (-pi/4, pi/2, 0), v0 = 0, v1 = (-pi/10, 0, 0)
    # q_bc: dq = (-pi/4, -pi/4, 0), v0 = (-pi/10, 0, 0), v1 = 0
    traj = mp.piecewise_cubic(TASK_B_T, TASK_B_Q, velocities='heuristic')
    ab = ascending(traj, 0)
    bc = ascending(traj, 1)
    exp_ab = np.array([[0, 0, 0], [0, 0, 0], [-2 * PI / 25, 6 * PI / 25, 0],
                       [2 * PI / 125, -8 * PI / 125, 0]])
    exp_bc = np.array([[-PI / 4, PI / 2, 0], [-PI / 10, 0, 0], [-PI / 25, -3 * PI / 25, 0],
                       [2 * PI / 125, 4 * PI / 125, 0]])
    np.testing.assert_allclose(ab, exp_ab, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(bc, exp_bc, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(traj.breakpoints, TASK_B_T)


def test_task_b_table_against_closed_form():
    traj = mp.piecewise_cubic(TASK_B_T, TASK_B_Q)
    t = np.linspace(0, 5, 21)
    tau = np.where(t < 2.5, t, t - 2.5)
    a = np.where(t[:, None] < 2.5,
                 np.array([[0, 0, 0]]) + np.array([[-2, 6, 0]]) * PI / 25 * tau[:, None] ** 2
                 + np.array([[2, -8, 0]]) * PI / 125 * tau[:, None] ** 3,
                 TASK_B_Q[1] + np.array([[-PI / 10, 0, 0]]) * tau[:, None]
                 + np.array([[-1, -3, 0]]) * PI / 25 * tau[:, None] ** 2
                 + np.array([[2, 4, 0]]) * PI / 125 * tau[:, None] ** 3)
    np.testing.assert_allclose(traj.position(t), a, atol=1e-12)


# -- heuristic rules ----------------------------------------------------------------------------
def test_heuristic_rules_zero_slope_and_sign_change():
    t = [0, 1, 2, 3, 4, 6]
    q = [0, 1, 1, 3, 2, 4]      # slopes 1, 0, 2, -1, 1
    v = mp.heuristic_velocities(t, q, v0=0.3, vf=-0.2)[:, 0]
    # point 1: slopes 1, 0 -> zero slope -> 0; point 2: 0, 2 -> 0; point 3: 2, -1 -> 0;
    # point 4: -1, +1 -> 0; ends: v0, vf
    np.testing.assert_array_equal(v, [0.3, 0, 0, 0, 0, -0.2])
    v = mp.heuristic_velocities([0, 1, 3, 4], [0, 1, 5, 6])[:, 0]   # slopes 1, 2, 1
    np.testing.assert_allclose(v, [0, 1.5, 1.5, 0])


def test_zero_and_given_via_velocities():
    t = [0.0, 1.0, 2.0, 4.0]
    q = np.array([[0.0, 1.0], [1.0, 0.0], [3.0, 2.0], [2.0, 2.0]])
    tr = mp.piecewise_cubic(t, q, velocities='zero')
    np.testing.assert_allclose(tr.velocity(np.array(t)), 0.0, atol=1e-14)
    v = np.array([[0.1, 0.2], [1.0, -1.0], [0.5, 0.5], [-0.3, 0.0]])
    tr = mp.piecewise_cubic(t, q, velocities=v)
    np.testing.assert_allclose(tr.velocity(np.array(t)), v, atol=1e-13)
    np.testing.assert_allclose(tr.position(np.array(t)), q, atol=1e-13)


# -- one polynomial -----------------------------------------------------------------------------
def test_polynomial_hand_solved_three_points():
    # q(0)=0, q(1)=1, q(2)=0, qd=qdd=0 at both ends. Even in s = t - 1: q = A + B s^2 + C s^4 +
    # D s^6 with A = 1, 1+B+C+D = 0, 2B+4C+6D = 0, 2B+12C+30D = 0 -> (1 - s^2)^3 = (t (2 - t))^3
    # = 8 t^3 - 12 t^4 + 6 t^5 - t^6.
    tr = mp.polynomial([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    assert tr.curve.c.shape == (7, 1, 1)
    np.testing.assert_allclose(ascending(tr, 0)[:, 0], [0, 0, 0, 8, -12, 6, -1], atol=1e-12)
    # time-shifted and stretched by 2: q(t) = (u (2 - u))^3 with u = (t - 3)/2
    tr = mp.polynomial([3.0, 5.0, 7.0], [[0.0], [1.0], [0.0]])
    t = np.linspace(3, 7, 41)
    u = (t - 3) / 2
    np.testing.assert_allclose(tr.position(t)[:, 0], (u * (2 - u)) ** 3, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(t)[:, 0],
                               3 * (u * (2 - u)) ** 2 * (2 - 2 * u) / 2, atol=1e-11)


def test_polynomial_end_conditions_and_degree():
    rng = np.random.default_rng(3)
    t = np.array([0.5, 1.0, 2.2, 3.0, 4.5])
    q = rng.normal(size=(5, 3))
    v0, vf, a0, af = rng.normal(size=(4, 3))
    tr = mp.polynomial(t, q, v0, vf, a0, af)
    assert tr.curve.c.shape[0] == 5 + 4          # degree N + 3
    np.testing.assert_allclose(tr.position(t), q, atol=1e-10)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), [v0, vf], atol=1e-9)
    np.testing.assert_allclose(tr.acceleration(t[[0, -1]]), [a0, af], atol=1e-8)


def test_polynomial_ill_conditioning_warns_then_refuses():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        mp.polynomial(np.arange(6.0), np.arange(6.0) ** 2)          # well conditioned: silent
    t = np.arange(10.0)
    # ill-conditioned (5e8) but small values (0.1 sin t): warns, and meets every condition
    with pytest.warns(UserWarning, match='ill-conditioned'):
        tr = mp.polynomial(t, 0.1 * np.sin(t))
    np.testing.assert_allclose(tr.position(t)[:, 0], 0.1 * np.sin(t), rtol=0, atol=1e-9)
    t = np.arange(11.0)
    # sin(t): the degree-14 power-basis coefficients reach ~1e8 and cancel, the waypoints are
    # missed by ~1e-8: exact or refuse
    with pytest.raises(PlanningError, match='misses its position at waypoint'):
        mp.polynomial(t, np.sin(t))
    with pytest.raises(PlanningError, match='condition number'):
        mp.polynomial(np.arange(20.0), np.zeros(20))


# -- C2 spline and quintic ----------------------------------------------------------------------
def test_spline_boundary_and_c2():
    t = np.array([0.0, 0.7, 1.5, 3.0, 3.4])
    q = np.array([[0, 1], [1, 0.5], [0.2, 2], [2, 2], [1.5, 0.0]])
    tr = mp.cubic_spline(t, q, v0=[0.5, -1.0], vf=[0.0, 0.25])
    np.testing.assert_allclose(tr.position(t), q, atol=1e-13)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), [[0.5, -1.0], [0.0, 0.25]], atol=1e-12)
    for order in (0, 1, 2):
        lft, rgt = one_sided(tr, order)
        np.testing.assert_allclose(lft, rgt, atol=1e-10)
    lft, rgt = one_sided(tr, 3)                     # the jerk jumps: the check can tell
    assert np.abs(lft - rgt).max() > 1e-3


def test_piecewise_cubic_is_c1_not_c2():
    tr = mp.piecewise_cubic(TASK_B_T, TASK_B_Q)
    for order in (0, 1):
        lft, rgt = one_sided(tr, order)
        np.testing.assert_allclose(lft, rgt, atol=1e-12)
    lft, rgt = one_sided(tr, 2)
    # qdd jumps at q_b: left 2 a2 + 6 a3 h, right 2 b2 (joint 2: 12pi/25 - 48pi/25 vs -6pi/25)
    np.testing.assert_allclose(lft[0, 1], 12 * PI / 25 - 6 * 8 * PI / 125 * 2.5, rtol=1e-12)
    np.testing.assert_allclose(rgt[0, 1], -6 * PI / 25, rtol=1e-12)


@pytest.mark.parametrize('velocities', ['spline', 'c4', 'heuristic', 'zero'])
def test_quintic_c2_and_ends(velocities):
    t = np.array([1.0, 2.0, 2.5, 4.0, 5.0, 6.5])
    q = np.array([[0, 0], [1, -1], [1.5, 0], [0.5, 2], [0.8, 2.5], [2, 2]])
    v0, vf, a0, af = [0.2, 0.0], [0.0, -0.3], [0.5, 0.0], [0.0, 1.0]
    tr = mp.piecewise_quintic(t, q, v0, vf, a0, af, velocities=velocities)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-11)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), [v0, vf], atol=1e-10)
    np.testing.assert_allclose(tr.acceleration(t[[0, -1]]), [a0, af], atol=1e-9)
    top = 4 if velocities == 'c4' else 2
    for order in range(top + 1):
        lft, rgt = one_sided(tr, order)
        np.testing.assert_allclose(lft, rgt, atol=1e-8 * 10 ** order)
    if velocities == 'zero':
        np.testing.assert_allclose(tr.velocity(t[1:-1]), 0.0, atol=1e-12)
        np.testing.assert_allclose(tr.acceleration(t[1:-1]), 0.0, atol=1e-12)


def test_quintic_hermite_against_lecture_example():
    # lecture: q(0) = 0, q(2) = 20, rest: q = 20 (10 u^3 - 15 u^4 + 6 u^5), u = t/2
    c = mp.quintic_hermite_coeffs(2.0, 0.0, 0.0, 0.0, 20.0, 0.0, 0.0)
    np.testing.assert_allclose(c, [0, 0, 0, 200 / 8, -300 / 16, 120 / 32], atol=1e-12)


# -- LSPB through via points --------------------------------------------------------------------
def test_lspb_via_geometry():
    t = np.array([0.0, 2.0, 4.0, 6.0, 8.0])
    q = np.array([[0.0], [2.0], [1.0], [3.0], [3.5]])
    a = 4.0
    tr = mp.lspb_via(t, q, a)
    # ends exact and at rest
    np.testing.assert_allclose(tr.position(t[[0, -1]]), q[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), 0.0, atol=1e-12)
    # |qdd| is a or 0 everywhere
    ts = np.linspace(0, 8, 20001)
    acc = np.abs(tr.acceleration(ts)[:, 0])
    assert np.all(np.isclose(acc, a) | np.isclose(acc, 0.0, atol=1e-12))
    # velocity is continuous (C1)
    lft, rgt = one_sided(tr, 1)
    np.testing.assert_allclose(lft, rgt, atol=1e-12)
    # interior via 2 (between interior segments, slopes -0.5 and 1): a blend centred on t_2 with
    # dv = 1.5 cuts the corner by dv^2/(8 a), towards the inside of the turn (up)
    np.testing.assert_allclose(tr.position(4.0)[0], 1.0 + 1.5 ** 2 / (8 * a), rtol=1e-12)
    # the interior segment's linear part lies on the line through its two via points
    np.testing.assert_allclose(tr.position(5.0)[0], 2.0, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(5.0)[0], 1.0, atol=1e-12)


def test_lspb_via_per_joint_acceleration_and_single_segment():
    t = [0.0, 1.0, 3.0]
    q = np.array([[0.0, 0.0], [0.5, -1.0], [1.0, 1.0]])
    acc = np.array([3.0, 10.0])
    tr = mp.lspb_via(t, q, acc)
    ts = np.linspace(0, 3, 30001)
    np.testing.assert_allclose(np.abs(tr.acceleration(ts)).max(axis=0), acc, rtol=1e-12)
    # one segment: the lecture's LSPB, tb = (h - sqrt(h^2 - 4|dq|/a))/2 . a ... speed = a tb
    h, dq, a = 2.0, 1.0, 2.0
    tr = mp.lspb_via([0.0, h], [[0.0], [dq]], a)
    tb = (h - np.sqrt(h ** 2 - 4 * dq / a)) / 2
    np.testing.assert_allclose(np.abs(tr.velocity(1.0)), a * tb, rtol=1e-12)
    np.testing.assert_allclose(tr.position(h)[0], dq, atol=1e-12)


def test_lspb_via_infeasible_acceleration_named():
    with pytest.raises(InfeasibleError, match=r'joint2, segment 0 .*minimum 2'):
        mp.lspb_via([0.0, 1.0, 2.0], [[0, 0], [0.1, 1.0], [0.2, 1.0]], [3.0, 1.0])
    with pytest.raises(InfeasibleError, match='overlap'):
        mp.lspb_via([0.0, 1.0, 1.1, 2.1], [[0.0], [1.0], [0.0], [1.0]], 5.0)
    with pytest.raises(LimitError, match=r'acceleration\[1\]\[0\]'):
        mp.lspb_via([0.0, 1.0, 2.0], [[0.0], [1.0], [0.0]], [[1.0], [-1.0], [1.0]])


# -- plan_via: limit-driven timing --------------------------------------------------------------
def test_plan_via_two_points_is_lab_min_time():
    # rest-to-rest cubic: T = max_j max(3|dq|/(2 vmax), sqrt(6|dq|/amax)) (lab Task B 2a)
    q0, qf = np.array([0.0, 0.2, -1.0]), np.array([1.0, -0.5, 0.5])
    vmax, amax = np.array([1.0, 0.5, 2.0]), np.array([2.0, 0.5, 1.0])
    dq = np.abs(qf - q0)
    T = max(np.max(1.5 * dq / vmax), np.max(np.sqrt(6 * dq / amax)))
    for method in ('cubic', 'spline'):
        tr = mp.plan_via(np.vstack([q0, qf]), method=method, vmax=vmax, amax=amax, t0=2.0)
        assert tr.t0 == 2.0
        np.testing.assert_allclose(tr.duration, T, rtol=1e-9)


# the methods timed from vmax/amax ('scurve' needs jmax too: test_scurve.py)
VA_METHODS = [m for m in mp.METHODS if m != 'scurve']


@pytest.mark.parametrize('method', VA_METHODS)
def test_plan_via_limits_dense_sampling(method):
    rng = np.random.default_rng(11)
    q = np.cumsum(rng.uniform(-1, 1, size=(6 if method == 'polynomial' else 8, 4)), axis=0)
    vmax = np.array([1.0, 0.8, 1.5, 2.0])
    amax = np.array([2.0, 3.0, 1.0, 4.0])
    tr = mp.plan_via(q, method=method, vmax=vmax, amax=amax, joint_names=list('abcd'))
    assert tr.joint_names == list('abcd')
    pv, pa = dense_peaks(tr)
    assert np.all(pv <= vmax * (1 + 1e-9)), pv / vmax
    assert np.all(pa <= amax * (1 + 1e-9)), pa / amax
    # the binding limit is met (exact peaks; a one-sided peak at a breakpoint escapes sampling)
    assert binding(tr, vmax, amax) > 1 - 1e-9
    assert tr.waypoint_times[0] == 0.0 and tr.waypoint_times[-1] == tr.tf
    if method != 'lspb':
        np.testing.assert_allclose(tr.position(tr.waypoint_times), q, atol=1e-9)
    else:
        np.testing.assert_allclose(tr.position([tr.t0, tr.tf]), q[[0, -1]], atol=1e-9)


def test_plan_via_nonzero_end_velocity():
    q = np.array([[0.0, 0.0], [1.0, 0.5], [1.5, 2.0]])
    tr = mp.plan_via(q, method='spline', vmax=1.0, amax=2.0, v0=[0.5, 0.0], vf=[0.0, -0.2])
    np.testing.assert_allclose(tr.velocity(tr.t0), [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(tr.velocity(tr.tf), [0.0, -0.2], atol=1e-12)
    pv, pa = dense_peaks(tr)
    assert pv.max() <= 1 + 1e-9 and pa.max() <= 2 + 1e-9
    assert binding(tr, 1.0, 2.0) > 1 - 1e-9
    with pytest.raises(LimitError, match=r'v0\[0\]'):
        mp.plan_via(q, vmax=1.0, amax=2.0, v0=[1.5, 0.0])


def test_plan_via_given_times_checked_never_clamped():
    q = TASK_B_Q
    tr = mp.plan_via(q, TASK_B_T, method="cubic", vmax=1.0, amax=2.0)  # peak qdd 12pi/25
    np.testing.assert_allclose(ascending(tr, 0)[2], [-2 * PI / 25, 6 * PI / 25, 0], rtol=1e-12)
    # joint2 q_ab: peak |qd| at tau = -a2/(3 a3) = 1.25 s: 2 a2 tau + 3 a3 tau^2 = 3pi/10
    peak = 3 * PI / 10
    with pytest.raises(LimitError) as ei:
        mp.plan_via(q, TASK_B_T, method="cubic", vmax=0.9, amax=2.0)
    msg = str(ei.value)
    assert 'joint2 velocity' in msg and 'segment 0' in msg and f'{peak:.6f}'[:6] in msg
    assert '0.9' in msg


def test_plan_via_no_motion_and_errors():
    # untimed repeated waypoints are refused, naming the repeat, for every method and however
    # many points repeat (2 or 3 identical, or one repeat among moving points)
    q_rep = np.array([[0.0, 0.0], [1.0, 0.5], [1.0, 0.5], [2.0, 0.0]])
    for method in mp.METHODS:
        for q, k in ((np.ones((2, 2)), 1), (np.ones((3, 2)), 1), (q_rep, 2)):
            with pytest.raises(PlanningError, match=rf'waypoint {k} repeats waypoint {k - 1}'):
                mp.plan_via(q, method=method, vmax=1.0, amax=1.0)
    # with times the repeat is a dwell: the arm stays at the point
    tr = mp.plan_via(q_rep, [0, 1, 2, 3], method='cubic')
    np.testing.assert_allclose(tr.position(np.linspace(1, 2, 5)), [[1.0, 0.5]] * 5)
    # a moving start may return to its point: the first segment is then a motion
    tr = mp.plan_via(np.array([[0.0], [0.0], [1.0]]), method='spline', vmax=1.0, amax=1.0,
                     v0=0.5)
    assert tr.duration > 0
    with pytest.raises(LimitError, match='vmax'):
        mp.plan_via(TASK_B_Q)
    with pytest.raises(PlanningError, match='unknown method'):
        mp.plan_via(TASK_B_Q, TASK_B_T, method='bezier')
    with pytest.raises(PlanningError, match='unexpected arguments'):
        mp.plan_via(TASK_B_Q, TASK_B_T, method='spline', velocities='zero')
    with pytest.raises(LimitError, match=r'vmax\[1\]'):
        mp.plan_via(TASK_B_Q, vmax=[1.0, -1.0, 1.0], amax=1.0)


# -- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize('fn', [mp.polynomial, mp.piecewise_cubic, mp.cubic_spline,
                                mp.piecewise_quintic, lambda t, q: mp.lspb_via(t, q, 1.0)])
def test_bad_input_names_the_index(fn):
    q = np.zeros((4, 2))
    with pytest.raises(PlanningError, match=r'times\[2\] = 1 is not after times\[1\] = 1'):
        fn([0.0, 1.0, 1.0, 2.0], q)
    with pytest.raises(PlanningError, match=r'times\[3\]'):
        fn([0.0, 1.0, 2.0, np.nan], q)
    bad = q.copy()
    bad[2, 1] = np.inf
    with pytest.raises(PlanningError, match=r'q\[2\]\[1\]'):
        fn([0.0, 1.0, 2.0, 3.0], bad)
    with pytest.raises(PlanningError, match=r'times: expected shape \(4,\)'):
        fn([0.0, 1.0, 2.0], q)
    with pytest.raises(PlanningError, match='at least 2'):
        fn([0.0], q[:1])
    with pytest.raises(PlanningError, match='shape'):
        fn([0.0, 1.0], np.zeros((2, 2, 2)))


def test_bad_waypoint_shape_names_the_dimensions():
    with pytest.raises(PlanningError, match=r'cubic_spline: q: expected shape \(N, n_joints\), '
                                            r'got \(2, 2, 2\)'):
        mp.cubic_spline([0.0, 1.0], np.zeros((2, 2, 2)))
    with pytest.raises(PlanningError, match=r'plan_via: times: expected shape \(3,\), '
                                            r'got \(3, 1\)'):
        mp.plan_via(TASK_B_Q, np.zeros((3, 1)))


def test_bad_end_conditions_and_velocities():
    with pytest.raises(PlanningError, match=r'v0: expected 3 values, got 2'):
        mp.cubic_spline(TASK_B_T, TASK_B_Q, v0=[0, 0])
    with pytest.raises(PlanningError, match=r'af\[1\]: must be finite'):
        mp.piecewise_quintic(TASK_B_T, TASK_B_Q, af=[0, np.nan, 0])
    with pytest.raises(PlanningError, match="velocities must be"):
        mp.piecewise_cubic(TASK_B_T, TASK_B_Q, velocities='mean')
    with pytest.raises(PlanningError, match=r'shape \(3, 3\)'):
        mp.piecewise_cubic(TASK_B_T, TASK_B_Q, velocities=np.zeros((2, 3)))


def test_segment_peaks_against_sampling():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.3, 1.5, 7))
    q = rng.normal(size=(7, 3))
    for tr in (mp.cubic_spline(t, q), mp.piecewise_quintic(t, q), mp.polynomial(t, q)):
        for order in (1, 2):
            pk = mp.segment_peaks(tr, order, t)
            for s in range(6):
                ts = np.linspace(t[s], t[s + 1], 20001)
                ref = np.abs(tr.evaluate(ts, order)).max(axis=0)
                np.testing.assert_allclose(pk[s], ref, rtol=1e-6, atol=1e-12)


# -- properties ---------------------------------------------------------------------------------
@st.composite
def waypoints(draw, min_points=3, max_points=7):
    N = draw(st.integers(min_points, max_points))
    n = draw(st.integers(1, 3))
    gaps = draw(st.lists(st.floats(0.2, 3.0), min_size=N - 1, max_size=N - 1))
    t0 = draw(st.floats(-5.0, 5.0))
    q = draw(st.lists(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n),
                      min_size=N, max_size=N))
    return t0 + np.concatenate([[0.0], np.cumsum(gaps)]), np.array(q)


PROP = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROP
@given(waypoints(), st.sampled_from(['heuristic', 'zero', 'spline']))
def test_prop_cubic_c1_interpolates(wp, vel):
    t, q = wp
    tr = mp.piecewise_cubic(t, q, velocities=vel, v0=0.1, vf=-0.1)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), [[0.1] * q.shape[1], [-0.1] * q.shape[1]],
                               atol=1e-9)
    lft, rgt = one_sided(tr, 1)
    np.testing.assert_allclose(lft, rgt, atol=1e-8)


@PROP
@given(waypoints(), st.sampled_from(['spline', 'quintic']))
def test_prop_c2_methods(wp, kind):
    t, q = wp
    tr = mp.cubic_spline(t, q) if kind == 'spline' else mp.piecewise_quintic(t, q)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), 0.0, atol=1e-9)
    for order in (1, 2):
        lft, rgt = one_sided(tr, order)
        np.testing.assert_allclose(lft, rgt, atol=1e-7)


@PROP
@given(waypoints(), st.floats(-10.0, 10.0))
def test_prop_time_shift_invariance(wp, dt):
    t, q = wp
    for build in (mp.cubic_spline, mp.piecewise_quintic, mp.piecewise_cubic):
        a, b = build(t, q), build(t + dt, q)
        ts = np.linspace(t[0], t[-1], 50)
        np.testing.assert_allclose(b.position(ts + dt), a.position(ts), atol=1e-9)
        np.testing.assert_allclose(b.velocity(ts + dt), a.velocity(ts), atol=1e-8)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(waypoints(min_points=2, max_points=6), st.sampled_from(['spline', 'cubic', 'quintic']),
       st.floats(0.2, 3.0), st.floats(0.2, 5.0))
@example(wp=(np.arange(4.0), np.array([[0.0], [1.0], [1.0], [1.0]])), method='spline',
         vmax=1.0, amax=1.0)                 # three equal points in a row (a fresh clone's run)
def test_prop_plan_via_respects_limits(wp, method, vmax, amax):
    _, q = wp
    if np.ptp(q, axis=0).max() < 1e-3:
        q = q + np.arange(q.shape[0])[:, None]
    # no repeated waypoint (plan_via refuses them without times): each repeat moves joint 0 of
    # it and of every later point by 0.5, so a run of repeats is spread out too
    q[1:, 0] += 0.5 * np.cumsum(np.all(q[1:] == q[:-1], axis=1))
    tr = mp.plan_via(q, method=method, vmax=vmax, amax=amax)
    pv, pa = dense_peaks(tr, 100_001)
    assert pv.max() <= vmax * (1 + 1e-9)
    assert pa.max() <= amax * (1 + 1e-9)
    assert binding(tr, vmax, amax) > 1 - 1e-9


def test_plan_via_polynomial_exact_or_refuses():
    # 7 points (degree 10) meet their waypoints to ~5e-12; 8 of this walk miss by ~1e-9, the
    # tolerance, on one BLAS and not on another: not a case for a test
    q = np.cumsum(np.random.default_rng(0).uniform(-1, 1, (7, 2)), axis=0)
    tr = mp.plan_via(q, method='polynomial', vmax=1.0, amax=1.0)
    np.testing.assert_allclose(tr.position(tr.waypoint_times), q, rtol=0, atol=1e-9)
    assert 1 - 1e-6 < binding(tr, 1.0, 1.0) <= 1 + 1e-9
    # 11 points: degree 14, the power-basis coefficients cancel and the waypoints are missed
    # by ~1e-7: refused instead of returned with a warning
    q = np.cumsum(np.random.default_rng(0).uniform(-1, 1, (11, 2)), axis=0)
    with pytest.raises(PlanningError, match='misses its'):
        mp.plan_via(q, method='polynomial', vmax=1.0, amax=1.0)
    with pytest.raises(PlanningError, match='ill-conditioned'):
        mp.plan_via(np.arange(16.0)[:, None], method='polynomial', vmax=1.0, amax=1.0)


def test_plan_via_lspb_given_times_and_per_point_acceleration():
    t = np.array([0.0, 2.0, 4.0, 6.0])
    q = np.array([[0.0], [1.0], [0.5], [2.0]])
    acc = np.array([[2.0], [4.0], [1.0], [3.0]])
    tr = mp.plan_via(q, t, method='lspb', acceleration=acc)
    # each blend uses its own point's acceleration: sample inside the blend centred on t_1, t_2
    np.testing.assert_allclose(np.abs(tr.acceleration(np.array([2.0, 4.0]))[:, 0]), [4.0, 1.0])
    with pytest.raises(LimitError, match='acceleration'):
        mp.plan_via(q, t, method='lspb', acceleration=acc, amax=2.0)


def test_plan_via_given_via_velocities_kept_when_timing():
    # given via velocities are absolute (not rescaled with the times): still within limits
    q = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.5], [3.0, 3.0]])
    v = np.array([[0.0, 0.0], [0.5, 0.2], [0.5, 0.0], [0.0, 0.0]])
    tr = mp.plan_via(q, method='cubic', velocities=v, vmax=1.0, amax=1.0)
    np.testing.assert_allclose(tr.velocity(tr.waypoint_times), v, atol=1e-12)
    pv, pa = dense_peaks(tr)
    assert pv.max() <= 1 + 1e-9 and pa.max() <= 1 + 1e-9
    assert binding(tr, 1.0, 1.0) > 1 - 1e-8


@pytest.mark.parametrize('method', VA_METHODS)
def test_plan_via_task_b_with_a_still_joint(method):
    # joint 3 never moves: zero polynomials must not upset the peak search
    tr = mp.plan_via(TASK_B_Q, method=method, vmax=1.0, amax=1.0)
    pv, pa = dense_peaks(tr)
    assert pv[2] == 0.0 and pa[2] == 0.0
    assert pv.max() <= 1 + 1e-9 and pa.max() <= 1 + 1e-9
    assert binding(tr, 1.0, 1.0) > 1 - 1e-8


@PROP
@given(waypoints(min_points=2, max_points=6))
def test_prop_lspb_via(wp):
    t, q = wp
    h = np.diff(t)
    a = 16 * np.abs(np.diff(q, axis=0)).max() / h.min() ** 2 + 1.0   # blends << segments
    tr = mp.lspb_via(t, q, a)
    np.testing.assert_allclose(tr.position(t[[0, -1]]), q[[0, -1]], atol=1e-9)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), 0.0, atol=1e-9)
    lft, rgt = one_sided(tr, 1)
    np.testing.assert_allclose(lft, rgt, atol=1e-8 * a)
    lft, rgt = one_sided(tr, 0)
    np.testing.assert_allclose(lft, rgt, atol=1e-9 * max(1.0, a))
    assert np.abs(tr.curve.c[0]).max() * 2 <= a * (1 + 1e-12)
    # interior segments: the middle of the linear part is on the line through the two vias
    for k in range(1, len(t) - 2):
        mid = 0.5 * (t[k] + t[k + 1])
        np.testing.assert_allclose(tr.position(mid), 0.5 * (q[k] + q[k + 1]), atol=1e-9)


def test_plan_via_non_covariant_path_matches_rest_limit():
    # a vanishing end velocity takes the bisection path: it must land on the rest-to-rest times
    q = np.cumsum(np.random.default_rng(0).uniform(-1, 1, (10, 6)), axis=0)
    rest = mp.plan_via(q, method='spline', vmax=1.5, amax=3.0)
    tiny = mp.plan_via(q, method='spline', vmax=1.5, amax=3.0, v0=1e-9)
    np.testing.assert_allclose(tiny.waypoint_times, rest.waypoint_times, rtol=1e-6)
    with pytest.raises(LimitError, match='blend acceleration'):
        mp.plan_via(q, method='lspb', vmax=1.5, amax=3.0, acceleration=4.0)


def test_lspb_via_through_passes_the_vias():
    t = np.array([0.0, 2.0, 4.0, 6.0, 8.0])
    q = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0], [3.0, 2.0], [3.5, 0.0]])
    near = mp.lspb_via(t, q, 4.0)
    assert np.abs(near.position(t[1:-1]) - q[1:-1]).max() > 1e-2      # Craig: near, not through
    tr = mp.lspb_via(t, q, 4.0, through=True)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-10)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), 0.0, atol=1e-12)
    acc = np.abs(tr.acceleration(np.linspace(0, 8, 20001)))
    assert np.all(np.isclose(acc, 4.0) | np.isclose(acc, 0.0, atol=1e-12))
    lft, rgt = one_sided(tr, 1)
    np.testing.assert_allclose(lft, rgt, atol=1e-12)
    planned = mp.plan_via(q, method='lspb', vmax=1.5, amax=4.0, through=True)
    np.testing.assert_allclose(planned.position(planned.waypoint_times), q, atol=1e-10)
    pv, pa = dense_peaks(planned)
    assert pv.max() <= 1.5 * (1 + 1e-9) and pa.max() <= 4.0 * (1 + 1e-9)


@pytest.mark.parametrize('t0', [0.0, 1e6, 1e8, 1.7e9])
@pytest.mark.parametrize('method', ['spline', 'cubic'])
def test_plan_via_limits_hold_at_large_t0(method, t0):
    # times omitted: the returned trajectory must pass check_limits whatever t0 (the closed-form
    # timing must see the same rounded durations as the built trajectory); the acceleration of
    # a cubic segment is linear, so its peak is at a segment end: |2 c2| or |2 c2 + 6 c3 h|
    from trajectory_planner.timing import check_limits
    rng = np.random.default_rng(3)
    cases = [(np.array([[0, 0], [1, .5], [0, 1.]]), np.array([1.0, 1.0]), np.array([2.0, 2.0]))]
    for _ in range(6):
        cases.append((rng.uniform(-2, 2, (6, 3)), rng.uniform(.1, 3, 3), rng.uniform(.1, 10, 3)))
    for q, vmax, amax in cases:
        tr = mp.plan_via(q, None, method, vmax=vmax, amax=amax, t0=t0)
        assert tr.t0 == t0
        assert check_limits(tr, vmax, amax).ok
        c, h = tr.curve.c, np.diff(tr.curve.x)[:, None]
        acc_ends = np.maximum(np.abs(2 * c[1]), np.abs(2 * c[1] + 6 * c[0] * h)).max(axis=0)
        assert np.all(acc_ends <= amax * (1 + 1e-9)), acc_ends / amax
        pv, _ = dense_peaks(tr, 20_001)
        assert np.all(pv <= vmax * (1 + 1e-9)), pv / vmax


def test_plan_via_polynomial_repeated_waypoint_named_not_ill_conditioned():
    q = np.array([[0.0], [1.0], [1.0], [0.0]])
    with pytest.raises(PlanningError, match='waypoint 2 repeats waypoint 1') as exc:
        mp.plan_via(q, method='polynomial', vmax=1.0, amax=1.0)
    assert 'ill-conditioned' not in str(exc.value)


def test_lspb_via_joints_are_independent():
    # the joints share breakpoints (the union of their blends) but each must be its own
    # one-joint LSPB: compare every joint with the plan of that joint alone, densely
    rng = np.random.default_rng(21)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(1.0, 2.5, 5))])
    q = rng.uniform(-1, 1, (6, 4))
    q[:, 2] = 0.3                                      # a still joint
    acc = rng.uniform(4.0, 12.0, (6, 4))
    tr = mp.lspb_via(t, q, acc)
    ts = np.linspace(t[0], t[-1], 2001)
    for j in range(4):
        one = mp.lspb_via(t, q[:, j], acc[:, j:j + 1])
        for order in (0, 1, 2):
            np.testing.assert_allclose(tr.evaluate(ts, order)[:, j], one.evaluate(ts, order)[:, 0],
                                       atol=1e-12)


@pytest.mark.parametrize('method', ['cubic', 'spline'])
def test_plan_via_refuses_end_accelerations_a_cubic_cannot_impose(method):
    q = np.array([[0.0], [1.0], [0.5]])
    with pytest.raises(PlanningError, match='cannot impose end accelerations'):
        mp.plan_via(q, None, method, vmax=1.0, amax=2.0, a0=[0.5])
    with pytest.raises(PlanningError, match='cannot impose end accelerations'):
        mp.plan_via(q, [0.0, 1.0, 2.0], method, af=[0.1])
    # zero end accelerations are what a cubic has anyway: accepted
    assert mp.plan_via(q, None, method, vmax=1.0, amax=2.0, a0=[0.0]).duration > 0


@pytest.mark.parametrize('method,kw', [('cubic', {}), ('cubic', {'velocities': 'zero'}),
                                       ('cubic', {'velocities': 'spline'}), ('spline', {})])
def test_limit_ratio_function_matches_dense_sampling(method, kw):
    # reference: each built segment's own polynomial sampled densely on its closed interval
    # (the acceleration jumps at the via points, so a whole-trajectory evaluation at a shared
    # end point would take the next segment's value)
    rng = np.random.default_rng(11)
    vmax, amax = np.array([1.0, 2.0, 0.5]), np.array([3.0, 1.0, 2.0])
    for _ in range(20):
        q = np.cumsum(rng.uniform(-1, 1, (6, 3)), axis=0)
        times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 3.0, 5))]) + 7.0
        v0 = rng.uniform(-0.5, 0.5, 3)
        f = mp.limit_ratio_function(q, method, vmax, amax, v0=v0, **kw)
        got = f(times)
        tr = mp.plan_via(q, times, method, v0=v0, **kw)
        ref = np.empty(times.size - 1)
        c = tr.curve.c                                    # (4, segments, joints), descending
        for k in range(times.size - 1):
            u = np.linspace(0.0, times[k + 1] - times[k], 4001)
            vel = np.array([np.polyval(np.polyder(c[:, k, j]), u) for j in range(3)])
            acc = np.array([np.polyval(np.polyder(c[:, k, j], 2), u) for j in range(3)])
            ref[k] = max((np.abs(vel).max(axis=1) / vmax).max(),
                         np.sqrt((np.abs(acc).max(axis=1) / amax).max()))
        np.testing.assert_allclose(got, ref, rtol=1e-6)


def test_limit_ratio_function_is_none_without_a_closed_form():
    q = np.array([[0.0], [1.0], [0.5]])
    for method, kw in (('quintic', {}), ('polynomial', {}), ('lspb', {}),
                       ('cubic', {'velocities': np.zeros((3, 1))})):
        assert mp.limit_ratio_function(q, method, 1.0, 1.0, **kw) is None
