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
from ..timing import check_limits, position_extremes
from ..trajectory import Trajectory

PROFILES = ('trapezoidal', 'quintic', 'cubic')
A0_METHODS = ('quintic', 'polynomial')   # via methods that impose the start acceleration a0
MIN_DURATION = 1e-3          # s; a plan to where the arm already rests still lasts this long


# -- limit-respecting plans from a moving state (pure numpy, no ROS) --------------------------
def _trapezoid_min_time(D, v0, vmax, amax):
    """Per-joint minimum time to move D with initial velocity v0 and end at rest (bang-coast-bang).

    Mirrors each joint so that it moves in the positive direction after the (possible) braking:
    direction s = sign(D - d_stop), d_stop = v0 |v0| / (2 amax).
    """
    d_stop = v0 * np.abs(v0) / (2.0 * amax)
    s = np.where(D - d_stop < 0.0, -1.0, 1.0)
    Dm, vm = s * D, s * v0
    vpeak = np.minimum(vmax, np.sqrt(np.maximum(amax * Dm + 0.5 * vm ** 2, 0.0)))
    t1 = np.abs(vpeak - vm) / amax
    t3 = vpeak / amax
    area = 0.5 * (vm + vpeak) * t1 + 0.5 * vpeak * t3
    with np.errstate(divide='ignore', invalid='ignore'):
        t2 = np.where(vpeak > 0.0, (Dm - area) / vpeak, 0.0)
    return t1 + np.maximum(t2, 0.0) + t3


def _bcb_displacement(vc, T, v0, amax):
    """Displacement of accelerate(v0 -> vc) / cruise(vc) / decelerate(vc -> 0) lasting T."""
    d1 = vc - v0
    return vc * T - np.sign(d1) * d1 ** 2 / (2.0 * amax) - np.sign(vc) * vc ** 2 / (2.0 * amax)


