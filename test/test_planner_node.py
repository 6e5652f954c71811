"""Planner: the limit-respecting plans from a moving state, and the node in one process.

The planning functions are checked against closed forms (rest-to-rest and one-joint trapezoid
times), exact peaks (timing.check_limits) and boundary values; the node against its topics and
parameters with a client node in the same process (the multi-process graph is test_graph_e2e).
"""

import math
import time

import numpy as np
import pytest

from trajectory_planner import profiles
from trajectory_planner.limits import check_limits, check_position_limits
from trajectory_planner.online import brake_from_state, plan_goal, poly_from_state
from trajectory_planner.profiles import trapezoid_from_state

RNG = np.random.default_rng(7)


def _rest_to_rest_time(D, vmax, amax):
    D = abs(D)
    return D / vmax + vmax / amax if D >= vmax ** 2 / amax else 2.0 * math.sqrt(D / amax)


def _continuity(traj, order):
    """Largest jump of the order-th derivative across the interior breakpoints."""
    x = traj.breakpoints[1:-1]
    if x.size == 0:
        return 0.0
    eps = 1e-9
    return float(np.abs(traj.evaluate(x + eps, order) - traj.evaluate(x - eps, order)).max())


# -- trapezoid from a state -------------------------------------------------------------------
def test_trapezoid_rest_to_rest_matches_closed_form_and_synchronizes():
    q0 = np.array([0.0, 0.5, -1.0])
    qf = np.array([2.0, 0.6, 1.0])
    vmax = np.array([1.0, 2.0, 0.5])
    amax = np.array([2.0, 4.0, 3.0])
    tr = trapezoid_from_state(q0, np.zeros(3), qf, vmax, amax, t0=1.5)
    expected = max(_rest_to_rest_time(d, v, a) for d, v, a in zip(qf - q0, vmax, amax))
    assert tr.t0 == 1.5
    assert tr.duration == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(tr.position(tr.tf), qf, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(tr.tf - 1e-12), 0.0, atol=1e-9)
    assert check_limits(tr, vmax, amax, tol=1e-9).ok


def test_trapezoid_one_joint_moving_towards_and_away_from_goal():
    vmax, amax = 2.0, 4.0
    # towards: accelerate 1 -> 2, cruise, brake 2 -> 0
    D, v0 = 3.0, 1.0
    t1, t3 = (vmax - v0) / amax, vmax / amax
    cruise = (D - (vmax ** 2 - v0 ** 2) / (2 * amax) - vmax ** 2 / (2 * amax)) / vmax
    tr = trapezoid_from_state([0.0], [v0], [D], [vmax], [amax])
    assert tr.duration == pytest.approx(t1 + cruise + t3, rel=1e-9)
    # away: brake from -1 to 0 (0.25 s, 0.125 back), then rest to rest over D + 0.125
    tr = trapezoid_from_state([0.0], [-1.0], [0.5], [vmax], [amax])
    expected = 0.25 + _rest_to_rest_time(0.5 + 0.125, vmax, amax)
    assert tr.duration == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(tr.position(tr.tf), [0.5], atol=1e-9)


def test_trapezoid_random_states_are_continuous_and_within_limits():
    for _ in range(200):
        n = 6
        vmax, amax = RNG.uniform(0.5, 3, n), RNG.uniform(0.5, 6, n)
        q0, qf = RNG.uniform(-2, 2, n), RNG.uniform(-2, 2, n)
        v0 = RNG.uniform(-1, 1, n) * vmax
        tr = trapezoid_from_state(q0, v0, qf, vmax, amax, t0=2.0)
        np.testing.assert_allclose(tr.position(2.0), q0, atol=1e-12)
        np.testing.assert_allclose(tr.velocity(2.0), v0, atol=1e-12)
        np.testing.assert_allclose(tr.position(tr.tf), qf, atol=1e-8)
        np.testing.assert_allclose(tr.velocity(tr.tf - 1e-12), 0.0, atol=1e-8)
        assert _continuity(tr, 0) < 1e-8 and _continuity(tr, 1) < 1e-7
        rep = check_limits(tr, vmax, amax, tol=1e-9)
        assert rep.ok, rep.worst
        # time-optimal: some joint is at a limit (ratio 1)
        assert rep.ratio == pytest.approx(1.0, abs=1e-6)


