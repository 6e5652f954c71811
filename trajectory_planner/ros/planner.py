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
(:func:`~trajectory_planner.task_space.plan_ee_path`), both with a quintic time law fitted to the
joint limits. An all-zero quaternion means "orientation not given" (held); a unit quaternion is
slerped to where the arm has the freedom (on the planar lab arm: its yaw). They start at rest:
while a plan runs they are refused (send them after it or ``~/cancel`` first); when holding they
start from the held setpoint, when idle from ``joint_states`` at rest. Poses out of reach, through
a singularity or over the position limits are rejected with task_space's reason (path parameter,
time, position) on ``/diagnostics``.

Bad input (NaN/inf, wrong/duplicate/missing names, wrong lengths, empty messages, non-increasing
times, positions outside the joint limits, more than ``max_points`` points, times that need more
than the limits) is rejected with the reason in the log and on ``/diagnostics``; the node keeps
running and the running plan (or the held setpoint) continues unchanged.
"""

import math
import sys
import time

import numpy as np

from ..errors import PlanningError
from ..online import (
    A0_METHODS,
    PROFILES,
    brake_from_state,
    check_plan_positions,
    plan_goal,
    via_from_state,
)


# -- the node ---------------------------------------------------------------------------------
def _make_node_class():
    """Build the node class (imports rclpy lazily so the planning functions need no ROS)."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rcl_interfaces.msg import (
        FloatingPointRange,
        IntegerRange,
        ParameterDescriptor,
        ParameterType,
        SetParametersResult,
    )
    from rclpy.exceptions import ParameterUninitializedException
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

    from .. import multipoint
    from ..cdr import CommandEncoder
    from ..errors import KinematicsError
    from ..kinematics import load_robot
    from . import convert
    from .diagnostics import Diagnostics

    via_methods = tuple(getattr(multipoint, 'METHODS', ('spline', 'cubic', 'quintic', 'lspb')))

    def frange(lo, hi, text, read_only=False):
        return ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE, description=text, read_only=read_only,
            floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])

    class PlannerNode(Node):
        """Plans goals/waypoints from the current state and streams the setpoint."""

        def __init__(self, node_name='planner', **kwargs):
            super().__init__(node_name, **kwargs)
            self._log = self.get_logger()
            self.declare_parameter('robot', 'lab_3dof', ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING, read_only=True,
                description='builtin robot name or robot file path (joint names and limits)'))
            self.robot = load_robot(self.get_parameter('robot').value)
            self.joint_names = list(self.robot.joint_names)
            self._names_t = tuple(self.joint_names)
            lim = self.robot.limits
            self._pos_lim = np.asarray(lim.position, dtype=float)
            self._robot_v = np.asarray(lim.velocity, dtype=float)
            self._robot_a = np.asarray(lim.acceleration, dtype=float)
            self._cfg = {}
            self._timer = None
            self.add_on_set_parameters_callback(self._on_set_parameters)
            self.declare_parameter('profile', 'trapezoidal', ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING,
                description='goal law: ' + ' | '.join(PROFILES),
                additional_constraints='one of ' + ', '.join(PROFILES)))
            self.declare_parameter('via_method', 'cubic', ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING,
                description='via-point method for waypoints: ' + ' | '.join(via_methods),
                additional_constraints='one of ' + ', '.join(via_methods)))
            self.declare_parameter('velocity_scale', 1.0, frange(
                0.001, 1.0, 'fraction of the velocity limits used for planning'))
            self.declare_parameter('acceleration_scale', 1.0, frange(
                0.001, 1.0, 'fraction of the acceleration limits used for planning'))
            for name, what in (('max_velocity', 'velocity'), ('max_acceleration', 'acceleration')):
                self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
                    type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                    description=f'per-joint {what} limits (robot order, at most the robot\'s); '
                                f'unset = the robot file\'s'))
            self.declare_parameter('sample_rate', 100.0, frange(
                1.0, 10000.0, 'Hz of the samples on planned_trajectory'))
            self.declare_parameter('command_rate', 200.0, frange(
                1.0, 2000.0, 'Hz of the setpoint stream on joint_command'))
            self.declare_parameter('max_points', 1000, ParameterDescriptor(
                type=ParameterType.PARAMETER_INTEGER,
                description='largest number of points accepted on waypoints',
                integer_range=[IntegerRange(from_value=1, to_value=1000000, step=1)]))
            self.declare_parameter('joint_states_timeout', 0.5, frange(
                0.001, 3600.0, 's; no plan without joint_states newer than this'))
            self.declare_parameter('rest_velocity', 1e-3, frange(
                0.0, 1.0, 'idle start: measured |qd| at or below this on every joint counts as '
                'rest (v0 = 0; the arm settles to numerical noise, not to exactly zero)'))
            self.declare_parameter('start_tolerance', 0.05, frange(
                0.0, 10.0, 'largest distance of a waypoints point at t=0 from the start state'))
            for name in ('max_velocity', 'max_acceleration'):
                try:
                    self._cfg[name] = self.get_parameter(name).value
                except ParameterUninitializedException:
                    self._cfg[name] = None

            self._epoch_ns = self.get_clock().now().nanoseconds
            self._traj = None            # active plan, times in s since _epoch_ns
            self._measured = None        # (receive time s, q, qd)
            self.plans = 0
            self.diag = Diagnostics(self, hardware_id=self.robot.name)
            latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._pub_plan = self.create_publisher(JointTrajectory, 'planned_trajectory', latched)
            self._pub_cmd = self.create_publisher(JointTrajectory, 'joint_command', 10)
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

        # -- parameters -------------------------------------------------------------------
        def _on_set_parameters(self, params):
            new = {}
            n = len(self.joint_names)
            for p in params:
                v = p.value
                if p.name == 'profile' and v not in PROFILES:
                    return SetParametersResult(successful=False, reason=(
                        f'profile: {v!r} is not one of {", ".join(PROFILES)}'))
                if p.name == 'via_method' and v not in via_methods:
                    return SetParametersResult(successful=False, reason=(
                        f'via_method: {v!r} is not one of {", ".join(via_methods)}'))
                if p.name in ('max_velocity', 'max_acceleration') and v is not None:
                    arr = np.asarray(v, dtype=float)
                    robot = self._robot_v if p.name == 'max_velocity' else self._robot_a
                    if arr.shape != (n,):
                        return SetParametersResult(successful=False, reason=(
                            f'{p.name}: expected {n} values (robot order '
                            f'{", ".join(self.joint_names)}), got {arr.size}'))
                    bad = ~np.isfinite(arr) | (arr <= 0) | (arr > robot)
                    if bad.any():
                        j = int(np.argmax(bad))
                        return SetParametersResult(successful=False, reason=(
                            f'{p.name}[{j}] ({self.joint_names[j]}) = {arr[j]:g}: must be > 0 '
                            f'and at most the robot\'s limit {robot[j]:g}'))
                    v = arr
                if isinstance(v, float) and not math.isfinite(v):
                    return SetParametersResult(successful=False,
                                               reason=f'{p.name}: not finite ({v})')
                new[p.name] = v
            self._cfg.update(new)
            if 'command_rate' in new and self._timer is not None:
                self.destroy_timer(self._timer)
                self._make_timer()
            return SetParametersResult(successful=True)

        def _make_timer(self):
            self._timer = self.create_timer(1.0 / self._cfg['command_rate'], self._on_command)

        def limits(self):
            """Planning limits (vmax, amax) per joint: explicit or the robot's, times the scale."""
            vm = self._cfg['max_velocity']
            am = self._cfg['max_acceleration']
            vm = self._robot_v if vm is None else np.asarray(vm, dtype=float)
            am = self._robot_a if am is None else np.asarray(am, dtype=float)
            return vm * self._cfg['velocity_scale'], am * self._cfg['acceleration_scale']

        # -- time and state ---------------------------------------------------------------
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

        def _start_state(self, t, what):
            """(q0, v0, a0, source) to plan from; raises PlanningError without joint_states."""
            timeout = self._cfg['joint_states_timeout']
            if self._measured is None:
                raise PlanningError(f'{what}: no joint_states received yet; not planning')
            age = t - self._measured[0]
            if age > timeout:
                raise PlanningError(f'{what}: the last joint_states is {age:.3f} s old '
                                    f'(joint_states_timeout {timeout:g} s); not planning')
            if self.moving(t):
                q, v, a = self.setpoint(t)
                return q, v, a, 'setpoint'
            _, q, v = self._measured
            v = v.copy()
            if np.abs(v).max() <= self._cfg['rest_velocity']:
                v[:] = 0.0
            return q.copy(), v, np.zeros_like(q), 'joint_states'

        # -- callbacks --------------------------------------------------------------------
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
            t = self._now()
            try:
                js = convert.joint_state_to_arrays(msg, self._names_t, where='goal')
                convert.check_position_limits(js.q, self.joint_names, self._pos_lim,
                                              'goal.position')
                q0, v0, a0, src = self._start_state(t, 'goal')
                vmax, amax = self.limits()
                traj, note = plan_goal(self._cfg['profile'], q0, v0, a0, js.q, vmax, amax, t,
                                       self.joint_names)
                check_plan_positions(traj, self._pos_lim)
            except PlanningError as exc:
                self.diag.reject('goal', str(exc))
                return
            if note:
                self.diag.warn('goal', note)
            self._accept(traj, 'goal', src, t_in)

        def _on_waypoints(self, msg):
            t_in = time.perf_counter()
            t = self._now()
            try:
                traj, src = self._plan_waypoints(msg, t)
                check_plan_positions(traj, self._pos_lim)
            except PlanningError as exc:
                self.diag.reject('waypoints', str(exc))
                return
            self._accept(traj, 'waypoints', src, t_in)

        def _plan_waypoints(self, msg, t):
            wp = convert.msg_to_waypoints(msg, self._names_t, self._pos_lim,
                                          self._cfg['max_points'])
            q0, v0, a0, src = self._start_state(t, 'waypoints')
            Q, times = wp.q, wp.times
            qd, qdd = wp.qd, wp.qdd
            n = len(self.joint_names)
            for arr, given, field in ((qd, wp.qd_given, 'velocities'),
                                      (qdd, wp.qdd_given, 'accelerations')):
                if arr is None:
                    continue
                if not given.all():
                    i = int(np.argmin(given))
                    raise PlanningError(f'waypoints.points[{i}].{field}: missing (give them at '
                                        f'every point or at none)')
                if np.any(arr[-1] != 0.0):
                    raise PlanningError(f'waypoints.points[{len(Q) - 1}].{field}: the last '
                                        f'point must be at rest (all zero)')
            tol = self._cfg['start_tolerance']
            gap = np.abs(Q[0] - q0)
            first_is_start = times is not None and times[0] == 0.0
            if first_is_start and gap.max() > tol:
                j = int(np.argmax(gap))
                raise PlanningError(
                    f'waypoints.points[0]: at time_from_start 0 but {self.joint_names[j]} is '
                    f'{gap[j]:.4g} from the start state ({src}; start_tolerance {tol:g}); give '
                    f'it a time > 0 or start at the current position')
            if first_is_start or (times is None and gap.max() <= tol):
                Q = Q.copy()
                Q[0] = q0            # start exactly at the start state
            else:
                Q = np.vstack([q0, Q])
                times = None if times is None else np.concatenate([[0.0], times])
                qd = None if qd is None else np.vstack([v0, qd])
                qdd = None if qdd is None else np.vstack([a0, qdd])
            if len(Q) < 2:
                raise PlanningError('waypoints: the only point is the start state; nothing to '
                                    'plan (send a goal to hold)')
            vmax, amax = self.limits()
            kw = {}
            method = self._cfg['via_method']
            if qd is not None:
                qd = qd.copy()
                qd[0] = v0
                if qdd is not None:
                    qdd = qdd.copy()
                    qdd[0] = a0
                    method, kw = 'quintic', {'velocities': qd, 'accelerations': qdd}
                else:
                    method, kw = 'cubic', {'velocities': qd}
            # only 'quintic' and 'polynomial' impose a start acceleration; the cubic methods
            # cannot, so they get a0 = 0 (q and qd stay continuous at a replan, qdd may jump)
            a0 = a0 if method in A0_METHODS else np.zeros(n)
            if times is None:
                return via_from_state(Q, method, vmax, amax, v0, a0, t, self.joint_names,
                                      **kw), src
            traj = multipoint.plan_via(Q, times + t, method, vmax, amax, v0=v0, vf=np.zeros(n),
                                       a0=a0, joint_names=self.joint_names, **kw)
            return traj, src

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

        def _plan_ee(self, what, poses, t):
            """TaskPlan through ``poses`` [(position, quaternion or None)] from the rest state."""
            from .. import task_space
            q0, src = self._ee_start(t, what)
            vmax, amax = self.limits()
            if what == 'ee_goal':
                plan = task_space.plan_ee_goal(self.robot, q0, poses[0], vmax=vmax, amax=amax,
                                               t0=t)
            else:
                plan = task_space.plan_ee_path(self.robot, q0, poses, vmax=vmax, amax=amax,
                                               t0=t)
            traj = plan.trajectory
            traj.joint_names = list(self.joint_names)
            check_plan_positions(traj, self._pos_lim)
            return traj, src

        def _on_ee_goal(self, msg):
            t_in = time.perf_counter()
            t = self._now()
            try:
                pose = convert.convert_pose(msg.pose, 'ee_goal.pose')
                traj, src = self._plan_ee('ee_goal', [pose], t)
            except (PlanningError, KinematicsError) as exc:
                self.diag.reject('ee_goal', str(exc))
                return
            self._accept(traj, 'ee_goal', src, t_in)

        def _on_ee_path(self, msg):
            t_in = time.perf_counter()
            t = self._now()
            try:
                if not msg.poses:
                    raise PlanningError('ee_path.poses: empty (give at least one pose)')
                if len(msg.poses) > self._cfg['max_points']:
                    raise PlanningError(f'ee_path.poses: {len(msg.poses)} poses, more than '
                                        f'max_points ({self._cfg["max_points"]})')
                poses = [convert.convert_pose(p.pose, f'ee_path.poses[{i}].pose')
                         for i, p in enumerate(msg.poses)]
                traj, src = self._plan_ee('ee_path', poses, t)
            except (PlanningError, KinematicsError) as exc:
                self.diag.reject('ee_path', str(exc))
                return
            self._accept(traj, 'ee_path', src, t_in)

        def _accept(self, traj, what, src, t_in=None):
            self._traj = traj
            self.plans += 1
            self._on_command()            # the arm gets the new plan's first setpoint first
            if self._timer is not None:
                self._timer.reset()
            # sampled once: the message and the reported peaks come from the same samples (the
            # limits were verified exactly when planning; no second check_limits here)
            t = traj.times(self._cfg['sample_rate'])
            if hasattr(traj, 'sample_at'):              # q, qd, qdd in one pass
                _, q, qd, qdd = traj.sample_at(t)
            else:
                q, qd, qdd = traj.evaluate(t, 0), traj.evaluate(t, 1), traj.evaluate(t, 2)
            # published serialized: no Python message object per point (trajectory_planner.cdr)
            self._pub_plan.publish(convert.samples_to_cdr(self.joint_names, t - traj.t0, q, qd,
                                                          qdd, stamp=self._stamp_ns(traj.t0)))
            handling = None if t_in is None else time.perf_counter() - t_in
            vmax, amax = self.limits()
            ratio = max(float((np.abs(qd) / vmax).max()), float((np.abs(qdd) / amax).max()))
            text = (f'planned {traj.duration:.3f} s from the {src} ({t.size} points, '
                    f'sampled peak/limit {ratio:.3f})')
            self._log.info(f'{what}: {text}')
            self.diag.report(DiagnosticStatus.OK, what, text, log=False, throttle=False,
                             duration=f'{traj.duration:.6f}', points=t.size,
                             start=src, **({} if handling is None else
                                           {'handling_ms': f'{1e3 * handling:.3f}'}))

        def _on_command(self):
            t = self._now()
            sp = self.setpoint(t)
            if sp is None:
                return
            # stamped with the time the setpoint was evaluated at (the plan's clock)
            self._pub_cmd.publish(self._cmd_cdr.encode(*sp, stamp=self._stamp_ns(t)))

        def _on_cancel(self, request, response):
            t_in = time.perf_counter()
            t = self._now()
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

        def ready(self, t=None):
            """True when a joint_states message is recent enough to plan from."""
            t = self._now() if t is None else t
            return (self._measured is not None
                    and t - self._measured[0] <= self._cfg['joint_states_timeout'])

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

    return PlannerNode


def __getattr__(name):
    if name == 'PlannerNode':
        cls = _make_node_class()
        globals()['PlannerNode'] = cls
        return cls
    raise AttributeError(name)


def main(args=None):
    """Run the planner node until Ctrl-C or shutdown; 2 when it cannot start."""
    from .runtime import run_node
    return run_node(lambda: _make_node_class()(), 'planner', args)


if __name__ == '__main__':
    sys.exit(main())
