"""online: the planner node's arithmetic, offline."""
import numpy as np
import pytest

from trajectory_planner.errors import PlanningError
from trajectory_planner.multipoint import plan_via
from trajectory_planner.online import MAX_PLAN_SAMPLES, sample_plan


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
