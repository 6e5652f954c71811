"""``sim_arm`` node: a simulated arm driven as a joint trajectory controller (ros2_control's JTC),
or by the ``joint_command`` setpoint stream; it publishes ``joint_states``.

The arm (:class:`trajectory_planner.control.SimArm`, joint-space PD tracking
``qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q)`` with the joint limits enforced) is integrated at
``control_rate`` in a dedicated thread with absolute ``time.perf_counter`` deadlines: it sleeps
until ``busy_wait_us`` before each deadline and spins the rest (rclpy timers at 1 kHz cost about
twice the CPU here and drift). Every ``round(control_rate / publish_rate)``-th step publishes
``joint_states`` (position, velocity) from that thread.

Whole trajectories: ``~/follow_joint_trajectory`` (control_msgs/action/FollowJointTrajectory)
and ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory) in, ``~/controller_state``
(control_msgs/msg/JointTrajectoryControllerState) out at ``state_publish_rate``; see
:mod:`trajectory_planner.ros.trajectory_controller` and :mod:`trajectory_planner.execution`.
The stream: ``joint_command`` (trajectory_msgs/JointTrajectory with one point: positions, optional
velocities/accelerations, joints in any order), kept for compatibility; a command replaces a
running trajectory (its goal ends ABORTED, INVALID_GOAL) and a trajectory replaces the stream.
Out: ``joint_states`` and ``/diagnostics``. Service ``~/reset`` (std_srvs/Trigger): back to the
initial state.

Diagnostics (``/diagnostics``, name ``'sim_arm: <what>'``):

* ``joint_command`` ERROR: a rejected command (the arm keeps its last setpoint);
* ``joint_command`` WARN: no command for ``command_timeout`` s while moving: decelerating to rest;
* ``limits`` WARN: which joint limits changed the commanded motion;
* ``loop`` OK every ``stats_period`` s: achieved ``rate_hz``, ``period_mean_us``,
  ``period_std_us``, ``period_p99_us`` (|period - nominal| 99th percentile), ``period_max_us``,
  ``late_max_us``, ``overruns``, counts of commands/rejections/limited steps. benchmarks read it.
"""

import os
import queue
import sys
import threading
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from .. import execution
from ..control import (
    DECELERATE,
    REST,
    TRACK,
    JointPD,
    JointSetpoint,
    LoopStats,
    SimArm,
    describe_limits,
)
from ..errors import PlanningError
from ..kinematics import load_robot
from ..limits import check_point_limits
from ..opspace import make_controller
from . import runtime
from .convert import joint_state_msg, msg_to_command
from .diagnostics import OK, WARN, Diagnostics
from .params import Param, as_float_array, check, declare, value
from .trajectory_controller import TrajectoryInterface

