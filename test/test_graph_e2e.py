"""The graph end to end: planner, sim_arm and kinematics as separate processes over real DDS.

One graph per module (localhost only, the domain id of test/conftest.py); every wait is bounded
and the processes are stopped in the fixture's finally (SIGINT, SIGTERM, SIGKILL). The lab arm
(lab_3dof): |qd| <= 2 rad/s, |qdd| <= 4 rad/s^2, |q| <= pi on every joint.
"""

import importlib.util
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from helpers import live_graph  # noqa: E402

from trajectory_planner.ros.graph import Graph  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
QMAX = math.pi


def _planning_limits():
    """The planner's limits in these tests: lab_3dof's (2 rad/s, 4 rad/s^2) times the scales of
    config/params.yaml, the file the graph is started with."""
    import pathlib

    import yaml
    cfg = yaml.safe_load((pathlib.Path(__file__).resolve().parents[1] / 'config' /
                          'params.yaml').read_text())['planner']['ros__parameters']
    return 2.0 * cfg['velocity_scale'], 4.0 * cfg['acceleration_scale']


VMAX, AMAX = _planning_limits()
# bound of every wait for something the graph does "soon" (a plan, a rejection, a command): the
# waits return as soon as it happens, the bound only has to hold on a machine loaded by others
WAIT = 20.0
STARTUP = 120.0
HAVE_KIN = importlib.util.find_spec('trajectory_planner.ros.kinematics') is not None


def _sec(d):
    return d.sec + d.nanosec * 1e-9


def _arrays(plan):
    t = np.array([_sec(p.time_from_start) for p in plan.points])
    q = np.array([p.positions for p in plan.points])
    qd = np.array([p.velocities for p in plan.points])
    qdd = np.array([p.accelerations for p in plan.points])
    return t, q, qd, qdd


def _commands(client, since_t=None):
    """(stamp s, q, qd, qdd) arrays of the joint_command messages received so far."""
    msgs = client.msgs['joint_command']
    t = np.array([_sec(m.header.stamp) for m in msgs])
    q = np.array([m.points[0].positions for m in msgs])
    qd = np.array([m.points[0].velocities for m in msgs])
    qdd = np.array([m.points[0].accelerations for m in msgs])
    if since_t is not None:
        keep = t >= since_t
        return t[keep], q[keep], qd[keep], qdd[keep]
    return t, q, qd, qdd


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    nodes = ['planner', 'sim_arm'] + (['kinematics'] if HAVE_KIN else [])
    # these tests follow the planner's setpoint stream (joint_command), which stays supported;
    # the default path, through sim_arm's follow_joint_trajectory, is test_execution_e2e's.
    # Their closed forms are the trapezoid's: the goal law is set to it (the default for a
    # robot with jerk limits is the S-curve, test_execution_e2e and test_jerk_limits).
    # Three processes importing numpy/scipy/rclpy: on a loaded machine that alone can take
    # longer than 30 s (STARTUP)
    with live_graph(nodes, tmp_path_factory.mktemp('graph_logs'), 'e2e_client',
                    params={'planner': {'execution': 'stream', 'profile': 'trapezoidal'}},
                    startup=STARTUP) as client:
        yield client


def _end(plan):
    """The plan's end on the planner's clock (s): header stamp plus the last sample's time."""
    return _sec(plan.header.stamp) + _sec(plan.points[-1].time_from_start)


def _command_after(client, t, timeout=WAIT):
    """The first joint_command stamped at or after t (s); fails if none arrives in time."""
    i = client.wait_command_after(t, timeout)
    assert i is not None, f'no joint_command stamped at or after {t:.3f} within {timeout:g} s'
    return i


def _go(client, q, timeout=WAIT):
    """Move the arm to q with a goal and wait until it rests there and the plan has ended on the
    planner's clock (a joint_command stamped at or after its end: the arm can be within the
    tolerance a few ms earlier, while the planner still runs the plan and refuses a
    task-space goal, which starts at rest)."""
    plan, reason, _ = client.send_goal(NAMES, q, timeout=WAIT)
    assert plan is not None, reason
    assert client.wait_settled(q, NAMES, _sec(plan.points[-1].time_from_start) + timeout,
                               tol=1e-3, vel_tol=1e-2)
    _command_after(client, _end(plan), timeout)
    return plan


