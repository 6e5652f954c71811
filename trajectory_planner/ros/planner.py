"""The ``planner`` node: goals and via points in, limit-respecting joint trajectories out.

Subscribes ``goal`` (sensor_msgs/JointState: joints in any order, names must be the robot's),
``waypoints`` (trajectory_msgs/JointTrajectory; every ``time_from_start`` zero = time them from
the limits; optional velocities/accelerations per point) and ``joint_states``. Publishes the whole
plan on ``planned_trajectory`` (transient local, depth 1; q, qd, qdd at ``sample_rate``; header
stamp = plan start), streams the current setpoint on ``joint_command`` (one-point JointTrajectory
at ``command_rate``) and reports on ``/diagnostics``. ``~/cancel`` (std_srvs/Trigger) brings the
arm to rest with a synchronized deceleration within the acceleration limits. ``~/plan``
(trajectory_planner_interfaces/PlanTrajectory, handled in :mod:`.services`) is the offline
``trajectory-planner plan`` over ROS; it does not touch the running plan.

Where a plan starts: while a trajectory runs, from the current *setpoint* (q, qd, qdd): a new
goal replaces the running one with q and qd continuous (qdd too for the goal laws scurve and
quintic and the via methods scurve, quintic and polynomial; the others start from qdd = 0); after
its end, while the controller (or the stream) holds it, from its end, exactly at rest; when
idle (no plan yet, or the controller left it), from the measured ``joint_states`` (q and qd; qd
is zero when every joint is within ``rest_velocity``). Without a ``joint_states`` newer than
``joint_states_timeout`` nothing is planned.

Goal laws (``profile``, see :func:`~trajectory_planner.online.plan_goal`): ``auto`` (default) is
``scurve`` (time-optimal, jerk-limited, from q0, qd0, qdd0; within ``max_jerk`` or the robot's,
times ``jerk_scale``) with jerk limits, else ``trapezoidal`` (time-optimal, synchronized, qdd
steps at its switches); ``quintic`` (C2, slower) and ``cubic`` are timed to the limits.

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
instant: the previous plan evaluated there while it runs or holds its end (what the controller
follows), else the reference of the latest ``<controller>/controller_state`` (extrapolated with
its velocity and acceleration), else ``joint_states``. Each goal's result is logged and reported
on ``/diagnostics`` (``planner: execution``: status, error_code, error_string); a goal preempted
by the next plan ends ABORTED with INVALID_GOAL, which is expected and not an error. Once the
controller has the trajectory, the planner is no longer needed for it to be completed.

Every input topic is subscribed serialized (:mod:`.inbound`): a message over its byte limit,
with more than ``MAX_NAMES`` names, a string over ``MAX_STRING`` bytes or more than
``max_points`` points or poses is refused before it is deserialized, so no message holds up the
executor; the ``joint_command`` stream runs in a thread of its own (:mod:`.command_stream`).
Bad input (NaN/inf, wrong/duplicate/missing names, wrong lengths, empty messages, non-increasing
times, positions outside the joint limits, more than ``max_points`` points, times that need more
than the limits) is rejected with the reason in the log and on ``/diagnostics``; the node keeps
running and the running plan (or the held setpoint) continues unchanged.
"""

import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from trajectory_planner_interfaces.srv import PlanTrajectory

from ..cdr import CommandEncoder
from ..errors import KinematicsError, PlanningError
from ..execution import points_for
from ..kinematics import load_robot
from ..limits import check_point_limits, check_position_limits
from ..multipoint import METHODS as VIA_METHODS
from ..online import (
    PROFILES,
    MeasuredState,
    brake_from_state,
    check_limit_override,
    check_plan_samples,
    measured_start,
    peak_ratio,
    plan_ee,
    plan_goal,
    plan_waypoints,
    planning_jerk,
    planning_limits,
    sample_plan,
)
from . import convert, inbound, runtime, services
from .command_stream import SWITCH_INTERVAL, CommandStream
from .diagnostics import Diagnostics
from .params import declare, value
from .planner_execution import ControllerClient, ControllerExecution
from .planner_params import EXECUTION_MODES, PARAMETERS
from .planner_stream import StreamTiming, releasing

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
POINT_COST = 2.5e-4     # s per trajectory point from planning to the controller (measured ~0.2)