DEFAULT_ROBOT = 'lab_3dof'
PARAMETERS = (
    Param('robot', DEFAULT_ROBOT, "builtin robot name or robot file; '' = use joint_names and "
          'the limit parameters', read_only=True),
    Param('joint_names', None, 'joint names when robot is empty', read_only=True, dynamic=True),
    Param('control_mode', 'joint', "'joint': qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q); "
          "'operational': the same law on the task pose through a damped Jacobian inverse "
          '(kp/kv are then task gains)'),
    # arrays: dynamic typing so that integer lists ([0, 0, 0]) are accepted too
    Param('position_limits', None, 'lower/upper pairs, flat [lo1, hi1, lo2, ...]; overrides '
          'the robot file when given', read_only=True, dynamic=True),
    Param('velocity_limits', None, 'rad/s (or m/s) per joint; overrides the robot file',
          read_only=True, dynamic=True),
    Param('acceleration_limits', None, 'rad/s^2 (or m/s^2) per joint; overrides the robot',
          read_only=True, dynamic=True),
    Param('kp', [400.0], 'position gain(s) 1/s^2: one value for all joints or one per joint',
          dynamic=True),
    Param('kv', [40.0], 'velocity gain(s) 1/s: one value for all joints or one per joint',
          dynamic=True),
    Param('initial_positions', None, 'initial (and ~/reset) positions; default zeros',
          dynamic=True),
    Param('initial_velocities', None, 'initial (and ~/reset) velocities; default zeros',
          dynamic=True),
    # numbers: floats that accept integers too
    Param('control_rate', 1000.0, 'integration and control loop rate (Hz)', read_only=True,
          range=(10.0, 5000.0), number=True),
    Param('publish_rate', 100.0, 'joint_states rate (Hz): every round(control_rate/'
          'publish_rate)-th step', range=(1.0, 5000.0), number=True),
    Param('command_timeout', 0.5, 's without joint_command before decelerating to rest '
          '(0 = never)', range=(0.0, 60.0), number=True),
    Param('extrapolation_limit', 0.05, 's: between commands the setpoint is advanced with its '
          'velocity/acceleration for at most this long (0 = hold each command)',
          range=(0.0, 1.0), number=True),
    Param('stats_period', 1.0, 's between loop statistics on /diagnostics',
          range=(0.05, 60.0), number=True),
    Param('realtime_priority', 0, 'SCHED_FIFO priority of the control thread (Linux, needs '
          'the privilege); 0 = normal scheduling', read_only=True, range=(0, 99)),
    Param('busy_wait_us', 100, 'spin this long before each deadline instead of sleeping '
          '(jitter vs CPU)', range=(0, 1000)),
    # the trajectory controller (JTC's names where JTC has the parameter)
    Param('state_publish_rate', 50.0, '~/controller_state rate (Hz)', range=(1.0, 1000.0),
          number=True),
    Param('action_monitor_rate', 20.0, 'follow_joint_trajectory feedback rate (Hz)',
          range=(1.0, 1000.0), number=True),
    Param('interpolation_method', 'splines', "'splines': linear / cubic / quintic from what the "
          "points carry; 'none': hold each point until the next", read_only=True),
    Param('allow_partial_joints_goal', False, 'accept goals naming a subset of the joints (the '
          'others hold)', read_only=True),
    Param('max_points', 10000, 'most points a trajectory may have', read_only=True,
          range=(1, 1000000)),
    Param('path_tolerance', [0.0], 'rad: |reference - position| allowed while the trajectory '
          'runs, one value or one per joint (0 = not checked)', read_only=True, dynamic=True),
    Param('goal_tolerance', [0.01], 'rad: |goal - position| for success, one value or one per '
          'joint (0 = not checked)', read_only=True, dynamic=True),
    Param('stopped_velocity_tolerance', [0.05], 'rad/s: |velocity| for success, one value or '
          'one per joint (0 = not checked)', read_only=True, dynamic=True),
    Param('goal_time', 1.0, 's after the end within which the goal tolerance must be reached '
          '(0 = no limit)', read_only=True, range=(0.0, 600.0), number=True),
)
SWITCH_INTERVAL = 2e-4   # s, sys.setswitchinterval for the control thread