def _rejection(client, what, since, timeout=WAIT):
    def found():
        for _, st in client.statuses(since, what):
            if st.message.startswith('rejected'):
                return st.message
        return None
    return client.wait(found, timeout)


# -- goal -> planned_trajectory -> joint_command -> joint_states -> ee_pose --------------------
def test_goal_flows_through_the_graph(graph):
    _go(graph, [0.0, 0.0, 0.0])
    goal = [0.8, -0.6, 1.2]
    n_cmd = len(graph.msgs['joint_command'])
    n_ee = len(graph.msgs['ee_pose'])
    plan = _go(graph, goal)
    t, q, qd, qdd = _arrays(plan)
    assert list(plan.joint_names) == NAMES
    np.testing.assert_allclose(q[0], 0.0, atol=2e-3)            # from the measured rest state
    np.testing.assert_allclose(q[-1], goal, atol=1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-9)
    assert np.abs(qd).max() <= VMAX + 1e-9 and np.abs(qdd).max() <= AMAX + 1e-9
    # rest to rest, 1.2 rad, time-optimal trapezoid reaching VMAX: 1.2/VMAX + VMAX/AMAX
    # (1.1 s at the robot's 2 rad/s and 4 rad/s^2)
    assert t[-1] == pytest.approx(1.2 / VMAX + VMAX / AMAX, abs=1e-6)
    # the velocity samples are the derivative of the position samples
    fd = np.gradient(q, t, axis=0)
    assert np.abs(fd - qd)[1:-1].max() < 0.05
    # the planner's terminal setpoint: a command stamped at or after the plan's end (the arm can
    # look settled a period earlier: sim_arm extrapolates the last command)
    _command_after(graph, _end(plan))
    cmds = graph.msgs['joint_command'][n_cmd:]
    assert len(cmds) > 100                                      # 1.1 s at 200 Hz plus holding
    np.testing.assert_allclose(cmds[-1].points[0].positions, goal, atol=1e-9)
    js = graph.msgs['joint_states'][-1]
    np.testing.assert_allclose(js.position, goal, atol=1e-3)
    js_stamp = _sec(js.header.stamp)
    if not HAVE_KIN:
        pytest.skip('trajectory_planner/ros/kinematics.py not present: ee_pose not checked')
    from trajectory_planner.kinematics import load_robot
    assert graph.wait(lambda: len(graph.msgs['ee_pose']) > n_ee + 5, WAIT)
    # ee_pose carries the stamp of the joint_states it was computed from: wait for the pose of
    # the settled state (or a later one)
    assert graph.wait_stamped('ee_pose', js_stamp, WAIT) is not None, \
        'no ee_pose of the rest state'
    pose = graph.msgs['ee_pose'][-1].pose.position
    expected = load_robot('lab_3dof').fk(np.array(goal))[:3, 3]
    np.testing.assert_allclose([pose.x, pose.y, pose.z], expected, atol=3e-3)


