"""The planner's execution through a joint trajectory controller: a plan handed over as one
control_msgs/action/FollowJointTrajectory goal (or on ``<controller>/joint_trajectory``), and
the goals' results logged and reported on ``/diagnostics`` (``planner: execution``).

:class:`ControllerClient` is the action client it sends the goals with.
:class:`ControllerExecution` is a mixin of :class:`~trajectory_planner.ros.planner.PlannerNode`;
it uses the node's ``joint_names``, ``plans``, ``results``, ``diag``, ``_own``, ``_goal``,
``_action`` (a :class:`ControllerClient`), ``_pub_traj`` and ``_controller_ns``.
"""

from action_msgs.msg import GoalStatus
from control_msgs.action import FollowJointTrajectory
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import ActionClient

from . import convert
from .qos import ACTION_SERVICES


class ControllerClient(ActionClient):
    """rclpy's FollowJointTrajectory ActionClient on ``name``, with the deep service history of
    :data:`~trajectory_planner.ros.qos.ACTION_SERVICES` and without the walk over its pending
    futures on every event.

    rclpy's executors (both the SingleThreadedExecutor and the Jazzy wheels' EventsExecutor)
    set the executor of each future a client holds, goals and results still pending, on every
    event of that client: each status array, feedback and response. At 20 goals/s on a loaded
    machine a backlog of pending goals made every event slower, and the backlog grew (py-spy:
    29% of the planner in ``Future._set_executor``; `make soak`: the planner's memory +22% in 6
    minutes). This client keeps no futures for the executor: a goal's or result's future is
    completed in the executor's thread as its response is taken, and its done callbacks run
    there and then.
    """

    def __init__(self, node, name):
        super().__init__(node, FollowJointTrajectory, name,
                         goal_service_qos_profile=ACTION_SERVICES,
                         result_service_qos_profile=ACTION_SERVICES,
                         cancel_service_qos_profile=ACTION_SERVICES)

    def add_future(self, future):
        """Keep nothing: the future's done callbacks run when its response is taken."""

    def remove_future(self, future):
        """Nothing was kept (:meth:`add_future`)."""


class ControllerExecution:
    """Hands sampled plans to the controller and reports the goals' results."""

    def _execute(self, t, q, qd, qdd, stamp):
        """Hand the sampled plan to the controller (action goal or topic)."""
        self._own = True
        if self._pub_traj is not None:
            self._pub_traj.publish(convert.samples_to_cdr(self.joint_names, t, q, qd, qdd,
                                                          stamp=stamp))
            return
        goal = FollowJointTrajectory.Goal()
        goal.trajectory = convert.samples_to_msg(self.joint_names, t, q, qd, qdd)
        goal.trajectory.header.stamp.sec, goal.trajectory.header.stamp.nanosec = stamp
        if not self._action.server_is_ready():
            self._own = False
            self.diag.reject('execution', f'{self._controller_ns}/follow_joint_trajectory: no '
                             'action server; the plan was not executed')
            return
        sent = self._action.send_goal_async(goal)
        plan = self.plans
        sent.add_done_callback(lambda f: self._on_goal_response(f, plan))

    def _on_goal_response(self, future, plan):
        handle = future.result()
        if not handle.accepted:
            self._result(plan, GoalStatus.STATUS_ABORTED, None, 'goal rejected')
            return
        if plan == self.plans:
            self._goal = handle
        handle.get_result_async().add_done_callback(
            lambda f: self._result(plan, f.result().status, f.result().result.error_code,
                                   f.result().result.error_string))

    def _result(self, plan, status, code, text):
        """A goal ended: log and report it; a goal preempted by a later plan is expected."""
        preempted = plan != self.plans and code == FollowJointTrajectory.Result.INVALID_GOAL
        name = {GoalStatus.STATUS_SUCCEEDED: 'SUCCEEDED', GoalStatus.STATUS_ABORTED: 'ABORTED',
                GoalStatus.STATUS_CANCELED: 'CANCELED'}.get(status, str(status))
        self.results.append((plan, name, code, text))
        del self.results[:-100]
        if plan == self.plans and status != GoalStatus.STATUS_SUCCEEDED:
            self._own = False         # the controller brakes or holds: plan from its reference
        level = (DiagnosticStatus.OK if status == GoalStatus.STATUS_SUCCEEDED or preempted
                 else DiagnosticStatus.WARN)
        self.diag.report(level, 'execution', f'plan {plan}: {name} ({code}) {text}',
                         log=level != DiagnosticStatus.OK, throttle=False, plan=plan,
                         status=name, error_code='' if code is None else code,
                         error_string=text)
