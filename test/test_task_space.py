"""Task-space paths, time laws on the path parameter, and their mapping to joint space."""
import math
import os

import numpy as np
import pytest

from trajectory_planner import task_space as ts
from trajectory_planner.errors import InfeasibleError, PlanningError, SpecError
from trajectory_planner.kinematics import load_robot
from trajectory_planner.limits import check_limits
from trajectory_planner.peaks import position_extremes

Q_START = np.array([0.0, 1.2, 0.3])
CENTER = [0.55, -0.48, 0.0]          # reachable circle through FK(Q_START) for lab_3dof
LAB_V, LAB_A = 2 * np.pi / 5, 2 * np.pi / 25


def _ik_lab(x, y, phi, elbow):
    """Closed-form IK of lab_3dof (L = 0.5, 0.4, 0.2; x = L1 c1 + L2 c(1-2) + L3 c(1-2-3),
    phi = q1 - q2 - q3): wrist w = EE - L3 e(phi) = e(q1) (L1 + L2 e(-q2)); elbow = sign q2."""
    wx, wy = x - 0.2 * np.cos(phi), y - 0.2 * np.sin(phi)
    c2 = (wx * wx + wy * wy - 0.25 - 0.16) / (2 * 0.5 * 0.4)
    q2 = elbow * np.arccos(np.clip(c2, -1, 1))
    q1 = np.arctan2(wy, wx) - np.angle(0.5 + 0.4 * np.exp(-1j * q2))
    return np.array([q1, q2, q1 - q2 - phi])


@pytest.fixture(scope='module')
def robot():
    return load_robot('lab_3dof')


@pytest.fixture(scope='module')
def p_start(robot):
    return robot.fk(Q_START)[:3, 3]


@pytest.fixture(scope='module')
def lab_plan(robot, p_start):
    circ = ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=3)
    return ts.plan_path(robot, Q_START, circ, time_law='lspb', path_velocity=LAB_V,
                        path_acceleration=LAB_A, rate=100)


# -- path geometry ------------------------------------------------------------------------------
def _fd_check(path, s):
    h = 1e-5
    p, dp, ddp = path.evaluate(s)
    pp, pm = path.position(s + h), path.position(s - h)
    assert np.allclose((pp - pm) / (2 * h), dp, atol=1e-8)
    assert np.allclose((pp - 2 * p + pm) / h ** 2, ddp, atol=2e-4)


def test_line_points_on_segment():
    p0, p1 = np.array([0.1, -0.2, 0.3]), np.array([0.7, 0.4, -0.1])
    line = ts.LinePath(p0, p1)
    assert line.length == pytest.approx(np.linalg.norm(p1 - p0), abs=1e-15)
    s = np.linspace(0, line.length, 101)
    p = line.position(s)
    # collinear with p0-p1 and at distance s from p0
    cross = np.cross(p - p0, p1 - p0)
    assert np.abs(cross).max() < 1e-9
    assert np.abs(np.linalg.norm(p - p0, axis=1) - s).max() < 1e-9
    assert np.abs(p[-1] - p1).max() < 1e-12
    _fd_check(line, s[1:-1])


def test_circle_points_radius_plane_and_angle():
    c, n = np.array([0.2, 0.1, 0.3]), np.array([1.0, 1.0, 1.0]) / np.sqrt(3)
    u = np.array([1.0, -1.0, 0.0]) / np.sqrt(2)
    start = c + 0.25 * u
    circ = ts.CirclePath(c, n, start, turns=2.5)
    assert circ.length == pytest.approx(5 * np.pi)
    s = np.linspace(0, circ.length, 1001)
    p = circ.position(s)
    d = p - c
    assert np.abs(np.linalg.norm(d, axis=1) - 0.25).max() < 1e-9
    assert np.abs(d @ n).max() < 1e-9
    # the angle swept counter-clockwise about n (right-hand rule), measured independently
    v = np.cross(n, u)
    ang = np.unwrap(np.arctan2(d @ v, d @ u))
    assert np.abs(ang - s).max() < 1e-9
    assert np.abs(p[0] - start).max() < 1e-12
    _fd_check(circ, s[1:-1])
    # negative angle: clockwise
    cw = ts.CirclePath(c, n, start, angle=-np.pi / 2)
    assert np.allclose(cw.end, c - 0.25 * v, atol=1e-12)


def test_circle_radius_must_match_start(p_start):
    r = np.linalg.norm(p_start - np.array(CENTER))
    ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=1, radius=r)
    with pytest.raises(SpecError, match='radius'):
        ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=1, radius=r + 0.01)
    with pytest.raises(SpecError, match='off the circle plane'):
        ts.CirclePath(CENTER, [1, 0, 0], p_start, turns=1)


def test_sinusoid_path_is_the_lecture_example():
    # x = 5 0.5 (1 - cos(pi t)), y = 10 0.5 (1 - cos(pi t)), 0 <= t <= 1 with the linear law
    path = ts.SinusoidPath([0, 0, 0], [5, 10, 0])
    law = ts.make_time_law('linear', path.length, duration=1.0)
    t = np.linspace(0, 1, 201)
    p = path.position(law.position(t)[:, 0])
    assert np.abs(p[:, 0] - 5 * 0.5 * (1 - np.cos(np.pi * t))).max() < 1e-9
    assert np.abs(p[:, 1] - 10 * 0.5 * (1 - np.cos(np.pi * t))).max() < 1e-9
    _fd_check(ts.SinusoidPath([0.1, 0, 0], [0.2, -0.1, 0.05], [1, 2, 3]),
              np.linspace(0.01, 0.99, 50))