def test_task_b_waypoints_pass_the_via_point_on_time(graph):
    _go(graph, [0.0, 0.0, 0.0])
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    q_b, q_c = [-math.pi / 4, math.pi / 2, 0.0], [-math.pi / 2, math.pi / 4, 0.0]
    msg = JointTrajectory(joint_names=NAMES)
    for t, q in ((0.0, [0.0, 0.0, 0.0]), (2.5, q_b), (5.0, q_c)):
        msg.points.append(JointTrajectoryPoint(
            positions=q, time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9))))
    plan, reason, _ = graph.send_waypoints(msg, timeout=WAIT)
    assert plan is not None, reason
    t, q, qd, _ = _arrays(plan)
    k = int(np.argmin(np.abs(t - 2.5)))
    assert t[k] == pytest.approx(2.5)
    np.testing.assert_allclose(q[k], q_b, atol=1e-9)
    # the lecture's heuristic via velocity: joint1 keeps its direction (mean slope -pi/10),
    # joints 2 and 3 turn or rest there (0)
    # (the plan starts from the measured state, which _go leaves within 1e-3 rad of the start:
    # the mean slope of the first segment may differ by up to 1e-3 / 2.5 s)
    np.testing.assert_allclose(qd[k], [-math.pi / 10, 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(q[-1], q_c, atol=1e-9)
    assert t[-1] == pytest.approx(5.0)


# -- preemption ------------------------------------------------------------------------------
def test_new_goal_during_motion_keeps_position_and_velocity_continuous(graph):
    _go(graph, [-2.0, 1.0, 0.0])
    plan_a, reason, _ = graph.send_goal(NAMES, [2.0, -1.0, 0.5], timeout=WAIT)
    assert plan_a is not None, reason
    # mid-motion: 0.9 s into plan A on the planner's clock, joint1 at its velocity limit
    _command_after(graph, _sec(plan_a.header.stamp) + 0.9)
    plan_b, reason, _ = graph.send_goal(NAMES, [-1.0, -0.5, 1.0], timeout=WAIT)
    assert plan_b is not None, reason
    _command_after(graph, _sec(plan_b.header.stamp) + 0.5)      # 0.5 s of plan B streamed
    ta, qa, qda, _ = _arrays(plan_a)
    tb, qb, qdb, _ = _arrays(plan_b)
    switch = _sec(plan_b.header.stamp) - _sec(plan_a.header.stamp)
    assert 0.5 < switch < ta[-1]
    # plan B starts where plan A was at the switch (A's samples interpolated: cubic Hermite)
    from scipy.interpolate import CubicHermiteSpline
    a = CubicHermiteSpline(ta, qa, qda, axis=0)
    np.testing.assert_allclose(qb[0], a(switch), atol=1e-4)
    np.testing.assert_allclose(qdb[0], a(switch, 1), atol=2e-2)
    assert np.abs(qdb[0]).max() > 1.0                           # really switched while moving
    # the command stream across the switch: no jump in q, no spike in qd
    t, q, qd, qdd = _commands(graph, _sec(plan_a.header.stamp))
    dt = np.diff(t)
    ok = dt > 0
    dq = np.abs(np.diff(q, axis=0))[ok]
    dqd = np.abs(np.diff(qd, axis=0))[ok]
    assert np.all(dq <= VMAX * dt[ok, None] + 1e-6)
    assert np.all(dqd <= AMAX * dt[ok, None] + 1e-6)
    assert np.abs(qd).max() <= VMAX + 1e-9 and np.abs(qdd).max() <= AMAX + 1e-9
    before, after = t < _sec(plan_b.header.stamp), t >= _sec(plan_b.header.stamp)
    assert before.sum() > 50 and after.sum() > 20
    assert graph.wait_settled([-1.0, -0.5, 1.0], NAMES, tb[-1] + WAIT, tol=1e-3)


# -- cancel ----------------------------------------------------------------------------------
def test_cancel_decelerates_to_rest_within_the_limits(graph):
    _go(graph, [-2.0, 0.0, 0.0])
    plan, reason, _ = graph.send_goal(NAMES, [2.0, 0.0, 0.0], timeout=WAIT)
    assert plan is not None, reason
    _command_after(graph, _sec(plan.header.stamp) + 0.9)        # moving at the velocity limit
    n_plan = len(graph.msgs['planned_trajectory'])
    resp = graph.call_trigger('/planner/cancel', timeout=WAIT)
    assert resp is not None and resp.success, resp
    assert graph.wait(lambda: len(graph.msgs['planned_trajectory']) > n_plan, WAIT)
    stop = graph.msgs['planned_trajectory'][-1]
    t, q, qd, qdd = _arrays(stop)
    v0 = qd[0, 0]
    assert abs(v0) > 1.0
    assert t[-1] == pytest.approx(abs(v0) / AMAX, rel=1e-6)   # braking at the limit
    assert np.all(np.abs(qdd) <= AMAX + 1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-9)
    assert q[-1, 0] < 2.0 - 0.1                                 # stopped short of the goal
    _command_after(graph, _end(stop), t[-1] + WAIT)              # the braking plan has ended
    tc, qc, qdc, _ = _commands(graph, _sec(plan.header.stamp))
    dt = np.diff(tc)
    ok = dt > 0
    assert np.all(np.abs(np.diff(qdc, axis=0))[ok] <= AMAX * dt[ok, None] + 1e-6)
    np.testing.assert_allclose(qdc[-1], 0.0, atol=1e-12)
    assert graph.wait_settled(q[-1], NAMES, WAIT, tol=2e-3)
    resp = graph.call_trigger('/planner/cancel', timeout=WAIT)
    assert resp.success and 'not moving' in resp.message


# -- task space: ee_goal / ee_path -----------------------------------------------------------
def _fk(q):
    from trajectory_planner.kinematics import load_robot
    return load_robot('lab_3dof').fk_batch(np.atleast_2d(q))[:, :3, 3]


def _ee_settled(client, target, plan, timeout=WAIT, tol=2e-3):
    """Wait for the motion to end and ee_pose to come within tol of target; returns the error."""
    _command_after(client, _end(plan), _sec(plan.points[-1].time_from_start) + timeout)

    def close():
        if not client.msgs['ee_pose']:
            return None
        p = client.msgs['ee_pose'][-1].pose.position
        err = float(np.linalg.norm(np.array([p.x, p.y, p.z]) - target))
        return err if err < tol else None
    client.wait(close, timeout)
    p = client.msgs['ee_pose'][-1].pose.position
    return float(np.linalg.norm(np.array([p.x, p.y, p.z]) - target))


@pytest.mark.skipif(not HAVE_KIN, reason='needs the kinematics node (ee_pose)')
def test_ee_goal_moves_the_end_effector_on_a_straight_line_to_the_goal(graph):
    start = [0.0, 1.2, 0.3]
    _go(graph, start)
    p0 = _fk(start)[0]
    target = p0 + np.array([0.08, -0.06, 0.0])
    plan, reason, _ = graph.send_ee_goal(target, timeout=WAIT)
    assert plan is not None, reason
    t, q, qd, qdd = _arrays(plan)
    np.testing.assert_allclose(q[0], start, atol=2e-3)
    assert np.abs(qd).max() <= VMAX + 1e-9 and np.abs(qdd).max() <= AMAX + 1e-9
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    # every sample's FK lies on the segment p0 -> target (distance from the line)
    x = _fk(q)
    u = (target - p0) / np.linalg.norm(target - p0)
    rel = x - x[0]
    off = rel - np.outer(rel @ u, u)
    assert np.linalg.norm(off, axis=1).max() < 1e-5
    s = rel @ u
    assert np.all(np.diff(s) >= -1e-9) and s[-1] == pytest.approx(np.linalg.norm(target - x[0]))
    np.testing.assert_allclose(x[-1], target, atol=1e-6)          # the plan ends on the goal
    assert _ee_settled(graph, target, plan) < 2e-3               # and so does the arm


def test_ee_goal_out_of_reach_is_rejected_with_the_reason_and_the_node_keeps_answering(graph):
    since = len(graph.msgs['diagnostics'])
    n_plan = len(graph.msgs['planned_trajectory'])
    plan, reason, _ = graph.send_ee_goal([3.0, 0.0, 0.0], timeout=WAIT)     # links sum to 1 m
    assert plan is None
    assert reason.startswith('rejected') and 'workspace' in reason, reason
    assert 'position' in reason                                # says where
    assert _rejection(graph, 'ee_goal', since)
    assert len(graph.msgs['planned_trajectory']) == n_plan       # nothing was planned
    plan, reason, _ = graph.send_goal(NAMES, [0.0, 1.0, 0.5], timeout=WAIT)    # still answering
    assert plan is not None, reason
    # plans arrive in the order they were published: had the ee_goal been planned, its plan
    # would have come before this one
    assert len(graph.msgs['planned_trajectory']) == n_plan + 1
    assert graph.wait_settled([0.0, 1.0, 0.5], NAMES, _sec(plan.points[-1].time_from_start)
                              + WAIT, tol=1e-3)


def test_ee_goal_while_moving_is_refused_with_the_reason(graph):
    _go(graph, [0.0, 1.0, 0.5])
    plan, reason, _ = graph.send_goal(NAMES, [1.0, 0.0, 0.0], timeout=WAIT)
    assert plan is not None, reason
    target = _fk([0.0, 1.0, 0.5])[0] + [0.05, 0.0, 0.0]
    ee, reason, _ = graph.send_ee_goal(target, timeout=WAIT)
    assert ee is None and 'at rest' in reason and 'moving' in reason, reason
    assert graph.wait_settled([1.0, 0.0, 0.0], NAMES, _sec(plan.points[-1].time_from_start)
                              + WAIT, tol=1e-3)                  # the running plan went on


@pytest.mark.skipif(not HAVE_KIN, reason='needs the kinematics node (ee_pose)')
def test_ee_path_passes_through_its_three_poses(graph):
    start = [0.0, 1.2, 0.3]
    _go(graph, start)
    p0 = _fk(start)[0]
    poses = [p0 + d for d in ([0.06, 0.0, 0.0], [0.06, 0.06, 0.0], [0.0, 0.06, 0.0])]
    plan, reason, _ = graph.send_ee_path(poses, timeout=WAIT)
    assert plan is not None, reason
    t, q, qd, qdd = _arrays(plan)
    assert np.abs(qd).max() <= VMAX + 1e-9 and np.abs(qdd).max() <= AMAX + 1e-9
    x = _fk(q)
    np.testing.assert_allclose(x[0], p0, atol=2e-3)
    np.testing.assert_allclose(x[-1], poses[-1], atol=1e-6)
    # the samples come within half a sample step of each intermediate pose, in order
    step = np.linalg.norm(np.diff(x, axis=0), axis=1).max()
    idx = []
    for p in poses[:2]:
        d = np.linalg.norm(x - p, axis=1)
        idx.append(int(np.argmin(d)))
        assert d.min() <= 0.5 * step + 1e-6, (p, d.min(), step)
    assert 0 < idx[0] < idx[1] < len(x) - 1
    assert _ee_settled(graph, poses[-1], plan) < 2e-3


def test_bad_ee_path_is_rejected(graph):
    since = len(graph.msgs['diagnostics'])
    plan, reason, _ = graph.send_ee_path([], timeout=WAIT)
    assert plan is None and 'empty' in reason, reason
    plan, reason, _ = graph.send_ee_path([[0.6, float('nan'), 0.0]], timeout=WAIT)
    assert plan is None and 'ee_path.poses[0].pose.position' in reason, reason
    assert _rejection(graph, 'ee_path', since)


# -- bad input -------------------------------------------------------------------------------
def _goal(names, q):
    from sensor_msgs.msg import JointState
    return JointState(name=names, position=q)


def _wp(names, rows, times=None, n_points=None):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory(joint_names=names)
    if n_points is not None:
        rows = [[0.001 * i, 0.0, 0.0] for i in range(n_points)]
        times = [0.0] * n_points
    for i, q in enumerate(rows):
        t = 0.0 if times is None else times[i]
        msg.points.append(JointTrajectoryPoint(
            positions=q, time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))
    return msg


BAD = [
    ('goal', lambda: _goal(NAMES, [0.1, float('nan'), 0.0]), 'not finite'),
    ('goal', lambda: _goal(NAMES, [0.1, float('inf'), 0.0]), 'not finite'),
    ('goal', lambda: _goal(['joint1', 'joint2', 'elbow'], [0.1, 0.2, 0.3]), 'unknown joint'),
    ('goal', lambda: _goal(['joint1', 'joint1', 'joint3'], [0.1, 0.2, 0.3]), 'duplicate'),
    ('goal', lambda: _goal(['joint1', 'joint2'], [0.1, 0.2]), 'missing joint'),
    ('goal', lambda: _goal(NAMES, [0.1, 0.2]), 'expected 3 values'),
    ('goal', lambda: _goal([], []), 'no joint names'),
    ('goal', lambda: _goal(NAMES, [0.1, 3.5, 0.0]), 'outside its position limits'),
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.2, float('nan')], [0.2, 0.2, 0.2]]),
     'not finite'),
    ('waypoints', lambda: _wp(['joint1', 'joint2', 'joint2'], [[0, 0, 0], [0.1, 0.1, 0.1]]),
     'duplicate'),
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.1, 0.1], [0.2, 0.2]]), 'expected 3 values'),
    ('waypoints', lambda: _wp(NAMES, []), 'no points'),
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.3, 0.3, 0.3]],
                              times=[1.0, 2.0, 1.5]), 'times must increase'),
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.1, 0.1], [0.2, -4.0, 0.2]]),
     'outside its position limits'),
    ('waypoints', lambda: _wp(NAMES, None, n_points=1001), 'more than the maximum'),
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.1, 0.1], [2.0, 0.2, 0.2]], times=[0.5, 0.6]),
     'exceeds its limit'),
    # one point at time_from_start.sec = 2^31 - 1: once 1.56 TiB asked of the sampler
    ('waypoints', lambda: _wp(NAMES, [[0.1, 0.0, 0.0]], times=[2147483647.0]),
     'more than a plan may have'),
]


