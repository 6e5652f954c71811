"""sim_arm as a joint trajectory controller, over DDS from another process.

sim_arm runs as its own process (as it does in the graph); the test process is a client written
the way MoveIt's simple controller manager drives a FollowJointTrajectory server: wait for the
server, send the goal, wait for the goal response, then for the result, and read status and
error_code. Every wait is for the event asserted on, bounded.
"""
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('control_msgs')

from action_msgs.msg import GoalStatus  # noqa: E402
from control_msgs.action import FollowJointTrajectory  # noqa: E402
from control_msgs.msg import JointTolerance, JointTrajectoryControllerState  # noqa: E402
from helpers import InProcess, locked_action_client, wait_until  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectoryPoint  # noqa: E402

from trajectory_planner.ros.convert import sec_to_duration  # noqa: E402
from trajectory_planner.ros.graph import Graph  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
ROOT = pathlib.Path(__file__).resolve().parents[1]
Q_C = [-np.pi / 2, np.pi / 4, 0.0]       # Task B's end, q_c


class Client(InProcess):
    """An ActionClient on /sim_arm/follow_joint_trajectory plus joint_states and
    controller_state subscriptions, spun in a background thread."""

    def __init__(self):
        super().__init__('fjt_test_client')
        self.node = self.cli
        self.action = locked_action_client(self.node, FollowJointTrajectory,
                                           '/sim_arm/follow_joint_trajectory')
        self.states, self.ctrl, self.state_stamps = [], [], []
        self.node.create_subscription(JointState, '/joint_states', self._on_state, 100)
        self.node.create_subscription(JointTrajectoryControllerState,
                                      '/sim_arm/controller_state', self._on_ctrl, 100)
        self.start()

    def _on_state(self, msg):
        with self.lock:
            self.states.append((np.array(msg.position), np.array(msg.velocity)))
            self.state_stamps.append(stamp_s(msg))

    def _on_ctrl(self, msg):
        with self.lock:
            self.ctrl.append(msg)

    def now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def settled_after(self, t):
        """The first joint_states and controller_state stamped after ``t`` (s): what the arm
        and the controller report once the result is in, not a message already under way."""
        def later():
            with self.lock:
                q = next((s for s, ts in zip(self.states, self.state_stamps) if ts > t), None)
                c = next((m for m in self.ctrl if stamp_s(m) > t), None)
            return (q, c) if q is not None and c is not None else None
        return wait_until(later, 5.0, what=f'joint_states and controller_state stamped after {t}')

    def execute(self, goal, timeout):
        """Send ``goal``; returns (goal accepted, status, result) once the result is in."""
        sent = self.action.send_goal_async(goal)
        handle = wait_until(lambda: sent.done() and sent.result(), 10.0, what='goal response')
        if not handle.accepted:
            return False, None, None
        res = handle.get_result_async()
        wait_until(res.done, timeout, what='the action result')
        return True, res.result().status, res.result().result


@pytest.fixture(scope='module')
def arm(tmp_path_factory):
    graph = Graph(['sim_arm'], log_dir=tmp_path_factory.mktemp('fjt_logs'))
    client = None
    try:
        graph.start()
        client = Client()
        assert client.action.wait_for_server(timeout_sec=30.0), graph.log_tail('sim_arm')
        wait_until(lambda: client.states and client.ctrl, 20.0, what='joint_states and '
                   'controller_state')
        yield client
    finally:
        if client is not None:
            client.close()
        graph.stop()


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def goal_from_points(names, points, **kw):
    goal = FollowJointTrajectory.Goal()
    goal.trajectory.joint_names = list(names)
    for p in points:
        pt = JointTrajectoryPoint()
        pt.time_from_start = sec_to_duration(p['time_from_start'])
        for field in ('positions', 'velocities', 'accelerations'):
            if field in p:
                setattr(pt, field, [float(x) for x in p[field]])
        goal.trajectory.points.append(pt)
    for k, v in kw.items():
        setattr(goal, k, v)
    return goal


def task_b_points():
    out = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'plan',
                          str(ROOT / 'config' / 'task_b.yaml'), '--rate', '20', '--format',
                          'json'], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout)


def test_task_b_succeeds_within_the_goal_tolerance(arm):
    plan = task_b_points()
    assert len(plan['points']) == 101 and 'accelerations' in plan['points'][0]
    tol = [JointTolerance(name=n, position=0.005, velocity=0.05) for n in NAMES]
    goal = goal_from_points(plan['joint_names'], plan['points'], goal_tolerance=tol)
    accepted, status, result = arm.execute(goal, 20.0)
    assert accepted and status == GoalStatus.STATUS_SUCCEEDED, result
    assert result.error_code == FollowJointTrajectory.Result.SUCCESSFUL
    (q, _), ctrl = arm.settled_after(arm.now())
    assert np.max(np.abs(q - Q_C)) < 0.005
    # the controller state carries reference, feedback, error and output
    assert list(ctrl.joint_names) == NAMES
    np.testing.assert_allclose(ctrl.reference.positions, Q_C, atol=1e-9)
    np.testing.assert_allclose(np.array(ctrl.error.positions),
                               np.array(ctrl.reference.positions) - ctrl.feedback.positions)
    assert len(ctrl.output.accelerations) == 3


