"""A recorded run as arrays, for ``plot`` and ``demo``'s summary: :func:`load_run` reads a bag
(MCAP or rosbag2 sqlite3, decoded by :mod:`trajectory_planner.cdr`, no ROS graph needed) into a
:data:`Run`; the numbers drawn and printed from it (tracking errors, limits, the commanded jerk,
the plans' switching times, a circle plan's angle) are computed here.

Times are seconds from the start of the motion: t = 0 is the first plan's start (the header
stamp of the first ``planned_trajectory``), or without plans the first commanded sample
(``joint_command``, else the controller's reference), or the first ``joint_states``. A plan that
ended before the first ``joint_states`` (latched, from before the recording) is left out.
"""

from collections import namedtuple

import numpy as np

from ..cdr import (
    decode_controller_state,
    decode_joint_state,
    decode_joint_trajectory,
    decode_pose_stamped,
)

Run = namedtuple('Run', 'joint_names cmd_t cmd_q cmd_qd cmd_qdd js_t js_q js_qd ee_t ee_xyz '
                        'plans t0')
Run.__doc__ = """Arrays of a recorded run; times in s since ``t0`` (the bag time, s, of the
motion's start: see the module's description).

cmd_*: joint_command setpoints (N, n); js_*: joint_states (M, n) (js_qd NaN when not given);
ee_xyz: ee_pose positions (K, 3); plans: the planned_trajectory messages as :data:`Plan`, in
time order; columns follow ``joint_names`` (the first joint_states' order).
"""

Plan = namedtuple('Plan', 'start duration t q qd qdd')
Plan.__doc__ = """One recorded plan: ``start`` s (its header stamp, on the run's clock),
``duration`` s (the last point's time_from_start), samples t (N,) s on the run's clock and q, qd,
qdd (N, n) in the run's joint order (zeros where the message has none)."""


# the topics load_run reads and the message type each must have
_TOPICS = {'joint_states': ('sensor_msgs/msg/JointState', decode_joint_state),
           'joint_command': ('trajectory_msgs/msg/JointTrajectory', decode_joint_trajectory),
           'planned_trajectory': ('trajectory_msgs/msg/JointTrajectory', decode_joint_trajectory),
           'ee_pose': ('geometry_msgs/msg/PoseStamped', decode_pose_stamped),
           'controller_state': ('control_msgs/msg/JointTrajectoryControllerState',
                                decode_controller_state)}


def _stamp(msg, fallback_ns):
    return msg.stamp if msg.stamp > 0 else fallback_ns * 1e-9


def _ordered(names, values, order):
    idx = {n: i for i, n in enumerate(names)}
    vals = np.asarray(values, dtype=float)
    if len(vals) != len(names):
        return None
    try:
        return vals[[idx[n] for n in order]]
    except KeyError:
        return None