@pytest.mark.parametrize('topic,make,reason', BAD,
                         ids=[f'{b[0]}-{b[2].replace(" ", "_")}-{i}' for i, b in enumerate(BAD)])
def test_bad_input_is_rejected_with_reason_and_the_arm_holds(graph, topic, make, reason):
    if not graph.msgs['planned_trajectory']:
        _go(graph, [0.0, 0.0, 0.0])
    _command_after(graph, _end(graph.msgs['planned_trajectory'][-1]))  # the last plan has ended
    held = np.array(graph.msgs['joint_command'][-1].points[0].positions)
    # the arm at rest on the held setpoint (not on a snapshot of a state that may still move)
    assert graph.wait_settled(held, NAMES, WAIT, tol=1e-3)
    n_plan, n_diag = len(graph.msgs['planned_trajectory']), len(graph.msgs['diagnostics'])
    pub = graph.goal_pub if topic == 'goal' else graph.waypoints_pub
    pub.publish(make())
    message = _rejection(graph, topic, n_diag)
    assert message is not None, f'no rejection on /diagnostics for {topic}'
    assert reason in message
    assert len(graph.msgs['planned_trajectory']) == n_plan          # nothing planned
    # a command the planner sent after it had rejected the input still holds the setpoint
    _command_after(graph, graph.now())
    np.testing.assert_allclose(graph.msgs['joint_command'][-1].points[0].positions, held)
    # still answering: a goal to where the arm holds is planned
    plan, why, _ = graph.send_goal(NAMES, held.tolist(), timeout=WAIT)
    assert plan is not None, why
    assert len(graph.msgs['planned_trajectory']) == n_plan + 1      # (plans arrive in order)


