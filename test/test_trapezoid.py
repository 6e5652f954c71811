"""The one trapezoid: from any start velocity to rest, closed form, against Ruckig and closed forms.

Expected values come from outside the code under test: Ruckig's second-order profiles (max_jerk =
inf), the textbook rest-to-rest times, finite differences and the exact phase structure.
"""

import math

import numpy as np
import pytest

from trajectory_planner import profiles
from trajectory_planner.limits import check_limits
from trajectory_planner.peaks import peak_abs

ruckig = pytest.importorskip('ruckig')

N_JOINTS = 6


def _ruckig_duration(otg, inp, out, q0, v0, qf, vmax, amax):
    inp.current_position = list(q0)
    inp.current_velocity = list(v0)
    inp.current_acceleration = [0.0] * len(q0)
    inp.target_position = list(qf)
    inp.target_velocity = [0.0] * len(q0)
    inp.target_acceleration = [0.0] * len(q0)
    inp.max_velocity = list(vmax)
    inp.max_acceleration = list(amax)
    inp.max_jerk = [math.inf] * len(q0)
    try:
        res = otg.calculate(inp, out)
    except ruckig.RuckigError:          # Ruckig's own synchronization fails on a few extremes
        return None
    assert res in (ruckig.Result.Working, ruckig.Result.Finished), res
    return out.duration


def _cases(kind, count, rng):
    n = N_JOINTS
    for _ in range(count):
        vmax = rng.uniform(0.1, 3.0, n)
        amax = rng.uniform(0.1, 10.0, n)
        q0 = rng.uniform(-3, 3, n)
        qf = rng.uniform(-3, 3, n)
        v0 = np.zeros(n)
        if kind == 'moving':
            v0 = rng.uniform(-1, 1, n) * vmax
        elif kind == 'over_vmax':
            v0 = rng.choice([-1, 1], n) * rng.uniform(1.0, 2.0, n) * vmax
        elif kind == 'tiny':
            qf = q0 + rng.choice([0.0, 1e-12, 1e-6, 1e-3], n) * rng.choice([-1, 1], n)
            v0 = rng.choice([0.0, 1e-9], n) * vmax
        elif kind == 'boundary':
            # |dq| within a few ulps of vmax^2 / amax: reach-vmax and triangle meet
            d = vmax ** 2 / amax * (1.0 + rng.choice([-1, 0, 1], n) * rng.choice([1e-15, 1e-8], n))
            qf = q0 + rng.choice([-1, 1], n) * d
        elif kind == 'spread':
            # limits four decades apart (Ruckig refuses durations over 7,600 s)
            vmax = 10.0 ** rng.uniform(-1.5, 2, n)
            amax = 10.0 ** rng.uniform(-1, 3, n)
            v0 = rng.uniform(-1, 1, n) * vmax
        yield q0, v0, qf, vmax, amax


@pytest.mark.parametrize('kind', ['rest', 'moving', 'over_vmax', 'tiny', 'boundary', 'spread'])
def test_durations_equal_ruckig_and_every_plan_is_exact(kind):
    rng = np.random.default_rng(abs(hash(kind)) % 2 ** 32)
    otg, inp, out = ruckig.Ruckig(N_JOINTS), ruckig.InputParameter(N_JOINTS), ruckig.Trajectory(
        N_JOINTS)
    worst, compared = 0.0, 0
    for q0, v0, qf, vmax, amax in _cases(kind, 2000, rng):
        if not np.any(qf != q0) and not np.any(v0):
            continue
        tr = profiles.trapezoid_from_state(q0, v0, qf, vmax, amax)
        T_ref = _ruckig_duration(otg, inp, out, q0, v0, qf, vmax, amax)
        if T_ref is not None:
            compared += 1
            worst = max(worst, abs(tr.duration - T_ref) / max(T_ref, 1e-300))
        # exact start and end states
        np.testing.assert_array_equal(tr.curve(tr.t0, 1), v0)
        assert np.all(tr.curve(tr.tf, 1) == 0.0)
        np.testing.assert_allclose(tr.curve(tr.tf), qf, rtol=0, atol=4e-16 * max(1, np.abs(
            qf).max()) * 4)
        # peaks: acceleration never over amax; velocity never over vmax, except a start above it,
        # which only comes down
        pa = peak_abs(tr, 2)
        assert np.all(pa <= amax * (1 + 1e-12))
        pv = peak_abs(tr, 1)
        assert np.all(pv <= np.maximum(vmax, np.abs(v0)) * (1 + 1e-12))
    assert compared >= 1900
    assert worst <= 1e-9, f'{kind}: worst relative duration difference {worst:.3g}'


