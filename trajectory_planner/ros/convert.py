"""Conversions between the core types and trajectory_msgs / sensor_msgs / builtin_interfaces.

Outgoing (fast): :func:`trajectory_to_msg` / :func:`samples_to_msg` build a JointTrajectory from
numpy arrays without per-element checks; :func:`command_to_msg` builds the single-point
``joint_command``; :func:`joint_state_msg` a JointState, :func:`jacobian_msg` the ``jacobian``
Float64MultiArray (read back by :func:`jacobian_from_msg`). :func:`samples_to_cdr` /
:func:`command_to_cdr` give the same JointTrajectory already serialized (bytes for
``Publisher.publish``), which is what the planner publishes.

Incoming (validated): :func:`msg_to_waypoints`, :func:`msg_to_command` and
:func:`joint_state_to_arrays` reorder the message's joints to the robot's ``joint_names`` and
raise :class:`~trajectory_planner.errors.PlanningError` with what is wrong and where (NaN/inf,
array lengths, missing/duplicate/unknown names, non-increasing times, positions outside the
limits, too many points).

Times: ``time_from_start`` is a builtin_interfaces/Duration; :func:`duration_to_sec` and
:func:`sec_to_duration` convert. A ``stamp`` argument may be None (zero stamp), a
builtin_interfaces/Time, an ``rclpy.time.Time`` or float seconds (and, for the serialized
messages, a (sec, nanosec) pair of ints).
"""

import array
import functools
from collections import namedtuple

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..cdr import encode_joint_trajectory, split_seconds
from ..errors import PlanningError
from ..inputs import shorten, shorten_items
from ..kinematics.rotations import quaternion_from_matrix
from ..limits import check_point_limits

Waypoints = namedtuple('Waypoints', 'joint_names times q qd qdd qd_given qdd_given')
Waypoints.__doc__ = """Waypoints read from a JointTrajectory, columns in the robot's joint order.

times: (N,) seconds from start, or None when every time_from_start is zero (untimed: time them
from the limits). q: (N, n). qd / qdd: (N, n) or None when no point gives them; rows of points that
do not give them are NaN and qd_given / qdd_given (N,) bool mark the rows that do (None with qd).
"""

JointStateArrays = namedtuple('JointStateArrays', 'q qd effort stamp')
JointStateArrays.__doc__ = ('A JointState in the robot joint order: q (n,), qd and effort (n,) or '
                            'None when the message leaves them empty, stamp in seconds.')

Command = namedtuple('Command', 'q qd qdd')
Command.__doc__ = 'A single-point joint command: q, qd, qdd (n,) (qd/qdd zero when not given).'

_A = array.array
_new = object.__new__
# The generated message classes keep fields in '_<name>' slots; building points through them
# skips the per-element Python checks of the property setters (the hot path of conversion).
_FAST = (set(JointTrajectoryPoint.__slots__) >= {'_positions', '_velocities', '_accelerations',
                                                  '_effort', '_time_from_start', '_check_fields'}
         and set(Duration.__slots__) >= {'_sec', '_nanosec', '_check_fields'})


# -- time ------------------------------------------------------------------------------------
def duration_to_sec(d):
    """builtin_interfaces/Duration (or Time) -> float seconds."""
    return d.sec + d.nanosec * 1e-9


def sec_to_duration(t):
    """Float seconds -> builtin_interfaces/Duration (nanosec in [0, 1e9), sec may be negative)."""
    sec, ns = split_seconds(float(t))
    return Duration(sec=sec, nanosec=ns)