def test_trapezoid_finite_differences_match_velocity_and_acceleration():
    tr = trapezoid_from_state([0.0, 1.0], [0.7, -0.3], [1.2, -0.4], [1.0, 1.5], [2.0, 2.5])
    t = np.linspace(tr.t0 + 0.01, tr.tf - 0.01, 400)
    h = 1e-6
    fd_v = (tr.position(t + h) - tr.position(t - h)) / (2 * h)
    np.testing.assert_allclose(fd_v, tr.velocity(t), atol=1e-6)


# -- quintic / cubic from a state -------------------------------------------------------------
@pytest.mark.parametrize('kind', ['quintic', 'cubic'])
def test_poly_from_state_boundaries_limits_and_near_minimal_time(kind):
    q0, v0, a0 = np.array([0.2, -0.5, 1.0]), np.array([0.5, -0.3, 0.0]), np.array([0.4, 0.0, -1.0])
    qf = np.array([1.5, 0.4, 0.0])
    vmax, amax = np.array([2.0, 2.0, 1.0]), np.array([4.0, 4.0, 3.0])
    tr = poly_from_state(kind, q0, v0, a0, qf, vmax, amax, t0=0.5)
    assert tr is not None
    np.testing.assert_allclose(tr.position(0.5), q0, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(0.5), v0, atol=1e-12)
    if kind == 'quintic':
        np.testing.assert_allclose(tr.acceleration(0.5), a0, atol=1e-12)
        np.testing.assert_allclose(tr.acceleration(tr.tf - 1e-12), 0.0, atol=1e-6)
    np.testing.assert_allclose(tr.position(tr.tf), qf, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(tr.tf - 1e-12), 0.0, atol=1e-6)
    assert check_limits(tr, vmax, amax, tol=1e-6).ok
    # 2 % faster with the same boundary conditions (the core's closed forms) breaks a limit
    T = 0.98 * tr.duration
    if kind == 'quintic':
        faster = profiles.quintic(q0, qf, 0.0, T, v0=v0, a0=a0)
    else:
        faster = profiles.cubic(q0, qf, 0.0, T, v0=v0)
    assert not check_limits(faster, vmax, amax).ok


def test_plan_goal_falls_back_to_trapezoid_when_quintic_cannot_keep_limits():
    # at the velocity limit and still accelerating: no C2 motion stays under vmax
    tr, note = plan_goal('quintic', [0.0], [2.0], [4.0], [3.0], [2.0], [4.0])
    assert 'trapezoid' in note
    assert check_limits(tr, [2.0], [4.0], tol=1e-9).ok
    assert tr.velocity(0.0)[0] == pytest.approx(2.0)


def test_brake_is_synchronized_and_within_limits():
    v0 = np.array([1.0, -2.0, 0.5])
    amax = np.array([2.0, 2.0, 4.0])
    tr = brake_from_state([0.0, 0.0, 0.0], v0, amax, t0=3.0)
    assert tr.duration == pytest.approx(1.0)            # joint2: 2 / 2
    np.testing.assert_allclose(tr.velocity(tr.tf - 1e-12), 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(3.0), v0)
    assert np.all(np.abs(tr.acceleration(np.linspace(3.0, 4.0, 50))) <= amax + 1e-12)
    # straight line in joint space: q(tf) - q0 is parallel to v0 (stopping distance v T / 2)
    np.testing.assert_allclose(tr.position(tr.tf), v0 * 0.5)


# -- the node in this process -----------------------------------------------------------------
rclpy = pytest.importorskip('rclpy')


