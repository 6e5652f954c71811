"""The ``planner`` node: goals and via points in, limit-respecting joint trajectories out.

Subscribes ``goal`` (sensor_msgs/JointState: joints in any order, names must be the robot's),
``waypoints`` (trajectory_msgs/JointTrajectory; every ``time_from_start`` zero = time them from
the limits; optional velocities/accelerations per point) and ``joint_states``. Publishes the whole
plan on ``planned_trajectory`` (transient local, depth 1; q, qd, qdd at ``sample_rate``; header
stamp = plan start), streams the current setpoint on ``joint_command`` (one-point JointTrajectory
at ``command_rate``) and reports on ``/diagnostics``. ``~/cancel`` (std_srvs/Trigger) brings the
arm to rest with a synchronized deceleration within the acceleration limits.

Where a plan starts: while a trajectory runs, from the current *setpoint* (q, qd, qdd), so that a
new goal replaces the running one with q and qd continuous (and qdd too for ``profile:=quintic``;
for waypoints only with ``via_method`` quintic or polynomial, the methods that impose a start
acceleration: cubic, spline and lspb start from qdd = 0, so at such a replan the acceleration may
jump while q and qd stay continuous); when idle, from the measured ``joint_states`` (q and qd;
qd counts as zero when every joint is within ``rest_velocity``, the noise floor of an arm at
rest). Without a ``joint_states`` message
newer than ``joint_states_timeout`` nothing is planned.

Goal profiles (parameter ``profile``):

- ``trapezoidal`` (default): the time-optimal synchronized trapezoid (bang-coast-bang velocity
  profile) from the start state (q0, qd0) to the goal at rest: the slowest joint reaches its
  velocity or acceleration limit, the others are stretched to arrive at the same time. This is
  what a user of an industrial controller expects from "go there as fast as the limits allow".
  q and qd are continuous, qdd steps at the switches (as with any trapezoid).
- ``quintic``: one quintic per joint from (q0, qd0, qdd0) to the goal at rest, with the shortest
  duration that keeps every joint within its limits; C2 (no acceleration steps), slower.
- ``cubic``: the lecture's cubic from (q0, qd0), limit-timed the same way.

End-effector motions: ``ee_goal`` (geometry_msgs/PoseStamped) is a straight line of the end
effector from the current pose to the goal (:func:`~trajectory_planner.task_space.plan_ee_goal`),
``ee_path`` (nav_msgs/Path) a C2 spline through its poses
(:func:`~trajectory_planner.task_space.plan_ee_path`); the line with a quintic time law fitted to
the joint limits, the path with the fastest motion along it within them (time_optimal). An
all-zero quaternion means "orientation not given" (held); a unit quaternion is slerped to where
the arm has the freedom (on the planar lab arm: its yaw). They start at rest:
while a plan runs they are refused (send them after it or ``~/cancel`` first); when holding they
start from the held setpoint, when idle from ``joint_states`` at rest. Poses out of reach, through
a singularity or over the position limits are rejected with task_space's reason (path parameter,
time, position) on ``/diagnostics``.

Execution (parameter ``execution``): ``action`` (default) sends every plan, sampled at
``sample_rate`` with positions, velocities and accelerations, as one
control_msgs/action/FollowJointTrajectory goal to ``<controller>/follow_joint_trajectory``;
``topic`` publishes it on ``<controller>/joint_trajectory``; ``stream`` is the old setpoint stream
on ``joint_command`` at ``command_rate``. With the controller, a plan made at time t starts at
``t + switch_lead`` (its header stamp): the controller keeps running the previous trajectory until
then and switches there, and the plan starts from the state the controller's reference has at that
instant: the previous plan evaluated there while it runs (that is what the controller follows),
else the reference of the latest ``<controller>/controller_state`` (extrapolated with its
velocity and acceleration), else ``joint_states``. Each goal's result is logged and reported on
``/diagnostics`` (``planner: execution``: status, error_code, error_string); a goal preempted by
the next plan ends ABORTED with INVALID_GOAL, which is expected and not an error. Once the
controller has the trajectory, the planner is no longer needed for it to be completed.

Bad input (NaN/inf, wrong/duplicate/missing names, wrong lengths, empty messages, non-increasing
times, positions outside the joint limits, more than ``max_points`` points, times that need more
than the limits) is rejected with the reason in the log and on ``/diagnostics``; the node keeps
running and the running plan (or the held setpoint) continues unchanged.
"""