class PlannerNode(StreamTiming, ControllerExecution, Node):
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
        self._stream = None
        self._init_stream_timing()
        # the callback runs for every declaration too: it fills _cfg
        self.add_on_set_parameters_callback(self._on_set_parameters)
        params = declare(self, PARAMETERS[1:])
        for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
            self._cfg[name] = value(self, params[name])

        self._epoch_ns = self.get_clock().now().nanoseconds
        self._traj = None            # active plan, times in s since _epoch_ns
        self._measured = None        # (receive time s, q, qd)
        m = self._cfg['joint_states_margin']
        self._monitor = MeasuredState(self.joint_names, self._pos_lim, self._robot_v, m, 0.1, m,
                                      timeout=self._cfg['joint_states_timeout'])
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
            self._action = ControllerClient(self, f'{ctrl}/follow_joint_trajectory')
        # every input is taken serialized and checked for its size before it is deserialized
        self._inbound = inbound.Inbound(lambda: self._cfg['max_points'])
        subs = [('goal', 'goal', self._on_goal, 10),
                ('waypoints', 'waypoints', self._on_waypoints, 10),
                ('ee_goal', 'ee_goal', self._on_ee_goal, 10),
                ('ee_path', 'ee_path', self._on_ee_path, 10),
                ('joint_states', 'joint_states', self._on_joint_states, qos_profile_sensor_data)]
        if self.execution != 'stream':
            # best effort, as joint_states: a stalled planner must never hold up the
            # controller's loop, which publishes this state (a reliable reader can)
            subs.append(('controller_state', f'{ctrl}/controller_state',
                         self._on_controller_state, qos_profile_sensor_data))
        for what, topic, callback, qos in subs:
            inbound.subscribe(self, self._inbound, what, topic, callback, qos, self.diag.reject)
        self._cmd_cdr = CommandEncoder(self.joint_names)      # serialized setpoints
        self.create_service(Trigger, '~/cancel', self._on_cancel)
        self.create_service(PlanTrajectory, '~/plan',
                            services.callback(self, 'plan', services.fill_plan))
        self._warm_up()
        self._make_stream()
        self.create_timer(1.0, self._on_status)

    def _warm_up(self):
        """Plan one goal from a moving state before streaming: the first plan's one-time costs
        (importing Ruckig, a shared library loaded with the GIL held; measured: the first
        S-curve goal 7.9 ms, the third 0.85 ms) are paid before there is a stream to delay."""
        q = np.nan_to_num(self._pos_lim.mean(axis=1), nan=0.0, posinf=0.0, neginf=0.0)
        vmax, amax = self.limits()
        try:
            plan_goal(self._cfg['profile'], q, 0.1 * vmax, 0.0 * q, q, vmax, amax, 0.0,
                      self.joint_names, self.jerk_limits())[0].state(0.0)
        except ValueError:        # only a warm-up: the first real goal reports its own error
            pass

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
                if p.name in ('max_velocity', 'max_acceleration', 'max_jerk') and v is not None:
                    robot = getattr(self.robot.limits, p.name[len('max_'):])  # None: no jerk
                    v = check_limit_override(p.name, v, robot, self.joint_names)
                if isinstance(v, float) and not math.isfinite(v):
                    raise PlanningError(f'{p.name}: not finite ({v})')
            except PlanningError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            new[p.name] = v
        self._cfg.update(new)
        if 'command_rate' in new and self._stream is not None:
            self._stream.set_rate(new['command_rate'])
        return SetParametersResult(successful=True)

    def _make_stream(self):
        """The setpoint stream (execution: stream) in a thread of its own: it never waits for
        an input's deserialization, a plan or a service (:mod:`.command_stream`)."""
        if self._cfg.get('execution', 'action') == 'stream':
            if sys.getswitchinterval() > SWITCH_INTERVAL:
                sys.setswitchinterval(SWITCH_INTERVAL)
            self._stream = CommandStream(
                self._on_command, self._cfg['command_rate'], alive=self.context.ok,
                on_error=lambda exc: self._log.error(f'joint_command: {exc!r}'),
                priority=self._cfg['realtime_priority'], note=self._log.info)

    def limits(self):
        """Planning limits (vmax, amax) per joint: explicit or the robot's, times the scale."""
        c = self._cfg
        return planning_limits(self._robot_v, self._robot_a, c['max_velocity'],
                               c['max_acceleration'], c['velocity_scale'],
                               c['acceleration_scale'])

    def jerk_limits(self):
        """Planning jerk limits per joint (explicit or the robot's, times the scale) or None."""
        return planning_jerk(self.robot.limits.jerk, self._cfg['max_jerk'],
                             self._cfg['jerk_scale'])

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
        # the controller runs (or has finished) the plan sent last: that plan is its reference,
        # also after the end, where extrapolating controller_state would overshoot the stop. A
        # stream is that controller: after its plan it holds the end, and a plan from the
        # measured (still settling) state would make its setpoints jump
        if (self._own or self.execution == 'stream') and self._traj is not None:
            q, v, a = self.setpoint(t)
            return q, v, a, 'setpoint' if self.moving(t) else 'held setpoint'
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

    def _plan_time(self, points=0, what=None):
        """The time a new plan starts: now, or through a controller now + switch_lead + the
        time its ``points`` (an estimate) take to build, send and unpack as a Python message
        (POINT_COST each), so that it reaches the controller before it starts. Stream: see
        :meth:`.StreamTiming._stream_start` (``what``: the kind of request)."""
        if self.execution == 'stream':
            return self._stream_start(points, what)
        t = self._now()
        return t + self._cfg['switch_lead'] + POINT_COST * points

    def _on_controller_state(self, msg):
        try:
            arrays = convert.controller_reference(msg, self._names_t)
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
        now = self._now()
        status, text = self._monitor.update(js.stamp if js.stamp else now, js.q, qd)
        if status == 'refused':
            self.diag.reject('joint_states', text)
            return
        if status == 'restart' or (status == 'resumed' and self.execution != 'stream'):
            # the old plan and controller state belong to the arm before the jump: hold the
            # measured state (a stream holds it; a controller holds by itself). After a silence
            # a controller's own state tells where it is; a stream keeps its plan (a stalled
            # arm catches up with it, as before the silence)
            self._own, self._reference = False, None
            # one assignment: the stream's thread never sees the plan missing in between
            self._prev = None
            self._traj = (brake_from_state(js.q, 0.0 * qd, self.limits()[1], now,
                                           self.joint_names)
                          if self.execution == 'stream' else None)
            self.diag.report(DiagnosticStatus.WARN, 'joint_states', f'{text}: dropped the '
                             'running plan; planning from the measured state', throttle=False)
        elif status == 'resumed':
            self.diag.report(DiagnosticStatus.WARN, 'joint_states', f'{text}: streaming the '
                             'running plan on', throttle=False)
        first = self._measured is None
        self._measured = (now, js.q, qd)
        if first:
            self._on_status(throttle=False)    # tell waiting clients at once: goals accepted

    @releasing
    def _on_goal(self, msg):
        t_in = time.perf_counter()
        t = self._plan_time(self._last_points)     # its size is not known before planning
        try:
            js = convert.joint_state_to_arrays(msg, self._names_t, where='goal')
            check_point_limits(js.q, self.joint_names, self._pos_lim, 'goal.position')
            q0, v0, a0, src = self._start_state(t, 'goal')
            vmax, amax = self.limits()
            traj, note = plan_goal(self._cfg['profile'], q0, v0, a0, js.q, vmax, amax, t,
                                   self.joint_names, self.jerk_limits())
            check_position_limits(traj, self._pos_lim)
        except PlanningError as exc:
            self.diag.reject('goal', str(exc))
            return
        if note:
            self.diag.warn('goal', note)
        self._accept(traj, 'goal', src, t_in)

    @releasing
    def _on_waypoints(self, msg):
        t_in = time.perf_counter()
        last = msg.points[-1].time_from_start if msg.points else None
        duration = 0.0 if last is None else convert.duration_to_sec(last)
        try:
            check_plan_samples(duration, self._cfg['sample_rate'])    # before any work
            t = self._plan_time(len(msg.points) + duration * self._cfg['sample_rate'],
                                'waypoints')
            wp = convert.msg_to_waypoints(msg, self._names_t, self._pos_lim,
                                          self._cfg['max_points'])
            q0, v0, a0, src = self._start_state(t, 'waypoints')
            vmax, amax = self.limits()
            method = self._cfg['via_method' if wp.times is not None else 'untimed_via_method']
            traj = plan_waypoints(wp, q0, v0, a0, src, method, vmax, amax, t, self.joint_names,
                                  self._cfg['start_tolerance'], self.jerk_limits())
            check_position_limits(traj, self._pos_lim)
        except PlanningError as exc:
            self.diag.reject('waypoints', str(exc))
            return
        self._accept(traj, 'waypoints', src, t_in)

    @releasing
    def _on_ee(self, what, poses, t_in, count=1):
        """Plan a task-space motion from rest through ``poses()`` (the message's ``count``
        poses, read and validated first)."""
        t = self._plan_time(count, what)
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
        def poses():     # at most max_points poses: inbound refused more before reading them
            if not msg.poses:
                raise PlanningError('ee_path.poses: empty (give at least one pose)')
            return [convert.convert_pose(p.pose, f'ee_path.poses[{i}].pose')
                    for i, p in enumerate(msg.poses)]
        self._on_ee('ee_path', poses, time.perf_counter(), len(msg.poses))

    def _accept(self, traj, what, src, t_in=None):
        # sampled once: the message and the reported peaks come from the same samples (the
        # limits were verified exactly when planning; no second check_limits here). A plan
        # too long to sample is refused before it replaces the running one.
        try:
            t, q, qd, qdd = sample_plan(traj, self._cfg['sample_rate'])
        except PlanningError as exc:
            self.diag.reject(what, str(exc))
            return
        rel = t - traj.t0
        traj = self._install(traj)
        self.plans += 1
        self._last_points = t.size
        if self.execution == 'stream':
            self._stream.kick()       # the arm gets the new plan's first setpoint first
        else:
            self._execute(*points_for(traj, self._cfg['sample_rate']), self._stamp_ns(traj.t0))
        # published serialized: no Python message object per point (trajectory_planner.cdr)
        self._pub_plan.publish(convert.samples_to_cdr(self.joint_names, rel, q, qd, qdd,
                                                      stamp=self._stamp_ns(traj.t0)))
        handling = None if t_in is None else time.perf_counter() - t_in
        ratio = peak_ratio(qd, qdd, *self.limits())
        text = (f'planned {traj.duration:.3f} s from the {src} ({t.size} points, '
                f'sampled peak/limit {ratio:.3f})')
        self._log.info(f'{what}: {text}')
        self.diag.report(DiagnosticStatus.OK, what, text, log=False, throttle=False,
                         duration=f'{traj.duration:.6f}', points=t.size,
                         start=src, **({} if handling is None else
                                       {'handling_ms': f'{1e3 * handling:.3f}'}))

    @releasing
    def _on_cancel(self, request, response):
        t_in = time.perf_counter()
        t = self._plan_time()
        if self.moving(t) and not self._own and self.execution != 'stream':
            # the controller already left our plan (aborted): it brakes and holds by itself
            self._prev = self._traj = None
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
        if self._stream is not None:
            self._stream.stop()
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
        level = DiagnosticStatus.OK
        if self._measured is not None and not self.ready(t):
            level = DiagnosticStatus.WARN        # the arm was there and went silent
            text += f'; no joint_states for {t - self._measured[0]:.1f} s: not planning'
        self.diag.report(level, 'status', text, log=level != DiagnosticStatus.OK,
                         throttle=throttle, **values)


def main(args=None):
    """Run the planner node until Ctrl-C or shutdown; 2 when it cannot start."""
    return runtime.run_node(PlannerNode, 'planner', args)


if __name__ == '__main__':
    sys.exit(main())