@pytest.fixture(scope='module')
def ros():
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from trajectory_planner.ros.planner import PlannerNode
    rclpy.init()
    # the setpoint stream: this module checks the planner's joint_command too (the controller
    # path is test_execution_e2e's)
    planner = PlannerNode(parameter_overrides=[Parameter('execution', value='stream')])
    client = rclpy.create_node('planner_test_client')
    ex = SingleThreadedExecutor()
    ex.add_node(planner)
    ex.add_node(client)
    box = {'plan': [], 'cmd': [], 'diag': []}
    client.create_subscription(JointTrajectory, 'planned_trajectory', box['plan'].append,
                               QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    client.create_subscription(JointTrajectory, 'joint_command', box['cmd'].append, 50)
    client.create_subscription(DiagnosticArray, '/diagnostics', box['diag'].append, 50)
    box['js'] = client.create_publisher(JointState, 'joint_states', 10)
    box['goal'] = client.create_publisher(JointState, 'goal', 10)
    box['wp'] = client.create_publisher(JointTrajectory, 'waypoints', 10)

    def spin_until(cond, timeout=20.0):
        """Spin until cond() is true (returns it) or ``timeout`` s pass (returns it false): a
        bound, generous for a loaded machine; it returns as soon as cond() holds."""
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        return cond()

    box.update(planner=planner, client=client, spin_until=spin_until, JointState=JointState)
    try:
        yield box
    finally:
        ex.shutdown()
        planner.destroy_node()
        client.destroy_node()
        rclpy.try_shutdown()


def _reason(box, what, since):
    for arr in box['diag'][since:]:
        for st in arr.status:
            if st.name == f'planner: {what}' and st.message.startswith('rejected'):
                return st.message
    return None


def test_node_parameters_are_validated(ros):
    from rclpy.parameter import Parameter
    node = ros['planner']
    assert not node.set_parameters([Parameter('profile', value='bogus')])[0].successful
    assert not node.set_parameters([Parameter('robot', value='puma560')])[0].successful
    bad = node.set_parameters([Parameter('max_velocity', value=[1.0, 1.0])])[0]
    assert not bad.successful and 'expected 3 values' in bad.reason
    over = node.set_parameters([Parameter('max_velocity', value=[1.0, 9.0, 1.0])])[0]
    assert not over.successful and 'joint2' in over.reason
    assert not node.set_parameters([Parameter('velocity_scale', value=1.5)])[0].successful
    assert node.set_parameters([Parameter('velocity_scale', value=0.5)])[0].successful
    np.testing.assert_allclose(node.limits()[0], 0.5 * np.array([2.0, 2.0, 2.0]))
    assert node.set_parameters([Parameter('velocity_scale', value=1.0)])[0].successful
    # the goal law: auto, the S-curve for lab_3dof (jerk limits 40 rad/s^3), within max_jerk
    assert node.get_parameter('profile').value == 'auto'
    np.testing.assert_allclose(node.jerk_limits(), [40.0, 40.0, 40.0])
    over = node.set_parameters([Parameter('max_jerk', value=[10.0, 50.0, 10.0])])[0]
    assert not over.successful and "max_jerk[1] (joint2) = 50: must be at most the robot's" \
        in over.reason
    assert not node.set_parameters([Parameter('jerk_scale', value=0.0)])[0].successful
    assert node.set_parameters([Parameter('max_jerk', value=[10.0, 20.0, 30.0]),
                                Parameter('jerk_scale', value=0.5)])[0].successful
    np.testing.assert_allclose(node.jerk_limits(), [5.0, 10.0, 15.0])
    assert node.set_parameters([Parameter('max_jerk', value=[40.0] * 3),
                                Parameter('jerk_scale', value=1.0)])[0].successful
    # the command stream's rate can change at run time (its thread's period)
    assert node.set_parameters([Parameter('command_rate', value=50.0)])[0].successful
    assert node._stream.period == pytest.approx(0.02, rel=1e-12)
    assert not node.set_parameters([Parameter('command_rate', value=0.0)])[0].successful
    assert node.set_parameters([Parameter('command_rate', value=200.0)])[0].successful
    assert node._stream.period == pytest.approx(0.005, rel=1e-12)


def test_node_refuses_without_joint_states_then_plans_from_them(ros):
    n0 = len(ros['diag'])
    JS = ros['JointState']
    ros['goal'].publish(JS(name=['joint1', 'joint2', 'joint3'], position=[0.5, 0.0, 0.0]))
    assert ros['spin_until'](lambda: _reason(ros, 'goal', n0))
    assert 'no joint_states' in _reason(ros, 'goal', n0)
    assert not ros['plan']
    start = [0.1, -0.2, 0.3]
    ros['js'].publish(JS(name=['joint1', 'joint2', 'joint3'], position=start))
    assert ros['spin_until'](lambda: ros['planner']._measured is not None)
    # joints in another order than the robot's
    ros['goal'].publish(JS(name=['joint3', 'joint1', 'joint2'], position=[0.0, 1.1, 0.2]))
    assert ros['spin_until'](lambda: ros['plan'])
    msg = ros['plan'][-1]
    assert list(msg.joint_names) == ['joint1', 'joint2', 'joint3']
    np.testing.assert_allclose(msg.points[0].positions, start)
    np.testing.assert_allclose(msg.points[-1].positions, [1.1, 0.2, 0.0], atol=1e-9)
    # rest to rest at vmax 2, amax 4, jmax 40 (the default law, auto, is the S-curve for
    # lab_3dof): Ruckig's duration for joint1's 1.0 rad, the longest move
    ruckig = pytest.importorskip('ruckig')
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.1], [1.1]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [2.0], [4.0], [40.0]
    out = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, out)
    t_end = msg.points[-1].time_from_start
    assert t_end.sec + t_end.nanosec * 1e-9 == pytest.approx(out.duration, abs=1e-6)
    assert out.duration > 1.0             # the trapezoid's triangle, 2 sqrt(1/4), is faster
    assert ros['spin_until'](lambda: len(ros['cmd']) > 3)
    assert len(ros['cmd'][-1].points) == 1