def test_cubic_path_lecture_example():
    # Solved by hand: y(0) = 0, y'(0) = -1 -> c0 = 0, c1 = -1; y(1) = 2, y'(1) = -2 ->
    # c2 + c3 = 3, 2 c2 + 3 c3 = -1 -> c3 = -7, c2 = 10.
    assert np.allclose(ts.cubic_path_coefficients(0, 0, 1, 2, -1, -2), [0, -1, 10, -7],
                       atol=1e-12)
    path = ts.CubicPath(0, 0, 1, 2, -1, -2)
    s = np.linspace(0, path.length, 501)
    p, dp, _ = path.evaluate(s)
    x = p[:, 0]
    assert np.abs(p[:, 1] - (-x + 10 * x ** 2 - 7 * x ** 3)).max() < 1e-9
    assert np.allclose(p[[0, -1], :2], [[0, 0], [1, 2]], atol=1e-12)
    assert dp[0, 1] / dp[0, 0] == pytest.approx(-1, abs=1e-9)
    assert dp[-1, 1] / dp[-1, 0] == pytest.approx(-2, abs=1e-9)
    # s is the arc length: unit tangent and a dense polyline
    assert np.abs(np.linalg.norm(dp, axis=1) - 1).max() < 1e-12
    xx = np.linspace(0, 1, 200001)
    yy = -xx + 10 * xx ** 2 - 7 * xx ** 3
    assert path.length == pytest.approx(np.hypot(np.diff(xx), np.diff(yy)).sum(), rel=1e-9)
    _fd_check(path, s[1:-1])


def test_spline_path_through_points():
    P = np.array([[0, 0, 0], [0.1, 0.05, 0], [0.2, 0.0, 0.02], [0.25, -0.1, 0.0]])
    path = ts.SplinePath(P)
    assert np.abs(path.position(path.knots) - P).max() < 1e-12


# -- time laws ----------------------------------------------------------------------------------
@pytest.mark.parametrize('kind', ['cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal'])
def test_time_law_boundary_conditions_and_limits(kind):
    S, V, A = 2.0, 0.8, 1.5
    law = ts.make_time_law(kind, S, velocity=V, acceleration=A, t0=0.5)
    assert law.t0 == 0.5
    assert law.position(law.t0)[0] == pytest.approx(0.0, abs=1e-12)
    assert law.position(law.tf)[0] == pytest.approx(S, abs=1e-12)
    assert np.abs(law.velocity(np.array([law.t0, law.tf]))).max() < 1e-12
    t = np.linspace(law.t0, law.tf, 20001)
    assert np.abs(law.velocity(t)).max() <= V * (1 + 1e-9)
    assert np.abs(law.acceleration(t[1:-1])).max() <= A * (1 + 1e-6)
    if kind == 'quintic':
        assert np.abs(law.acceleration(np.array([law.t0, law.tf]))).max() < 1e-9


def test_shortest_durations_from_the_limits():
    S, V, A = 2.0, 0.8, 1.5
    # cubic: peak velocity 1.5 S/T, peak acceleration 6 S/T^2
    assert ts.make_time_law('cubic', S, velocity=V, acceleration=A).duration == \
        pytest.approx(max(1.5 * S / V, math.sqrt(6 * S / A)))
    # LSPB with V and a: tf = S/V + V/a
    assert ts.make_time_law('lspb', S, velocity=V, acceleration=A).duration == \
        pytest.approx(S / V + V / A)
    with pytest.raises(InfeasibleError, match='not reached'):
        ts.make_time_law('lspb', 0.1, velocity=V, acceleration=A)
    with pytest.raises(InfeasibleError, match='peaks'):
        ts.make_time_law('cubic', S, duration=1.0, velocity=V)


def test_lab_circle_switching_times_and_total_angle():
    # derived by hand: tb = (2pi/5)/(2pi/25) = 5 s, blend angle a tb^2/2 = pi, cruise angle
    # 6pi - 2pi = 4pi at 2pi/5 rad/s = 10 s -> switches at 5 s and 15 s, end at 20 s.
    tb, tc, tf = ts.lspb_switch_times(6 * np.pi, LAB_V, LAB_A)
    assert (tb, tc, tf) == pytest.approx((5.0, 15.0, 20.0), abs=1e-12)
    law = ts.lab_circle_law()
    assert np.allclose(law.breakpoints, [0, 5, 15, 20], atol=1e-12)
    s = law.position(np.array([5.0, 15.0, 20.0]))[:, 0]
    assert np.allclose(s, [np.pi, 5 * np.pi, 6 * np.pi], atol=1e-12)
    assert law.position(20.0)[0] == pytest.approx(6 * np.pi, abs=1e-12)
    assert law.position(25.0)[0] == pytest.approx(6 * np.pi, abs=1e-12)     # stays at rest
    assert law.velocity(10.0)[0] == pytest.approx(LAB_V, abs=1e-12)
    assert law.acceleration(2.0)[0] == pytest.approx(LAB_A, abs=1e-12)
    assert law.acceleration(17.0)[0] == pytest.approx(-LAB_A, abs=1e-12)
    # the lab report's blend angle pi/5 and switch time 14 s are wrong
    assert abs(law.position(5.0)[0] - np.pi / 5) > 2.0
    assert abs(law.velocity(14.5)[0] - LAB_V) < 1e-12      # still cruising after 14 s


def test_time_optimal_line_is_the_trapezoid():
    line = ts.LinePath([0, 0, 0], [1.0, 0, 0])
    law = ts.time_optimal_law(line, 0.5, 1.0, grid=1000)
    assert law.duration == pytest.approx(1.0 / 0.5 + 0.5 / 1.0, rel=1e-6)
    assert law.position(law.tf)[0] == pytest.approx(1.0, abs=1e-12)