class SimArmNode(Node):
    """The ``sim_arm`` node (see the module docstring)."""

    def __init__(self, node_name='sim_arm', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare(self, PARAMETERS)

        self.diag = Diagnostics(self)
        self._lock = threading.Lock()
        self._setup_robot()
        self.control_rate = self._param('control_rate')
        self.dt = 1.0 / self.control_rate
        kp, kv = self._gains(self._param('kp'), self._param('kv'),
                             self._param('control_mode'))
        self._q0, self._qd0 = self._initial(self._param('initial_positions'),
                                            self._param('initial_velocities'))
        self.control_mode = self._param('control_mode')
        self.arm = SimArm(self.n, self.dt, self.position_limits, self.velocity_limits,
                          self.acceleration_limits, q0=self._q0, qd0=self._qd0,
                          controller=self._controller(self.control_mode, kp, kv))
        self._apply_rates(self._param('publish_rate'))
        self.command_timeout = self._param('command_timeout')
        self.stats_period = self._param('stats_period')
        self.extrapolation_limit = self._param('extrapolation_limit')
        self.busy_wait = self._param('busy_wait_us') * 1e-6
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.counts = {'commands': 0, 'rejected': 0, 'limited_steps': 0, 'published': 0}
        self.trajectories = self._trajectory_executor()
        self.following = False       # True: the trajectory executor drives the arm
        # the executor clock: seconds since the loop's origin, ROS time and perf_counter alike
        self._perf_t0 = time.perf_counter()
        self._ros_t0 = self.get_clock().now().nanoseconds
        self._last_command = None     # perf_counter time of the last accepted command
        self._command = None          # its JointSetpoint (extrapolated between commands)
        self._timed_out = False
        self.stats = LoopStats(self.dt, max(int(self.control_rate * 2), 16))
        self.last_summary = {}

        self.pub = self.create_publisher(JointState, 'joint_states', 10)
        self.create_subscription(JointTrajectory, 'joint_command', self._on_command, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.jtc = TrajectoryInterface(self, self.trajectories, self._follow,
                                       self._param('action_monitor_rate'))
        self.state_every = max(1, int(round(self.control_rate /
                                            self._param('state_publish_rate'))))
        # the control thread must get the GIL back promptly from the executor thread: the
        # default 5 ms switch interval would show up as 5 ms period jitter (process-wide setting)
        if sys.getswitchinterval() > SWITCH_INTERVAL:
            sys.setswitchinterval(SWITCH_INTERVAL)
        self._events = queue.SimpleQueue()    # (kind, what, payload) from the control loop
        self.create_timer(0.02, self._drain_events)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name='sim_arm_loop', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'sim_arm: {self.robot_name} {self.joint_names} at {self.control_rate:g} Hz, '
            f'joint_states every {self.publish_every} steps')

    # -- set-up -----------------------------------------------------------------------------
    def _param(self, name):
        """The parameter's value (numbers checked), None when declared without a value."""
        return value(self, self.params[name])

    def _setup_robot(self):
        robot_name = self._param('robot')
        lim_pos = lim_vel = lim_acc = None
        if robot_name:
            robot = load_robot(robot_name)
            self.robot = robot
            self.robot_name = robot.name
            self.joint_names = list(robot.joint_names)
            lim = robot.limits
            lim_pos, lim_vel, lim_acc = lim.position, lim.velocity, lim.acceleration
        else:
            names = self._param('joint_names')
            if not names or not all(isinstance(x, str) and x for x in names):
                raise PlanningError("sim_arm: robot is '' and joint_names is not a list of names")
            self.robot_name = 'custom'
            self.robot = None
            self.joint_names = list(names)
        self.n = n = len(self.joint_names)

        def override(name, shape):
            v = self._param(name)
            if v is None or np.size(v) == 0:
                return None
            a = as_float_array(name, v)
            if a.size != int(np.prod(shape)):
                raise PlanningError(f'{name}: expected {int(np.prod(shape))} values, got {a.size}')
            return a.reshape(shape)

        p = override('position_limits', (n, 2))
        v = override('velocity_limits', (n,))
        a = override('acceleration_limits', (n,))
        self.position_limits = p if p is not None else _limits_array(lim_pos, (n, 2))
        self.velocity_limits = v if v is not None else _limits_array(lim_vel, (n,))
        self.acceleration_limits = a if a is not None else _limits_array(lim_acc, (n,))

    def _trajectory_executor(self):
        n = self.n
        tol = []
        for name in ('path_tolerance', 'goal_tolerance', 'stopped_velocity_tolerance'):
            a = as_float_array(name, self._param(name))
            if a.size not in (1, n):
                raise PlanningError(f'{name}: expected 1 or {n} values, got {a.size}')
            tol.append(np.broadcast_to(a, (n,)))
        tolerances = execution.default_tolerances(n, path=(tol[0], 0.0, 0.0),
                                                  goal=(tol[1], tol[2], 0.0),
                                                  goal_time=self._param('goal_time'))
        return execution.TrajectoryExecutor(
            self.joint_names, self.position_limits, self.velocity_limits,
            self.acceleration_limits, tolerances, self._param('max_points'),
            self._param('interpolation_method'), self._param('allow_partial_joints_goal'),
            q0=self._q0)

    # -- the executor clock ---------------------------------------------------------------
    def clock_now(self):
        """Now on the executor clock (s)."""
        return time.perf_counter() - self._perf_t0

    def to_clock(self, stamp_sec):
        """A ROS time (float s) on the executor clock."""
        return stamp_sec - self._ros_t0 * 1e-9

    def _follow(self):
        """Under the lock: a trajectory takes over the arm from the stream."""
        if not self.following:
            self.following = True
            if self.trajectories.active is None:
                self.arm.command(self.trajectories.reference(self.clock_now()))
        self._timed_out = False

    def _gains(self, kp, kv, mode='joint'):
        """Validated gain arrays: joint mode (n,) (one value = all joints); operational mode as
        given (one value or one per task row, checked by the controller)."""
        out = []
        for name, g in (('kp', kp), ('kv', kv)):
            a = as_float_array(name, g)
            if not np.all(np.isfinite(a)) or np.any(a < 0) or a.size == 0:
                raise PlanningError(f'{name}: gains must be finite and >= 0, got {a.tolist()}')
            if mode == 'joint':
                if a.size not in (1, self.n):
                    raise PlanningError(f'{name}: expected 1 or {self.n} values, got {a.size}')
                a = np.broadcast_to(a, (self.n,)).copy()
            out.append(a)
        return out

    def _controller(self, mode, kp, kv):
        """The control law for ``control_mode`` (see control.Controller)."""
        if mode == 'joint':
            return JointPD(kp, kv)
        if mode == 'operational':
            return make_controller(mode, self.robot, kp if kp.size > 1 else float(kp[0]),
                                   kv if kv.size > 1 else float(kv[0]))
        raise PlanningError(f"control_mode: {mode!r} is not one of 'joint', 'operational'")

    def _install(self, controller):
        """Switch the control law; joint setpoints (commands, holds) are kept as they are."""
        sp = self.arm.setpoint
        self.arm.controller = controller
        if not isinstance(sp, JointSetpoint):
            self.arm.setpoint = controller.hold_setpoint(self.arm.state)

    def _initial(self, q0, qd0):
        out = []
        for name, v in (('initial_positions', q0), ('initial_velocities', qd0)):
            if v is None or np.size(v) == 0:
                out.append(np.zeros(self.n))
                continue
            a = as_float_array(name, v)
            if a.size != self.n:
                raise PlanningError(f'{name}: expected {self.n} values, got {a.size}')
            if not np.all(np.isfinite(a)):
                raise PlanningError(f'{name}: values must be finite, got {a.tolist()}')
            out.append(a)
        if self.position_limits is not None:
            check_point_limits(out[0], self.joint_names, self.position_limits,
                               'initial_positions')
        if self.velocity_limits is not None and np.any(np.abs(out[1]) > self.velocity_limits):
            j = int(np.argmax(np.abs(out[1]) > self.velocity_limits))
            raise PlanningError(f'initial_velocities: {self.joint_names[j]} = {out[1][j]:g} is '
                                f'above the velocity limit {self.velocity_limits[j]:g}')
        return out

    def _apply_rates(self, publish_rate):
        if publish_rate > self.control_rate:
            raise PlanningError(f'publish_rate: {publish_rate:g} Hz is above control_rate '
                                f'{self.control_rate:g} Hz')
        self.publish_every = max(1, int(round(self.control_rate / publish_rate)))

    def _on_set_parameters(self, params):
        changes = {p.name: p.value for p in params}
        try:
            for name in changes:
                changes[name] = check(self.params.get(name), changes[name])
            mode = changes.get('control_mode', self.control_mode)
            kp, kv = self._gains(changes.get('kp', self._param('kp')),
                                 changes.get('kv', self._param('kv')), mode)
            controller = None
            if {'kp', 'kv', 'control_mode'} & set(changes):
                controller = self._controller(mode, kp, kv)
            q0, qd0 = self._initial(
                changes.get('initial_positions', self._param('initial_positions')),
                changes.get('initial_velocities',
                            self._param('initial_velocities')))
            rate = changes.get('publish_rate', self._param('publish_rate'))
            if rate > self.control_rate:
                raise PlanningError(f'publish_rate: {rate:g} Hz is above control_rate '
                                    f'{self.control_rate:g} Hz')
        except (PlanningError, TypeError, ValueError, ImportError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        with self._lock:
            if controller is not None:
                self._install(controller)
                self.control_mode = mode
            self._q0, self._qd0 = q0, qd0
            self.arm.set_initial_state(q0, qd0)
            self._apply_rates(rate)
            self.command_timeout = changes.get('command_timeout', self.command_timeout)
            self.stats_period = changes.get('stats_period', self.stats_period)
            self.extrapolation_limit = changes.get('extrapolation_limit',
                                                   self.extrapolation_limit)
            if 'busy_wait_us' in changes:
                self.busy_wait = changes['busy_wait_us'] * 1e-6
        return SetParametersResult(successful=True)

    # -- callbacks --------------------------------------------------------------------------
    def _on_command(self, msg):
        try:
            cmd = msg_to_command(msg, self.joint_names, self.position_limits)
        except PlanningError as exc:
            self.counts['rejected'] += 1
            self.diag.reject('joint_command', str(exc), holding='last setpoint')
            return
        with self._lock:
            resumed = self._timed_out
            if self.following:
                self.following = False
                replaced = [o._replace(message='replaced by the joint_command stream')
                            for o in self.trajectories.cancel(self.clock_now())]
                self._events.put(('outcomes', replaced, None))
            self.arm.command(cmd)
            self._command = self.arm.setpoint
            self._last_command = time.perf_counter()
            self._timed_out = False
            self.counts['commands'] += 1
        if resumed:
            self.diag.ok('joint_command', 'commands resumed: tracking', log=True)

    def _on_reset(self, request, response):
        with self._lock:
            self.arm.reset()
            self._events.put(('outcomes', [o._replace(status='aborted', message='reset')
                                           for o in self.trajectories.cancel(self.clock_now())],
                              None))
            self.trajectories.hold(self.arm.q)
            self.following = False
            self._last_command = None
            self._command = None
            self._timed_out = False
        response.success = True
        response.message = f'reset to q={self._q0.tolist()} qd={self._qd0.tolist()}'
        self.diag.ok('reset', response.message, log=True)
        return response

    # -- control loop -----------------------------------------------------------------------
    def _set_realtime(self):
        prio = self._param('realtime_priority')
        if not prio:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            self._events.put(('ok', 'loop', f'control thread at SCHED_FIFO priority {prio}'))
        except (AttributeError, OSError) as exc:
            self._events.put(('warn', 'loop', f'realtime_priority {prio} not applied: {exc}'))

    def _loop(self):
        self._set_realtime()
        perf = time.perf_counter
        deadline = perf()
        # joint_states are stamped with the ideal time of their step (the deadline mapped to ROS
        # time), not the moment the publish call happens: the simulated state belongs to that
        # instant, so finite differences of the stream are exact despite scheduling jitter
        ros_t0, perf_t0 = self._ros_t0, self._perf_t0
        deadline = perf_t0 + np.ceil((perf() - perf_t0) / self.dt) * self.dt
        next_stats = deadline + self.stats_period
        next_limit_report, last_flags = deadline, b''
        k = 0
        while not self._stop.is_set():
            start = perf()
            self.stats.add(start, start - deadline)
            with self._lock:
                if self.following:
                    ref, outcomes = self.trajectories.update(deadline - perf_t0, self.arm.q,
                                                         self.arm.qd)
                    self.arm.command(ref)
                    if outcomes:
                        self._events.put(('outcomes', outcomes, None))
                else:
                    self._check_timeout(deadline)
                    self._extrapolate(deadline)
                    ref = self.arm.setpoint
                result = self.arm.step()     # a failing controller -> result.fault, brakes
                q, qd, qdd = self.arm.q, self.arm.qd, self.arm.qdd
                publish = k % self.publish_every == 0
                state = k % self.state_every == 0
            k += 1
            # reports go through a queue to the executor thread: rclpy logging (~1 ms a call)
            # and diagnostics publishing stay out of the control loop
            if result.flags.any():
                self.counts['limited_steps'] += 1
                if result.flags.tobytes() != last_flags or start >= next_limit_report:
                    last_flags, next_limit_report = result.flags.tobytes(), start + 0.1
                    self._events.put(('warn', 'limits', result.flags.copy()))
            if result.fault:
                self._events.put(('error', 'controller', result.fault))
            if result.stopped:
                why = 'the controller failure' if self.arm.fault else 'the command timeout'
                self._events.put(('warn', 'joint_command', f'at rest after {why}, '
                                  f'holding q={np.round(q, 6).tolist()}'))
            if start >= next_stats:
                next_stats = start + self.stats_period
                self._events.put(('stats', self.stats.summary(), None))
            try:
                if publish:
                    stamp = Time(nanoseconds=ros_t0 + round((deadline - perf_t0) * 1e9))
                    self.pub.publish(joint_state_msg(self.joint_names, q, qd, stamp=stamp))
                    self.counts['published'] += 1
                if state and isinstance(ref, tuple):
                    stamp = Time(nanoseconds=ros_t0 + round((deadline - perf_t0) * 1e9))
                    self.jtc.state_pub.publish(self.jtc.state_msg(stamp, ref, q, qd, qdd))
            except Exception as exc:  # noqa: BLE001 - context shut down under the thread
                if self._stop.is_set() or not rclpy.ok(context=self.context):
                    return
                self.get_logger().error(f'control loop: {exc!r}')
            deadline += self.dt
            now = perf()
            # behind by less than a second (a stall: scheduling, another thread holding the GIL)
            # the missed steps run back to back, so simulated time keeps up with the clock and
            # the arm keeps following; further behind (the process was suspended) it resyncs
            if now - deadline > 1.0:
                self.stats.overruns += 1
                deadline = now
                continue
            remaining = deadline - now
            if remaining > self.busy_wait:
                self._stop.wait(remaining - self.busy_wait)
            while perf() < deadline:
                pass

    def _extrapolate(self, now):
        """Between commands, advance the last setpoint at its own velocity and acceleration.

        A command streamed at command_rate < control_rate would otherwise be a staircase that the
        PD term turns into acceleration spikes. The horizon is capped at ``extrapolation_limit``.
        """
        if self.arm.mode != TRACK or self._command is None or self.extrapolation_limit <= 0:
            return
        s = min(max(now - self._last_command, 0.0), self.extrapolation_limit)
        q, qd, qdd = self._command
        self.arm.setpoint = JointSetpoint(q + qd * s + 0.5 * qdd * s * s, qd + qdd * s, qdd)

    def _check_timeout(self, now):
        if (self.arm.mode != TRACK or self.command_timeout <= 0 or self._last_command is None
                or self._timed_out):
            return
        idle = now - self._last_command
        if idle < self.command_timeout:
            return
        self._timed_out = True
        sp = self._command if self._command is not None else self.arm.setpoint
        if not np.any(sp.qd) and not np.any(sp.qdd):
            # the stream ended on a rest setpoint: keep holding it
            self.arm.mode = REST
            self._events.put(('ok', 'joint_command', f'no command for {idle:.3f} s; holding '
                              'the last setpoint (at rest)'))
            return
        self.arm.decelerate()
        self._events.put(('warn', 'joint_command', f'no command for {idle:.3f} s '
                          f'(command_timeout {self.command_timeout:g} s): decelerating to rest '
                          'within the acceleration limits'))

    def _drain_events(self):
        """Executor thread: log and publish what the control loop queued."""
        while True:
            try:
                kind, what, payload = self._events.get_nowait()
            except queue.Empty:
                return
            if kind == 'stats':
                self._report_stats(what)
            elif kind == 'outcomes':
                self.jtc.finish(what)
            elif what == 'limits':
                self.diag.warn('limits', describe_limits(payload, self.joint_names))
            elif kind == 'warn':
                self.diag.warn(what, payload)
            elif kind == 'error':
                self.diag.error(what, payload)
            else:
                self.diag.ok(what, payload)

    def _report_stats(self, s):
        if not s:
            return
        self.last_summary = s
        values = {k: (f'{v:.3f}' if isinstance(v, float) else v) for k, v in s.items()}
        values.update(self.counts, mode=self.arm.mode, target_hz=self.control_rate)
        self.diag.report(self.diag_ok_level, 'loop', f'{s["rate_hz"]:.1f} Hz', log=False,
                         throttle=False, **values)

    @property
    def diag_ok_level(self):
        """OK when the loop keeps at least 98% of control_rate, WARN otherwise."""
        s = self.last_summary
        return OK if not s or s['rate_hz'] >= 0.98 * self.control_rate else WARN

    def loop_stats(self):
        """Current loop statistics (dict, see :class:`LoopStats.summary`)."""
        return self.stats.summary()

    @property
    def mode(self):
        """'track', 'decelerate' or 'rest'."""
        return self.arm.mode

    def destroy_node(self):
        """Stop the control thread, then destroy the node."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        return super().destroy_node()


def _limits_array(v, shape):
    """Robot limits -> float array; None entries -> unbounded (+-inf)."""
    if v is None:
        return None
    if len(shape) == 2:
        rows = [(-np.inf, np.inf) if r is None else
                (-np.inf if r[0] is None else r[0], np.inf if r[1] is None else r[1]) for r in v]
        return np.asarray(rows, dtype=float).reshape(shape)
    return np.asarray([np.inf if x is None else x for x in v], dtype=float).reshape(shape)


__all__ = ['SimArmNode', 'main', 'DECELERATE', 'REST', 'TRACK']


def main(args=None):
    """Run the sim_arm node until Ctrl-C / SIGTERM; 2 when it cannot start."""
    # the action server runs goals as executor tasks; the Jazzy wheels' EventsExecutor was seen
    # never to resume one (an execute coroutine awaiting a Future): the SingleThreadedExecutor
    return runtime.run_node(SimArmNode, 'sim_arm', args, executor=SingleThreadedExecutor)


if __name__ == '__main__':
    sys.exit(main())