def trapezoid_from_state(q0, v0, qf, vmax, amax, t0=0.0, joint_names=None,
                         min_duration=MIN_DURATION):
    """Time-optimal synchronized trapezoid from (q0, v0) to qf at rest, starting at t0.

    Every joint accelerates at +-amax from v0 to a cruise velocity vc (|vc| <= vmax), cruises and
    decelerates at amax to rest; the duration T is the largest per-joint minimum time and each
    joint's vc solves displacement(vc; T) = qf - q0 (monotone in vc, solved by bisection for all
    joints at once). Position and velocity are continuous; returns a piecewise-quadratic
    :class:`~trajectory_planner.trajectory.Trajectory` on [t0, t0 + T].
    """
    q0, v0, qf = (np.asarray(a, dtype=float) for a in (q0, v0, qf))
    vmax, amax = np.asarray(vmax, dtype=float), np.asarray(amax, dtype=float)
    D = qf - q0
    T = max(float(_trapezoid_min_time(D, v0, vmax, amax).max()), min_duration)
    # feasible cruise velocities: |vc - v0| + |vc| <= amax T and |vc| <= vmax
    lo = np.maximum(-vmax, 0.5 * (v0 - amax * T))
    hi = np.minimum(vmax, 0.5 * (v0 + amax * T))
    lo = np.minimum(lo, hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        up = _bcb_displacement(mid, T, v0, amax) < D
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
    vc = 0.5 * (lo + hi)
    t1 = np.abs(vc - v0) / amax
    t3 = np.abs(vc) / amax
    t2 = np.maximum(T - t1 - t3, 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        a1 = np.where(t1 > 0, (vc - v0) / t1, 0.0)
        a3 = np.where(t3 > 0, -vc / t3, 0.0)
    # union of every joint's switch times -> segments on which each joint's qdd is constant
    x = np.unique(np.concatenate([[0.0, T], np.clip(t1, 0, T), np.clip(t1 + t2, 0, T)]))
    x = x[np.concatenate([[True], np.diff(x) > 1e-12 * max(T, 1.0)])]
    x[-1] = T
    if x.size < 2:
        x = np.array([0.0, T])
    tk = x[:-1, None]
    mid = 0.5 * (x[:-1] + x[1:])[:, None]
    tau1 = np.clip(tk, 0.0, t1)
    tau2 = np.clip(tk - t1, 0.0, t2)
    tau3 = np.clip(tk - t1 - t2, 0.0, t3)
    q = q0 + v0 * tau1 + 0.5 * a1 * tau1 ** 2 + vc * tau2 + vc * tau3 + 0.5 * a3 * tau3 ** 2
    v = v0 + a1 * tau1 + a3 * tau3
    acc = np.where(mid < t1, a1, np.where(mid > t1 + t2, a3, 0.0))
    coeffs = np.stack([q, v, 0.5 * acc], axis=1)            # (m, 3, n)
    return Trajectory.from_power_coeffs(x + t0, coeffs, joint_names)


def _poly_coeffs(kind, T, q0, v0, a0, D):
    """Ascending coefficients (K, k+1, n) of the cubic/quintic from (q0, v0[, a0]) to rest at D."""
    T = T[:, None]
    if kind == 'cubic':
        c2 = (3.0 * D - 2.0 * v0 * T) / T ** 2
        c3 = (-2.0 * D + v0 * T) / T ** 3
        cs = [np.broadcast_to(q0, c2.shape), np.broadcast_to(v0, c2.shape), c2, c3]
    else:
        c3 = (20.0 * D - 12.0 * v0 * T - 3.0 * a0 * T ** 2) / (2.0 * T ** 3)
        c4 = (-30.0 * D + 16.0 * v0 * T + 3.0 * a0 * T ** 2) / (2.0 * T ** 4)
        c5 = (12.0 * D - 6.0 * v0 * T - a0 * T ** 2) / (2.0 * T ** 5)
        cs = [np.broadcast_to(q0, c3.shape), np.broadcast_to(v0, c3.shape),
              np.broadcast_to(0.5 * a0, c3.shape), c3, c4, c5]
    return np.stack(cs, axis=1)


def _sampled_peaks(c, T, n_samples=129):
    """Peak |qd|, |qdd| (K, n) of polynomials c (K, k+1, n) on [0, T_k], densely sampled."""
    k1 = c.shape[1]
    t = np.linspace(0.0, 1.0, n_samples)[None, :] * T[:, None]           # (K, S)
    p = np.arange(k1)
    dc = c[:, 1:] * p[1:, None]                                           # qd coefficients
    ddc = dc[:, 1:] * p[1:-1, None]                                       # qdd coefficients
    tp = t[:, :, None] ** p[None, None, :k1 - 1]                          # (K, S, k)
    v = np.einsum('ksp,kpn->ksn', tp, dc)
    a = np.einsum('ksp,kpn->ksn', tp[:, :, :k1 - 2], ddc)
    return np.abs(v).max(axis=1), np.abs(a).max(axis=1)


def poly_from_state(kind, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None):
    """Limit-timed cubic or quintic from (q0, v0[, a0]) to qf at rest, or None if none fits.

    The duration is the shortest one (searched from the time-optimal trapezoid's duration, a lower
    bound, up to 20 times it, then refined by bisection) for which every joint stays within vmax
    and amax; the result is verified with the exact peaks of
    :func:`~trajectory_planner.timing.check_limits`. Returns None when no duration works (a
    nonzero start acceleration at the velocity limit cannot be kept C2 within the limits).
    """
    q0, v0, a0, qf = (np.asarray(a, dtype=float) for a in (q0, v0, a0, qf))
    vmax, amax = np.asarray(vmax, dtype=float), np.asarray(amax, dtype=float)
    D = qf - q0
    if kind == 'cubic':
        a0 = np.zeros_like(q0)
    T_lo = float(_trapezoid_min_time(D, v0, vmax, amax).max())
    if T_lo < MIN_DURATION:
        if not (np.any(v0) or np.any(a0)):
            return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names)
        T_lo = MIN_DURATION
    margin = 1.0 - 1e-3

    def ok(T):
        c = _poly_coeffs(kind, T, q0, v0, a0, D)
        pv, pa = _sampled_peaks(c, T)
        return np.all(pv <= vmax * margin, axis=1) & np.all(pa <= amax * margin, axis=1)

    Ts = T_lo * np.geomspace(1.0, 20.0, 96)
    feas = ok(Ts)
    if not feas.any():
        return None
    k = int(np.argmax(feas))
    hi = Ts[k]
    if k > 0:
        lo = Ts[k - 1]
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            if ok(np.array([mid]))[0]:
                hi = mid
            else:
                lo = mid
    for _ in range(20):
        c = _poly_coeffs(kind, np.array([hi]), q0, v0, a0, D)[0]
        traj = Trajectory.from_power_coeffs([t0, t0 + hi], c, joint_names)
        if check_limits(traj, vmax, amax, tol=1e-6).ok:
            return traj
        hi *= 1.01
    return None


def brake_from_state(q0, v0, amax, t0=0.0, joint_names=None):
    """Synchronized stop: all joints decelerate uniformly to rest at the same time T.

    T = max_j |v0_j| / amax_j, qdd_j = -v0_j / T (within amax, the direction of motion is kept).
    """
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    T = float((np.abs(v0) / np.asarray(amax, dtype=float)).max())
    if T < MIN_DURATION:
        T = MIN_DURATION
    acc = -v0 / T
    return Trajectory.from_power_coeffs([t0, t0 + T], np.stack([q0, v0, 0.5 * acc]), joint_names)


def plan_goal(profile, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None):
    """Plan a goal with ``profile`` (see :data:`PROFILES`) from (q0, v0, a0); returns (traj, note).

    ``note`` is '' or says why another law was used (quintic/cubic infeasible from this state:
    the time-optimal trapezoid is used instead).
    """
    if profile not in PROFILES:
        raise PlanningError(f'profile: unknown {profile!r}; expected one of {", ".join(PROFILES)}')
    if profile != 'trapezoidal':
        traj = poly_from_state(profile, q0, v0, a0, qf, vmax, amax, t0, joint_names)
        if traj is not None:
            return traj, ''
        note = (f'{profile}: no duration keeps the limits from this state; used the time-optimal '
                f'trapezoid')
        return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names), note
    return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names), ''


