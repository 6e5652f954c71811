"""Via-point timing from the limits (plan_via): the single polynomial's exactness, LSPB timing."""

import numpy as np
import pytest

from trajectory_planner.errors import InfeasibleError, PlanningError
from trajectory_planner.limits import check_limits
from trajectory_planner.multipoint import lspb_via, plan_via, polynomial, segment_peaks
from trajectory_planner.multipoint.lspb import lspb_ratios


def test_single_polynomial_refuses_to_miss_its_goal():
    # issue 14 item 5: degree 14 through 11 points, timed from vmax = amax = 1, used to end
    # 5.8e-7 rad off its goal (1e-8 rad/s) with only a conditioning warning
    Q = np.array([-2.8, -1.11, 0.88, -1.01, 0.58, -0.81, 2.28, -2.05, -2.89, -2.4, 0.14])[:, None]
    with pytest.raises(PlanningError, match=r'misses its position at waypoint \d+ by'):
        plan_via(Q, None, 'polynomial', 1.0, 1.0)
    # on the same times a polynomial through the first 6 points is exact (checked against the
    # waypoints and the rest conditions)
    t = np.array([0.0, 5.44728541, 11.35831749, 17.11891697, 22.40258278, 27.34277876])
    tr = polynomial(t, Q[:6])
    np.testing.assert_allclose(tr.position(t), Q[:6], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(t[[0, -1]]), 0.0, rtol=0, atol=1e-9)


def _lspb_grid_optimum(Q, vmax, amax, h0s, h1s):
    """Shortest h0 + h1 on a grid for which lspb_via (blend acceleration amax) exists and
    keeps the limits, judged by dense sampling."""
    best = np.inf
    for h0 in h0s:
        for h1 in h1s:
            if h0 + h1 >= best:
                continue
            try:
                tr = lspb_via([0.0, h0, h0 + h1], Q, amax)
            except InfeasibleError:
                continue
            t = np.linspace(0.0, h0 + h1, 2001)
            if np.abs(tr.velocity(t)).max() <= vmax * (1 + 1e-9):
                best = h0 + h1
    return best


def test_lspb_via_timing_of_short_moves():
    # issue 14 item 4: 0.318 s by default and 0.531 s with rtol=1e-9, max_iter=300 (more
    # iterations made it worse); the spline takes 0.235 s
    Q = np.array([[0.0068, 0.0015], [0.0072, 0.0019], [0.0149, -0.0008]])
    default = plan_via(Q, None, 'lspb', 1.0, 1.0)
    tight = plan_via(Q, None, 'lspb', 1.0, 1.0, rtol=1e-9, max_iter=300)
    assert tight.duration <= default.duration * (1 + 1e-9)
    for tr in (default, tight):
        np.testing.assert_allclose(tr.position(tr.waypoint_times[[0, -1]]), Q[[0, -1]],
                                   rtol=0, atol=1e-12)
        assert check_limits(tr, 1.0, 1.0).ok
    grid = _lspb_grid_optimum(Q, 1.0, 1.0, np.linspace(0.03, 0.08, 26),
                              np.linspace(0.10, 0.16, 31))
    assert grid == pytest.approx(0.1803, abs=2e-3)        # the optimum, to the grid step
    assert default.duration <= 1.04 * grid
    assert default.duration < plan_via(Q, None, 'spline', 1.0, 1.0).duration


@pytest.mark.parametrize('seed', range(3))
def test_lspb_closed_form_ratios_match_the_built_plan(seed):
    # lspb_ratios (the timing's fast path) against lspb_via + exact peaks, also from a start
    rng = np.random.default_rng(seed)
    Q = np.cumsum(rng.uniform(-1, 1, (5, 3)), axis=0)
    v0 = rng.uniform(-0.5, 0.5, 3)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(1.5, 3.0, 4))])
    r = lspb_ratios(t, Q, 2.0, vmax=1.0, v0=v0)
    tr = lspb_via(t, Q, 2.0, v0=v0)
    pv = segment_peaks(tr, 1, t).max(axis=1)
    np.testing.assert_allclose(tr.velocity(0.0), v0, rtol=0, atol=1e-12)
    # with a small vmax the velocity ratios dominate: the largest is the exact peak over vmax
    # (per via segment they differ: a blend centred on t_k spans both neighbours)
    r_v = lspb_ratios(t, Q, 2.0, vmax=1e-3, v0=v0)
    assert r_v.max() * 1e-3 == pytest.approx(pv.max(), rel=1e-12)
    # feasible times: every ratio <= 1 and the build succeeds; the blend shares are below 1
    assert np.all(r <= 1.0) == (pv.max() <= 1.0)
    # and too short times are refused by both
    t_short = t * 0.2
    assert lspb_ratios(t_short, Q, 2.0, vmax=1.0, v0=v0).max() > 1
    with pytest.raises(InfeasibleError):
        lspb_via(t_short, Q, 2.0, v0=v0)