def test_time_optimal_circle_respects_cartesian_limits():
    circ = ts.CirclePath([0.5, 0, 0], [0, 0, 1], [0.7, 0, 0], turns=1)
    v, a = 0.3, 0.5
    law = ts.time_optimal_law(circ, v, a, grid=800)
    t = np.linspace(law.t0, law.tf, 40001)
    s = law.position(t)[:, 0]
    sd, sdd = law.velocity(t)[:, 0], law.acceleration(t)[:, 0]
    _, dp, ddp = circ.evaluate(s)
    speed = np.linalg.norm(dp * sd[:, None], axis=1)
    acc = np.linalg.norm(ddp * sd[:, None] ** 2 + dp * sdd[:, None], axis=1)
    assert speed.max() <= v * (1 + 1e-6)
    assert acc.max() <= a * (1 + 1e-3)
    # near time-optimal: cruising at the speed limit most of the way (r w = 0.3 m/s,
    # centripetal 0.45 m/s^2 < 0.5)
    assert law.duration < 1.35 * (2 * np.pi * 0.2 / v)


def test_quintic_hermite_matches_end_conditions():
    rng = np.random.default_rng(3)
    t = np.array([0.0, 0.3, 1.0, 1.2])
    q, qd, qdd = rng.normal(size=(3, 4, 2))
    tr = ts.quintic_hermite(t, q, qd, qdd)
    pp = tr.curve
    h = np.diff(t)
    for order, ref in ((0, q), (1, qd), (2, qdd)):
        assert np.allclose(tr.evaluate(t, order), ref, atol=1e-9)
        # each segment's own polynomial at its right end (the left limit)
        d = pp.derivative(order) if order else pp
        c = d.c                                       # (k+1, m, n) descending, local time
        left = sum(c[i] * h[:, None] ** (c.shape[0] - 1 - i) for i in range(c.shape[0]))
        assert np.allclose(left, ref[1:], atol=1e-9)


# -- joint mapping ------------------------------------------------------------------------------
def test_lab_circle_joint_mapping_on_path_and_within_limits(robot, lab_plan):
    plan = lab_plan
    assert plan.law.duration == pytest.approx(20.0, abs=1e-12)
    assert plan.slowdown == 1.0
    t = np.linspace(0, 20, 40001)
    ee = plan.ee_position(t)
    # on the circle (radius from the start point) and in the plane, also between IK samples
    r0 = np.linalg.norm(robot.fk(Q_START)[:3, 3] - np.array(CENTER))
    assert np.abs(np.linalg.norm(ee - CENTER, axis=1) - r0).max() < 1e-9
    assert np.abs(ee - plan.ee_desired(t)).max() < 1e-9
    # orientation phi held at its start value
    T = robot.fk_batch(plan.trajectory.position(t))
    phi = np.arctan2(T[:, 1, 0], T[:, 0, 0])
    assert np.abs(phi - phi[0]).max() < 1e-9
    # back at the start configuration after three circles, at rest
    assert np.allclose(plan.trajectory.position(20.0), Q_START, atol=1e-9)
    assert np.abs(plan.trajectory.velocity(20.0)).max() < 1e-9
    rep = check_limits(plan.trajectory, robot.limits.velocity, robot.limits.acceleration)
    assert rep.ok
    # the joint velocity matches finite differences of the positions (J^-1 xd is consistent)
    h = 1e-6
    tt = np.linspace(0.5, 19.5, 97)
    fd = (plan.trajectory.position(tt + h) - plan.trajectory.position(tt - h)) / (2 * h)
    assert np.abs(fd - plan.trajectory.velocity(tt)).max() < 1e-6
    # and the acceleration J^-1 (xdd - Jdot qd) matches differences of the velocity
    fa = (plan.trajectory.velocity(tt + h) - plan.trajectory.velocity(tt - h)) / (2 * h)
    assert np.abs(fa - plan.trajectory.acceleration(tt)).max() < 1e-5


def test_joint_limits_slow_the_law_down(robot, p_start):
    circ = ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=1)
    fast = ts.plan_path(robot, Q_START, circ, time_law='quintic', duration=0.8, rate=200)
    vmax, amax = robot.limits.velocity, robot.limits.acceleration
    assert fast.slowdown > 1.0
    assert fast.law.duration == pytest.approx(0.8 * fast.slowdown)
    assert fast.warnings and 'slowed down' in fast.warnings[0]
    rep = check_limits(fast.trajectory, vmax, amax)
    assert rep.ok and rep.ratio > 0.999          # tight: slowed no more than needed
    # the same path unlimited: peaks scale as 1/k and 1/k^2 of the slowed one
    free = ts.plan_path(robot, Q_START, circ, time_law='quintic', duration=0.8, rate=200,
                        vmax=1e9, amax=1e9)
    k = fast.slowdown
    rv = check_limits(free.trajectory, vmax, amax)
    assert max(np.max(rv.peak_velocity / vmax), np.sqrt(np.max(rv.peak_acceleration / amax))) \
        == pytest.approx(k, rel=1e-6)


