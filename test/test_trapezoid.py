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
from trajectory_planner.limits import check_limits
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