def load_run(path):
    """Read a bag into a :data:`Run` (raises ValueError when it has no joint_states)."""
    from ..bag import read_messages

    names = None
    cmd, js, ee, plans, ref = [], [], [], [], []
    for m in read_messages(path):
        topic = m.topic.rsplit('/', 1)[-1]
        type_name, decode = _TOPICS.get(topic, (None, None))
        if m.type_name != type_name:
            continue
        msg = decode(m.data)
        t = _stamp(msg, m.log_time)
        if topic == 'joint_states':
            if names is None:
                names = list(msg.name)
            q = _ordered(msg.name, msg.position, names)
            if q is None:
                continue
            qd = _ordered(msg.name, msg.velocity, names) if len(msg.velocity) else None
            js.append((t, q, np.full(len(names), np.nan) if qd is None else qd))
        elif topic in ('joint_command', 'controller_state') and len(msg.points) == 1:
            p = msg.points[0]
            (cmd if topic == 'joint_command' else ref).append(
                (t, list(msg.joint_names), p.positions, p.velocities, p.accelerations))
        elif topic == 'ee_pose':
            ee.append((t, tuple(msg.position)))
        elif topic == 'planned_trajectory' and len(msg.points):
            plans.append((t, list(msg.joint_names), msg.points))
    if names is None:
        raise ValueError(f'{path}: no joint_states in this bag; nothing to plot')
    n = len(names)
    rows = []
    for t, cn, q, qd, qdd in (cmd or ref):     # the stream's setpoints, else the reference
        q = _ordered(cn, q, names)
        if q is None:
            continue
        qd = _ordered(cn, qd, names) if len(qd) else np.zeros(n)
        qdd = _ordered(cn, qdd, names) if len(qdd) else np.zeros(n)
        rows.append((t, q, qd if qd is not None else np.zeros(n),
                     qdd if qdd is not None else np.zeros(n)))
    # a plan over before the first joint_states is a latched one from before the recording
    first = min((r[0] for r in js), default=-np.inf)
    plans = [p for p in (_plan(t, cn, pts, names) for t, cn, pts in plans)
             if p is not None and p.start + p.duration >= first]
    plans.sort(key=lambda p: p.start)
    t0 = (plans[0].start if plans else min(r[0] for r in rows) if rows
          else min((r[0] for r in js), default=0.0))
    js.sort(key=lambda r: r[0])
    rows.sort(key=lambda r: r[0])
    ee.sort(key=lambda r: r[0])

    def col(seq, i, width):
        return np.array([r[i] for r in seq], dtype=float).reshape(len(seq), width)
    return Run(names, col(rows, 0, 1).ravel() - t0, col(rows, 1, n), col(rows, 2, n),
               col(rows, 3, n), col(js, 0, 1).ravel() - t0, col(js, 1, n), col(js, 2, n),
               col(ee, 0, 1).ravel() - t0, col(ee, 1, 3),
               [p._replace(start=p.start - t0, t=(p.start - t0) + p.t) for p in plans], t0)


def _plan(stamp, names, points, order):
    """:data:`Plan` of a planned_trajectory's points in the joint order ``order``, or None when
    its joints are not those or a point lacks positions."""
    if len(set(names)) != len(names) or sorted(names) != sorted(order):
        return None
    cols = [names.index(nm) for nm in order]
    t = np.array([p.time_from_start for p in points], dtype=float)   # from the stamp (exact)
    arrays = []
    for field in ('positions', 'velocities', 'accelerations'):
        vals = [getattr(p, field) for p in points]
        if any(len(v) != len(names) for v in vals):
            if field == 'positions':
                return None
            arrays.append(np.zeros((len(points), len(order))))     # not given
            continue
        arrays.append(np.array(vals, dtype=float).reshape(len(points), -1)[:, cols])
    return Plan(stamp, float(t[-1]), t, *arrays)


def tracking(run):
    """Tracking error q_cmd(t) - q(t) at the joint_states times inside the commanded span.

    q_cmd(t) continues the latest setpoint (q_k, qd_k, qdd_k, stamped t_k) to t:
    q_k + qd_k (t - t_k) + qdd_k (t - t_k)^2 / 2, i.e. the planned trajectory the stream samples,
    so that the error is the arm's, not the sampling's. Returns (t, err (M, n), rms per joint,
    max |err| per joint); empty without commands.
    """
    n = len(run.joint_names)
    if run.cmd_t.size == 0:
        return np.empty(0), np.empty((0, n)), np.zeros(n), np.zeros(n)
    inside = (run.js_t >= run.cmd_t[0]) & (run.js_t <= run.cmd_t[-1])
    t = run.js_t[inside]
    k = np.clip(np.searchsorted(run.cmd_t, t, side='right') - 1, 0, run.cmd_t.size - 1)
    dt = (t - run.cmd_t[k])[:, None]
    q_cmd = run.cmd_q[k] + run.cmd_qd[k] * dt + 0.5 * run.cmd_qdd[k] * dt ** 2
    err = q_cmd - run.js_q[inside]
    if err.size == 0:
        return t, err, np.zeros(n), np.zeros(n)
    return t, err, np.sqrt(np.mean(err ** 2, axis=0)), np.abs(err).max(axis=0)


def _robot_order(run, robot):
    """Column indices mapping the run's joints to ``robot``'s order, or None if they differ."""
    names = list(robot.joint_names)
    if sorted(names) != sorted(run.joint_names):
        return None
    return [run.joint_names.index(n) for n in names]