def test_branch_continuity_along_a_long_path(robot, p_start):
    # ten circles: the elbow (sign of sin q2) never flips and consecutive samples stay close
    circ = ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=10)
    plan = ts.plan_path(robot, Q_START, circ, time_law='trapezoidal', path_velocity=1.5,
                        path_acceleration=1.0, rate=100)
    t = plan.trajectory.breakpoints
    q = plan.trajectory.position(t)
    assert np.all(np.sign(np.sin(q[:, 1])) == np.sign(np.sin(Q_START[1])))
    dq = np.abs(np.diff(q, axis=0)).max()
    assert dq <= robot.limits.velocity.max() * np.diff(t).max() * 1.001
    # the mirrored elbow: same EE pose and phi, other branch, stays in it
    x, y, phi = robot.task_pose(Q_START)
    q_other = _ik_lab(x, y, phi, -np.sign(Q_START[1]))
    assert np.allclose(robot.task_pose(q_other), [x, y, phi], atol=1e-12)
    plan2 = ts.plan_path(robot, q_other, circ, time_law='trapezoidal', path_velocity=1.5,
                         path_acceleration=1.0, rate=100)
    q2 = plan2.trajectory.position(plan2.trajectory.breakpoints)
    assert np.all(np.sign(np.sin(q2[:, 1])) == np.sign(np.sin(q_other[1])))
    assert np.abs(robot.fk_batch(q2)[:, :3, 3] - robot.fk_batch(q)[:, :3, 3]).max() < 1e-9


def test_unreachable_path_rejected_with_its_location(robot, p_start):
    # a line straight out of reach along +x; with phi held the wrist (EE - L3 (cos phi,
    # sin phi)) leaves the circle |w| = L1 + L2 = 0.9 at a point computed here independently
    goal = p_start + np.array([0.6, 0.0, 0.0])
    line = ts.LinePath(p_start, goal)
    with pytest.raises(PlanningError) as err:
        ts.plan_path(robot, Q_START, line, time_law='cubic', duration=3.0)
    msg = str(err.value)
    assert 'leaves the workspace' in msg and 'position [' in msg and 't = ' in msg
    phi = robot.task_pose(Q_START)[2]
    w0 = p_start[:2] - 0.2 * np.array([np.cos(phi), np.sin(phi)])
    # |w0 + s e_x| = 0.9 -> s = -w0x + sqrt(0.81 - w0y^2)
    s_exit = -w0[0] + np.sqrt(0.81 - w0[1] ** 2)
    s_reported = float(msg.split('s = ')[1].split()[0])
    assert s_reported == pytest.approx(s_exit, abs=0.01)


def test_example_circle_spec_is_out_of_reach(robot):
    # the example centre [0.6, 0.2, 0] with this arm: the circle leaves the workspace
    circ = ts.CirclePath([0.6, 0.2, 0.0], [0, 0, 1], robot.fk(Q_START)[:3, 3], turns=3)
    with pytest.raises(PlanningError, match=r'leaves the workspace at path parameter s = '):
        ts.plan_path(robot, Q_START, circ, time_law='lspb', path_velocity=1.2566,
                     path_acceleration=0.2513)


def test_singular_path_rejected_with_its_location(robot):
    # phi held at 0: the wrist (EE - L3 e_x) runs on a circle of radius 0.2 about (0.7, 0),
    # inside the reach disc |w| <= L1 + L2 = 0.9 and touching its edge at (0.9, 0) half-way round
    # (s = pi): reachable everywhere, but through the stretched-arm singularity
    q_a = _ik_lab(0.7, 0.0, 0.0, 1.0)
    start = robot.fk(q_a)[:3, 3]
    assert np.allclose(start, [0.7, 0, 0], atol=1e-12)
    circ = ts.CirclePath([0.9, 0, 0], [0, 0, 1], start, turns=1)
    with pytest.raises(PlanningError, match='singularity') as err:
        ts.plan_path(robot, q_a, circ, time_law='quintic', duration=4.0)
    msg = str(err.value)
    assert 'leaves the workspace' not in msg and 'position [' in msg
    s_reported = float(msg.split('s = ')[-1].split()[0])
    assert s_reported == pytest.approx(np.pi, abs=0.1)


def test_start_must_be_on_the_path(robot, p_start):
    line = ts.LinePath(p_start + [0.05, 0, 0], p_start + [0.1, 0, 0])
    with pytest.raises(PlanningError, match='does not start at the arm'):
        ts.plan_path(robot, Q_START, line, duration=1.0)


def test_time_optimal_with_joint_limits(robot, p_start):
    line = ts.LinePath(p_start, p_start + [-0.2, 0.25, 0])
    plan = ts.plan_path(robot, Q_START, line, time_law='time_optimal', cartesian_velocity=1.0,
                        cartesian_acceleration=5.0, rate=200)
    rep = check_limits(plan.trajectory, robot.limits.velocity, robot.limits.acceleration)
    assert rep.ok
    # time-optimal means bang-bang: at (almost) every instant some limit is (nearly) active --
    # a joint velocity or acceleration, the EE speed or the EE acceleration (dense sampling)
    tr = plan.trajectory
    t = np.linspace(tr.t0, tr.tf, 20001)
    _, v, a = plan.ee_desired_state(t)
    use = np.maximum.reduce([(np.abs(tr.velocity(t)) / robot.limits.velocity).max(axis=1),
                             (np.abs(tr.acceleration(t)) / robot.limits.acceleration).max(axis=1),
                             np.linalg.norm(v, axis=1) / 1.0, np.linalg.norm(a, axis=1) / 5.0])
    assert use.max() <= 1 + 1e-6
    assert np.mean(use >= 0.97) >= 0.98
    # faster than the best uniformly scaled quintic over the same line
    quint = ts.plan_path(robot, Q_START, line, time_law='quintic', duration=1.0,
                         fit_to_limits=True, rate=200)
    assert plan.law.duration < quint.law.duration