def via_from_state(Q, method, vmax, amax, v0, a0, t0=0.0, joint_names=None, tries=12,
                   **method_kwargs):
    """Untimed via points Q (m, n) from the state (Q[0], v0, a0), timed from the limits.

    At rest (v0 = a0 = 0, no given via velocities) this is ``multipoint.plan_via`` with
    ``times=None`` (the shortest limit-respecting times). From a moving state the rest-to-rest
    times are the start, with the first segment at least the time-optimal trapezoid's from
    (Q[0], v0) to Q[1] (a lower bound: the arm must first brake or turn); then the first segment
    is stretched by 1.2 and the others by 1.05 until the plan with the actual v0/a0 keeps the
    limits (at most ``tries`` times; then plan_via's own search). This is much cheaper than
    plan_via's search from a moving state. Given via velocities (``velocities=...``) are kept;
    the times then come from the cubic method.
    """
    from ..errors import LimitError
    from ..multipoint import limit_ratio_function, plan_via

    n = Q.shape[1]
    zeros = np.zeros(n)
    if method not in A0_METHODS:              # cubic/spline/lspb cannot impose a0
        a0 = zeros
    moving = bool(np.any(v0) or np.any(a0))
    if not moving and not method_kwargs:
        return plan_via(Q, None, method, vmax, amax, t0=t0, joint_names=joint_names)
    ref = plan_via(Q, None, 'cubic' if method_kwargs else method, vmax, amax, t0=t0,
                   joint_names=joint_names)
    times = ref.breakpoints - t0
    if times.size != len(Q):                 # blends add breakpoints (lspb): no per-point times
        if method_kwargs:
            times = np.linspace(0.0, ref.duration, len(Q))
        else:
            return plan_via(Q, None, method, vmax, amax, v0=v0, vf=zeros, a0=a0, t0=t0,
                            joint_names=joint_names)
    h = np.diff(times)
    h[0] = max(h[0], float(_trapezoid_min_time(Q[1] - Q[0], np.asarray(v0, dtype=float),
                                               np.asarray(vmax, dtype=float),
                                               np.asarray(amax, dtype=float)).max()))
    # closed-form peaks (cubic methods) screen out the candidates that are clearly over the
    # limits without building them; plan_via still verifies the one it builds
    screen = limit_ratio_function(Q, method, vmax, amax, v0, zeros, **method_kwargs)
    error = None
    for _ in range(tries):
        tk = t0 + np.concatenate([[0.0], np.cumsum(h)])
        if screen is None or screen(tk).max() <= 1.0 + 1e-6:
            try:
                return plan_via(Q, tk, method, vmax, amax, v0=v0, vf=zeros, a0=a0,
                                joint_names=joint_names, **method_kwargs)
            except LimitError as exc:
                error = exc
        h[0] *= 1.2
        h[1:] *= 1.05
    if method_kwargs:
        if error is None:          # every candidate was screened out: the last one says why
            return plan_via(Q, tk, method, vmax, amax, v0=v0, vf=zeros, a0=a0,
                            joint_names=joint_names, **method_kwargs)
        raise error
    return plan_via(Q, None, method, vmax, amax, v0=v0, vf=zeros, a0=a0, t0=t0,
                    joint_names=joint_names)