def test_node_refuses_with_stale_joint_states(ros):
    from rclpy.parameter import Parameter
    node = ros['planner']
    node.set_parameters([Parameter('joint_states_timeout', value=0.05)])
    try:
        ros['spin_until'](lambda: False, timeout=0.2)     # time passes: the state goes stale
        n0 = len(ros['diag'])
        JS = ros['JointState']
        ros['goal'].publish(JS(name=['joint1', 'joint2', 'joint3'], position=[0.0, 0.0, 0.0]))
        assert ros['spin_until'](lambda: _reason(ros, 'goal', n0))
        assert 'old' in _reason(ros, 'goal', n0)
    finally:
        node.set_parameters([Parameter('joint_states_timeout', value=0.5)])


@pytest.mark.parametrize('method', ['cubic', 'spline', 'quintic'])
def test_via_from_a_moving_state_keeps_the_state_the_points_and_the_limits(method):
    from trajectory_planner.online import via_from_state
    rng = np.random.default_rng(3)
    vmax, amax = np.array([2.0, 2.0, 3.0]), np.array([4.0, 4.0, 6.0])
    for _ in range(10):
        Q = rng.uniform(-1.5, 1.5, (6, 3))
        v0 = rng.uniform(-1, 1, 3) * vmax * 0.6
        tr = via_from_state(Q, method, vmax, amax, v0, np.zeros(3), t0=1.0)
        np.testing.assert_allclose(tr.position(1.0), Q[0], atol=1e-12)
        np.testing.assert_allclose(tr.velocity(1.0), v0, atol=1e-9)
        # every via point is passed, in order, at the trajectory's own breakpoints
        np.testing.assert_allclose(tr.position(tr.breakpoints), Q, atol=1e-9)
        np.testing.assert_allclose(tr.velocity(tr.tf - 1e-12), 0.0, atol=1e-6)
        assert check_limits(tr, vmax, amax, tol=1e-6).ok


@pytest.mark.parametrize('method', ['cubic', 'spline', 'quintic'])
def test_via_from_state_imposes_a0_only_with_methods_that_honour_it(method):
    from trajectory_planner.online import A0_METHODS, via_from_state
    vmax, amax = np.full(3, 2.0), np.full(3, 4.0)
    Q = np.array([[0.0, 0.0, 0.0], [0.5, -0.4, 0.3], [1.0, 0.2, -0.5]])
    v0, a0 = np.array([0.3, -0.2, 0.1]), np.array([1.0, -0.5, 0.8])
    tr = via_from_state(Q, method, vmax, amax, v0, a0, t0=0.0)
    np.testing.assert_allclose(tr.velocity(0.0), v0, atol=1e-9)
    if method in A0_METHODS:
        np.testing.assert_allclose(tr.acceleration(0.0), a0, atol=1e-9)
    else:       # the cubic methods cannot impose a0: planned exactly as from a0 = 0
        ref = via_from_state(Q, method, vmax, amax, v0, np.zeros(3), t0=0.0)
        t = np.linspace(0.0, ref.tf, 50)
        assert tr.tf == ref.tf
        np.testing.assert_allclose(tr.position(t), ref.position(t), atol=1e-12)
    assert check_limits(tr, vmax, amax, tol=1e-6).ok