def test_ee_goal_and_ee_path_entry_points(robot, p_start):
    goal = p_start + [-0.1, 0.15, 0]
    plan = ts.plan_ee_goal(robot, Q_START, goal)
    assert np.allclose(plan.ee_position(plan.law.tf)[0], goal, atol=1e-9)
    assert check_limits(plan.trajectory, robot.limits.velocity, robot.limits.acceleration).ok
    pts = [p_start + [0.05, 0.05, 0], p_start + [0.0, 0.12, 0], p_start + [-0.08, 0.1, 0]]
    path_plan = ts.plan_ee_path(robot, Q_START, pts, duration=3.0)
    ee = path_plan.ee_position(path_plan.trajectory.breakpoints)
    for p in pts:
        assert np.linalg.norm(ee - p, axis=1).min() < 2e-3      # passes near each pose
    assert np.allclose(ee[-1], pts[-1], atol=1e-9)
    # slerp without a goal orientation is refused the same way by both entry points
    with pytest.raises(SpecError, match=r'goal\.orientation: orientation slerp needs'):
        ts.plan_ee_goal(robot, Q_START, goal, orientation='slerp')
    with pytest.raises(SpecError, match=r'poses\[2\]\.orientation: orientation slerp needs'):
        ts.plan_ee_path(robot, Q_START, pts, orientation='slerp', duration=3.0)


def test_ee_goal_full_pose_on_a_6_joint_arm():
    ur = load_robot('ur5e')
    q0 = np.array([0.3, -1.2, 1.5, -1.8, -1.5, 0.2])
    T0 = ur.fk(q0)
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ T0[:3, :3]
    G = np.eye(4)
    G[:3, :3], G[:3, 3] = R, T0[:3, 3] + [0.1, 0.05, -0.1]
    plan = ts.plan_ee_goal(ur, q0, G, duration=2.0)
    assert plan.task.orientation == 'slerp'
    assert np.abs(ur.fk(plan.trajectory.position(plan.law.tf)) - G).max() < 1e-9
    mid = ur.fk(plan.trajectory.position(1.0))
    # halfway in time of a symmetric law: halfway along the line and half the rotation
    assert np.allclose(mid[:3, 3], T0[:3, 3] + [0.05, 0.025, -0.05], atol=1e-9)
    ang = np.arccos(np.clip((np.trace(mid[:3, :3] @ T0[:3, :3].T) - 1) / 2, -1, 1))
    assert ang == pytest.approx(0.2, abs=1e-9)


# -- plan spec ----------------------------------------------------------------------------------
def test_plan_spec_circle_points_carry_ee_position():
    from trajectory_planner import spec
    result = spec.plan_spec({'robot': 'lab_3dof', 'profile': 'circle', 'center': CENTER,
                             'normal': [0, 0, 1], 'turns': 3, 'time_law': 'lspb',
                             'path_velocity': '2*pi/5', 'path_acceleration': '2*pi/25',
                             'start': {'positions': Q_START.tolist()}})
    out = spec.result_to_dict(result, np.array([0.0, 5.0, 20.0]))
    assert out['duration'] == pytest.approx(20.0)
    ee = np.array([p['ee_position'] for p in out['points']])
    p0 = np.array(out['points'][0]['ee_position'])
    assert np.allclose(ee[1], 2 * np.array(CENTER) - p0, atol=1e-9)   # antipode after pi
    assert np.allclose(ee[2], p0, atol=1e-9)


@pytest.mark.parametrize('change, field', [({'radius': 0.5}, 'radius'),
                                           ({'start': None}, 'start'),
                                           ({'time_law': 'bogus'}, 'time_law'),
                                           ({'centre': [0, 0, 0]}, 'centre')])
def test_plan_spec_circle_bad_fields(change, field):
    from trajectory_planner import spec
    s = {'robot': 'lab_3dof', 'profile': 'circle', 'center': CENTER, 'turns': 1,
         'time_law': 'lspb', 'path_velocity': 1.0, 'path_acceleration': 1.0,
         'start': {'positions': Q_START.tolist()}}
    s.update(change)
    if change.get('start', 1) is None:
        del s['start']
    with pytest.raises(SpecError) as err:
        spec.plan_spec(s)
    assert str(err.value).startswith(field)


def test_plan_spec_line_sinusoid_and_cubic(p_start):
    from trajectory_planner import spec
    base = {'robot': 'lab_3dof', 'start': {'positions': Q_START.tolist()}}
    r = spec.plan_spec(dict(base, profile='line', goal=(p_start + [-0.1, 0.1, 0]).tolist(),
                            time_law='quintic', duration=2.0))
    assert np.allclose(r.extra['ee_position'](np.array([2.0]))[0], p_start + [-0.1, 0.1, 0],
                       atol=1e-9)
    r = spec.plan_spec(dict(base, profile='sinusoid_path', amplitude=[-0.1, 0.15, 0],
                            duration=3.0))
    t = np.linspace(0, r.trajectory.tf, 7)
    ee = r.extra['ee_position'](t)
    assert np.allclose(ee[:, 1] - p_start[1], 0.15 * 0.5 * (1 - np.cos(np.pi * t / t[-1])),
                       atol=1e-9)
    r = spec.plan_spec(dict(base, profile='cubic_path', xf=p_start[0] - 0.15,
                            yf=p_start[1] + 0.1, slope0=0.5, slopef=-1.0, duration=3.0))
    ee = r.extra['ee_position'](np.linspace(0, r.trajectory.tf, 50))
    c = ts.cubic_path_coefficients(p_start[0], p_start[1], p_start[0] - 0.15, p_start[1] + 0.1,
                                   0.5, -1.0)
    assert np.abs(ee[:, 1] - np.polynomial.polynomial.polyval(ee[:, 0], c)).max() < 1e-9