def time_to_sec(stamp):
    """builtin_interfaces/Time -> float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_time_msg(stamp):
    """None / builtin Time / rclpy Time / float seconds -> builtin_interfaces/Time."""
    if stamp is None:
        return Time()
    if isinstance(stamp, Time):
        return stamp
    if hasattr(stamp, 'to_msg'):
        return stamp.to_msg()
    sec, ns = split_seconds(float(stamp))
    return Time(sec=sec, nanosec=ns)


# -- outgoing --------------------------------------------------------------------------------
def _flat(a, N, n, name):
    """(N, n) float array -> one flat array.array('d') (row-major), or None."""
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    if a.shape != (N, n):
        raise PlanningError(f'{name}: expected shape ({N}, {n}), got {a.shape}')
    return _A('d', np.ascontiguousarray(a).tobytes())


def _points_fast(sec, ns, n, q, qd, qdd):
    # slicing one flat array.array per field is a C-level copy: no per-element Python work
    empty = _A('d')

    def point(s, nsec, o):
        pt = _new(JointTrajectoryPoint)
        pt._check_fields = False
        pt._positions = q[o:o + n]
        pt._velocities = qd[o:o + n] if qd is not None else empty[:]
        pt._accelerations = qdd[o:o + n] if qdd is not None else empty[:]
        pt._effort = empty[:]
        d = _new(Duration)
        d._check_fields = False
        d._sec = s
        d._nanosec = nsec
        pt._time_from_start = d
        return pt

    return list(map(point, sec, ns, range(0, len(sec) * n, n)))


def _points_checked(sec, ns, n, q, qd, qdd):
    pts = []
    for i, (s, nsec) in enumerate(zip(sec, ns)):
        o = i * n
        pt = JointTrajectoryPoint()
        pt.positions = q[o:o + n]
        if qd is not None:
            pt.velocities = qd[o:o + n]
        if qdd is not None:
            pt.accelerations = qdd[o:o + n]
        pt.time_from_start = Duration(sec=s, nanosec=nsec)
        pts.append(pt)
    return pts


def samples_to_msg(joint_names, t, q, qd=None, qdd=None, stamp=None, frame_id=''):
    """JointTrajectory from arrays: t (N,) seconds from start, q/qd/qdd (N, n); qd/qdd optional."""
    t = np.asarray(t, dtype=float).ravel()
    N, n = t.size, len(joint_names)
    if not np.all(np.isfinite(t)):
        raise PlanningError('times: not finite')
    qs = _flat(q, N, n, 'positions')
    qds = _flat(qd, N, n, 'velocities')
    qdds = _flat(qdd, N, n, 'accelerations')
    sec, ns = (a.tolist() for a in split_seconds(t))
    msg = JointTrajectory(check_fields=False)
    msg.header.stamp = to_time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.joint_names = [str(x) for x in joint_names]
    msg.points = (_points_fast if _FAST else _points_checked)(sec, ns, n, qs, qds, qdds)
    return msg


def trajectory_to_msg(traj, rate=None, times=None, stamp=None, frame_id='',
                      velocities=True, accelerations=True):
    """Sample a Trajectory into a JointTrajectory.

    ``times`` (absolute trajectory times) or ``rate`` (Hz, uniform incl. both ends; default 100)
    choose the samples; ``time_from_start = t - traj.t0``. ``stamp`` goes into the header.
    """
    if times is not None and rate is not None:
        raise PlanningError('give either rate or times, not both')
    t = traj.times(100.0 if rate is None else rate) if times is None else \
        np.asarray(times, dtype=float).ravel()
    q = traj.evaluate(t, 0)
    qd = traj.evaluate(t, 1) if velocities else None
    qdd = traj.evaluate(t, 2) if accelerations else None
    return samples_to_msg(traj.joint_names, t - traj.t0, q, qd, qdd, stamp, frame_id)


_INT32 = (-2 ** 31, 2 ** 31 - 1)


def _stamp_pair(stamp):
    """A ``stamp`` argument (see the module docstring) -> (sec, nanosec), checked to fit the
    builtin_interfaces/Time fields (int32 sec, nanosec in [0, 1e9))."""
    if stamp is None:
        return 0, 0
    if isinstance(stamp, tuple):
        sec, nsec = stamp
    elif hasattr(stamp, 'nanoseconds'):                     # rclpy.time.Time
        sec, nsec = divmod(stamp.nanoseconds, 1_000_000_000)
    else:
        m = to_time_msg(stamp)
        sec, nsec = m.sec, m.nanosec
    if not (isinstance(sec, int) and isinstance(nsec, int) and _INT32[0] <= sec <= _INT32[1]
            and 0 <= nsec < 1_000_000_000):
        raise PlanningError(f'stamp: ({sec!r}, {nsec!r}) is not an int32 sec and a nanosec in '
                            f'[0, 1e9)')
    return sec, nsec


def samples_to_cdr(joint_names, t, q, qd=None, qdd=None, stamp=None, frame_id=''):
    """The serialized JointTrajectory of :func:`samples_to_msg` (same arguments), as bytes.

    ``Publisher.publish`` takes the bytes as they are; no Python message object is built, which
    makes long plans about 20 times cheaper to publish (see :mod:`trajectory_planner.cdr`).
    """
    t = np.asarray(t, dtype=float).ravel()
    N, n = t.size, len(joint_names)
    if not np.all(np.isfinite(t)):
        raise PlanningError('times: not finite')
    if N and not (_INT32[0] <= np.floor(t.min()) and np.floor(t.max()) < _INT32[1]):
        raise PlanningError(f'times: [{t.min():g}, {t.max():g}] s do not fit the int32 seconds '
                            f'of time_from_start')
    arrays = []
    for a, name in ((q, 'positions'), (qd, 'velocities'), (qdd, 'accelerations')):
        if a is not None:
            a = np.asarray(a, dtype=float)
            if a.shape != (N, n):
                raise PlanningError(f'{name}: expected shape ({N}, {n}), got {a.shape}')
        arrays.append(a)
    return encode_joint_trajectory(joint_names, t, *arrays, stamp=_stamp_pair(stamp),
                                   frame_id=frame_id)


def command_to_cdr(joint_names, q, qd=None, qdd=None, stamp=None):
    """The serialized single-point ``joint_command`` of :func:`command_to_msg`, as bytes
    (checked like :func:`samples_to_cdr`; the planner's stream uses
    :class:`trajectory_planner.cdr.CommandEncoder`, which fills a template)."""
    rows = [None if v is None else np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd)]
    return samples_to_cdr(joint_names, [0.0], *rows, stamp=stamp)


def command_to_msg(joint_names, q, qd=None, qdd=None, stamp=None):
    """The single-point JointTrajectory of ``joint_command`` (time_from_start = 0)."""
    n = len(joint_names)
    row = [np.asarray(v, dtype=float).reshape(1, n) if v is not None else None
           for v in (q, qd, qdd)]
    return samples_to_msg(joint_names, [0.0], *row, stamp=stamp)


def joint_state_msg(joint_names, q, qd=None, effort=None, stamp=None):
    """sensor_msgs/JointState from arrays (qd/effort optional)."""
    msg = JointState(check_fields=False)
    msg.header.stamp = to_time_msg(stamp)
    msg.name = list(joint_names)
    msg.position = _A('d', np.asarray(q, dtype=float).tolist())
    if qd is not None:
        msg.velocity = _A('d', np.asarray(qd, dtype=float).tolist())
    if effort is not None:
        msg.effort = _A('d', np.asarray(effort, dtype=float).tolist())
    return msg


def jacobian_msg(J):
    """Float64MultiArray of a (rows, cols) matrix, row-major, dims labelled 'rows' and 'cols'."""
    J = np.asarray(J, dtype=float)
    rows, cols = J.shape
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='rows', size=rows, stride=rows * cols),
                      MultiArrayDimension(label='cols', size=cols, stride=cols)]
    msg.layout.data_offset = 0
    msg.data = np.ascontiguousarray(J).ravel().tolist()
    return msg


def jacobian_from_msg(msg):
    """(rows, cols) array from a Float64MultiArray written by :func:`jacobian_msg`."""
    dims = {d.label: d.size for d in msg.layout.dim}
    rows, cols = dims['rows'], dims['cols']
    data = np.asarray(msg.data, dtype=float)[msg.layout.data_offset:]
    return data[:rows * cols].reshape(rows, cols)


# -- incoming --------------------------------------------------------------------------------
@functools.lru_cache(maxsize=64)
def _order(msg_names, robot_names, where):
    """Index array idx with robot_value[k] = msg_value[idx[k]]; validates the names."""
    if not msg_names:
        raise PlanningError(f'{where}: no joint names')
    seen = set()
    for name in msg_names:
        if name in seen:
            raise PlanningError(f'{where}: duplicate joint name {shorten(name)}')
        seen.add(name)
    if robot_names is None:
        return None
    unknown = [x for x in msg_names if x not in robot_names]
    if unknown:
        raise PlanningError(f'{where}: unknown joint name(s) {shorten_items(unknown)}; the '
                            f'robot has {shorten_items(robot_names, 12)}')
    missing = [x for x in robot_names if x not in seen]
    if missing:
        raise PlanningError(f'{where}: missing joint(s) {shorten_items(missing, 12)}')
    pos = {name: i for i, name in enumerate(msg_names)}
    idx = np.array([pos[name] for name in robot_names], dtype=np.intp)
    return None if np.array_equal(idx, np.arange(idx.size)) else idx


def _finite(a, where, names):
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        if a.ndim == 2:
            raise PlanningError(f'{where}[{bad[0]}]: {names[bad[1]]} is not finite '
                                f'({a[tuple(bad)]})')
        raise PlanningError(f'{where}: {names[bad[0]]} is not finite ({a[bad[0]]})')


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


def named_positions(names, values, joint_names, where='positions', names_field='joint_names'):
    """Values (n,) in ``joint_names`` order from a request's parallel ``names`` and ``values``
    (any order; every joint once). ``names`` empty: ``values`` as given, for the caller's own
    check in the robot's order (``Robot.check_q``). Raises PlanningError for duplicate, unknown
    or missing names (``names_field`` in the message), a length that differs from the names and
    NaN/inf (``where``)."""
    a = np.frombuffer(values, dtype=float) if isinstance(values, array.array) and \
        values.typecode == 'd' else np.asarray(values, dtype=float)
    if not len(names):
        return a.copy()
    names = tuple(names)
    idx = _order(names, tuple(joint_names), names_field)
    if a.shape != (len(names),):
        raise PlanningError(f'{where}: expected {len(names)} values (one per joint name), '
                            f'got {a.size}')
    _finite(a, where, names)
    return a[idx] if idx is not None else a.copy()


def pose_stamped(T, frame_id, stamp=None):
    """geometry_msgs/PoseStamped of a 4x4 pose ``T`` in ``frame_id`` (quaternion x y z w)."""
    msg = PoseStamped()
    msg.header.stamp = to_time_msg(stamp)
    msg.header.frame_id = frame_id
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in T[:3, 3])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_from_matrix(T))
    return msg


def msg_to_waypoints(msg, joint_names=None, position_limits=None, max_points=None,
                     where='waypoints'):
    """Validated :data:`Waypoints` from a JointTrajectory (columns in ``joint_names`` order).

    ``joint_names`` None keeps the message's order (names still must be unique). Raises
    PlanningError for: no points, more than ``max_points``, NaN/inf, array lengths that differ
    from the names, negative or non-increasing times (unless all are zero: untimed), positions
    outside ``position_limits`` (n, 2, robot order).
    """
    names = tuple(msg.joint_names)
    robot = tuple(joint_names) if joint_names is not None else None
    idx = _order(names, robot, where + '.joint_names')
    out_names = list(robot if robot is not None else names)
    points = msg.points
    N, n = len(points), len(names)
    if N == 0:
        raise PlanningError(f'{where}: no points')
    if max_points is not None and N > max_points:
        raise PlanningError(f'{where}: {N} points, more than the maximum of {max_points}')
    q = np.empty((N, n))
    t = np.empty(N)
    qd_rows, qdd_rows = [], []
    for i, p in enumerate(points):
        if len(p.positions) != n:
            raise PlanningError(f'{where}.points[{i}].positions: expected {n} values (one per '
                                f'joint name), got {len(p.positions)}')
        q[i] = p.positions
        for field, rows in (('velocities', qd_rows), ('accelerations', qdd_rows)):
            v = getattr(p, field)
            if len(v):
                if len(v) != n:
                    raise PlanningError(f'{where}.points[{i}].{field}: expected {n} values or '
                                        f'none, got {len(v)}')
                rows.append((i, v))
        t[i] = p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
    _finite(q, f'{where}.points.positions', names)

    def stack(rows, field):
        if not rows:
            return None, None
        a = np.full((N, n), np.nan)
        given = np.zeros(N, dtype=bool)
        for i, v in rows:
            a[i] = v
            given[i] = True
        _finite(a[given], f'{where}.points.{field}', names)
        return a, given

    qd, qd_given = stack(qd_rows, 'velocities')
    qdd, qdd_given = stack(qdd_rows, 'accelerations')
    if np.any(t < 0):
        i = int(np.argmax(t < 0))
        raise PlanningError(f'{where}.points[{i}].time_from_start: negative ({t[i]:g} s)')
    if np.all(t == 0):
        times = None
    else:
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            raise PlanningError(f'{where}.points[{i}].time_from_start: times must increase '
                                f'({t[i - 1]:g} s then {t[i]:g} s)')
        times = t
    if idx is not None:
        q = q[:, idx]
        qd = qd[:, idx] if qd is not None else None
        qdd = qdd[:, idx] if qdd is not None else None
    check_point_limits(q, out_names, position_limits, f'{where}.points')
    return Waypoints(out_names, times, q, qd, qdd, qd_given, qdd_given)


def msg_to_command(msg, joint_names, position_limits=None, where='joint_command'):
    """Validated single-point :data:`Command` (robot order) from a ``joint_command`` message."""
    names = tuple(msg.joint_names)
    idx = _order(names, tuple(joint_names), where + '.joint_names')
    if len(msg.points) != 1:
        raise PlanningError(f'{where}: expected exactly one point, got {len(msg.points)}')
    p = msg.points[0]
    n = len(names)
    out = []
    for field in ('positions', 'velocities', 'accelerations'):
        v = getattr(p, field)
        if len(v) == 0 and field != 'positions':
            out.append(np.zeros(n))
            continue
        if len(v) != n:
            raise PlanningError(f'{where}.points[0].{field}: expected {n} values, got {len(v)}')
        a = np.frombuffer(v, dtype=float) if isinstance(v, array.array) else \
            np.asarray(v, dtype=float)
        _finite(a, f'{where}.points[0].{field}', names)
        out.append(a[idx] if idx is not None else a.copy())
    check_point_limits(out[0], list(joint_names), position_limits, f'{where}.points[0]')
    return Command(*out)


def controller_reference(msg, joint_names):
    """(q, qd, qdd) of a control_msgs/JointTrajectoryControllerState's ``reference`` for the
    robot's ``joint_names`` (the controller's own order must be the robot's); velocities or
    accelerations left empty read as zeros. Raises PlanningError."""
    ref = msg.reference
    names = tuple(msg.joint_names)
    if names != tuple(joint_names):
        raise PlanningError(f'controller_state.joint_names: {shorten_items(names)} are not '
                            f'the robot\'s {shorten_items(joint_names)}')
    n = len(names)
    arrays = [np.asarray(v, dtype=float) if len(v) == n else np.zeros(n)
              for v in (ref.positions, ref.velocities, ref.accelerations)]
    if len(ref.positions) != n or not all(np.all(np.isfinite(a)) for a in arrays):
        raise PlanningError('controller_state.reference: positions missing or not finite')
    return arrays


def joint_state_to_arrays(msg, joint_names=None, require_velocity=False, position_limits=None,
                          where='joint_states'):
    """Validated :data:`JointStateArrays` (robot order) from a sensor_msgs/JointState.

    Positions are required; velocity/effort may be empty (None) unless ``require_velocity``.
    """
    names = tuple(msg.name)
    robot = tuple(joint_names) if joint_names is not None else None
    idx = _order(names, robot, where + '.name')
    out_names = list(robot if robot is not None else names)
    n = len(names)
    out = []
    for field in ('position', 'velocity', 'effort'):
        v = getattr(msg, field)
        if len(v) == 0 and (field == 'effort' or (field == 'velocity' and not require_velocity)):
            out.append(None)
            continue
        if len(v) != n:
            raise PlanningError(f'{where}.{field}: expected {n} values (one per name), '
                                f'got {len(v)}')
        a = np.frombuffer(v, dtype=float) if isinstance(v, array.array) else \
            np.asarray(v, dtype=float)
        _finite(a, f'{where}.{field}', names)
        out.append(a[idx] if idx is not None else a.copy())
    check_point_limits(out[0], out_names, position_limits, f'{where}.position')
    return JointStateArrays(out[0], out[1], out[2], time_to_sec(msg.header.stamp))


# -- whole trajectories (the controller side) ----------------------------------------------
TrajectoryFields = namedtuple('TrajectoryFields', 'names stamp times positions velocities '
                              'accelerations efforts')
TrajectoryFields.__doc__ = ('A JointTrajectory message as plain Python for '
                            'execution.validate_points: names, header stamp (float s, 0 = '
                            'now), times (N,), and per point the positions, velocities, '
                            'accelerations and efforts sequences (possibly empty).')


def trajectory_fields(msg):
    """:data:`TrajectoryFields` of a trajectory_msgs/JointTrajectory (no validation: the
    executor checks every field and says which is wrong)."""
    pts = msg.points
    times = np.fromiter((p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in pts),
                        dtype=float, count=len(pts))
    return TrajectoryFields(list(msg.joint_names), time_to_sec(msg.header.stamp), times,
                            [p.positions for p in pts], [p.velocities for p in pts],
                            [p.accelerations for p in pts], [p.effort for p in pts])


def tolerance_tuples(tolerances):
    """control_msgs/JointTolerance[] -> [(name, position, velocity, acceleration)]."""
    return [(t.name, t.position, t.velocity, t.acceleration) for t in tolerances]


def trajectory_point(q=None, qd=None, qdd=None):
    """trajectory_msgs/JointTrajectoryPoint with the given (n,) arrays (None = left empty)."""
    p = JointTrajectoryPoint()
    if q is not None:
        p.positions = array.array('d', np.asarray(q, dtype=float).tobytes())
    if qd is not None:
        p.velocities = array.array('d', np.asarray(qd, dtype=float).tobytes())
    if qdd is not None:
        p.accelerations = array.array('d', np.asarray(qdd, dtype=float).tobytes())
    return p
