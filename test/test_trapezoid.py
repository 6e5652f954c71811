"""The one trapezoid: from any start velocity to rest, against closed forms.

Expected values come from outside the code under test: the textbook rest-to-rest times, finite
differences and the exact phase structure. The seeded comparison with Ruckig is in
test/reference/test_ref_ruckig.py.
"""

import math

import numpy as np
import pytest

from trajectory_planner import profiles
from trajectory_planner.errors import PlanningError
from trajectory_planner.limits import check_limits, within_by_construction
from trajectory_planner.peaks import peak_abs

N_JOINTS = 6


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


def test_a_zero_move_from_rest_says_so():
    # Ruckig returns a 0 s trajectory; a Trajectory needs a duration: refuse in words, or hold
    with pytest.raises(PlanningError, match='q0 equals qf at rest, there is no motion'):
        profiles.trapezoid_from_state([0.5, 1.0], [0.0, 0.0], [0.5, 1.0], [1.0, 1.0], [1.0, 1.0])
    hold = profiles.trapezoid_from_state([0.5, 1.0], [0.0, 0.0], [0.5, 1.0], [1.0, 1.0],
                                         [1.0, 1.0], min_duration=0.25)
    assert hold.duration == 0.25
    np.testing.assert_array_equal(hold.position([0.0, 0.1, 0.25]), [[0.5, 1.0]] * 3)


def test_a_plan_builds_its_ppoly_on_first_use_and_samples_as_the_eager_one():
    # a single plan keeps its phases and builds the PPoly when first evaluated; the batch's
    # trajectory(i) builds the same move's PPoly at once: samples and states must be the same
    # bits, t0/tf those of the breakpoints, and later changes to the input arrays must not leak in
    rng = np.random.default_rng(5)
    for k in range(300):
        n = int(rng.integers(1, 8))
        vmax, amax = rng.uniform(0.1, 3, n), rng.uniform(0.1, 6, n)
        q0, qf = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        v0 = rng.uniform(-1.2, 1.2, n) * vmax if k % 2 else np.zeros(n)
        if k % 5 == 0 and n > 1:
            qf[0] = q0[0]                                 # a joint that does not move
        t0 = float(rng.uniform(-5, 5)) if k % 3 else 0.0
        eager = profiles.trapezoid_batch(q0[None], qf[None], vmax, amax, v0[None],
                                         t0).trajectory(0)
        plans = [profiles.trapezoid_from_state(q0.copy(), v0.copy(), qf.copy(), vmax.copy(),
                                               amax.copy(), t0)]
        if k % 2 == 0:
            plans.append(profiles.trapezoidal(q0, qf, vmax, amax, t0=t0))
        for tr in plans:
            assert tr.__dict__['_curve'] is None            # nothing built yet
            assert (tr.t0, tr.tf) == (t0, eager.tf)
            t = np.concatenate([rng.uniform(t0 - 0.1, eager.tf + 0.1, 50), eager.breakpoints])
            t.sort()
            got, want = tr.sample_at(t), eager.sample_at(t)
            for a, b in zip(got, want):
                assert np.array_equal(a, b)
            np.testing.assert_array_equal(tr.curve.c, eager.curve.c)
            np.testing.assert_array_equal(tr.curve.x, eager.curve.x)
            assert (tr.curve.x[0], tr.curve.x[-1]) == (tr.t0, tr.tf)
            for s in t[::7]:
                for a, b in zip(tr.state(s), eager.state(s)):
                    assert np.array_equal(a, b)
    # the inputs are copied: a caller reusing its arrays does not change a plan not yet built
    q0, v0, qf = np.zeros(3), np.array([0.5, 0.0, -0.2]), np.array([1.0, -1.0, 0.5])
    lim_v, lim_a = np.full(3, 2.0), np.full(3, 3.0)
    want = profiles.trapezoid_from_state(q0, v0, qf, lim_v, lim_a).sample(50.0)
    tr = profiles.trapezoid_from_state(q0, v0, qf, lim_v, lim_a)
    for a in (q0, v0, qf, lim_a):
        a += 7.0
    for a, b in zip(tr.sample(50.0), want):
        assert np.array_equal(a, b)
    # a plan whose phases are not finite is refused when planned, not when first evaluated
    # (the hot path trusts its inputs: the inf runs through the phase arithmetic first)
    with pytest.raises(PlanningError, match='breakpoints must be finite'), \
            np.errstate(invalid='ignore'):
        profiles.trapezoid_from_state([0.0, 0.0], [0.0, math.inf], [1.0, 1.0], [1.0, 1.0],
                                      [1.0, 1.0])


def test_the_rest_to_rest_trapezoid_says_it_keeps_its_limits():
    # within_limits: what check_limits finds on the exact peaks, so that spec checks can skip it
    rng = np.random.default_rng(8)
    for _ in range(200):
        vmax, amax = rng.uniform(0.1, 3, N_JOINTS), rng.uniform(0.1, 6, N_JOINTS)
        tr = profiles.trapezoidal(rng.uniform(-2, 2, N_JOINTS), rng.uniform(-2, 2, N_JOINTS),
                                  vmax, amax)
        assert within_by_construction(tr, vmax, amax) and check_limits(tr, vmax, amax).ok
        assert within_by_construction(tr, vmax * 2, None)
        assert not within_by_construction(tr, vmax * 0.99, amax)
        assert not within_by_construction(tr, vmax, amax, jmax=1e6)     # qdd steps: infinite
    moving = profiles.trapezoid_from_state([0.0], [3.0], [1.0], 1.0, 1.0)  # starts over vmax
    assert moving.within_limits is None and not within_by_construction(moving, 1.0, 1.0)