def test_plan_spec_line_to_a_joint_goal_interpolates_phi(robot):
    from trajectory_planner import spec
    q_goal = np.array([0.2, 1.0, 0.1])
    r = spec.plan_spec({'robot': 'lab_3dof', 'profile': 'line',
                        'start': {'positions': Q_START.tolist()},
                        'goal': {'positions': q_goal.tolist()}, 'duration': 2.0})
    # the same EE pose (x, y, phi) as the goal configuration, reached on the same elbow
    assert np.allclose(robot.task_pose(r.trajectory.position(2.0)), robot.task_pose(q_goal),
                       atol=1e-9)
    t = np.linspace(0, 2, 21)
    T = robot.fk_batch(r.trajectory.position(t))
    phi = np.unwrap(np.arctan2(T[:, 1, 0], T[:, 0, 0]))
    p = T[:, :3, 3]
    # phi moves in proportion to the distance travelled along the line (same law)
    frac_p = np.linalg.norm(p - p[0], axis=1) / np.linalg.norm(p[-1] - p[0])
    frac_phi = (phi - phi[0]) / (phi[-1] - phi[0])
    assert np.allclose(frac_p, frac_phi, atol=1e-9)


def test_free_orientation_redundant_mapping(robot, p_start):
    # orientation free: 3 joints for (x, y); the joint trajectory is a C2 spline through the IK
    # samples, so positions and velocities agree and the EE stays on the circle
    circ = ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=1)
    plan = ts.plan_path(robot, Q_START, circ, time_law='quintic', duration=6.0,
                        orientation='free', rate=200)
    assert plan.task.orientation == 'free'
    t = np.linspace(0, plan.law.tf, 20001)
    assert np.abs(plan.ee_position(t) - plan.ee_desired(t)).max() < 1e-7
    h = 1e-6
    tt = np.linspace(0.5, 5.5, 41)
    fd = (plan.trajectory.position(tt + h) - plan.trajectory.position(tt - h)) / (2 * h)
    assert np.abs(fd - plan.trajectory.velocity(tt)).max() < 1e-6
    # and the acceleration J^-1 (xdd - Jdot qd) matches differences of the velocity
    fa = (plan.trajectory.velocity(tt + h) - plan.trajectory.velocity(tt - h)) / (2 * h)
    assert np.abs(fa - plan.trajectory.acceleration(tt)).max() < 1e-5
    assert check_limits(plan.trajectory, robot.limits.velocity, robot.limits.acceleration).ok


def test_planar_arm_refuses_a_tilted_circle(robot, p_start):
    n = np.array([0.0, 0.3, 1.0])
    c = p_start - 0.1 * np.cross(n / np.linalg.norm(n), [1.0, 0.0, 0.0])
    circ = ts.CirclePath(c, n, p_start, turns=1)
    with pytest.raises(PlanningError, match='leaves the plane z = 0'):
        ts.plan_path(robot, Q_START, circ, duration=5.0)


def test_arc_through_three_points():
    c = np.array([0.3, -0.2, 0.5])
    n = np.array([0.0, 0.6, 0.8])
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(n, e1)
    r = 0.15
    pts = [c + r * (np.cos(a) * e1 + np.sin(a) * e2) for a in (0.0, 1.0, 2.5)]
    arc = ts.CirclePath.through(*pts)
    assert np.allclose(arc.center, c, atol=1e-12) and np.allclose(arc.normal, n, atol=1e-12)
    assert arc.length == pytest.approx(2.5, abs=1e-12)
    assert np.allclose(arc.position(1.0)[0], pts[1], atol=1e-12)
    assert np.allclose(arc.end, pts[2], atol=1e-12)
    with pytest.raises(SpecError, match='collinear'):
        ts.CirclePath.through([0, 0, 0], [1, 1, 1], [2, 2, 2])


def test_plan_spec_arc_through_via_and_goal(p_start):
    from trajectory_planner import spec
    via, goal = p_start + [-0.05, 0.08, 0], p_start + [-0.15, 0.1, 0]
    r = spec.plan_spec({'robot': 'lab_3dof', 'profile': 'circle', 'via': via.tolist(),
                        'goal': goal.tolist(), 'time_law': 'quintic', 'duration': 3.0,
                        'start': {'positions': Q_START.tolist()}})
    ee = r.extra['ee_position'](np.linspace(0, 3, 3001))
    assert np.allclose(ee[-1], goal, atol=1e-9)
    assert np.linalg.norm(ee - via, axis=1).min() < 1e-4
    with pytest.raises(SpecError, match='^center'):
        spec.plan_spec({'robot': 'lab_3dof', 'profile': 'circle', 'via': via.tolist(),
                        'goal': goal.tolist(), 'center': [0, 0, 0], 'duration': 3.0,
                        'start': {'positions': Q_START.tolist()}})