import math
import sys
import time

import numpy as np
from action_msgs.msg import GoalStatus
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..cdr import CommandEncoder
from ..errors import KinematicsError, PlanningError
from ..execution import points_for
from ..kinematics import load_robot
from ..limits import check_point_limits, check_position_limits
from ..multipoint import METHODS as VIA_METHODS
from ..online import (
    PROFILES,
    brake_from_state,
    check_limit_override,
    check_plan_samples,
    measured_start,
    peak_ratio,
    plan_ee,
    plan_goal,
    plan_waypoints,
    planning_limits,
    sample_plan,
)
from . import convert, runtime
from .diagnostics import Diagnostics
from .params import Param, declare, value

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# 'robot' comes first: the on-set callback checks the others against its limits
PARAMETERS = (
    Param('robot', 'lab_3dof', 'builtin robot name or robot file path (joint names and limits)',
          read_only=True),
    Param('profile', 'trapezoidal', 'goal law: ' + ' | '.join(PROFILES),
          constraints='one of ' + ', '.join(PROFILES)),
    Param('via_method', 'cubic', 'via-point method for waypoints: ' + ' | '.join(VIA_METHODS),
          constraints='one of ' + ', '.join(VIA_METHODS)),
    Param('untimed_via_method', 'time_optimal', 'via-point method for waypoints whose times '
          'are all zero (timed from the limits): ' + ' | '.join(VIA_METHODS),
          constraints='one of ' + ', '.join(VIA_METHODS)),
    Param('velocity_scale', 1.0, 'fraction of the velocity limits used for planning',
          range=(0.001, 1.0)),
    Param('acceleration_scale', 1.0, 'fraction of the acceleration limits used for planning',
          range=(0.001, 1.0)),
    Param('max_velocity', Parameter.Type.DOUBLE_ARRAY, "per-joint velocity limits (robot "
          "order, at most the robot's); unset = the robot file's"),
    Param('max_acceleration', Parameter.Type.DOUBLE_ARRAY, "per-joint acceleration limits "
          "(robot order, at most the robot's); unset = the robot file's"),
    Param('sample_rate', 100.0, 'Hz of the samples on planned_trajectory', range=(1.0, 10000.0)),
    Param('command_rate', 200.0, 'Hz of the setpoint stream on joint_command',
          range=(1.0, 2000.0)),
    Param('max_points', 1000, 'largest number of points accepted on waypoints',
          range=(1, 1000000)),
    Param('joint_states_timeout', 0.5, 's; no plan without joint_states newer than this',
          range=(0.001, 3600.0)),
    Param('rest_velocity', 1e-3, 'idle start: measured |qd| at or below this on every joint '
          'counts as rest (v0 = 0; the arm settles to numerical noise, not to exactly zero)',
          range=(0.0, 1.0)),
    Param('start_tolerance', 0.05, 'largest distance of a waypoints point at t=0 from the start '
          'state', range=(0.0, 10.0)),
    Param('execution', 'action', "how plans reach the arm: 'action' (FollowJointTrajectory "
          "goal), 'topic' (<controller>/joint_trajectory), 'stream' (joint_command setpoints)",
          read_only=True, constraints='one of ' + ', '.join(('action', 'topic', 'stream'))),
    Param('controller', 'sim_arm', 'namespace of the joint trajectory controller: its '
          'follow_joint_trajectory, joint_trajectory and controller_state', read_only=True),
    Param('switch_lead', 0.05, 's from planning to the plan\'s start time (header stamp): the '
          'time the trajectory has to reach the controller', range=(0.0, 1.0)),
)
EXECUTION_MODES = ('action', 'topic', 'stream')
POINT_COST = 2.5e-4     # s per trajectory point from planning to the controller (measured ~0.2)


