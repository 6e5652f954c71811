"""The planner's execution through a joint trajectory controller: a plan handed over as one
control_msgs/action/FollowJointTrajectory goal (or on ``<controller>/joint_trajectory``), and
the goals' results logged and reported on ``/diagnostics`` (``planner: execution``).

:class:`ControllerExecution` is a mixin of :class:`~trajectory_planner.ros.planner.PlannerNode`;
it uses the node's ``joint_names``, ``plans``, ``results``, ``diag``, ``_own``, ``_goal``,
``_action``, ``_pub_traj`` and ``_controller_ns``.
"""

from action_msgs.msg import GoalStatus
from control_msgs.action import FollowJointTrajectory
from diagnostic_msgs.msg import DiagnosticStatus

from . import convert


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