def commanded_ee(run, robot):
    """FK of the joint_command setpoints: (N, 3) commanded EE positions, or None when the run's
    joints are not ``robot``'s."""
    order = _robot_order(run, robot)
    if order is None or run.cmd_t.size == 0:
        return None
    return robot.fk_batch(run.cmd_q[:, order])[:, :3, 3]


def ee_tracking(run, robot):
    """End-effector tracking error |FK(q_cmd(t)) - x(t)| at the joint_states times t inside the
    commanded span, x = FK(joint_states) (the pose the kinematics node publishes as ee_pose).

    q_cmd(t) as in :func:`tracking`. Returns (t, err (M,) m, rms m, max m), or None when the
    run's joints are not ``robot``'s.
    """
    order = _robot_order(run, robot)
    if order is None:
        return None
    t, err, _, _ = tracking(run)
    if t.size == 0:
        return t, np.empty(0), 0.0, 0.0
    inside = (run.js_t >= run.cmd_t[0]) & (run.js_t <= run.cmd_t[-1])
    q = run.js_q[inside]
    q_cmd = q + err
    e = np.linalg.norm(robot.fk_batch(q_cmd[:, order])[:, :3, 3]
                       - robot.fk_batch(q[:, order])[:, :3, 3], axis=1)
    return t, e, float(np.sqrt(np.mean(e ** 2))), float(e.max())


def derivative_limits(run, robot):
    """``{order: (n,) limits in the run's joint order}`` of ``robot`` for the velocity (1),
    acceleration (2) and, when it has jerk limits, the jerk (3); {} without a robot or when its
    joints are not the run's."""
    if robot is None or _robot_order(run, robot) is None:
        return {}
    idx = [list(robot.joint_names).index(n) for n in run.joint_names]
    lim = robot.limits
    out = {1: np.asarray(lim.velocity, dtype=float)[idx],
           2: np.asarray(lim.acceleration, dtype=float)[idx]}
    if getattr(lim, 'jerk', None) is not None:
        out[3] = np.asarray(lim.jerk, dtype=float)[idx]
    return out


def commanded_jerk(run):
    """(t (N-1,), jerk (N-1, n)): finite differences of the commanded qdd, at the midpoints of
    the sample intervals (the mean jerk over each interval: never above the true peak; an
    acceleration step shows as step / interval)."""
    t, qdd = run.cmd_t, run.cmd_qdd
    if t.size < 2:
        return np.empty(0), np.empty((0, len(run.joint_names)))
    dt = np.diff(t)
    ok = dt > 0
    return (0.5 * (t[1:] + t[:-1]))[ok], (np.diff(qdd, axis=0)[ok] / dt[ok, None])


def plan_switches(run, rtol=1e-6):
    """Per plan, per joint, its switching times (:func:`switching.switching_times` on the plan's
    qd and qdd): a list (one per plan) of lists (one per joint) of (times (K,) s on the run's
    clock; :data:`switching.Switches`) or None (not piecewise). A plan replaced by the next
    keeps only the switches before the next one's start."""
    from ..switching import switching_times
    out = []
    for i, p in enumerate(run.plans):
        end = run.plans[i + 1].start if i + 1 < len(run.plans) else np.inf
        per_joint = []
        for r in switching_times(p.t - p.start, p.qd, p.qdd, rtol=rtol):
            if r is not None:
                keep = r.times + p.start < end
                r = r._replace(times=r.times[keep] + p.start, steps=r.steps[keep])
            per_joint.append(r)
        out.append(per_joint)
    return out


CirclePlan = namedtuple('CirclePlan', 'index center normal radius off t theta theta_dot '
                                      'switches js_t js_theta js_theta_dot')
CirclePlan.__doc__ = """A plan whose commanded end effector runs on a circle: plan ``index``, the
fitted circle (``center`` (3,) m, unit ``normal``, ``radius`` m, ``off`` m: the largest distance
of the plan's EE points from it), the angle theta (rad, counter-clockwise about the normal, 0 at
the plan's first point) and its rate (rad/s) at the plan's samples t (s), the switching times of
its time law (s; where theta's acceleration changes) and the actual angle and rate at the
joint_states times inside the plan (FK and Jacobian of joint_states; rate NaN without their
velocities)."""