def test_position_limit_crossed_between_ik_samples_is_refused(robot, p_start, tmp_path):
    """A joint peak between the 10 Hz IK samples: a limit between the sampled maximum and the
    dense maximum must refuse the plan (exact per-segment extrema, not the samples)."""
    import yaml

    from trajectory_planner import kinematics
    from trajectory_planner.errors import LimitError
    circ = ts.CirclePath(CENTER, [0, 0, 1], p_start, turns=1)
    plan = ts.plan_path(robot, Q_START, circ, time_law='quintic', duration=8.0, rate=10)
    tr = plan.trajectory
    q = tr.position(np.linspace(tr.t0, tr.tf, 400001))[:, 1]
    q_samples = tr.position(tr.breakpoints)[:, 1].max()
    assert q.max() - q_samples > 1e-5                     # the peak lies between samples
    lim = 0.5 * (q.max() + q_samples)
    d = yaml.safe_load(open(os.path.join(kinematics.ROBOTS_DIR, 'lab_3dof.yaml')))
    d['joints'][1]['limits']['position'] = [-3.0, float(lim)]
    f = tmp_path / 'lab_tight.yaml'
    f.write_text(yaml.safe_dump(d))
    tight = load_robot(str(f))
    with pytest.raises(LimitError, match=r'position limits of joint2 .* at path parameter s = '
                                         r'.* rad, t = .* s, position \['):
        ts.plan_path(tight, Q_START, circ, time_law='quintic', duration=8.0, rate=10)
    # the exact extremes bracket the dense samples and are reached at the reported times
    lo, tlo, hi, thi = position_extremes(tr)
    assert hi[:, 1].max() >= q.max() - 1e-15 and hi[:, 1].max() - q.max() < 1e-9
    i = int(np.argmax(hi[:, 1]))
    assert tr.position(thi[i, 1])[1] == pytest.approx(hi[i, 1], abs=1e-15)


def test_time_optimal_on_the_sinusoid_path_plans_within_the_cartesian_limits():
    """p'(0) = p'(1) = 0 on sinusoid_path: the end effector is at rest at the ends whatever
    sd is; the time-optimal law must plan (no injected duration) and keep the limits."""
    from trajectory_planner import spec
    vc, ac = 0.2, 0.5
    res = spec.plan_spec({'robot': 'lab_3dof', 'profile': 'sinusoid_path',
                          'start': {'positions': Q_START.tolist()},
                          'amplitude': [-0.1, 0.15, 0], 'time_law': 'time_optimal',
                          'cartesian_velocity': vc, 'cartesian_acceleration': ac,
                          'ik_rate': 200})
    tr = res.trajectory
    assert tr.duration != pytest.approx(1.0, abs=1e-3)
    t = np.linspace(tr.t0, tr.tf, 100001)
    dt = t[1] - t[0]
    ee = res.extra['ee_position'](t)
    v = np.linalg.norm(np.diff(ee, axis=0), axis=1) / dt
    a = np.linalg.norm(np.diff(ee, 2, axis=0), axis=1) / dt ** 2
    assert v.max() <= vc * (1 + 1e-5) and a.max() <= ac * (1 + 1e-3)
    assert v.max() >= 0.999 * vc and a.max() >= 0.98 * ac        # limits actually used
    # the lower bound L / vc (arc length of the half cosine: |A| (2/pi) ... = |A| exactly)
    L = np.hypot(0.1, 0.15)
    assert L / vc < tr.duration < 1.5 * (L / vc + vc / ac)
    assert np.allclose(tr.velocity(np.array([tr.t0, tr.tf])), 0, atol=1e-12)


_LINE_SPEC = {'robot': 'lab_3dof', 'profile': 'line', 'start': {'positions': Q_START.tolist()},
              'goal': [0.5, -0.3, 0]}


@pytest.mark.parametrize('extra, field', [
    ({'time_law': 'linear', 'duration': 2, 'path_acceleration': 0.001}, 'path_acceleration'),
    ({'time_law': 'quintic', 'duration': 2, 'cartesian_acceleration': 0.001},
     'cartesian_acceleration'),
    ({'time_law': 'lspb', 'path_velocity': 0.1, 'path_acceleration': 0.1,
      'cartesian_velocity': 0.05}, 'cartesian_velocity'),
])
def test_timing_fields_the_law_does_not_use_are_refused(extra, field):
    from trajectory_planner import spec
    with pytest.raises(SpecError, match=f'^{field}: only used by|^{field}: not used by'):
        spec.plan_spec(dict(_LINE_SPEC, **extra))


@pytest.mark.parametrize('extra', [{'path_velocity': 0.01, 'path_acceleration': 0.05},
                                   {'path_velocity': 0.01, 'cartesian_velocity': 0.5,
                                    'cartesian_acceleration': 1.0}])
def test_time_optimal_honours_path_velocity(extra):
    """s is the arc length on a line: path_velocity 0.01 caps the EE speed at 0.01 m/s."""
    from trajectory_planner import spec
    res = spec.plan_spec(dict(_LINE_SPEC, time_law='time_optimal', **extra))
    tr = res.trajectory
    t = np.linspace(tr.t0, tr.tf, 20001)
    ee = res.extra['ee_position'](t)
    v = np.linalg.norm(np.diff(ee, axis=0), axis=1) / np.diff(t)
    assert v.max() <= 0.01 * (1 + 1e-4) and v.max() > 0.0099
    L = np.linalg.norm(np.array([0.5, -0.3]) - ee[0, :2])
    assert tr.duration >= L / 0.01


def test_linear_law_only_on_paths_at_rest_at_both_ends(robot, p_start):
    """sinusoid_path's default law is linear: with 1 half period p'(0) = p'(1) = 0 (rest),
    with 1.5 the path ends at full speed (sin(1.5 pi) != 0): refused, and so is a line."""
    from trajectory_planner import spec
    base = {'robot': 'lab_3dof', 'profile': 'sinusoid_path',
            'start': {'positions': Q_START.tolist()}, 'amplitude': [-0.05, 0.075, 0]}
    res = spec.plan_spec(dict(base, duration=4.0))
    v = res.trajectory.velocity(np.array([res.trajectory.t0, res.trajectory.tf]))
    assert np.allclose(v, 0, atol=1e-12)
    with pytest.raises(SpecError, match=r'^time_law: linear: the path is not at rest at its end'):
        spec.plan_spec(dict(base, duration=4.0, half_periods=1.5))
    with pytest.raises(SpecError, match=r'^time_law: linear: the path is not at rest at its '
                                        r'start'):
        ts.plan_path(robot, Q_START, ts.LinePath(p_start, p_start + [0.05, 0, 0]),
                     time_law='linear', duration=2.0)


