"""Point-to-point profiles: the lecture's worked examples, boundary conditions, limits, errors."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajectory_planner import profiles, timing
from trajectory_planner.errors import InfeasibleError, LimitError, PlanningError

finite = st.floats(-3.0, 3.0, allow_nan=False)
pos_lim = st.floats(0.1, 5.0)
start_time = st.floats(-50.0, 50.0)
duration = st.floats(0.2, 5.0)


def vec(n):
    return st.lists(finite, min_size=n, max_size=n).map(np.array)


def dense(traj, n=100_001):
    t = np.linspace(traj.t0, traj.tf, n)
    return t, traj.position(t), traj.velocity(t), traj.acceleration(t)


# -- the lecture's worked examples -----------------------------------------------------------

def test_lecture_cubic_10_to_minus_20_deg():
    # q0 = 10, qf = -20, t0 = 0, tf = 1, rest to rest: a0 = q0, a1 = 0, a2 + a3 = qf - q0 and
    # 2 a2 + 3 a3 = 0 give a2 = 3 (qf - q0) = -90, a3 = -2 (qf - q0) = 60.
    traj = profiles.cubic([10.0], [-20.0], t0=0.0, tf=1.0)
    t = np.linspace(0, 1, 11)
    expect = 10.0 - 90.0 * t ** 2 + 60.0 * t ** 3
    np.testing.assert_allclose(traj.position(t)[:, 0], expect, atol=1e-12)
    # power-basis coefficients of the PPoly (t0 = 0, so local time = t)
    np.testing.assert_allclose(traj.curve.c[::-1, 0, 0], [10.0, 0.0, -90.0, 60.0], atol=1e-12)
    # qd = 6 dq t - 6 dq t^2 peaks at t = 1/2 with 1.5 |dq| = 45 deg/s; qdd = 6 dq - 12 dq t
    # peaks at the ends with 6 |dq| = 180 deg/s^2
    assert traj.velocity(0.5)[0] == pytest.approx(-45.0)
    assert traj.acceleration(0.0)[0] == pytest.approx(-180.0)
    assert traj.acceleration(1.0)[0] == pytest.approx(180.0)
    assert timing.peak_abs(traj, 1)[0] == pytest.approx(45.0)
    assert timing.peak_abs(traj, 2)[0] == pytest.approx(180.0)


def test_lecture_quintic_0_to_20_in_2s():
    # rest to rest: q = q0 + h (10 s^3 - 15 s^4 + 6 s^5), s = t/T, so a3 = 10 h/T^3 = 25,
    # a4 = -15 h/T^4 = -18.75, a5 = 6 h/T^5 = 3.75
    traj = profiles.quintic([0.0], [20.0], t0=0.0, tf=2.0)
    np.testing.assert_allclose(traj.curve.c[::-1, 0, 0], [0, 0, 0, 25.0, -18.75, 3.75],
                               atol=1e-12)
    # and the lecture's 6x6 system solved directly
    t0, tf = 0.0, 2.0
    A = np.array([[1, t0, t0 ** 2, t0 ** 3, t0 ** 4, t0 ** 5],
                  [0, 1, 2 * t0, 3 * t0 ** 2, 4 * t0 ** 3, 5 * t0 ** 4],
                  [0, 0, 2, 6 * t0, 12 * t0 ** 2, 20 * t0 ** 3],
                  [1, tf, tf ** 2, tf ** 3, tf ** 4, tf ** 5],
                  [0, 1, 2 * tf, 3 * tf ** 2, 4 * tf ** 3, 5 * tf ** 4],
                  [0, 0, 2, 6 * tf, 12 * tf ** 2, 20 * tf ** 3]])
    a = np.linalg.solve(A, [0, 0, 0, 20, 0, 0])
    np.testing.assert_allclose(a, [0, 0, 0, 25.0, -18.75, 3.75], atol=1e-12)
    # peaks: 15 h/(8 T) = 18.75 at mid-time, 10 h/(sqrt(3) T^2)
    assert timing.peak_abs(traj, 1)[0] == pytest.approx(18.75)
    assert timing.peak_abs(traj, 2)[0] == pytest.approx(50.0 / math.sqrt(3.0))


def test_quintic_general_matches_lecture_system_at_nonzero_t0():
    t0, tf = 1.5, 3.0
    q0, v0, a0, qf, vf, af = 0.3, -0.4, 1.2, -0.7, 0.5, -2.0
    A = np.array([[t0 ** k for k in range(6)],
                  [k * t0 ** (k - 1) if k else 0 for k in range(6)],
                  [k * (k - 1) * t0 ** (k - 2) if k > 1 else 0 for k in range(6)],
                  [tf ** k for k in range(6)],
                  [k * tf ** (k - 1) if k else 0 for k in range(6)],
                  [k * (k - 1) * tf ** (k - 2) if k > 1 else 0 for k in range(6)]])
    a = np.linalg.solve(A, [q0, v0, a0, qf, vf, af])
    traj = profiles.quintic(q0, qf, t0, tf, v0=v0, vf=vf, a0=a0, af=af)
    t = np.linspace(t0, tf, 7)
    np.testing.assert_allclose(traj.position(t)[:, 0], np.polyval(a[::-1], t), atol=1e-9)


def test_lecture_sinusoid():
    # a0 = 1, T = 1: q = 0.5 (1 - cos(pi t)), qd = 0.5 pi sin(pi t), qdd = 0.5 pi^2 cos(pi t)
    traj = profiles.sinusoidal([0.0], [1.0], 0.0, 1.0)
    t = np.linspace(0, 1, 9)
    np.testing.assert_allclose(traj.position(t)[:, 0], 0.5 * (1 - np.cos(np.pi * t)), atol=1e-14)
    np.testing.assert_allclose(traj.velocity(t)[:, 0], 0.5 * np.pi * np.sin(np.pi * t),
                               atol=1e-12)
    np.testing.assert_allclose(traj.acceleration(t)[:, 0],
                               0.5 * np.pi ** 2 * np.cos(np.pi * t), atol=1e-12)


def test_lspb_blend_time_from_lecture():
    # q0 = 0, qf = 1, tf = 2, V = 0.75: tb = (q0 - qf + V tf)/V = 0.5/0.75 = 2/3
    tb = (0.0 - 1.0 + 0.75 * 2.0) / 0.75
    traj = profiles.lspb([0.0], [1.0], t0=0.0, tf=2.0, V=0.75)
    np.testing.assert_allclose(traj.breakpoints, [0.0, tb, 2.0 - tb, 2.0], atol=1e-12)
    assert traj.velocity(tb)[0] == pytest.approx(0.75)
    assert traj.acceleration(tb / 2)[0] == pytest.approx(0.75 / tb)        # alpha = V / tb
    assert traj.position(tb)[0] == pytest.approx(0.75 / (2 * tb) * tb ** 2)
    assert traj.position(1.0)[0] == pytest.approx(0.5)                     # symmetry
    assert traj.velocity(1.0)[0] == pytest.approx(0.75)
    assert traj.acceleration(2.0 - tb / 2)[0] == pytest.approx(-0.75 / tb)
    np.testing.assert_allclose(traj.position([0.0, 2.0])[:, 0], [0.0, 1.0], atol=1e-12)


def test_lspb_nonzero_t0_negative_move_and_still_joint():
    traj = profiles.lspb([1.0, 0.2], [-1.0, 0.2], t0=10.0, tf=14.0, V=0.75)
    tb = 4.0 - 2.0 / 0.75
    assert traj.velocity(12.0)[0] == pytest.approx(-0.75)
    assert traj.acceleration(10.0 + tb / 2)[0] == pytest.approx(-0.75 / tb)
    t = np.linspace(10, 14, 101)
    np.testing.assert_allclose(traj.position(t)[:, 1], 0.2)
    np.testing.assert_allclose(traj.velocity(t)[:, 1], 0.0)


def test_lspb_infeasible_velocity_message_gives_range():
    # 0 -> 1 in 2 s: feasible |V| in (0.5, 1]
    for V in (0.5, 0.3, 1.01):
        with pytest.raises(InfeasibleError) as exc:
            profiles.lspb([0.0, 0.0], [1.0, -4.0], tf=2.0, V=[V, 3.0])
        msg = str(exc.value)
        assert '(0.5, 1]' in msg and '(2, 4]' in msg
        assert 'joint1' in msg
    profiles.lspb([0.0], [1.0], tf=2.0, V=1.0)          # the triangular limit is feasible
    with pytest.raises(InfeasibleError):
        profiles.lspb([0.0], [1.0], tf=2.0, V=-0.75)    # V pointing away from qf
    with pytest.raises(PlanningError):
        profiles.lspb([0.0], [1.0], V=0.75)             # V without tf


def test_lspb_with_v_and_limits_refuses_violation():
    with pytest.raises(InfeasibleError):
        profiles.lspb([0.0], [1.0], tf=2.0, V=0.75, vmax=0.7, amax=10)
    with pytest.raises(InfeasibleError):
        profiles.lspb([0.0], [1.0], tf=2.0, V=0.75, vmax=1, amax=1.0)   # alpha = 1.125
    traj = profiles.lspb([0.0], [1.0], tf=2.0, V=0.75, vmax=0.75, amax=1.125)
    assert timing.check_limits(traj, 0.75, 1.125).ok


# -- trapezoid ---------------------------------------------------------------------------------

def test_trapezoid_time_optimal_synchronized():
    q0 = np.array([0.0, 0.0, 1.0, 0.5])
    qf = np.array([3.0, -0.1, 1.0, 1.5])
    vmax, amax = np.array([1.0, 1.0, 1.0, 2.0]), np.array([2.0, 2.0, 2.0, 2.0])
    traj = profiles.trapezoidal(q0, qf, vmax, amax, t0=7.0)
    # joint 1 reaches vmax: T = 3/1 + 1/2 = 3.5; joint 2 triangular 2 sqrt(0.1/2); joint 4
    # triangular (1 < 4/2) 2 sqrt(1/2)
    assert traj.duration == pytest.approx(3.5, rel=1e-12)
    np.testing.assert_allclose(traj.position([7.0, 10.5]), [q0, qf], atol=1e-12)
    np.testing.assert_allclose(traj.velocity([7.0, 10.5]), 0.0, atol=1e-12)
    t, q, qd, qdd = dense(traj)
    assert np.abs(qd).max(axis=0) == pytest.approx([1.0, 0, 0, 0], abs=0.4)  # sanity
    # binding joint cruises at vmax; the slower ones keep amax and cruise at v from
    # v (T - v/a) = d (the smaller root)
    for j, d in ((0, 3.0), (1, 0.1), (3, 1.0)):
        v = (amax[j] * 3.5 - math.sqrt((amax[j] * 3.5) ** 2 - 4 * amax[j] * d)) / 2
        assert np.abs(qd[:, j]).max() == pytest.approx(v, rel=1e-6)
        assert np.abs(qdd[:, j]).max() == pytest.approx(amax[j])
    np.testing.assert_allclose(q[:, 2], 1.0)
    assert timing.check_limits(traj, vmax, amax, tol=0.0).ok


def test_trapezoid_requested_tf():
    with pytest.raises(InfeasibleError, match='3.5'):
        profiles.trapezoidal([0.0], [3.0], 1.0, 2.0, t0=1.0, tf=4.0)
    traj = profiles.trapezoidal([0.0], [3.0], 1.0, 2.0, t0=1.0, tf=6.0)
    assert traj.tf == 6.0
    v = (2 * 5 - math.sqrt(100 - 4 * 2 * 3)) / 2
    assert timing.peak_abs(traj, 1)[0] == pytest.approx(v)
    assert timing.check_limits(traj, 1.0, 2.0).ok


def test_lspb_without_v_is_trapezoid():
    a = profiles.lspb([0.0, 1.0], [2.0, 0.0], vmax=1.0, amax=3.0)
    b = profiles.trapezoidal([0.0, 1.0], [2.0, 0.0], 1.0, 3.0)
    t = np.linspace(0, a.tf, 50)
    np.testing.assert_allclose(a.position(t), b.position(t))


# -- limits: the lab's minimum time and compliance -------------------------------------------

@pytest.mark.parametrize('vmax, amax, binding', [(1.0, 100.0, 'v'), (100.0, 6.0, 'a')])
def test_lab_min_time_both_branches(vmax, amax, binding):
    # dq = 2 on joint 2: 3 dq/(2 vmax) = 3 for the velocity branch; sqrt(6 dq/amax) = sqrt(2)
    T = timing.min_time_cubic([0.0, 1.0], [0.5, -1.0], vmax, amax)
    expect = 3.0 * 2.0 / (2 * vmax) if binding == 'v' else math.sqrt(6 * 2.0 / amax)
    assert T == pytest.approx(expect)
    traj = profiles.cubic([0.0, 1.0], [0.5, -1.0], vmax=vmax, amax=amax)
    assert traj.duration == pytest.approx(expect, rel=1e-12)
    _, _, qd, qdd = dense(traj)
    # the binding limit is reached (the rule is tight), neither is exceeded
    peak = np.abs(qd).max() / vmax if binding == 'v' else np.abs(qdd).max() / amax
    assert peak == pytest.approx(1.0, rel=1e-8)
    assert np.abs(qd).max() <= vmax and np.abs(qdd).max() <= amax


@pytest.mark.parametrize('fn', [profiles.quintic, profiles.sinusoidal])
def test_min_time_quintic_sinusoid_tight(fn):
    traj = fn([0.0, 0.0], [1.0, -2.0], vmax=[1.0, 1.5], amax=[20.0, 30.0])
    _, _, qd, qdd = dense(traj)
    assert np.max(np.abs(qd).max(axis=0) / [1.0, 1.5]) == pytest.approx(1.0, rel=1e-8)
    assert np.all(np.abs(qdd).max(axis=0) <= [20.0, 30.0])
    traj = fn([0.0, 0.0], [1.0, -2.0], vmax=[100.0, 100.0], amax=[2.0, 3.0])
    _, _, qd, qdd = dense(traj)
    assert np.max(np.abs(qdd).max(axis=0) / [2.0, 3.0]) == pytest.approx(1.0, rel=1e-8)


def test_requested_tf_too_short_names_minimum():
    with pytest.raises(InfeasibleError, match='minimum is tf = t0 \\+ 3'):
        profiles.cubic([0.0], [2.0], tf=2.0, vmax=1.0, amax=100.0)
    traj = profiles.cubic([0.0], [2.0], tf=3.5, vmax=1.0, amax=100.0)
    assert traj.tf == 3.5


@settings(max_examples=25, deadline=None)
@given(q0=vec(3), qf=vec(3), vmax=st.lists(pos_lim, min_size=3, max_size=3),
       amax=st.lists(pos_lim, min_size=3, max_size=3), t0=start_time,
       kind=st.sampled_from(['trapezoidal', 'cubic', 'quintic', 'sinusoidal', 'guarded']))
def test_limit_compliance_dense(q0, qf, vmax, amax, t0, kind):
    if np.all(np.abs(qf - q0) < 1e-6):
        qf = q0 + 0.5
    if kind == 'trapezoidal':
        traj = profiles.trapezoidal(q0, qf, vmax, amax, t0=t0)
    elif kind == 'guarded':
        traj = profiles.guarded(q0, qf, vmax, amax, t0=t0)
    else:
        traj = getattr(profiles, kind)(q0, qf, t0=t0, vmax=vmax, amax=amax)
    _, _, qd, qdd = dense(traj)
    assert np.all(np.abs(qd).max(axis=0) <= np.array(vmax) * (1 + 1e-9))
    assert np.all(np.abs(qdd).max(axis=0) <= np.array(amax) * (1 + 1e-9))
    rep = timing.check_limits(traj, vmax, amax)
    assert rep.ok, rep.worst
    # time-optimal: some limit is reached
    assert rep.ratio == pytest.approx(1.0, rel=1e-8)


# -- properties: boundary conditions, time shift, derivatives ----------------------------------

def make(kind, q0, qf, t0, T, v0, vf, a0, af):
    if kind == 'cubic':
        return profiles.cubic(q0, qf, t0, t0 + T, v0=v0, vf=vf)
    if kind == 'quintic':
        return profiles.quintic(q0, qf, t0, t0 + T, v0=v0, vf=vf, a0=a0, af=af)
    if kind == 'sinusoidal':
        return profiles.sinusoidal(q0, qf, t0, t0 + T)
    if kind == 'lspb':
        return profiles.lspb(q0, qf, t0, t0 + T, V=1.5 * np.abs(qf - q0) / T)
    return profiles.trapezoidal(q0, qf, 1.0, 2.0, t0=t0)


kinds = st.sampled_from(['cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal'])


@settings(max_examples=60, deadline=None)
@given(kind=kinds, q0=vec(3), qf=vec(3), t0=start_time, T=duration, v0=vec(3), vf=vec(3),
       a0=vec(3), af=vec(3))
def test_boundary_conditions(kind, q0, qf, t0, T, v0, vf, a0, af):
    if kind in ('lspb', 'trapezoidal'):
        qf = np.where(np.abs(qf - q0) < 1e-3, q0 + 0.5, qf)
    traj = make(kind, q0, qf, t0, T, v0, vf, a0, af)
    assert traj.t0 == t0
    ends = [traj.t0, traj.tf]
    scale = 1 + np.abs(q0).max() + np.abs(qf).max()
    np.testing.assert_allclose(traj.position(ends), [q0, qf], atol=1e-9 * scale)
    if kind in ('cubic', 'quintic'):
        np.testing.assert_allclose(traj.velocity(ends), [v0, vf], atol=1e-8 * scale)
    else:
        np.testing.assert_allclose(traj.velocity(ends), 0.0, atol=1e-8 * scale)
    if kind == 'quintic':
        np.testing.assert_allclose(traj.acceleration(ends), [a0, af], atol=1e-7 * scale)
    # outside [t0, tf] the end state is held
    np.testing.assert_allclose(traj.position([t0 - 1, traj.tf + 1]), [q0, qf],
                               atol=1e-9 * scale)
    np.testing.assert_allclose(traj.velocity([t0 - 1, traj.tf + 1]), 0.0)


@settings(max_examples=40, deadline=None)
@given(kind=kinds, q0=vec(2), qf=vec(2), t0=start_time, c=st.floats(-100, 100), T=duration,
       v0=vec(2), vf=vec(2), a0=vec(2), af=vec(2))
def test_time_shift_invariance(kind, q0, qf, t0, c, T, v0, vf, a0, af):
    if kind in ('lspb', 'trapezoidal'):
        qf = np.where(np.abs(qf - q0) < 1e-3, q0 + 0.5, qf)
    a = make(kind, q0, qf, t0, T, v0, vf, a0, af)
    b = make(kind, q0, qf, t0 + c, T, v0, vf, a0, af)
    assert b.duration == pytest.approx(a.duration, rel=1e-9, abs=1e-9)
    s = np.linspace(0, 1, 41)
    for order in (0, 1, 2):
        if order == 2:
            # qdd steps at a trapezoid's switch times: which side a sample taken exactly there
            # lands on depends on the rounding of t0 + t_switch, so compare away from them
            switch = (a.breakpoints[1:-1] - a.t0) / a.duration
            s = s[np.all(np.abs(s[:, None] - switch[None, :]) > 1e-9, axis=1)]
        np.testing.assert_allclose(b.evaluate(b.t0 + s * b.duration, order),
                                   a.evaluate(a.t0 + s * a.duration, order),
                                   atol=1e-6 * (1 + np.abs(a.evaluate(a.t0, order)).max()
                                                + 10 ** order))


@settings(max_examples=40, deadline=None)
@given(kind=kinds, q0=vec(2), qf=vec(2), t0=start_time, T=duration, v0=vec(2), vf=vec(2),
       a0=vec(2), af=vec(2))
def test_derivatives_match_finite_differences(kind, q0, qf, t0, T, v0, vf, a0, af):
    if kind in ('lspb', 'trapezoidal'):
        qf = np.where(np.abs(qf - q0) < 1e-3, q0 + 0.5, qf)
    traj = make(kind, q0, qf, t0, T, v0, vf, a0, af)
    h = 1e-5 * traj.duration
    t = np.linspace(traj.t0 + 2 * h, traj.tf - 2 * h, 201)
    fd_v = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    fd_a = (traj.velocity(t + h) - traj.velocity(t - h)) / (2 * h)
    v, a = traj.velocity(t), traj.acceleration(t)
    np.testing.assert_allclose(fd_v, v, atol=1e-4 * (1 + np.abs(v).max()))
    # acceleration may jump at the LSPB blend times: compare away from breakpoints
    far = np.min(np.abs(t[:, None] - traj.breakpoints[None, :]), axis=1) > 2 * h
    np.testing.assert_allclose(fd_a[far], a[far], atol=1e-4 * (1 + np.abs(a).max()))


# -- guarded motion ---------------------------------------------------------------------------

def test_guarded_fraction_segments():
    q0, qf = np.array([0.0, 1.0]), np.array([2.0, -1.0])
    vmax, amax = np.array([1.0, 2.0]), np.array([2.0, 4.0])
    traj = profiles.guarded(q0, qf, vmax, amax, t0=3.0, fraction=0.1, slow=0.25)
    assert timing.check_limits(traj, vmax, amax).ok
    lift, app = q0 + 0.2 * np.array([1, -1]), qf - 0.2 * np.array([1, -1])
    lift_leg = profiles.trapezoidal(q0, lift, 0.25 * vmax, 0.25 * amax, t0=3.0)
    free_leg = profiles.trapezoidal(lift, app, vmax, amax, t0=lift_leg.tf)
    set_leg = profiles.trapezoidal(app, qf, 0.25 * vmax, 0.25 * amax, t0=free_leg.tf)
    t1, t2 = lift_leg.tf, free_leg.tf
    assert traj.tf == pytest.approx(set_leg.tf)
    np.testing.assert_allclose(traj.position([3.0, t1, t2, traj.tf]), [q0, lift, app, qf],
                               atol=1e-12)
    np.testing.assert_allclose(traj.velocity([t1, t2]), 0.0, atol=1e-12)
    # guarded legs at the reduced limits, the free leg fast
    tl = np.linspace(3.0, t1, 2001)[:-1]      # at t1 itself the next leg starts
    assert np.all(np.abs(traj.velocity(tl)) <= 0.25 * vmax * (1 + 1e-9))
    assert np.all(np.abs(traj.acceleration(tl)) <= 0.25 * amax * (1 + 1e-9))
    tm = np.linspace(t1, t2, 2001)
    assert np.abs(traj.velocity(tm)).max(axis=0)[0] == pytest.approx(vmax[0], rel=1e-6)
    # velocity continuous at the joins
    for tj in (t1, t2):
        np.testing.assert_allclose(traj.velocity(tj - 1e-9), traj.velocity(tj + 1e-9),
                                   atol=1e-7)


@pytest.mark.parametrize('profile', ['trapezoidal', 'cubic', 'quintic', 'sinusoidal'])
def test_guarded_offsets(profile):
    q0, qf = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.5, -1.0])
    up = np.array([0.0, -0.2, 0.1])
    traj = profiles.guarded(q0, qf, 1.0, 2.0, lift_off=up, set_down=up, slow=0.5,
                            profile=profile)
    assert timing.check_limits(traj, 1.0, 2.0).ok
    t = np.linspace(traj.t0, traj.tf, 100_001)
    q = traj.position(t)
    # passes through the lift-off and approach points (q0 + up and qf + up)
    for target in (q0 + up, qf + up):
        assert np.min(np.abs(q - target).max(axis=1)) < 1e-4
    np.testing.assert_allclose(traj.position([traj.t0, traj.tf]), [q0, qf], atol=1e-12)


def test_guarded_rejects_bad_options():
    with pytest.raises(PlanningError):
        profiles.guarded([0.0], [1.0], 1.0, 1.0, slow=0.0)
    with pytest.raises(PlanningError):
        profiles.guarded([0.0], [1.0], 1.0, 1.0, fraction=0.5)
    with pytest.raises(PlanningError):
        profiles.guarded([0.0], [1.0], 1.0, 1.0, profile='jerk')
    with pytest.raises(PlanningError):
        profiles.guarded([0.0], [1.0], 1.0, 1.0, lift_off=[0.1, 0.2])


# -- rejected input ---------------------------------------------------------------------------

@pytest.mark.parametrize('bad', [0.0, -1.0, float('nan'), float('inf')])
def test_bad_limits_rejected(bad):
    with pytest.raises(LimitError):
        profiles.trapezoidal([0.0, 0.0], [1.0, 1.0], [1.0, bad], 1.0)
    with pytest.raises(LimitError):
        profiles.cubic([0.0], [1.0], vmax=1.0, amax=bad)
    with pytest.raises(LimitError):
        timing.min_time_cubic([0.0], [1.0], bad, 1.0)
    with pytest.raises(LimitError):
        profiles.trapezoid_batch(np.zeros((2, 2)), np.ones((2, 2)), 1.0, [1.0, bad])


@pytest.mark.parametrize('fn', [profiles.cubic, profiles.quintic, profiles.sinusoidal])
@pytest.mark.parametrize('tf', [1.0, 0.5, float('nan')])
def test_tf_not_after_t0_rejected(fn, tf):
    with pytest.raises(PlanningError):
        fn([0.0], [1.0], t0=1.0, tf=tf)


def test_tf_not_after_t0_rejected_lspb_trapezoid():
    with pytest.raises(PlanningError):
        profiles.lspb([0.0], [1.0], t0=2.0, tf=2.0, V=1.0)
    with pytest.raises(PlanningError):
        profiles.trapezoidal([0.0], [1.0], 1.0, 1.0, t0=2.0, tf=1.0)


def test_bad_points_rejected():
    with pytest.raises(PlanningError, match='qf'):
        profiles.cubic([0.0, 1.0], [1.0], tf=1.0)
    with pytest.raises(PlanningError, match=r'q0\[1\]'):
        profiles.quintic([0.0, float('nan')], [1.0, 1.0], tf=1.0)
    with pytest.raises(PlanningError):
        profiles.trapezoidal([1.0], [1.0], 1.0, 1.0)        # nothing to time


@settings(max_examples=40, deadline=None)
@given(q0=vec(3), qf=vec(3), t0=start_time, T=duration,
       k=st.lists(st.floats(1.001, 2.0), min_size=3, max_size=3).map(np.array))
def test_lspb_random_feasible_velocity(q0, qf, t0, T, k):
    qf = np.where(np.abs(qf - q0) < 1e-3, q0 + 0.5, qf)
    d = np.abs(qf - q0)
    V = k * d / T                                   # inside (d/T, 2d/T]
    traj = profiles.lspb(q0, qf, t0, t0 + T, V=V)
    tb = T - d / V                                  # the lecture's (q0 - qf + V tf)/V, t0 = 0
    np.testing.assert_allclose(np.abs(np.diag(traj.velocity(t0 + tb))), V, rtol=1e-9)
    np.testing.assert_allclose(np.abs(traj.velocity(t0 + T / 2)), V, rtol=1e-9)
    np.testing.assert_allclose(timing.peak_abs(traj, 1), V, rtol=1e-9)
    np.testing.assert_allclose(timing.peak_abs(traj, 2), V / tb, rtol=1e-9)
    np.testing.assert_allclose(traj.position(t0 + T / 2), (q0 + qf) / 2, atol=1e-9)


def test_trapezoid_at_large_t0_stays_within_limits():
    # Regression (found by hypothesis): at t0 = 32 the breakpoints' rounding defeated the fixed
    # ulp margin of the final stretch.
    vmax, amax = np.array([1.375, 1.0, 1.0]), np.array([3.5, 3.0, 1.0])
    traj = profiles.trapezoidal([1.0, 0.0, 0.0], [-1.0, 1.0, 0.0], vmax, amax, t0=32.0)
    t = np.linspace(traj.t0, traj.tf, 100001)
    assert np.all(np.abs(traj.velocity(t)) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(traj.acceleration(t)) <= amax * (1 + 1e-9))
    base = profiles.trapezoidal([1.0, 0.0, 0.0], [-1.0, 1.0, 0.0], vmax, amax)
    assert traj.duration == pytest.approx(base.duration, rel=1e-12)


@pytest.mark.parametrize('fn', ['cubic', 'quintic', 'sinusoidal', 'trapezoidal', 'guarded'])
def test_tiny_limits_refused_not_overflowing(fn):
    # vmax = 1e-300 would need a duration of ~1e300 s: a LimitError, not an OverflowError or
    # coefficients that underflow to a motionless "plan"
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(LimitError, match='too small for this move'):
            if fn in ('trapezoidal', 'guarded'):
                getattr(profiles, fn)([0.0], [1.0], 1e-300, 1.0)
            else:
                getattr(profiles, fn)([0.0], [1.0], vmax=1e-300, amax=1.0)


@pytest.mark.parametrize('fn, deg', [('cubic', 3), ('quintic', 5), ('sinusoidal', 2)])
def test_unrepresentable_given_duration_refused(fn, deg):
    # tf - t0 = 1e200 s: 1/T**deg underflows; refused with a PlanningError naming tf - t0
    with pytest.raises(PlanningError, match='tf - t0'):
        getattr(profiles, fn)([0.0], [1.0], 0.0, 1e200)
    with pytest.raises(PlanningError, match='tf - t0'):
        profiles.trapezoidal([0.0], [1.0], 1.0, 1.0, tf=1e200)


@pytest.mark.parametrize('fn, cv, ca', [('cubic', 1.5, 6.0),
                                        ('quintic', 15 / 8, 10 / math.sqrt(3)),
                                        ('sinusoidal', math.pi / 2, math.pi ** 2 / 2)])
def test_one_limit_times_the_move_from_that_limit(fn, cv, ca):
    # tf omitted, only vmax (or only amax): T from that limit alone, never an invented 1 s
    q0, qf = np.array([0.0, 1.0]), np.array([2.0, 0.5])
    d = np.abs(qf - q0)
    vmax, amax = np.array([0.5, 0.2]), np.array([0.3, 2.0])
    tr = getattr(profiles, fn)(q0, qf, t0=1.0, vmax=vmax)
    np.testing.assert_allclose(tr.duration, np.max(cv * d / vmax), rtol=1e-12)
    assert timing.check_limits(tr, vmax).ok
    tr = getattr(profiles, fn)(q0, qf, t0=1.0, amax=amax)
    np.testing.assert_allclose(tr.duration, np.max(np.sqrt(ca * d / amax)), rtol=1e-12)
    assert timing.check_limits(tr, None, amax).ok


@pytest.mark.parametrize('tf, count, last3', [
    (1.0000000001, 101, [0.98, 0.99, 1.0000000001]),      # 1e-8 of a period after 1.0: merged
    (0.99999999999, 101, [0.98, 0.99, 0.99999999999]),    # just before 1.0: merged too
    (1.0 + 1e-7, 102, [0.99, 1.0, 1.0 + 1e-7]),           # 1e-5 of a period: kept apart
    (1.0, 101, [0.98, 0.99, 1.0]),
    (0.015, 3, [0.0, 0.01, 0.015]),
])
def test_uniform_times_merge_a_last_sample_next_to_tf(tf, count, last3):
    t = profiles.cubic([0.0], [1.0], t0=0.0, tf=tf).times(100)
    assert t.size == count and t[0] == 0.0 and t[-1] == tf
    np.testing.assert_allclose(t[-3:], last3, rtol=0, atol=1e-15)
    assert np.diff(t).min() > 1e-6 / 100
    # a duration shorter than the merge distance still has both ends
    t = profiles.cubic([0.0], [1.0], t0=2.0, tf=2.0 + 1e-9).times(100)
    assert t.tolist() == [2.0, 2.0 + 1e-9]


def _ppoly_reference(traj, t, order):
    """scipy's own derivative PPoly, clipped to [t0, tf], derivatives zero outside."""
    pp = traj.curve
    v = pp.derivative(order)(np.clip(t, pp.x[0], pp.x[-1])) if order else \
        pp(np.clip(t, pp.x[0], pp.x[-1]))
    if order:
        v[(t < pp.x[0]) | (t > pp.x[-1])] = 0.0
    return v