def test_batch_equals_single_plans_and_ruckig():
    rng = np.random.default_rng(3)
    N = 300
    q0 = rng.uniform(-2, 2, (N, N_JOINTS))
    qf = rng.uniform(-2, 2, (N, N_JOINTS))
    vmax = rng.uniform(0.2, 2.0, N_JOINTS)
    amax = rng.uniform(0.5, 5.0, N_JOINTS)
    v0 = rng.uniform(-1, 1, (N, N_JOINTS)) * vmax
    b = profiles.trapezoid_batch(q0, qf, vmax, amax, v0=v0, t0=2.0)
    t = 2.0 + np.linspace(0, b.duration.max(), 257)
    for order in (0, 1, 2):
        got = b.evaluate(t, order)
        for i in range(0, N, 37):
            ref = profiles.trapezoid_from_state(q0[i], v0[i], qf[i], vmax, amax, t0=2.0)
            np.testing.assert_allclose(got[i], ref.evaluate(t, order), rtol=1e-12, atol=1e-12)
    otg, inp, out = ruckig.Ruckig(N_JOINTS), ruckig.InputParameter(N_JOINTS), ruckig.Trajectory(
        N_JOINTS)
    for i in range(0, N, 11):
        T_ref = _ruckig_duration(otg, inp, out, q0[i], v0[i], qf[i], vmax, amax)
        assert T_ref is not None and b.duration[i] == pytest.approx(T_ref, rel=1e-12)


def test_cruise_never_over_vmax_at_the_reach_vmax_boundary():
    # d = vmax^2/amax (1 + 1e-8): sqrt(T^2 - 4d/amax) cancels; the cruise must still be <= vmax
    b = profiles.trapezoid_batch([[0.0]], [[1.0 + 1e-8]], 1.0, 1.0)
    assert abs(b.v_cruise[0, 0]) <= 1.0
    tr = profiles.trapezoidal([0.0], [1.0 + 1e-8], 1.0, 1.0)
    rep = check_limits(tr, 1.0, 1.0, tol=0.0)
    assert rep.ok, rep.worst
    rng = np.random.default_rng(11)
    over = 0
    for _ in range(2000):
        vmax = rng.uniform(0.1, 2, N_JOINTS)
        amax = rng.uniform(0.1, 4, N_JOINTS)
        q0 = rng.uniform(-2, 2, N_JOINTS)
        qf = rng.uniform(-2, 2, N_JOINTS)
        tr = profiles.trapezoidal(q0, qf, vmax, amax)
        over += int(np.any(peak_abs(tr, 1) > vmax * (1 + 4e-16)))     # the last ulp of evaluation
        over += int(np.any(peak_abs(tr, 2) > amax))
    assert over == 0


def _assert_velocity_continuous(tr, atol=1e-12):
    """qd at every interior breakpoint: the end of the piece before equals the start of the next."""
    d = tr.curve.derivative(1)
    h = np.diff(d.x)[:-1]
    c = d.c[:, :-1, :]
    left = np.zeros(c.shape[1:])
    for row in c:                                   # Horner at the end of each piece
        left = left * h[:, None] + row
    np.testing.assert_allclose(left, d.c[-1, 1:, :], rtol=0, atol=atol)


