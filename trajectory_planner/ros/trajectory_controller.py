"""The joint trajectory controller interface of ``sim_arm``, as ros2_control's JTC offers it.

:class:`TrajectoryInterface` wires onto the sim_arm node (it is not a node itself):

* ``~/follow_joint_trajectory`` (control_msgs/action/FollowJointTrajectory) action server;
* ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory) subscription;
* ``~/controller_state`` (control_msgs/msg/JointTrajectoryControllerState), published by the
  control loop at ``state_publish_rate`` (:meth:`state_msg`);
* action feedback (desired, actual, error) at ``action_monitor_rate``.

The trajectory handling itself (validation, interpolation, tolerances, switching, braking) is
:class:`trajectory_planner.execution.TrajectoryExecutor`; the node's control loop calls its
``update`` every step under the node's lock. Every goal is accepted; an invalid one is then
aborted at once with its ``error_code`` and an ``error_string`` naming the joint and the value
(a rejected goal could carry neither). A new goal preempts the running one, which ends ABORTED
with INVALID_GOAL (JTC on Jazzy); a cancel brakes to rest within the acceleration limits and ends
CANCELED.
"""

import itertools
import time

from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future
from trajectory_msgs.msg import JointTrajectory

from .. import execution
from ..errors import PlanningError, TrajectoryRejectedError
from .convert import duration_to_sec, tolerance_tuples, trajectory_fields, trajectory_point