def _ppoly_trajectories(rng, t0):
    """Polynomial trajectories of every kind the planners build, plus PPolys of random
    coefficients of degree 3, 1 and 0 (no acceleration, no velocity terms)."""
    from scipy.interpolate import PPoly

    from trajectory_planner import multipoint
    from trajectory_planner.trajectory import Trajectory
    q = np.cumsum(rng.uniform(-1, 1, (10, 6)), axis=0)
    return [multipoint.plan_via(q, method='spline', vmax=2.0, amax=4.0, t0=t0),
            multipoint.plan_via(q, method='cubic', vmax=2.0, amax=4.0, t0=t0),
            multipoint.plan_via(q, method='quintic', vmax=2.0, amax=4.0, t0=t0),
            profiles.trapezoidal(q[0], q[1], 1.0, 2.0, t0=t0),
            Trajectory(PPoly(rng.normal(size=(4, 3, 2)), t0 + np.array([0.0, 1, 2, 4]))),
            Trajectory(PPoly(rng.normal(size=(2, 3, 2)), t0 + np.array([0.0, 1, 2, 4]))),
            Trajectory(PPoly(rng.normal(size=(1, 2, 2)), t0 + np.array([0.0, 1, 2])))]


def _assert_matches_reference(tr, t, got):
    for order in range(3):
        ref = _ppoly_reference(tr, t, order)
        assert got[order].shape == ref.shape
        np.testing.assert_allclose(got[order], ref, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize('t0', [0.0, -3.0, 1.7e9])
def test_sample_at_matches_scipy_ppoly_evaluation(t0):
    rng = np.random.default_rng(4)
    for tr in _ppoly_trajectories(rng, t0):
        dense = np.sort(np.concatenate([tr.times(1000.0), tr.breakpoints,
                                        [tr.t0 - 1.0, tr.tf + 0.5]]))
        for t in (dense, rng.permutation(dense)[:50]):
            smp = tr.sample_at(t)
            _assert_matches_reference(tr, t, (smp.q, smp.qd, smp.qdd))


@pytest.mark.parametrize('t0', [0.0, -3.0, 1.7e9])
def test_state_at_one_time_matches_scipy_ppoly_evaluation(t0):
    rng = np.random.default_rng(8)
    for tr in _ppoly_trajectories(rng, t0):
        times = np.concatenate([rng.uniform(tr.t0 - 1.0, tr.tf + 1.0, 200), tr.breakpoints,
                                [tr.t0 - 1.0, tr.tf + 0.5]])
        for t in times:
            got = tr.state(t)
            _assert_matches_reference(tr, np.array([t]), [g[None] for g in got])


def test_state_at_nan_is_nan_like_evaluate():
    from scipy.interpolate import PPoly

    from trajectory_planner.trajectory import Trajectory
    for tr in (profiles.cubic([0.0, 1.0], [1.0, 0.0], t0=0.0, tf=1.0),
               Trajectory(PPoly(np.ones((1, 1, 2)), [0.0, 1.0]))):
        for got in tr.state(math.nan):
            assert np.isnan(got).all()


def test_state_of_a_non_polynomial_curve_is_its_evaluation():
    tr = profiles.sinusoidal([0.0, 1.0], [2.0, -1.0], t0=1.0, tf=3.0)
    for t in (0.5, 1.0, 1.7, 3.0, 4.0):
        got = tr.state(t)
        ref = (tr.position(t), tr.velocity(t), tr.acceleration(t))
        for a, b in zip(got, ref):
            np.testing.assert_array_equal(a, b)
