"""Timing: minimum times, time scaling, limit checks and the batched trapezoid planner."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import PPoly

from trajectory_planner import profiles, timing
from trajectory_planner.errors import LimitError, PlanningError
from trajectory_planner.trajectory import Trajectory


def test_rest_to_rest_peak_constants_from_shape_functions():
    tau = np.linspace(0, 1, 200_001)
    shapes = {  # s(tau) derivatives written out independently
        'cubic': (6 * tau - 6 * tau ** 2, 6 - 12 * tau),
        'quintic': (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4,
                    60 * tau - 180 * tau ** 2 + 120 * tau ** 3),
        'sinusoidal': (np.pi / 2 * np.sin(np.pi * tau), np.pi ** 2 / 2 * np.cos(np.pi * tau)),
    }
    for name, (ds, dds) in shapes.items():
        cv, ca = timing.REST_TO_REST_PEAKS[name]
        assert np.abs(ds).max() == pytest.approx(cv, rel=1e-9)
        assert np.abs(dds).max() == pytest.approx(ca, rel=1e-9)


def test_min_time_cubic_lab_rule_per_joint_max():
    q0, qf = np.array([0.0, 1.0, 2.0]), np.array([1.0, -1.0, 2.0])
    vmax, amax = np.array([0.5, 4.0, 1.0]), np.array([10.0, 0.5, 1.0])
    # joint 1: max(3/(2*0.5), sqrt(6/10)) = 3; joint 2: max(6/8, sqrt(12/0.5)) = sqrt(24)
    assert timing.min_time_cubic(q0, qf, vmax, amax) == pytest.approx(math.sqrt(24.0))
    np.testing.assert_allclose(timing.min_times_rest_to_rest(q0, qf, vmax, amax),
                               [3.0, math.sqrt(24.0), 0.0])
    assert timing.min_time_cubic([1.0], [1.0], 1.0, 1.0) == 0.0
    with pytest.raises(PlanningError):
        timing.min_times_rest_to_rest(q0, qf, vmax, amax, profile='septic')


def test_trapezoid_min_times_branches():
    # d = 3, v = 1, a = 2: reaches vmax, T = 3 + 0.5; d = 0.1: triangular 2 sqrt(0.05);
    # d = v^2/a = 0.5 is the boundary where both formulas give 2 v/a = 1
    T = profiles.trapezoid_min_times([0, 0, 0, 0], [3.0, -0.1, 0.5, 0.0], 1.0, 2.0)
    np.testing.assert_allclose(T, [3.5, 2 * math.sqrt(0.05), 1.0, 0.0])


@pytest.mark.parametrize('kind', ['ppoly', 'cosine'])
def test_time_scale(kind):
    if kind == 'ppoly':
        traj = profiles.quintic([0.0, 1.0], [1.0, -1.0], t0=2.0, tf=4.0, v0=[0.3, 0], af=1.0)
    else:
        traj = profiles.sinusoidal([0.0, 1.0], [1.0, -1.0], t0=2.0, tf=4.0)
    s = 2.5
    slow = timing.time_scale(traj, s)
    assert slow.t0 == 2.0 and slow.duration == pytest.approx(2.0 * s)
    t = np.linspace(2.0, 4.0, 33)
    ts = 2.0 + s * (t - 2.0)
    np.testing.assert_allclose(slow.position(ts), traj.position(t), atol=1e-12)
    np.testing.assert_allclose(slow.velocity(ts), traj.velocity(t) / s, atol=1e-12)
    np.testing.assert_allclose(slow.acceleration(ts), traj.acceleration(t) / s ** 2,
                               atol=1e-12)
    for bad in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(PlanningError):
            timing.time_scale(traj, bad)


def test_stretch_to_limits():
    traj = profiles.cubic([0.0, 0.0], [2.0, 1.0], tf=1.0)     # peaks 3, 1.5 and 12, 6
    assert timing.stretch_to_limits(traj, 10.0, 100.0) is traj
    out = timing.stretch_to_limits(traj, [1.0, 1.0], [100.0, 100.0])
    assert out.duration == pytest.approx(3.0, rel=1e-12)       # velocity binds: s = 3
    out = timing.stretch_to_limits(traj, [10.0, 10.0], [3.0, 100.0])
    assert out.duration == pytest.approx(2.0, rel=1e-12)       # acceleration: s = sqrt(12/3)
    rep = timing.check_limits(out, [10.0, 10.0], [3.0, 100.0], tol=0.0)
    assert rep.ok and rep.ratio <= 1.0


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=8, max_size=8), st.floats(0.3, 3.0))
def test_peak_abs_exact_vs_dense(c, T):
    c = np.array(c).reshape(4, 2)
    traj = Trajectory.from_power_coeffs([1.0, 1.0 + T], c)
    t = np.linspace(1.0, 1.0 + T, 200_001)
    for order in (0, 1, 2):
        dense = np.abs(traj.evaluate(t, order)).max(axis=0)
        exact = timing.peak_abs(traj, order)
        assert np.all(exact >= dense - 1e-12)
        np.testing.assert_allclose(exact, dense, rtol=1e-6, atol=1e-9)


def test_check_limits_reports_worst_joint():
    traj = profiles.cubic([0.0, 0.0], [1.0, 2.0], tf=1.0, joint_names=['a', 'b'])
    rep = timing.check_limits(traj, vmax=[2.0, 2.0])
    assert not rep.ok and rep.ratio == pytest.approx(1.5) and rep.worst.startswith('b velocity')
    assert timing.check_limits(traj, vmax=3.0, amax=12.0).ok
    with pytest.raises(LimitError):
        timing.check_limits(traj, vmax=[1.0])


# -- batch --------------------------------------------------------------------------------------

def random_moves(N, n, seed=1):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-3, 3, (N, n))
    qf = rng.uniform(-3, 3, (N, n))
    still = rng.random((N, n)) < 0.05        # some joints stay put
    qf[still] = q0[still]
    return q0, qf


def test_batch_matches_single_plans():
    q0, qf = random_moves(40, 6)
    qf[3] = q0[3]                       # a plan that does not move at all
    qf[5, 2] = q0[5, 2]                 # a joint that stays put
    vmax = np.array([1.0, 2.0, 0.5, 3.0, 1.5, 1.0])
    amax = np.array([2.0, 1.0, 4.0, 3.0, 0.5, 8.0])
    b = profiles.trapezoid_batch(q0, qf, vmax, amax, t0=5.0)
    T_ref = np.array([profiles.trapezoid_min_times(a, c, vmax, amax).max()
                      for a, c in zip(q0, qf)])
    np.testing.assert_allclose(b.duration, T_ref, rtol=1e-14)
    assert b.duration[3] == 0.0
    np.testing.assert_allclose(b.evaluate(np.array([0.0, 5.0]))[:, 1], q0)   # before/at t0
    np.testing.assert_allclose(b.evaluate(5.0 + b.duration[:, None])[:, 0], qf, atol=1e-12)
    for i in (0, 5, 17):
        single = profiles.trapezoidal(q0[i], qf[i], vmax, amax, t0=5.0)
        t = np.linspace(4.0, single.tf + 1, 301)
        for order in (0, 1, 2):
            got = b.evaluate(t, order)[i]
            ref = single.evaluate(t, order)
            near = np.min(np.abs(t[:, None] - single.breakpoints), axis=1) < 1e-9
            np.testing.assert_allclose(got[~near], ref[~near], atol=1e-9)
        tr = b.trajectory(i)
        np.testing.assert_allclose(tr.position(t), single.position(t), atol=1e-9)


def test_batch_limits_dense_and_finite_differences():
    q0, qf = random_moves(50, 6, seed=7)
    vmax, amax = 1.3, 2.7
    b = profiles.trapezoid_batch(q0, qf, vmax, amax)
    M = 20_001
    t = b.duration[:, None] * np.linspace(0, 1, M)[None, :]     # per-plan times (N, M)
    qd = b.evaluate(t, 1)
    qdd = b.evaluate(t, 2)
    assert np.abs(qd).max() <= vmax * (1 + 1e-12)
    assert np.abs(qdd).max() <= amax * (1 + 1e-12)
    # every plan is time-optimal: some joint reaches vmax or amax
    assert np.all(np.maximum(np.abs(qd).max(axis=(1, 2)) / vmax,
                             np.abs(qdd).max(axis=(1, 2)) / amax) > 1 - 1e-9)
    q = b.evaluate(t, 0)
    h = t[:, 1:2] - t[:, 0:1]
    fd = (q[:, 2:] - q[:, :-2]) / (2 * h[:, :, None])
    # central differences of a piecewise quadratic are exact except across the blend times
    tm = t[:, 1:-1, None]
    ta, T = b.t_accel[:, None, :], b.duration[:, None, None]
    far = (np.abs(tm - ta) > 2 * h[:, :, None]) & (np.abs(tm - (T - ta)) > 2 * h[:, :, None])
    np.testing.assert_allclose(fd[far], qd[:, 1:-1][far], atol=1e-9)
    np.testing.assert_allclose(q[:, -1], qf, atol=1e-12)
    np.testing.assert_allclose(qd[:, [0, -1]], 0.0, atol=1e-12)


def test_batch_rejects_bad_input():
    with pytest.raises(PlanningError):
        profiles.trapezoid_batch(np.zeros((3, 2)), np.zeros((3, 3)), 1.0, 1.0)
    with pytest.raises(PlanningError):
        profiles.trapezoid_batch(np.full((3, 2), np.nan), np.zeros((3, 2)), 1.0, 1.0)
    with pytest.raises(LimitError):
        profiles.trapezoid_batch(np.zeros((3, 2)), np.ones((3, 2)), -1.0, 1.0)
    b = profiles.trapezoid_batch(np.zeros((3, 2)), np.ones((3, 2)), 1.0, 1.0)
    with pytest.raises(PlanningError):
        b.evaluate(np.zeros((2, 4)))
    with pytest.raises(PlanningError):
        b.evaluate([0.0], order=3)


def test_batch_durations_equal_ruckig():
    ruckig = pytest.importorskip('ruckig')
    q0, qf = random_moves(30, 6, seed=3)
    vmax = np.array([1.0, 2.0, 0.5, 3.0, 1.5, 1.0])
    amax = np.array([2.0, 1.0, 4.0, 3.0, 0.5, 8.0])
    b = profiles.trapezoid_batch(q0, qf, vmax, amax)
    otg = ruckig.Ruckig(6)
    inp = ruckig.InputParameter(6)
    inp.max_velocity, inp.max_acceleration = list(vmax), list(amax)
    inp.max_jerk = [math.inf] * 6
    out = ruckig.Trajectory(6)
    for i in range(len(b)):
        inp.current_position, inp.target_position = list(q0[i]), list(qf[i])
        otg.calculate(inp, out)
        assert b.duration[i] == pytest.approx(out.duration, rel=1e-9)


@pytest.mark.parametrize('degree', [2, 3, 4, 5, 6, 7])
def test_peak_abs_matches_dense_sampling_for_random_polynomials(degree):
    # Random segments of every degree, plus segments with double roots in the derivative
    # (q = (tau - r)^3 style), must give the same peaks as very dense sampling.
    rng = np.random.default_rng(degree)
    m, n = 40, 3
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 3.0, m))]) + 7.0
    c = rng.normal(size=(degree + 1, m, n)) * 10.0 ** rng.uniform(-3, 3, (1, m, n))
    r = rng.uniform(0, 1, m) * np.diff(x)
    if degree >= 3:
        c[:, :4, 0] = 0.0
        c[-4:, :4, 0] = np.stack([np.ones(4), -3 * r[:4], 3 * r[:4] ** 2, -r[:4] ** 3])
    traj = Trajectory(PPoly(c, x))
    h = np.diff(x)
    for order in (0, 1, 2):
        # reference: numpy's roots, one polynomial at a time, plus both ends of every segment
        ref = np.zeros(n)
        for s in range(m):
            for j in range(n):
                p = np.polyder(c[:, s, j], order) if order else c[:, s, j]
                cand = [0.0, h[s]]
                if p.size > 2:
                    rts = np.roots(np.polyder(p))
                    rts = rts[np.abs(rts.imag) < 1e-7].real
                    cand += list(rts[(rts > 0) & (rts < h[s])])
                ref[j] = max(ref[j], np.abs(np.polyval(p, np.array(cand))).max())
        t = np.union1d(np.linspace(x[0], x[-1], 200001), x)
        dense = np.abs(traj.curve(t, order)).max(axis=0)
        exact = timing.peak_abs(traj, order, steps=False)
        assert np.all(exact >= dense * (1 - 1e-12))
        assert np.allclose(exact, ref, rtol=1e-9)
        # the random pieces do not join: every derivative above the position is an impulse
        if order:
            assert np.all(np.isinf(timing.peak_abs(traj, order)))


def test_jerk_of_a_trapezoid_is_infinite_and_check_limits_says_where():
    # the trapezoid's acceleration steps from amax to 0 at the end of its first phase: an
    # impulse of jerk, whatever the finite jmax
    traj = profiles.trapezoidal([0.0, 0.0], [1.0, 4.0], [1.0, 1.0], [1.0, 1.0])  # joint2: 4 s
    assert np.all(np.isinf(timing.peak_abs(traj, 3)))
    assert np.all(np.isfinite(timing.peak_abs(traj, 3, steps=False)))
    for jmax in (1e-6, 1.0, 1e12):
        rep = timing.check_limits(traj, [1.0, 1.0], [1.0, 1.0], jmax=jmax)
        assert not rep.ok and rep.ratio == math.inf
    # joint1 cruises at vc = 2 d / (T + sqrt(T^2 - 4 d / amax)) (d = 1, T = 5 s): its
    # acceleration steps from 1 to 0 at t = vc / amax
    vc = 2.0 / (5.0 + math.sqrt(21.0))
    worst = timing.check_limits(traj, jmax=[1e9, 1.0]).worst
    assert worst.startswith('joint1 jerk peak inf')
    assert f'acceleration steps by 1 at t = {vc:.6g} s' in worst
    # within vmax/amax the velocity and acceleration checks still pass
    assert timing.check_limits(traj, [1.0, 1.0], [1.0, 1.0]).ok


def test_jerk_of_smooth_laws_is_finite_and_exact():
    # quintic rest to rest: q''' = dq/T^3 (60 - 360 tau + 360 tau^2), largest 60 dq/T^3 at the ends
    dq, T = 0.8, 2.0
    traj = profiles.quintic([0.0], [dq], 0.0, T)
    assert timing.peak_abs(traj, 3)[0] == pytest.approx(60 * dq / T ** 3, rel=1e-12)
    assert timing.check_limits(traj, jmax=60 * dq / T ** 3 * (1 + 1e-10)).ok
    assert not timing.check_limits(traj, jmax=60 * dq / T ** 3 * (1 - 1e-8)).ok
    # a C2 cubic spline through via points: jerk steps at the knots, but the acceleration is
    # continuous, so the jerk peak is the pieces' largest value (compare finite differences)
    from trajectory_planner import multipoint
    sp = multipoint.cubic_spline([0.0, 1.0, 2.5, 3.0], [[0.0], [0.7], [0.2], [0.5]])
    jerk = timing.peak_abs(sp, 3)[0]
    assert np.isfinite(jerk)
    t = np.linspace(0.0, 3.0, 300001)
    fd = np.abs(np.diff(sp.acceleration(t)[:, 0]) / np.diff(t)).max()
    assert fd == pytest.approx(jerk, rel=1e-4)
    # a velocity step (two lines joined) is an infinite acceleration
    # q = t on [0, 1], then 1 - (t - 1) on [1, 2] (descending local powers per segment)
    kink = Trajectory(PPoly(np.array([[[1.0], [-1.0]], [[0.0], [1.0]]]), [0.0, 1.0, 2.0]))
    assert timing.peak_abs(kink, 1)[0] == 1.0
    assert timing.peak_abs(kink, 2)[0] == math.inf


def test_stretch_refuses_a_jerk_limit_a_trapezoid_cannot_meet():
    # the triangle (1 rad at vmax = amax = 1) turns from +amax to -amax at t = 1 s
    traj = profiles.trapezoidal([0.0], [1.0], 1.0, 1.0)
    with pytest.raises(LimitError, match=r'no slow-down .* acceleration steps by 2 at t = 1 s'):
        timing.stretch_to_limits(traj, jmax=10.0)
