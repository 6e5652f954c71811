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
from trajectory_msgs.msg import JointTrajectory

from .. import execution
from ..errors import PlanningError, TrajectoryRejectedError
from .convert import duration_to_sec, tolerance_tuples, trajectory_fields, trajectory_point
from .qos import ACTION_SERVICES

LATE_WARNING = 0.005     # s: a trajectory arriving this long after its start time is reported
# s a finished goal's result stays available to get_result (rclpy: 900). Every goal the server
# keeps is in each status array it publishes (3 per goal: accepted, executing, done), and every
# client deserializes all of them: at 20 goals/s, 30 s made 600-entry arrays some 60 times a
# second, the planner's largest cost and its memory peaks. Clients ask for the result when the
# goal is accepted (rclpy, rclcpp, MoveIt), long before this.
RESULT_TIMEOUT = 5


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
        self._goals = {}             # tag -> goal handle of a goal not ended yet
        self._outcomes = {}          # id(goal handle) -> its execution.Outcome, until executed
        self._tags = itertools.count(1)
        self.counts = {'goals': 0, 'trajectories': 0, 'rejected': 0, 'succeeded': 0,
                       'aborted': 0, 'canceled': 0, 'late': 0}
        self.accept_latency = []     # s from arrival to accepted by the executor (benchmarks)
        self.server = ActionServer(
            node, FollowJointTrajectory, '~/follow_joint_trajectory',
            execute_callback=self._execute, goal_callback=lambda goal: GoalResponse.ACCEPT,
            handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel,
            # rclpy keeps every finished goal (its whole trajectory) this long: 900 s by
            # default, which at 20 goals/s grew sim_arm's memory for a quarter of an hour
            result_timeout=RESULT_TIMEOUT, goal_service_qos_profile=ACTION_SERVICES,
            result_service_qos_profile=ACTION_SERVICES,
            cancel_service_qos_profile=ACTION_SERVICES)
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
            now = self.node.clock_now()
            replaced = self.executor.submit(points, start, now, tolerances, tag)
            self.on_trajectory()
        late = now - start if start > 0 else 0.0
        if late > LATE_WARNING:
            self.counts['late'] += 1
            # one message text, the figure as a value: the diagnostics throttle then holds a
            # stream of late goals (20/s in a soak) to one line per interval instead of a log
            # line and a /diagnostics message each, which took the CPU from the control loop
            self.node.diag.warn('trajectory', 'arrived after its start time (header.stamp): it '
                                'starts where it is by then', log=True, late_ms=f'{late * 1e3:.1f}',
                                late_count=self.counts['late'])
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

    def _on_accepted(self, goal_handle):
        """A goal was accepted: hand its trajectory to the executor now; its result comes with
        its outcome (:meth:`finish`), when the goal is executed and ended at once. Until then
        the goal reports ACCEPTED. (Executing it now and waiting would need a thread per goal
        or a coroutine awaiting a Future, which rclpy's executors poll in a busy loop: either
        takes the CPU from the control loop.)"""
        self.counts['goals'] += 1
        tag = next(self._tags)
        self._goals[tag] = goal_handle
        request = goal_handle.request
        # rclpy's ActionServer keeps every goal handle, and with it the goal message, until
        # the result expires (RESULT_TIMEOUT after the goal ended): a 500-point goal is some
        # 360 kB of Python objects, 20 goals/s grew sim_arm by 70 MB in a minute. The
        # trajectory is copied into the executor here and nothing reads the request again.
        goal_handle._goal_request = None
        try:
            replaced = self._accept(request.trajectory, tag=tag, goal=request)
        except (TrajectoryRejectedError, PlanningError) as exc:
            self.counts['rejected'] += 1
            code = getattr(exc, 'code', execution.INVALID_GOAL)
            self.node.diag.reject('follow_joint_trajectory',
                                  f'{execution.CODE_NAMES[code]}: {exc}', holding='as before')
            self.finish([execution.Outcome(tag, 'rejected', code, str(exc))])
            return
        self.finish(replaced)

    def _execute(self, goal_handle):
        """End a goal with the outcome :meth:`finish` stored for it."""
        outcome = self._outcomes.pop(id(goal_handle))
        if outcome.status == 'succeeded':
            goal_handle.succeed()
        elif outcome.status == 'canceled' and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        if outcome.status in self.counts:
            self.counts[outcome.status] += 1
        if outcome.status == 'aborted' and outcome.code != execution.INVALID_GOAL:
            self.node.diag.warn('follow_joint_trajectory', outcome.message)
        return _result(outcome.code, outcome.message)

    def _on_cancel(self, goal_handle):
        tag = next((t for t, gh in self._goals.items() if gh is goal_handle), None)
        if tag is None:
            return CancelResponse.REJECT
        with self.node._lock:
            outcomes = self.executor.cancel(self.node.clock_now(), tag)
        # ended in a later callback (the node's event queue), once rclpy has moved the goal to
        # CANCELING on this ACCEPT
        self.node._events.put(('outcomes', outcomes, None))
        return CancelResponse.ACCEPT

    def finish(self, outcomes):
        """Deliver :data:`execution.Outcome` s (from the control loop or a replacement)."""
        for o in outcomes:
            goal_handle = self._goals.pop(o.tag, None)
            if goal_handle is not None:
                self._outcomes[id(goal_handle)] = o
                goal_handle.execute()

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
        goal_handle = self._goals.get(tag)
        if goal_handle is None:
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
        goal_handle.publish_feedback(fb)


def _result(code, message):
    r = FollowJointTrajectory.Result()
    r.error_code = int(code)
    r.error_string = message
    return r