# -- replay of a recorded goal ---------------------------------------------------------------
def test_replayed_goal_reproduces_the_planned_trajectory(graph, tmp_path):
    start = [0.3, -0.4, 0.2]
    _go(graph, start)
    bag = str(tmp_path / 'goal_bag')
    rec = Graph(['recorder'], env=graph.graph.env, log_dir=tmp_path / 'rec_logs',
                params={'recorder': {'output': bag, 'topics': ['goal', 'planned_trajectory']}})
    try:
        rec.start()
        assert graph.wait(lambda: graph.goal_pub.get_subscription_count() >= 2, 20.0), \
            rec.log_tail('recorder')
        graph.spin(0.3)
        goal = [-0.9, 0.7, -0.5]
        first = _go(graph, goal)
        graph.spin(0.3)
    finally:
        rec.stop(timeout=5.0)
    _go(graph, start)
    n_plan = len(graph.msgs['planned_trajectory'])
    rep = Graph(['replay'], env=graph.graph.env, log_dir=tmp_path / 'replay_logs',
                # the delay lets discovery finish: a subscriber count of 1 may still be the
                # stopped recorder's endpoint, not yet the planner's. This test's own goal
                # publisher is live, so the replay into the graph is deliberate: force
                params={'replay': {'bag': bag, 'topics': ['/goal'], 'delay': 1.5,
                                   'wait_for_subscribers': 1, 'wait_timeout': 10.0,
                                   'force': True}})
    try:
        rep.start()
        assert graph.wait(lambda: len(graph.msgs['planned_trajectory']) > n_plan, 25.0), \
            (rep.log_tail('replay'), [st.message for _, st in graph.statuses(0, 'goal')][-3:],
             graph.graph.log_tail('planner', 5))
    finally:
        rep.stop(timeout=5.0)
    second = graph.msgs['planned_trajectory'][n_plan]
    t1, q1, qd1, qdd1 = _arrays(first)
    t2, q2, qd2, qdd2 = _arrays(second)
    # same goal from the same rest state (measured: equal up to the tracking residual, so the
    # duration may differ by a hair and with it the number of 100 Hz samples by one)
    assert t2[-1] == pytest.approx(t1[-1], abs=2e-3)
    k = min(t1.size, t2.size) - 1
    np.testing.assert_allclose(t2[:k], t1[:k], atol=1e-6)
    np.testing.assert_allclose(q2[:k], q1[:k], atol=2e-3)
    np.testing.assert_allclose(qd2[:k], qd1[:k], atol=2e-2)
    np.testing.assert_allclose(q2[-1], goal, atol=1e-9)
    assert graph.wait_settled(goal, NAMES, t2[-1] + WAIT, tol=1e-3)


