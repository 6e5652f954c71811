"""benchmarks/jerk.lower_bound: the via-point bound the benchmark prints is a true lower bound
(no motion through the waypoints beats it) and exact where a closed form exists."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
jerk = pytest.importorskip('jerk')

from trajectory_planner import multipoint, profiles  # noqa: E402


def test_one_segment_is_the_rest_to_rest_trapezoid():
    q = np.array([np.zeros(6), [0.1, -0.5, 1.0, 3.0, -2.0, 0.7]])
    T = profiles.trapezoidal(q[0], q[1], jerk.VMAX, jerk.AMAX).duration
    assert jerk.lower_bound(q) == pytest.approx(T, rel=1e-12)


def test_collinear_vias_are_bounded_by_the_straight_line_at_its_fastest():
    # one time law s(t) for every joint passes all the collinear vias; at its fastest (s' and
    # s'' at the tightest joint's vmax/|dq| and amax/|dq|) it is a feasible motion, so the
    # bound is at most its duration, and at least the slowest joint's distance at vmax
    dq = np.array([0.5, 0.3, 0.8, 1.0, 1.0, 1.0])
    q = np.outer(np.arange(5.0), dq)
    span = q[-1] - q[0]
    vs, as_ = np.min(jerk.VMAX / span), np.min(jerk.AMAX / span)
    T = profiles.trapezoidal([0.0], [1.0], [vs], [as_]).duration
    lb = jerk.lower_bound(q)
    assert lb <= T * (1 + 1e-12)
    assert lb >= float(np.max(np.abs(span) / jerk.VMAX))


@pytest.mark.parametrize('seed', range(4))
def test_no_plan_beats_it(seed):
    q = jerk.random_walk(7, seed=seed)
    lb = jerk.lower_bound(q)
    for method in ('lspb', 'time_optimal'):
        try:
            tr = multipoint.plan_via(q, method=method, vmax=jerk.VMAX, amax=jerk.AMAX)
        except ValueError:
            continue
        assert tr.duration >= lb
    tr = multipoint.plan_via(q, method='scurve', vmax=jerk.VMAX, amax=jerk.AMAX,
                             jmax=200 * jerk.AMAX)
    assert tr.duration >= lb
    # and every joint turning back at a via rest to rest is slower still: the sum of
    # rest-to-rest segments bounds it from above
    stop = sum(profiles.trapezoidal(a, b, jerk.VMAX, jerk.AMAX).duration
               for a, b in zip(q[:-1], q[1:]))
    assert lb < stop