def circle_plans(run, robot, min_turns=1.0, rtol=1e-3):
    """The plans of ``run`` whose commanded end-effector path (FK of the plan's samples) is a
    circle of at least ``min_turns`` turns, to within 1e-3 of its radius: a list of
    :data:`CirclePlan` ([] without a robot whose joints are the run's)."""
    from ..switching import breaks
    from ..task_space import circle_angle, fit_circle
    order = None if robot is None else _robot_order(run, robot)
    if order is None:
        return []
    out = []
    for i, p in enumerate(run.plans):
        if p.t.size < 10:
            continue
        T, J = robot.fk_jacobian_batch(p.q[:, order])
        x = T[:, :3, 3]
        fit = fit_circle(x)
        if fit is None or not fit[3] <= 1e-3 * fit[2]:
            continue
        center, normal, radius, off = fit
        theta, rate = circle_angle(x, center, normal, np.einsum('kij,kj->ki', J[:, :3],
                                                                p.qd[:, order]))
        if theta[-1] < 2 * np.pi * min_turns * (1 - 1e-6):
            continue
        found = breaks(p.t - p.start, rate, theta, rtol=rtol)
        switches = np.empty(0) if found is None else found.times + p.start
        on = (run.js_t >= p.start) & (run.js_t <= p.t[-1])
        if on.any():
            Ta, Ja = robot.fk_jacobian_batch(run.js_q[on][:, order])
            xa = np.vstack((x[:1], Ta[:, :3, 3]))   # from the plan's first point
            va = np.einsum('kij,kj->ki', Ja[:, :3], run.js_qd[on][:, order])
            th_a, rate_a = circle_angle(xa, center, normal, np.vstack((np.zeros((1, 3)), va)))
            th_a, rate_a = th_a[1:], rate_a[1:]
        else:
            th_a = rate_a = np.empty(0)
        out.append(CirclePlan(i, center, normal, radius, off, p.t, theta, rate, switches,
                              run.js_t[on], th_a, rate_a))
    return out


TRACKING_WARN = 5e-3    # rad: a tracking error above this is flagged
GAP_WARN = 3.0          # a stream interval above this many times its median is a gap


def measured_peaks(run, t0=-np.inf, t1=np.inf):
    """Peaks of the arm's motion per joint over the joint_states stamped in [t0, t1] (s, the
    run's clock): (|qd| from their velocities, |qdd| from finite differences of those); NaN
    where there are too few."""
    n = len(run.joint_names)
    inside = (run.js_t >= t0) & (run.js_t <= t1) & np.isfinite(run.js_qd).all(axis=1)
    t, qd = run.js_t[inside], run.js_qd[inside]
    if t.size < 3:
        return np.full(n, np.nan), np.full(n, np.nan)
    dt = np.diff(t)
    ok = dt > 0
    qdd = np.abs(np.diff(qd, axis=0)[ok] / dt[ok, None]).max(axis=0)
    return np.abs(qd).max(axis=0), qdd


def stream_warnings(run, track_max):
    """``WARNING`` lines for a tracking error over TRACKING_WARN (``track_max``: per joint, as
    :func:`tracking` gives it) and for gaps (an interval over GAP_WARN times the median) in
    joint_states and in the commanded stream."""
    out = []
    for n, m in zip(run.joint_names, track_max):
        if m > TRACKING_WARN:
            out.append(f'WARNING: {n} tracked {1e3 * m:.1f} mrad off (above '
                       f'{1e3 * TRACKING_WARN:g} mrad)')
    for what, t in (('joint_states', run.js_t), ('commanded', run.cmd_t)):
        if t.size > 2:
            dt = np.diff(t)
            med = float(np.median(dt))
            if dt.max() > GAP_WARN * med:
                out.append(f'WARNING: gap of {1e3 * dt.max():.0f} ms in {what} at '
                           f'{t[int(np.argmax(dt))]:.2f} s (median interval {1e3 * med:.1f} ms)')
    return out