def test_no_velocity_step_from_merged_phases():
    # joint 2's blend lasts 1e-10 s of a 1001 s move: it must stay a phase of its own
    tr = profiles.trapezoidal([0, 0], [1000, 1e-4], vmax=[1, 1], amax=[1, 1000])
    assert np.all(tr.curve(tr.t0, 1) == 0.0)
    assert np.all(tr.curve(tr.tf, 1) == 0.0)
    _assert_velocity_continuous(tr)
    # the same holds from a moving state, at the end
    tr = profiles.trapezoid_from_state([0, 0], [0.5, 1e-7], [1000, 1e-4], [1, 1], [1, 1000])
    assert np.all(tr.curve(tr.tf, 1) == 0.0)
    _assert_velocity_continuous(tr)


def test_rest_to_rest_closed_forms():
    # reach vmax: T = d/vmax + vmax/amax; triangle: T = 2 sqrt(d/amax); the others synchronize
    tr = profiles.trapezoidal([0, 0, 0], [3.0, -0.1, 0.0], vmax=1.0, amax=2.0)
    assert tr.duration == pytest.approx(3.0 / 1.0 + 1.0 / 2.0, rel=1e-15)
    T = profiles.trapezoid_min_times([0, 0], [3.0, -0.1], 1.0, 2.0)
    np.testing.assert_allclose(T, [3.5, 2 * math.sqrt(0.1 / 2.0)], rtol=1e-15)
    # the synchronized joint keeps amax and cruises at v = 2d / (T + sqrt(T^2 - 4d/a))
    v = 2 * 0.1 / (3.5 + math.sqrt(3.5 ** 2 - 4 * 0.1 / 2.0))
    assert peak_abs(tr, 1)[1] == pytest.approx(v, rel=1e-14)
    assert peak_abs(tr, 2)[1] == 2.0
    assert peak_abs(tr, 1)[2] == 0.0


def test_moving_start_closed_forms():
    # one joint, v0 towards the goal and enough room: accelerate to vmax, cruise, brake
    v0, D, vmax, amax = 0.5, 4.0, 1.0, 2.0
    tr = profiles.trapezoid_from_state([0.0], [v0], [D], [vmax], [amax])
    t1, t3 = (vmax - v0) / amax, vmax / amax
    cruise = (D - (vmax ** 2 - v0 ** 2) / (2 * amax) - vmax ** 2 / (2 * amax)) / vmax
    assert tr.duration == pytest.approx(t1 + cruise + t3, rel=1e-15)
    # moving away from the goal: brake, come back
    tr = profiles.trapezoid_from_state([0.0], [-1.0], [0.5], [1.0], [1.0])
    # brake 1 s (back to -0.5), then 1.0 to cover as a rest-to-rest move: triangle 2 s
    assert tr.duration == pytest.approx(1.0 + 2.0, rel=1e-15)
    # too fast to stop before the goal: overshoot, return
    tr = profiles.trapezoid_from_state([0.0], [1.0], [0.25], [1.0], [1.0])
    # stop at 0.5 after 1 s, then 0.25 back: triangle 2 sqrt(0.25) = 1 s
    assert tr.duration == pytest.approx(2.0, rel=1e-15)


def test_derivatives_match_finite_differences():
    rng = np.random.default_rng(5)
    tr = profiles.trapezoid_from_state(rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4),
                                       rng.uniform(-1, 1, 4), [1, 2, 0.5, 1.5], [2, 1, 3, 0.7],
                                       t0=3.0)
    t = np.linspace(tr.t0 + 1e-3, tr.tf - 1e-3, 400)
    h = 1e-6
    fd = (tr.position(t + h) - tr.position(t - h)) / (2 * h)
    np.testing.assert_allclose(fd, tr.velocity(t), atol=1e-6)
    _assert_velocity_continuous(tr)


def test_brake_is_synchronized_and_within_amax():
    v0 = np.array([1.0, -0.5, 0.0])
    amax = np.array([2.0, 0.25, 1.0])
    tr = profiles.brake([0.0, 1.0, 2.0], v0, amax, t0=1.0)
    assert tr.duration == pytest.approx(max(0.5, 2.0))
    np.testing.assert_allclose(tr.velocity(tr.tf), 0.0, atol=1e-15)
    assert np.all(peak_abs(tr, 2) <= amax)
    assert profiles.brake_time(v0, amax) == pytest.approx(2.0)
