"""Plans from a moving state (online): limit-timed cubic/quintic replans, lspb via points, and
the sampling of a plan for the planner node."""

import numpy as np
import pytest

from trajectory_planner.errors import PlanningError
from trajectory_planner.multipoint import piecewise_quintic, plan_via
from trajectory_planner.online import (
    MAX_PLAN_SAMPLES,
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