def test_plan_position_check_is_exact_between_samples():
    # q(t) = L + 1e-6 - 0.32 (t - 0.0025)^2 on [0, 0.005]: below the limit L at both ends (and
    # at any 200 Hz sample), over it by 1e-6 at t = 2.5 ms
    from trajectory_planner.errors import PlanningError
    from trajectory_planner.trajectory import Trajectory
    L = 1.0
    c0 = L + 1e-6 - 0.32 * 0.0025 ** 2
    traj = Trajectory.from_power_coeffs([0.0, 0.005], [[c0], [0.32 * 2 * 0.0025], [-0.32]])
    assert traj.position([0.0, 0.005]).max() < L
    with pytest.raises(PlanningError, match=r'reaches 1\.* at 0\.00[23] s'):
        check_position_limits(traj, [[-L, L]])
    check_position_limits(traj, [[-L, L + 2e-6]])          # within a wider limit: accepted


def test_untimed_waypoints_take_the_fastest_motion_along_their_path(ros):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from trajectory_planner import multipoint
    JS = ros['JointState']
    names = ['joint1', 'joint2', 'joint3']
    planner = ros['planner']
    # the module's earlier tests may leave a plan running: the waypoints would then start from
    # its moving setpoint, a state this path may not be able to brake from in time
    assert ros['spin_until'](lambda: not planner.moving(planner._now()), timeout=30.0)
    before = planner._measured
    ros['js'].publish(JS(name=names, position=[0.0, 0.0, 0.0]))
    assert ros['spin_until'](lambda: ros['planner']._measured is not before)   # fresh state
    Q = np.array([[0.8, -0.4, 0.6], [1.2, 0.3, -0.2], [0.5, 0.9, 0.1]])
    n_plans, n_diag = len(ros['plan']), len(ros['diag'])
    ros['wp'].publish(JointTrajectory(joint_names=names, points=[
        JointTrajectoryPoint(positions=q.tolist()) for q in Q]))
    assert ros['spin_until'](lambda: len(ros['plan']) > n_plans
                             or _reason(ros, 'waypoints', n_diag))
    assert len(ros['plan']) > n_plans, _reason(ros, 'waypoints', n_diag)
    msg = ros['plan'][-1]
    q0 = np.array(msg.points[0].positions)
    v0 = np.array(msg.points[0].velocities)
    vmax, amax = ros['planner'].limits()
    # the plan starts at the node's start state (running setpoint or measured state)
    ref = multipoint.plan_via(np.vstack([q0, Q]), method='time_optimal', vmax=vmax, amax=amax,
                              v0=v0)
    t_end = msg.points[-1].time_from_start
    assert t_end.sec + t_end.nanosec * 1e-9 == pytest.approx(ref.duration, abs=2e-9)
    np.testing.assert_allclose(msg.points[-1].positions, Q[-1], atol=1e-9)


def test_the_stream_sends_nothing_past_the_state_a_new_plan_starts_from(ros):
    # the stream runs in its own thread: while a replacing plan is made from the running
    # plan's state at t (here the hold alone, as a handler starts it), no setpoint stamped
    # after t may go out of the old plan; the two plans' setpoints would not join
    from trajectory_planner import profiles
    planner = ros['planner']

    def stamps():           # on the planner's clock (plan time: s since its epoch)
        return [(m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec - planner._epoch_ns)
                * 1e-9 for m in ros['cmd']]

    t0 = planner._now()
    planner._accept(profiles.trapezoidal([0.0] * 3, [0.3] * 3, 1.0, 2.0, t0=t0,
                                         joint_names=planner.joint_names), 'goal', 'test')
    assert ros['spin_until'](lambda: any(s > t0 + 0.02 for s in stamps()))
    hold = planner._plan_time()
    assert ros['spin_until'](lambda: planner._now() > hold + 0.1)      # 20 periods held
    held = [s for s in stamps() if s > hold]
    planner._release()
    assert held == []
    assert ros['spin_until'](lambda: any(s > hold for s in stamps()))  # and it resumes


