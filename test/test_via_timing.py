"""Via-point timing from the limits (plan_via): the single polynomial's exactness, LSPB timing."""

import numpy as np
import pytest

from trajectory_planner.errors import PlanningError
from trajectory_planner.multipoint import plan_via, polynomial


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