def convert_pose(pose, where):
    """(position (3,), quaternion x y z w or None) of a geometry_msgs/Pose, validated.

    The all-zero quaternion (not a rotation) means "no orientation given": the orientation is
    then held (task_space decides; see plan_ee_goal). Raises PlanningError naming ``where``.
    """
    p, o = pose.position, pose.orientation
    pos = np.array([p.x, p.y, p.z], dtype=float)
    quat = np.array([o.x, o.y, o.z, o.w], dtype=float)
    if not np.all(np.isfinite(pos)):
        raise PlanningError(f'{where}.position: not finite ({pos.tolist()})')
    if not np.all(np.isfinite(quat)):
        raise PlanningError(f'{where}.orientation: not finite ({quat.tolist()})')
    norm = float(np.linalg.norm(quat))
    if norm == 0.0:
        return pos, None
    if abs(norm - 1.0) > 1e-3:
        raise PlanningError(f'{where}.orientation: quaternion norm {norm:.6g}, expected 1 (or '
                            f'all zero for "orientation not given")')
    return pos, quat / norm


def check_plan_positions(traj, position_limits, tol=1e-9):
    """Raise PlanningError when the plan leaves the position limits anywhere.

    Exact for polynomial plans: the extremes of every segment (timing.position_extremes).
    """
    lim = np.asarray(position_limits, dtype=float)
    lo, tlo, hi, thi = position_extremes(traj)
    q, t = np.concatenate([lo, hi]), np.concatenate([tlo, thi])
    bad = (q < lim[:, 0] - tol) | (q > lim[:, 1] + tol)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise PlanningError(f'the planned motion leaves the position limits: '
                            f'{traj.joint_names[j]} reaches {q[i, j]:.6g} at '
                            f'{t[i, j] - traj.t0:.3f} s (limits [{lim[j, 0]:g}, {lim[j, 1]:g}])')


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
    from ..errors import KinematicsError
    from ..kinematics import load_robot
    from . import convert
    from .cdr import CommandEncoder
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
                pose = convert_pose(msg.pose, 'ee_goal.pose')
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
                poses = [convert_pose(p.pose, f'ee_path.poses[{i}].pose')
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
            # published serialized: no Python message object per point (see ros/cdr.py)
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