class TrajectoryInterface:
    """Action server, trajectory topic and state/feedback messages of a trajectory controller.

    ``node``: the sim_arm node, which owns ``_lock``, ``arm``, ``joint_names``, ``diag`` and
    the mapping of ROS time to the executor clock (``node.clock_now()``, ``node.to_clock()``);
    ``executor``: the :class:`~trajectory_planner.execution.TrajectoryExecutor`;
    ``on_trajectory()``: called under the lock when a trajectory takes over the arm.
    """

    def __init__(self, node, executor, on_trajectory, monitor_rate):
        self.node = node
        self.executor = executor
        self.on_trajectory = on_trajectory
        self._goals = {}             # tag -> (goal_handle, Future of its execution.Outcome)
        self._tags = itertools.count(1)
        self.counts = {'goals': 0, 'trajectories': 0, 'rejected': 0, 'succeeded': 0,
                       'aborted': 0, 'canceled': 0}
        self.accept_latency = []     # s from arrival to accepted by the executor (benchmarks)
        self.server = ActionServer(
            node, FollowJointTrajectory, '~/follow_joint_trajectory',
            execute_callback=self._execute, goal_callback=lambda goal: GoalResponse.ACCEPT,
            cancel_callback=self._on_cancel)
        node.create_subscription(JointTrajectory, '~/joint_trajectory', self._on_topic, 10)
        self.state_pub = node.create_publisher(JointTrajectoryControllerState,
                                               '~/controller_state', 10)
        self._feedback_timer = node.create_timer(1.0 / monitor_rate, self._feedback)

    def set_monitor_rate(self, rate):
        """Change the feedback rate (Hz)."""
        self._feedback_timer.cancel()
        self.node.destroy_timer(self._feedback_timer)
        self._feedback_timer = self.node.create_timer(1.0 / rate, self._feedback)

    # -- input ------------------------------------------------------------------------------
    def _accept(self, msg, tolerances=None, tag=None, goal=None):
        """Validate and hand over a JointTrajectory; returns the replaced outcomes. Raises
        TrajectoryRejectedError."""
        arrival = time.perf_counter()
        f = trajectory_fields(msg)
        points = self.executor.validate(f.names, f.times, f.positions, f.velocities,
                                        f.accelerations, f.efforts)
        if goal is not None:
            if goal.multi_dof_trajectory.points or goal.multi_dof_trajectory.joint_names:
                raise TrajectoryRejectedError(execution.INVALID_GOAL, 'multi_dof_trajectory: '
                                              'not supported (no multi-DOF joints)')
            tolerances = execution.merge_tolerances(
                self.executor.tolerances, self.executor.joint_names,
                tolerance_tuples(goal.path_tolerance), tolerance_tuples(goal.goal_tolerance),
                duration_to_sec(goal.goal_time_tolerance))
        start = self.node.to_clock(f.stamp) if f.stamp > 0 else 0.0
        with self.node._lock:
            replaced = self.executor.submit(points, start, self.node.clock_now(), tolerances,
                                            tag)
            self.on_trajectory()
        self.accept_latency.append(time.perf_counter() - arrival)
        del self.accept_latency[:-1000]
        return replaced

    def _on_topic(self, msg):
        self.counts['trajectories'] += 1
        try:
            if not msg.points:
                # JTC: an empty trajectory stops the running one
                with self.node._lock:
                    replaced = self.executor.cancel(self.node.clock_now())
                self.finish(replaced)
                return
            self.finish(self._accept(msg))
        except (TrajectoryRejectedError, PlanningError) as exc:
            self.counts['rejected'] += 1
            code = getattr(exc, 'code', execution.INVALID_GOAL)
            self.node.diag.reject('joint_trajectory', f'{execution.CODE_NAMES[code]}: {exc}',
                                  holding='the running trajectory')

    async def _execute(self, goal_handle):
        """Execute a FollowJointTrajectory goal: awaits its outcome from the control loop."""
        self.counts['goals'] += 1
        tag = next(self._tags)
        done = Future()
        self._goals[tag] = (goal_handle, done)
        try:
            replaced = self._accept(goal_handle.request.trajectory, tag=tag,
                                    goal=goal_handle.request)
        except (TrajectoryRejectedError, PlanningError) as exc:
            del self._goals[tag]
            self.counts['rejected'] += 1
            code = getattr(exc, 'code', execution.INVALID_GOAL)
            self.node.diag.reject('follow_joint_trajectory',
                                  f'{execution.CODE_NAMES[code]}: {exc}', holding='as before')
            goal_handle.abort()
            return _result(code, str(exc))
        self.finish(replaced)
        outcome = await done
        self.counts[outcome.status] += 1
        if outcome.status == 'succeeded':
            goal_handle.succeed()
        elif outcome.status == 'canceled' and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        if outcome.status == 'aborted' and outcome.code != execution.INVALID_GOAL:
            self.node.diag.warn('follow_joint_trajectory', outcome.message)
        return _result(outcome.code, outcome.message)

    def _on_cancel(self, goal_handle):
        tag = next((t for t, (gh, _) in self._goals.items() if gh is goal_handle), None)
        if tag is None:
            return CancelResponse.REJECT
        with self.node._lock:
            outcomes = self.executor.cancel(self.node.clock_now(), tag)
        # the goal's task resumes in a later executor iteration, after rclpy has moved the goal
        # to CANCELING on this ACCEPT
        self.finish(outcomes)
        return CancelResponse.ACCEPT

    def finish(self, outcomes):
        """Deliver :data:`execution.Outcome` s (from the control loop or a replacement)."""
        for o in outcomes:
            entry = self._goals.pop(o.tag, None)
            if entry is not None and not entry[1].done():
                entry[1].set_result(o)

    # -- output -----------------------------------------------------------------------------
    def state_msg(self, stamp, ref, q, qd, qdd_applied):
        """JointTrajectoryControllerState: reference, feedback (q, qd), error (reference -
        feedback) and output (the acceleration the arm applied)."""
        msg = JointTrajectoryControllerState()
        msg.header.stamp = stamp.to_msg()
        msg.joint_names = self.executor.joint_names
        msg.reference = trajectory_point(*ref)
        msg.feedback = trajectory_point(q, qd)
        msg.error = trajectory_point(ref[0] - q, ref[1] - qd)
        msg.output = trajectory_point(qdd=qdd_applied)
        msg.speed_scaling_factor = 1.0
        return msg

    def _feedback(self):
        tag = self.executor.active_tag
        entry = self._goals.get(tag)
        if entry is None:
            return
        with self.node._lock:
            ref = self.executor.reference(self.node.clock_now())
            q, qd = self.node.arm.q.copy(), self.node.arm.qd.copy()
        fb = FollowJointTrajectory.Feedback()
        fb.header.stamp = self.node.get_clock().now().to_msg()
        fb.joint_names = self.executor.joint_names
        fb.desired = trajectory_point(*ref)
        fb.actual = trajectory_point(q, qd)
        fb.error = trajectory_point(ref[0] - q, ref[1] - qd)
        entry[0].publish_feedback(fb)


def _result(code, message):
    r = FollowJointTrajectory.Result()
    r.error_code = int(code)
    r.error_string = message
    return r