def test_unknown_joint_is_invalid_joints_and_the_arm_holds(arm):
    # at rest first: SUCCEEDED came once the arm was within the goal tolerance, still settling
    wait_until(lambda: np.all(np.abs(arm.states[-1][1]) < 1e-6), 5.0, what='rest')
    with arm.lock:
        q_before = arm.states[-1][0]
    goal = goal_from_points(['joint1', 'elbow', 'joint3'],
                            [{'time_from_start': 1.0, 'positions': [0, 0, 0]}])
    accepted, status, result = arm.execute(goal, 10.0)
    assert accepted and status == GoalStatus.STATUS_ABORTED
    assert result.error_code == FollowJointTrajectory.Result.INVALID_JOINTS
    assert "'elbow'" in result.error_string
    for bad, code in (
            ({'time_from_start': 1.0, 'positions': [0.0, float('nan'), 0.0]}, 'points[0]'),
            ({'time_from_start': 1.0, 'positions': [0.0, 9.0, 0.0]}, 'joint2 = 9'),
            ({'time_from_start': 1.0, 'positions': [0.0, 0.0]}, 'expected 3 values')):
        accepted, status, result = arm.execute(goal_from_points(NAMES, [bad]), 10.0)
        assert status == GoalStatus.STATUS_ABORTED and code in result.error_string
        assert result.error_code == FollowJointTrajectory.Result.INVALID_GOAL
    # the reference did not move (it holds where the last goal ended), the arm only settles
    (q_after, _), ctrl = arm.settled_after(arm.now())
    np.testing.assert_allclose(ctrl.reference.positions, Q_C, atol=1e-9)
    np.testing.assert_allclose(q_after, q_before, atol=1e-4)


def test_tight_path_tolerance_aborts_naming_the_joint(arm):
    with arm.lock:
        q0 = arm.states[-1][0]
    target = q0 + [0.0, 0.8, 0.0]
    tol = [JointTolerance(name='joint2', position=1e-4)]
    goal = goal_from_points(NAMES, [{'time_from_start': 0.6, 'positions': target.tolist()}],
                            path_tolerance=tol)
    accepted, status, result = arm.execute(goal, 10.0)
    assert accepted and status == GoalStatus.STATUS_ABORTED
    assert result.error_code == FollowJointTrajectory.Result.PATH_TOLERANCE_VIOLATED
    assert result.error_string.startswith('path tolerance violated: joint2 position error')
    # it brakes and holds: the arm comes to rest, and a valid goal afterwards still works
    wait_until(lambda: np.all(np.abs(arm.states[-1][1]) < 1e-6), 5.0, what='rest')
    goal = goal_from_points(NAMES, [{'time_from_start': 1.0, 'positions': Q_C}])
    accepted, status, result = arm.execute(goal, 10.0)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_string


def test_planner_gets_every_goal_response_while_its_executor_lags(arm):
    """A loaded planner can fall behind its executor's events, and sim_arm behind its own. A
    burst of goals must all reach the server, and their responses must wait for the planner:
    every goal's result is reported once it spins again, none is left pending, and no event
    walks the pending goals. (With rclpy's default service history, keep last 10, the server
    dropped the requests past the 10th and the planner the responses: those goals were never
    reported, and their requests stayed in rclpy's client for good.)"""
    from action_msgs.msg import GoalStatusArray
    from rclpy.qos import QoSProfile
    from rclpy.task import Future

    from trajectory_planner.ros import runtime
    from trajectory_planner.ros.planner import PlannerNode
    n_goals = 40
    accepted_after = set()         # goal ids the server accepted after t_start
    t_start = arm.now()

    def on_status(msg):
        with arm.lock:
            accepted_after.update(bytes(s.goal_info.goal_id.uuid) for s in msg.status_list
                                  if s.goal_info.stamp.sec + 1e-9 * s.goal_info.stamp.nanosec
                                  > t_start)
    sub = arm.node.create_subscription(GoalStatusArray,
                                       '/sim_arm/follow_joint_trajectory/_action/status',
                                       on_status, QoSProfile(depth=10))
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    planner = executor = None
    try:
        planner = PlannerNode(context=ctx)
        assert planner._action.wait_for_server(timeout_sec=20.0)
        with arm.lock:
            q0 = arm.states[-1][0]
        t = np.array([0.0, 0.5])
        q = np.tile(q0, (2, 1))
        # the executor is not spinning: every response waits in the planner's client
        for _ in range(n_goals):
            planner.plans += 1
            planner._execute(t, q, np.zeros_like(q), np.zeros_like(q), (0, 0))

        def answered():
            with arm.lock:
                return len(accepted_after) >= n_goals
        wait_until(answered, 20.0, what=f'the server accepting {n_goals} goals')
        executor = runtime.make_executor(ctx)
        executor.add_node(planner)
        # rclpy's executors set the executor of every future a client holds on each of its
        # events; the planner's client holds none, so the cost of an event does not grow with
        # the goals still pending (count the executors set on plain futures, not on Tasks)
        walked = []
        set_executor = Future._set_executor

        def counting(future, ex):
            if type(future) is Future and ex is not None:
                walked.append(future)
            set_executor(future, ex)
        Future._set_executor = counting
        try:
            wait_until(lambda: len(planner.results) >= n_goals, 30.0,
                       spin=lambda dt: executor.spin_once(timeout_sec=dt),
                       what=f'the results of all {n_goals} goals')
        finally:
            Future._set_executor = set_executor
        assert not walked
        plans = [r[0] for r in planner.results]
        assert sorted(plans) == list(range(1, n_goals + 1))
        last = next(r for r in planner.results if r[0] == n_goals)
        assert last[1] == 'SUCCEEDED', last
        assert not planner._action._pending_goal_requests
    finally:
        arm.node.destroy_subscription(sub)
        if executor is not None:
            executor.shutdown()
        if planner is not None:
            planner.destroy_node()
        rclpy.try_shutdown(context=ctx)