# -- parameters at run time, through the planner process's parameter services ---------------
def _set_planner_parameter(client, name, value, timeout=WAIT):
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    srv = client.node.create_client(SetParameters, '/planner/set_parameters')
    try:
        assert client.wait(lambda: srv.service_is_ready(), timeout)
        req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))])
        future = srv.call_async(req)
        assert client.wait(future.done, timeout)
        return future.result().results[0]
    finally:
        client.node.destroy_client(srv)


def _command_rate(client, n=100, timeout=WAIT):
    """The planner's command rate (Hz): 1 / the median stamp interval of ``n`` joint_commands
    sent after now. The planner stamps each command with the time its setpoint was evaluated:
    the rate is read on the planner's clock, not from when this process got to receive them
    (the median: a callback the loaded machine delayed does not move it)."""
    i = _command_after(client, client.now(), timeout)
    assert client.wait(lambda: len(client.msgs['joint_command']) >= i + n, timeout), \
        f'fewer than {n} joint_commands within {timeout:g} s'
    stamps = [client.stamp('joint_command', k) for k in range(i, i + n)]
    return 1.0 / float(np.median(np.diff(stamps)))


def test_command_rate_changes_at_run_time_and_bad_values_are_refused(graph):
    _go(graph, [0.1, 0.2, -0.1])            # a plan exists: the setpoint streams while holding
    try:
        before = _command_rate(graph)
        set_50 = _set_planner_parameter(graph, 'command_rate', 50.0)
        at_50 = _command_rate(graph)
        bad = _set_planner_parameter(graph, 'command_rate', 0.0)
        after_bad = _command_rate(graph)
    finally:
        restored = _set_planner_parameter(graph, 'command_rate', 200.0)
    assert abs(before - 200.0) < 20.0
    assert set_50.successful and abs(at_50 - 50.0) < 6.0
    assert not bad.successful and abs(after_bad - 50.0) < 6.0
    assert restored.successful and abs(_command_rate(graph) - 200.0) < 20.0
    # the planner still plans after the timer was replaced
    _go(graph, [0.0, 0.0, 0.0])


# -- the commands: send (against this graph) and demo (a graph of its own) ---------------------
def _cli(args, env, timeout):
    import subprocess
    import sys
    return subprocess.run([sys.executable, '-m', 'trajectory_planner.cli'] + args, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_send_goal_and_rejection(graph):
    _go(graph, [0.0, 0.0, 0.0])
    env = graph.graph.env
    ok = _cli(['send', '--goal', '0.4,-0.2,0.3', '--timeout', '20'], env, 60)
    assert ok.returncode == 0, ok.stderr
    assert 'planned: ' in ok.stdout and 'settled' in ok.stdout
    # a joint_states sent after the command returned (the arm had settled by then)
    assert graph.wait_stamped('joint_states', graph.now(), WAIT) is not None, 'no joint_states'
    np.testing.assert_allclose(graph.last_state()[0], [0.4, -0.2, 0.3], atol=2e-3)
    bad = _cli(['send', '--goal', '0.4,-0.2,9.0', '--timeout', '20'], env, 60)
    assert bad.returncode == 1
    assert 'outside its position limits' in bad.stderr