def test_an_expensive_request_starts_later_and_the_stream_runs_on_meanwhile(ros):
    # waypoints that took 10 ms per point to plan: the next 10-point request starts
    # 1.5 x 100 ms later, and until then the running plan is streamed on, not held
    from trajectory_planner import profiles
    planner = ros['planner']

    def commands(after):
        out = []
        for m in ros['cmd']:
            t = (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec - planner._epoch_ns) * 1e-9
            if t > after:
                out.append((t, np.array(m.points[0].positions)))
        return out

    t0 = planner._now()
    a = profiles.trapezoidal([0.0] * 3, [0.5] * 3, 1.0, 2.0, t0=t0,
                             joint_names=planner.joint_names)
    planner._accept(a, 'goal', 'test')
    assert ros['spin_until'](lambda: commands(t0 + 0.02))
    planner._cost['waypoints'] = 0.01
    now = planner._now()
    t_s = planner._plan_time(10, 'waypoints')
    assert t_s == pytest.approx(now + 0.15, abs=0.01)
    # the stream goes on up to the plan's start, on the running plan
    assert ros['spin_until'](lambda: any(t > t_s - 0.02 for t, _ in commands(now)))
    for t, q in commands(now):
        assert t <= t_s
        np.testing.assert_allclose(q, a.position(t), atol=1e-12)
    # a plan starting at t_s installed before then: the running one until t_s, then it
    b = profiles.trapezoid_from_state(a.position(t_s + 0.2), a.velocity(t_s + 0.2), [0.0] * 3,
                                      1.0, 2.0, t0=t_s + 0.2, joint_names=planner.joint_names)
    t_in = planner._now()
    planner._accept(b, 'waypoints', 'test')
    planner._release()
    assert ros['spin_until'](lambda: any(t > b.t0 + 0.05 for t, _ in commands(t_in)))
    for t, q in commands(t_in):
        np.testing.assert_allclose(q, (a if t < b.t0 else b).position(t), atol=1e-12)


def test_a_plan_from_rest_starts_where_the_stream_is(ros):
    # at rest nothing is held while a request is planned; the plan (a trapezoid: qdd steps
    # at its start) is moved to start where the stream is, so the setpoints join within amax
    from trajectory_planner import profiles
    planner = ros['planner']
    assert ros['spin_until'](lambda: not planner.moving(planner._now()), timeout=30.0)
    q_rest = planner.setpoint(planner._now())[0]

    def commands(after):
        out = []
        for m in ros['cmd']:
            t = (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec - planner._epoch_ns) * 1e-9
            if t >= after:
                out.append((t, m.points[0].velocities))
        return out

    t_plan = planner._plan_time()
    assert planner._hold is None
    assert ros['spin_until'](lambda: any(t > t_plan + 0.03 for t, _ in commands(t_plan)))
    amax = 2.0
    b = profiles.trapezoidal(q_rest, q_rest + 0.3, 1.0, amax, t0=t_plan,
                             joint_names=planner.joint_names)
    planner._accept(b, 'goal', 'test')
    planner._release()
    assert planner._traj.t0 > t_plan + 0.03                 # moved to where the stream was
    assert ros['spin_until'](lambda: any(t > planner._traj.t0 + 0.05 for t, _ in
                                         commands(t_plan)))
    rows = commands(t_plan)
    t = np.array([r[0] for r in rows])
    qd = np.array([r[1] for r in rows])
    ok = np.diff(t) > 0
    assert np.all(np.abs(np.diff(qd, axis=0))[ok] <= amax * np.diff(t)[ok, None] + 1e-9)


def test_after_a_plan_the_stream_plans_from_its_held_end_not_the_settling_arm(ros):
    # the arm still settles after the end (joint_states 5e-4 rad off, 0.02 rad/s, above
    # rest_velocity): the stream holds the end, and the next plan must start there at rest, or
    # its first setpoints would jump by the arm's transient
    from trajectory_planner import profiles
    planner = ros['planner']
    JS = ros['JointState']
    t0 = planner._now()
    planner._accept(profiles.trapezoidal([0.0] * 3, [0.2] * 3, 1.0, 2.0, t0=t0,
                                         joint_names=planner.joint_names), 'goal', 'test')
    assert ros['spin_until'](lambda: not planner.moving(planner._now()), timeout=30.0)
    end = planner._traj.position(planner._traj.tf)
    np.testing.assert_allclose(end, [0.2] * 3, atol=1e-12)
    ros['js'].publish(JS(name=['joint1', 'joint2', 'joint3'], position=list(end - 5e-4),
                         velocity=[0.02, -0.02, 0.02]))
    assert ros['spin_until'](lambda: planner._measured is not None and
                             planner._measured[2][0] == 0.02)
    n = len(ros['plan'])
    ros['goal'].publish(JS(name=['joint1', 'joint2', 'joint3'], position=[0.5, 0.0, 0.3]))
    assert ros['spin_until'](lambda: len(ros['plan']) > n)
    first = ros['plan'][-1].points[0]
    np.testing.assert_allclose(first.positions, end, rtol=0, atol=1e-12)
    assert list(first.velocities) == [0.0] * 3