class PlannerNode(Node):
    """Plans goals/waypoints from the current state and streams the setpoint."""

    def __init__(self, node_name='planner', **kwargs):
        super().__init__(node_name, **kwargs)
        self._log = self.get_logger()
        robot_param = declare(self, PARAMETERS[:1])['robot']
        self.robot = load_robot(value(self, robot_param))
        self.joint_names = list(self.robot.joint_names)
        self._names_t = tuple(self.joint_names)
        lim = self.robot.limits
        self._pos_lim = np.asarray(lim.position, dtype=float)
        self._robot_v = np.asarray(lim.velocity, dtype=float)
        self._robot_a = np.asarray(lim.acceleration, dtype=float)
        self._cfg = {}
        self._timer = None
        # the callback runs for every declaration too: it fills _cfg
        self.add_on_set_parameters_callback(self._on_set_parameters)
        params = declare(self, PARAMETERS[1:])
        for name in ('max_velocity', 'max_acceleration'):
            self._cfg[name] = value(self, params[name])

        self._epoch_ns = self.get_clock().now().nanoseconds
        self._traj = None            # active plan, times in s since _epoch_ns
        self._measured = None        # (receive time s, q, qd)
        self.plans = 0
        self.diag = Diagnostics(self, hardware_id=self.robot.name)
        self._pub_plan = self.create_publisher(JointTrajectory, 'planned_trajectory', LATCHED)
        self.execution = self._cfg['execution']
        if self.execution not in EXECUTION_MODES:
            raise PlanningError(f'execution: {self.execution!r} is not one of '
                                f'{", ".join(EXECUTION_MODES)}')
        ctrl = self._controller_ns = self._cfg['controller'].rstrip('/')
        self._own = False            # True while the controller runs the plan sent last
        self._reference = None       # (stamp s, q, qd, qdd) of the latest controller_state
        self.results = []            # (status, error_code, error_string) of finished goals
        self._goal = None            # handle of the goal sent last
        self._last_points = 0        # size of the last plan (the next goal's lead)
        self._pub_cmd = self._pub_traj = self._action = None
        if self.execution == 'stream':
            self._pub_cmd = self.create_publisher(JointTrajectory, 'joint_command', 10)
        elif self.execution == 'topic':
            self._pub_traj = self.create_publisher(JointTrajectory, f'{ctrl}/joint_trajectory',
                                                   10)
        else:
            self._action = ActionClient(self, FollowJointTrajectory,
                                        f'{ctrl}/follow_joint_trajectory')
        if self.execution != 'stream':
            # best effort, as joint_states: a stalled planner must never hold up the
            # controller's loop, which publishes this state (a reliable reader can)
            self.create_subscription(JointTrajectoryControllerState, f'{ctrl}/controller_state',
                                     self._on_controller_state, qos_profile_sensor_data)
        self._cmd_cdr = CommandEncoder(self.joint_names)      # serialized setpoints
        self.create_subscription(JointState, 'goal', self._on_goal, 10)
        self.create_subscription(JointTrajectory, 'waypoints', self._on_waypoints, 10)
        self.create_subscription(PoseStamped, 'ee_goal', self._on_ee_goal, 10)
        self.create_subscription(Path, 'ee_path', self._on_ee_path, 10)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                 qos_profile_sensor_data)
        self.create_service(Trigger, '~/cancel', self._on_cancel)
        self._make_timer()
        self.create_timer(1.0, self._on_status)

    # -- parameters -----------------------------------------------------------------------
    def _on_set_parameters(self, params):
        new = {}
        for p in params:
            v = p.value
            try:
                if p.name == 'profile' and v not in PROFILES:
                    raise PlanningError(f'profile: {v!r} is not one of {", ".join(PROFILES)}')
                if p.name in ('via_method', 'untimed_via_method') and v not in VIA_METHODS:
                    raise PlanningError(f'{p.name}: {v!r} is not one of '
                                        f'{", ".join(VIA_METHODS)}')
                if p.name in ('max_velocity', 'max_acceleration') and v is not None:
                    robot = self._robot_v if p.name == 'max_velocity' else self._robot_a
                    v = check_limit_override(p.name, v, robot, self.joint_names)
                if isinstance(v, float) and not math.isfinite(v):
                    raise PlanningError(f'{p.name}: not finite ({v})')
            except PlanningError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            new[p.name] = v
        self._cfg.update(new)
        if 'command_rate' in new and self._timer is not None:
            self.destroy_timer(self._timer)
            self._make_timer()
        return SetParametersResult(successful=True)

    def _make_timer(self):
        if self._cfg.get('execution', 'action') == 'stream':
            self._timer = self.create_timer(1.0 / self._cfg['command_rate'], self._on_command)

    def limits(self):
        """Planning limits (vmax, amax) per joint: explicit or the robot's, times the scale."""
        c = self._cfg
        return planning_limits(self._robot_v, self._robot_a, c['max_velocity'],
                               c['max_acceleration'], c['velocity_scale'],
                               c['acceleration_scale'])

    # -- time and state -------------------------------------------------------------------
    def _now(self):
        return (self.get_clock().now().nanoseconds - self._epoch_ns) * 1e-9

    def _stamp_ns(self, t):
        """(sec, nanosec) of plan time t (the header stamp, without an rclpy Time)."""
        return divmod(self._epoch_ns + int(round(t * 1e9)), 1_000_000_000)

    def moving(self, t=None):
        """True while the active plan has not reached its end."""
        t = self._now() if t is None else t
        return self._traj is not None and t < self._traj.tf

    def setpoint(self, t):
        """(q, qd, qdd) of the active plan at t, or None before the first plan."""
        if self._traj is None:
            return None
        return self._traj.state(t)

    def ready(self, t=None):
        """True when a joint_states message is recent enough to plan from."""
        t = self._now() if t is None else t
        return (self._measured is not None
                and t - self._measured[0] <= self._cfg['joint_states_timeout'])

    def _start_state(self, t, what):
        """(q0, v0, a0, source) to plan from; raises PlanningError without joint_states."""
        timeout = self._cfg['joint_states_timeout']
        if self._measured is None:
            raise PlanningError(f'{what}: no joint_states received yet; not planning')
        now = self._now()             # t may be later: the plan's start (switch_lead)
        age = now - self._measured[0]
        if age > timeout:
            raise PlanningError(f'{what}: the last joint_states is {age:.3f} s old '
                                f'(joint_states_timeout {timeout:g} s); not planning')
        if self.moving(t) and (self._own or self.execution == 'stream'):
            q, v, a = self.setpoint(t)
            return q, v, a, 'setpoint'
        if self._reference is not None and now - self._reference[0] <= timeout:
            ts, q, v, a = self._reference
            dt = max(t - ts, 0.0)
            if np.all(np.abs(v) <= self._cfg['rest_velocity']) and not np.any(a):
                return q, np.zeros_like(v), np.zeros_like(a), 'controller reference'
            return (q + v * dt + 0.5 * a * dt * dt, v + a * dt, a.copy(),
                    'controller reference')
        _, q, v = self._measured
        src = 'joint_states'
        if self.execution != 'stream':
            src += (' (no controller_state)' if self._reference is None else
                    f' (controller_state {now - self._reference[0]:.3f} s old)')
        return (*measured_start(q, v, self._cfg['rest_velocity']), src)

    def _plan_time(self, points=0):
        """The time a new plan starts: now, or through a controller now + switch_lead + the
        time its ``points`` (an estimate) take to build, send and unpack as a Python message
        (POINT_COST each), so that it reaches the controller before it starts."""
        t = self._now()
        if self.execution == 'stream':
            return t
        return t + self._cfg['switch_lead'] + POINT_COST * points

    def _on_controller_state(self, msg):
        try:
            ref = msg.reference
            names = tuple(msg.joint_names)
            if names != self._names_t:
                raise PlanningError(f'controller_state.joint_names: {list(names)} are not the '
                                    f'robot\'s {self.joint_names}')
            n = len(names)
            arrays = [np.asarray(v, dtype=float) if len(v) == n else np.zeros(n)
                      for v in (ref.positions, ref.velocities, ref.accelerations)]
            if len(ref.positions) != n or not all(np.all(np.isfinite(a)) for a in arrays):
                raise PlanningError('controller_state.reference: positions missing or not '
                                    'finite')
        except PlanningError as exc:
            self.diag.reject('controller_state', str(exc))
            return
        stamp = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                 - self._epoch_ns) * 1e-9
        self._reference = (stamp, *arrays)

    def _ee_start(self, t, what):
        """(q0, src) for a task-space motion: it starts at rest, so refuse while moving."""
        if self.moving(t):
            raise PlanningError(
                f'{what}: task-space motions start at rest and the arm is moving (the '
                f'running plan ends in {self._traj.tf - t:.3f} s); send it when the motion '
                f'has ended or call ~/cancel first')
        q0, v0, _, src = self._start_state(t, what)
        if self._traj is not None:
            # holding the end of the last plan: start from that setpoint, exactly at rest
            # (the command stays continuous; the measured qd is only the tracking transient)
            return self._traj.position(self._traj.tf), 'held setpoint'
        if np.any(v0):
            raise PlanningError(
                f'{what}: task-space motions start at rest and joint_states reports |qd| '
                f'up to {np.abs(v0).max():.3g} rad/s (rest_velocity '
                f'{self._cfg["rest_velocity"]:g}); wait until the arm has settled')
        return q0, src

    # -- callbacks ------------------------------------------------------------------------
    def _on_joint_states(self, msg):
        try:
            js = convert.joint_state_to_arrays(msg, self._names_t)
        except PlanningError as exc:
            self.diag.reject('joint_states', str(exc))
            return
        qd = js.qd if js.qd is not None else np.zeros_like(js.q)
        first = self._measured is None
        self._measured = (self._now(), js.q, qd)
        if first:
            self._on_status(throttle=False)    # tell waiting clients at once: goals accepted

    def _on_goal(self, msg):
        t_in = time.perf_counter()
        t = self._plan_time(self._last_points)     # its size is not known before planning
        try:
            js = convert.joint_state_to_arrays(msg, self._names_t, where='goal')
            check_point_limits(js.q, self.joint_names, self._pos_lim, 'goal.position')
            q0, v0, a0, src = self._start_state(t, 'goal')
            vmax, amax = self.limits()
            traj, note = plan_goal(self._cfg['profile'], q0, v0, a0, js.q, vmax, amax, t,
                                   self.joint_names)
            check_position_limits(traj, self._pos_lim)
        except PlanningError as exc:
            self.diag.reject('goal', str(exc))
            return
        if note:
            self.diag.warn('goal', note)
        self._accept(traj, 'goal', src, t_in)

    def _on_waypoints(self, msg):
        t_in = time.perf_counter()
        last = msg.points[-1].time_from_start if msg.points else None
        duration = 0.0 if last is None else convert.duration_to_sec(last)
        try:
            check_plan_samples(duration, self._cfg['sample_rate'])    # before any work
            t = self._plan_time(len(msg.points) + duration * self._cfg['sample_rate'])
            wp = convert.msg_to_waypoints(msg, self._names_t, self._pos_lim,
                                          self._cfg['max_points'])
            q0, v0, a0, src = self._start_state(t, 'waypoints')
            vmax, amax = self.limits()
            method = self._cfg['via_method' if wp.times is not None else 'untimed_via_method']
            traj = plan_waypoints(wp, q0, v0, a0, src, method, vmax, amax, t,
                                  self.joint_names, self._cfg['start_tolerance'])
            check_position_limits(traj, self._pos_lim)
        except PlanningError as exc:
            self.diag.reject('waypoints', str(exc))
            return
        self._accept(traj, 'waypoints', src, t_in)

    def _on_ee(self, what, poses, t_in):
        """Plan a task-space motion from rest through ``poses()`` (the message's poses, read and
        validated first)."""
        t = self._plan_time()
        try:
            targets = poses()
            q0, src = self._ee_start(t, what)
            vmax, amax = self.limits()
            traj = plan_ee(self.robot, q0, targets, vmax, amax, t, self.joint_names,
                           self._pos_lim, path=what == 'ee_path')
        except (PlanningError, KinematicsError) as exc:
            self.diag.reject(what, str(exc))
            return
        self._accept(traj, what, src, t_in)

    def _on_ee_goal(self, msg):
        self._on_ee('ee_goal', lambda: [convert.convert_pose(msg.pose, 'ee_goal.pose')],
                    time.perf_counter())

    def _on_ee_path(self, msg):
        def poses():
            if not msg.poses:
                raise PlanningError('ee_path.poses: empty (give at least one pose)')
            if len(msg.poses) > self._cfg['max_points']:
                raise PlanningError(f'ee_path.poses: {len(msg.poses)} poses, more than '
                                    f'max_points ({self._cfg["max_points"]})')
            return [convert.convert_pose(p.pose, f'ee_path.poses[{i}].pose')
                    for i, p in enumerate(msg.poses)]
        self._on_ee('ee_path', poses, time.perf_counter())

    def _accept(self, traj, what, src, t_in=None):
        # sampled once: the message and the reported peaks come from the same samples (the
        # limits were verified exactly when planning; no second check_limits here). A plan
        # too long to sample is refused before it replaces the running one.
        try:
            t, q, qd, qdd = sample_plan(traj, self._cfg['sample_rate'])
        except PlanningError as exc:
            self.diag.reject(what, str(exc))
            return
        self._traj = traj
        self.plans += 1
        self._last_points = t.size
        if self.execution == 'stream':
            self._on_command()        # the arm gets the new plan's first setpoint first
            if self._timer is not None:
                self._timer.reset()
        else:
            self._execute(*points_for(traj, self._cfg['sample_rate']), self._stamp_ns(traj.t0))
        # published serialized: no Python message object per point (trajectory_planner.cdr)
        self._pub_plan.publish(convert.samples_to_cdr(self.joint_names, t - traj.t0, q, qd,
                                                      qdd, stamp=self._stamp_ns(traj.t0)))
        handling = None if t_in is None else time.perf_counter() - t_in
        ratio = peak_ratio(qd, qdd, *self.limits())
        text = (f'planned {traj.duration:.3f} s from the {src} ({t.size} points, '
                f'sampled peak/limit {ratio:.3f})')
        self._log.info(f'{what}: {text}')
        self.diag.report(DiagnosticStatus.OK, what, text, log=False, throttle=False,
                         duration=f'{traj.duration:.6f}', points=t.size,
                         start=src, **({} if handling is None else
                                       {'handling_ms': f'{1e3 * handling:.3f}'}))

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

    def _on_command(self):
        t = self._now()
        sp = self.setpoint(t)
        if sp is None:
            return
        # stamped with the time the setpoint was evaluated at (the plan's clock)
        self._pub_cmd.publish(self._cmd_cdr.encode(*sp, stamp=self._stamp_ns(t)))

    def _on_cancel(self, request, response):
        t_in = time.perf_counter()
        t = self._plan_time()
        if self.moving(t) and not self._own and self.execution != 'stream':
            # the controller already left our plan (aborted): it brakes and holds by itself
            self._traj = None
        if not self.moving(t):
            response.success = True
            response.message = 'not moving; holding the current setpoint'
            return response
        q, v, _ = self.setpoint(t)
        _, amax = self.limits()
        traj = brake_from_state(q, v, amax, t, self.joint_names)
        self._accept(traj, 'cancel', 'setpoint', t_in)
        response.success = True
        response.message = f'stopping in {traj.duration:.3f} s'
        return response

    def destroy_node(self):
        """Destroy the action client before the node (as the rclpy action examples do): its
        waitable is otherwise torn down with the node while the executor may still hold it."""
        if self._action is not None:
            self._action.destroy()
            self._action = None
        return super().destroy_node()

    def _on_status(self, throttle=True):
        t = self._now()
        values = {'plans': self.plans, 'ready': 'true' if self.ready(t) else 'false'}
        if self.moving(t):
            text = 'moving'
            values['remaining'] = f'{self._traj.tf - t:.3f}'
        else:
            text = 'idle' if self._traj is None else 'holding'
        self.diag.report(DiagnosticStatus.OK, 'status', text, log=False, throttle=throttle,
                         **values)


def main(args=None):
    """Run the planner node until Ctrl-C or shutdown; 2 when it cannot start."""
    return runtime.run_node(PlannerNode, 'planner', args)


if __name__ == '__main__':
    sys.exit(main())
