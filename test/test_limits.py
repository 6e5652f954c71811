"""The one position-limit check: points (waypoints, commands, states) and whole motions."""
import numpy as np
import pytest

from trajectory_planner.errors import PlanningError
from trajectory_planner.limits import (
    check_point_limits,
    position_violation,
    trajectory_position_violation,
)
from trajectory_planner.trajectory import Trajectory

LIM = [[-1.0, 1.0], [-2.0, 0.5]]


def test_point_violation_names_the_first_point_and_joint():
    assert position_violation([0.0, 0.5], LIM) is None                 # on the limit: inside
    assert position_violation([[0.0, 0.0], [0.0, 0.6], [2.0, 0.0]], LIM) == (1, 1)
    assert position_violation([0.0, 0.5 + 1e-9], LIM, tol=1e-8) is None
    with pytest.raises(PlanningError, match=r'goal\.points\[2\]: b = 2 is outside its position '
                                            r'limits \[-2, 0\.5\]'):
        check_point_limits([[0, 0], [0, 0], [0, 2.0]], ['a', 'b'], LIM, 'goal.points')
    check_point_limits([9.0, 9.0], ['a', 'b'], None)                   # no limits: no check


def test_trajectory_violation_is_the_earliest_exact_extreme():
    # joint a: q = 1.5 - 2 (t - 2)^2 on [0, 3] peaks over its limit at t = 2 (0.5 over);
    # joint b: q = -2.25 + (t - 1)^2 dips under its limit first, at t = 1 (0.25 under), although
    # a's excess is larger; both ends of both joints are inside
    c = np.array([[-6.5, -1.25], [8.0, -2.0], [-2.0, 1.0]])         # ascending powers of t
    traj = Trajectory.from_power_coeffs([0.0, 3.0], c)
    tt = np.linspace(0, 3, 30001)
    q = traj.position(tt)
    lim = np.array([[-7.0, 1.0], [-2.0, 2.0]])
    assert q[:, 0].max() > 1.0 and q[:, 1].min() < -2.0                # dense samples agree
    assert np.all((q[[0, -1]] > lim[:, 0]) & (q[[0, -1]] < lim[:, 1]))  # both ends inside
    t_first, q_first, j = trajectory_position_violation(traj, lim)
    assert j == 1
    assert t_first == pytest.approx(1.0, abs=1e-12)
    assert q_first == pytest.approx(-2.25, abs=1e-12)
    assert trajectory_position_violation(traj, [[-7.0, 1.5], [-2.25, 2.0]], tol=1e-9) is None
    assert trajectory_position_violation(traj, [[-7.0, 1.5], [-2.25 + 1e-8, 2.0]], tol=1e-9)[2] == 1


def test_far_from_the_limits_passes_the_screen(monkeypatch):
    # the coefficient bound settles it: the exact extremes are not searched
    import trajectory_planner.limits as limits_module

    def no_root_finding(traj):
        raise AssertionError('position_extremes called although the screen settles it')
    monkeypatch.setattr(limits_module, 'position_extremes', no_root_finding)
    traj = Trajectory.from_power_coeffs([0.0, 1.0], [[0.1], [0.2], [-0.3]])
    assert trajectory_position_violation(traj, [[-1.0, 1.0]]) is None
    with pytest.raises(AssertionError, match='position_extremes called'):
        trajectory_position_violation(traj, [[-1.0, 0.15]])     # near the limit: searched