def test_circle_with_only_turns_is_fitted_to_the_joint_limits(robot):
    """No timing field: an LSPB (blends of a third) scaled until the first joint limit."""
    from trajectory_planner import spec
    res = spec.plan_spec({'robot': 'lab_3dof', 'profile': 'circle', 'center': CENTER,
                          'turns': 2, 'start': {'positions': Q_START.tolist()}})
    tr = res.trajectory
    t = np.linspace(tr.t0, tr.tf, 200001)
    qd, qdd = tr.velocity(t), tr.acceleration(t)
    lim = robot.limits
    ratio = max((np.abs(qd).max(axis=0) / lim.velocity).max(),
                (np.abs(qdd).max(axis=0) / lim.acceleration).max())
    assert ratio == pytest.approx(1.0, abs=2e-3)               # one joint at its limit
    ee = res.extra['ee_position'](t)
    ang = np.unwrap(np.arctan2(ee[:, 1] - CENTER[1], ee[:, 0] - CENTER[0]))
    assert ang[-1] - ang[0] == pytest.approx(4 * np.pi, abs=1e-8)
    sw = res.info['switch_times']
    assert np.allclose(np.diff(sw), tr.duration / 3, rtol=1e-9)   # blend, cruise, blend


def test_time_optimal_failure_says_path_parameter_time_and_position(robot, p_start):
    """Under joint limits only, the time-optimal law needs the whole path: the error still
    gives the time, that of the time-optimal law reaching the last reachable point."""
    line = ts.LinePath(p_start, p_start + np.array([0.6, 0.0, 0.0]))
    with pytest.raises(PlanningError) as err:
        ts.plan_path(robot, Q_START, line, time_law='time_optimal')
    msg = str(err.value)
    assert 'leaves the workspace' in msg and 'position [' in msg
    s_rep = float(msg.split('s = ')[1].split()[0])
    t_rep = float(msg.split('t = ')[1].split()[0])
    # the EE cannot be faster than the joint speeds allow: |xd| <= sum_j |J_j| vmax_j
    # <= (0.5 + 0.4 + 0.2 + 0.4 + 0.2 + 0.2) * 2 m/s along the path, so t >= s / 3.8
    assert s_rep / 3.8 < t_rep < 20.0


def test_messages_say_what_happened(robot, p_start):
    """No invented nominal law in the fitted-timing note; a path dipping into the inner hole
    of the workspace is 'leaves the workspace', not a singularity; goal == start named."""
    from trajectory_planner import spec
    res = spec.plan_spec(dict(_LINE_SPEC))                       # no timing at all
    assert not any('slowed down' in w for w in res.warnings)
    note = [w for w in res.warnings if 'fitted to the joint limits' in w]
    assert note and f'duration {res.trajectory.duration:.6g} s' in note[0]
    # wrist circle |w| >= |L1 - L2| = 0.1 is the inner boundary (phi held): a spline whose wrist
    # passes at 0.09999 from the base dips 7e-6 m inside it
    phi = robot.task_pose(Q_START)[2]
    e = np.array([np.cos(phi), np.sin(phi)])
    w0 = p_start[:2] - 0.2 * e
    u = w0 / np.linalg.norm(w0)
    tang = np.array([-u[1], u[0]])
    wt = 0.10001 * u
    pts = [np.append(w + 0.2 * e, 0.0) for w in (w0, wt - 0.05 * tang, wt, wt + 0.05 * tang)]
    path = ts.SplinePath(pts)
    s = np.linspace(0, path.length, 200001)
    assert np.linalg.norm(path.position(s)[:, :2] - 0.2 * e, axis=1).min() < 0.1
    with pytest.raises(PlanningError, match='leaves the workspace at path parameter s = .*, t = '):
        ts.plan_path(robot, Q_START, path, time_law='quintic', duration=3.0, rate=200)
    with pytest.raises(SpecError, match='^goal: coincides with the start EE position'):
        spec.plan_spec({'robot': 'lab_3dof', 'profile': 'circle', 'start':
                        {'positions': Q_START.tolist()}, 'via': (p_start + [0.05, 0.05, 0])
                        .tolist(), 'goal': p_start.tolist()})


def test_low_ik_rate_is_raised_until_the_path_holds(robot, p_start):
    """At 2 IK samples/s the quintic segments bow 1.8e-5 m off the line: the rate is raised
    (reported) until the dense deviation is within path_tol."""
    line = ts.LinePath(p_start, [0.5, -0.3, 0.0])
    plan = ts.plan_path(robot, Q_START, line, time_law='quintic', duration=2.0, rate=2)
    assert any('ik_rate 2/s raised to' in w for w in plan.warnings)
    t = np.linspace(plan.law.t0, plan.law.tf, 100001)
    dev = np.abs(plan.ee_position(t) - plan.ee_desired(t)).max()
    assert dev <= 1e-6 and plan.info['ik_rate'] > 2
    strict = ts.plan_path(robot, Q_START, line, time_law='quintic', duration=2.0, rate=2,
                          path_tol=1e-9)
    dev = np.abs(strict.ee_position(t) - strict.ee_desired(t)).max()
    assert dev <= 1e-9
    fine = ts.plan_path(robot, Q_START, line, time_law='quintic', duration=2.0, rate=100)
    assert fine.warnings == [] and fine.info['ik_rate'] == 100
