"""Plans from a state (ROS-free): goals, via points and braking from (q0, qd0, qdd0).

These are the functions the planner node calls for every request; ``plan`` specs use the same
laws. Inputs are numpy vectors in robot joint order; results are
:class:`~trajectory_planner.trajectory.Trajectory` objects starting at ``t0``.
"""

import numpy as np

from . import task_space
from .errors import LimitError, PlanningError
from .limits import as_limit, check_limits, check_position_limits
from .multipoint import limit_ratio_function, plan_via, segment_peaks
from .profiles import brake, trapezoid_from_state, trapezoid_min_times
from .trajectory import Trajectory

PROFILES = ('trapezoidal', 'quintic', 'cubic')
A0_METHODS = ('quintic', 'polynomial')   # via methods that impose the start acceleration a0
MIN_DURATION = 1e-3          # s; a plan to where the arm already rests still lasts this long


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


def _exact_peaks(c, T):
    """Exact peak |qd|, |qdd| (K, n) of polynomials c (K, k+1, n) (ascending) on [0, T_k].

    The K candidates are laid end to end as the pieces of one piecewise polynomial, so
    ``segment_peaks`` finds all their extremes (ends and interior roots) at once.
    """
    traj = Trajectory.from_power_coeffs(np.concatenate([[0.0], np.cumsum(T)]), c)
    return segment_peaks(traj, 1), segment_peaks(traj, 2)


def poly_from_state(kind, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None):
    """Limit-timed cubic or quintic from (q0, v0[, a0]) to qf at rest, or None if none fits.

    The duration is the shortest one (searched from the time-optimal trapezoid's duration, a lower
    bound, up to 20 times it, then refined by bisection) for which every joint's exact peak |qd|
    and |qdd| (ends and interior extremes) is within vmax and amax; a start velocity or
    acceleration at its limit is allowed (no margin is taken off the limits, so a start at the
    limit is not refused). The result is verified with
    :func:`~trajectory_planner.limits.check_limits`. Returns None when no duration works (|v0| or
    |a0| over the limits, or a nonzero start acceleration at the velocity limit that cannot be
    kept C2 within the limits).
    """
    q0, v0, a0, qf = (np.asarray(a, dtype=float) for a in (q0, v0, a0, qf))
    vmax, amax = np.asarray(vmax, dtype=float), np.asarray(amax, dtype=float)
    D = qf - q0
    if kind == 'cubic':
        a0 = np.zeros_like(q0)
    T_lo = float(trapezoid_min_times(q0, qf, vmax, amax, v0).max())
    if T_lo < MIN_DURATION:
        if not (np.any(v0) or np.any(a0)):
            return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION)
        T_lo = MIN_DURATION
    def ok(T):
        pv, pa = _exact_peaks(_poly_coeffs(kind, T, q0, v0, a0, D), T)
        return np.all(pv <= vmax, axis=1) & np.all(pa <= amax, axis=1)

    Ts = T_lo * np.geomspace(1.0, 20.0, 96)
    feas = ok(Ts)
    if not feas.any():
        return None
    k = int(np.argmax(feas))
    hi = Ts[k]
    if k > 0:
        lo = Ts[k - 1]
        while hi - lo > 1e-9 * hi:
            mid = 0.5 * (lo + hi)
            if ok(np.array([mid]))[0]:
                hi = mid
            else:
                lo = mid
    c = _poly_coeffs(kind, np.array([hi]), q0, v0, a0, D)[0]
    traj = Trajectory.from_power_coeffs([t0, t0 + hi], c, joint_names)
    rep = check_limits(traj, vmax, amax)
    if not rep.ok:              # ok(hi) held on the same peaks: only rounding can differ
        raise LimitError(f'poly_from_state: {kind} over the limits at T = {hi:.9g} s: '
                         f'{rep.worst}')
    return traj


def brake_from_state(q0, v0, amax, t0=0.0, joint_names=None):
    """The planner's stop: :func:`profiles.brake` lasting at least MIN_DURATION."""
    return brake(q0, v0, amax, t0, joint_names, MIN_DURATION)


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
        return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION), note
    return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION), ''


def via_from_state(Q, method, vmax, amax, v0, a0, t0=0.0, joint_names=None, tries=12,
                   **method_kwargs):
    """Untimed via points Q (m, n) from the state (Q[0], v0, a0), timed from the limits.

    At rest (v0 = a0 = 0, no given via velocities) this is ``multipoint.plan_via`` with
    ``times=None`` (the shortest limit-respecting times). From a moving state the rest-to-rest
    times are the start, with the first segment at least the time-optimal trapezoid's from
    (Q[0], v0) to Q[1] (a lower bound: the arm must first brake or turn); then the first segment
    is stretched by 1.2 and the others by 1.05 until the plan with the actual v0/a0 keeps the
    limits (at most ``tries`` times; then plan_via's own search). This is much cheaper than
    plan_via's search from a moving state. 'lspb' starts its first blend at v0 (q and qd
    continuous; two points: the time-optimal trapezoid from the state). Given via velocities
    (``velocities=...``) are kept; the times then come from the cubic method.
    """
    n = Q.shape[1]
    zeros = np.zeros(n)
    if method == 'time_optimal':              # starts along v0; its start acceleration is free
        return plan_via(Q, None, method, vmax, amax, v0=v0, t0=t0, joint_names=joint_names)
    if method not in A0_METHODS:              # cubic/spline/lspb cannot impose a0
        a0 = zeros
    moving = bool(np.any(v0) or np.any(a0))
    if not moving and not method_kwargs:
        return plan_via(Q, None, method, vmax, amax, t0=t0, joint_names=joint_names)
    if method == 'lspb' and len(Q) == 2 and not method_kwargs:
        # one LSPB segment from a moving state is the time-optimal trapezoid from that state
        return trapezoid_from_state(Q[0], v0, Q[1], vmax, amax, t0, joint_names, MIN_DURATION)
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
    h[0] = max(h[0], float(trapezoid_min_times(Q[0], Q[1], vmax, amax, v0).max()))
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


# -- the planner node's arithmetic: limits, start states, waypoints, task-space plans ---------
def planning_limits(robot_v, robot_a, max_velocity, max_acceleration, velocity_scale=1.0,
                    acceleration_scale=1.0):
    """(vmax, amax) to plan with: ``max_velocity``/``max_acceleration`` (or the robot's limits
    where None) times the scales."""
    vm = robot_v if max_velocity is None else max_velocity
    am = robot_a if max_acceleration is None else max_acceleration
    return (np.asarray(vm, dtype=float) * velocity_scale,
            np.asarray(am, dtype=float) * acceleration_scale)


def check_limit_override(name, value, robot_limit, joint_names):
    """The per-joint limits ``value`` of parameter ``name`` as an array: one value per joint
    (robot order), each finite, > 0 and at most the robot's; raises LimitError."""
    arr = as_limit(value, len(joint_names), name)
    over = arr > robot_limit
    if over.any():
        j = int(np.argmax(over))
        raise LimitError(f'{name}[{j}] ({joint_names[j]}) = {arr[j]:g}: must be at most the '
                         f'robot\'s limit {robot_limit[j]:g}')
    return arr


def measured_start(q, qd, rest_velocity):
    """(q0, v0, a0) to plan from a measured state: qd counts as zero when every joint is within
    ``rest_velocity`` (an arm at rest settles to numerical noise, not to exactly zero)."""
    v = np.array(qd, dtype=float)
    if np.abs(v).max() <= rest_velocity:
        v[:] = 0.0
    return np.array(q, dtype=float), v, np.zeros(len(q))


def plan_waypoints(wp, q0, v0, a0, src, method, vmax, amax, t0, joint_names, start_tolerance):
    """The plan through the waypoints ``wp`` (q, times, qd, qdd, qd_given, qdd_given as read by
    ``ros.convert.msg_to_waypoints``) from the start state (q0, v0, a0), ``src`` naming it.

    A first point within ``start_tolerance`` of q0 (or at time 0) is the start itself, else the
    start is prepended. Untimed waypoints are timed from the limits (:func:`via_from_state`);
    given velocities (and accelerations) choose the cubic (quintic) method. Raises
    PlanningError with the reason.
    """
    Q, times = wp.q, wp.times
    qd, qdd = wp.qd, wp.qdd
    n = len(joint_names)
    for arr, given, field in ((qd, wp.qd_given, 'velocities'),
                              (qdd, wp.qdd_given, 'accelerations')):
        if arr is None:
            continue
        if not given.all():
            i = int(np.argmin(given))
            raise PlanningError(f'waypoints.points[{i}].{field}: missing (give them at every '
                                f'point or at none)')
        if np.any(arr[-1] != 0.0):
            raise PlanningError(f'waypoints.points[{len(Q) - 1}].{field}: the last point must '
                                f'be at rest (all zero)')
    gap = np.abs(Q[0] - q0)
    first_is_start = times is not None and times[0] == 0.0
    if first_is_start and gap.max() > start_tolerance:
        j = int(np.argmax(gap))
        raise PlanningError(
            f'waypoints.points[0]: at time_from_start 0 but {joint_names[j]} is {gap[j]:.4g} '
            f'from the start state ({src}; start_tolerance {start_tolerance:g}); give it a '
            f'time > 0 or start at the current position')
    if first_is_start or (times is None and gap.max() <= start_tolerance):
        Q = Q.copy()
        Q[0] = q0            # start exactly at the start state
    else:
        Q = np.vstack([q0, Q])
        times = None if times is None else np.concatenate([[0.0], times])
        qd = None if qd is None else np.vstack([v0, qd])
        qdd = None if qdd is None else np.vstack([a0, qdd])
    if len(Q) < 2:
        raise PlanningError('waypoints: the only point is the start state; nothing to plan '
                            '(send a goal to hold)')
    kw = {}
    if qd is not None:
        qd = qd.copy()
        qd[0] = v0
        if qdd is not None:
            qdd = qdd.copy()
            qdd[0] = a0
            method, kw = 'quintic', {'velocities': qd, 'accelerations': qdd}
        else:
            method, kw = 'cubic', {'velocities': qd}
    # only 'quintic' and 'polynomial' impose a start acceleration; the cubic methods cannot,
    # so they get a0 = 0 (q and qd stay continuous at a replan, qdd may jump)
    a0 = a0 if method in A0_METHODS else np.zeros(n)
    if times is None:
        return via_from_state(Q, method, vmax, amax, v0, a0, t0, joint_names, **kw)
    return plan_via(Q, times + t0, method, vmax, amax, v0=v0, vf=np.zeros(n), a0=a0,
                    joint_names=joint_names, **kw)


def plan_ee(robot, q0, poses, vmax, amax, t0, joint_names, position_limits, path=False):
    """Task-space plan from rest at q0: a straight line to ``poses[0]`` (ee_goal), or with
    ``path`` a C2 spline through ``poses`` (ee_path, timed by the fastest motion along it within
    the joint limits); poses are (position, quaternion or None). Returns the joint Trajectory,
    checked against ``position_limits``."""
    if not path:
        plan = task_space.plan_ee_goal(robot, q0, poses[0], vmax=vmax, amax=amax, t0=t0)
    else:
        plan = task_space.plan_ee_path(robot, q0, poses, time_law='time_optimal', vmax=vmax,
                                       amax=amax, t0=t0)
    traj = plan.trajectory
    traj.joint_names = list(joint_names)
    check_position_limits(traj, position_limits)
    return traj


#: Most samples a plan published by the planner may have (duration x sample_rate): 100,000 are
#: 500 s at 200 Hz, a JointTrajectory of about 15 MB for 6 joints.
MAX_PLAN_SAMPLES = 100_000


def check_plan_samples(duration, rate):
    """Refuse (PlanningError) a plan of ``duration`` s that would need more than
    MAX_PLAN_SAMPLES samples at ``rate`` Hz; the planner asks before it plans, from the last
    waypoint's time, and :func:`sample_plan` before it allocates."""
    count = duration * rate + 1
    if not count <= MAX_PLAN_SAMPLES:
        raise PlanningError(f'the plan lasts {duration:.6g} s: at {rate:g} Hz that is '
                            f'{count:.3g} samples, more than a plan may have '
                            f'({MAX_PLAN_SAMPLES:,}); give earlier times or a lower '
                            f'sample_rate')


def sample_plan(traj, rate):
    """(t, q, qd, qdd): ``traj`` sampled at ``rate`` Hz, both ends included (refused by
    :func:`check_plan_samples` when too long)."""
    check_plan_samples(traj.duration, rate)
    t = traj.times(rate)
    if hasattr(traj, 'sample_at'):              # q, qd, qdd in one pass
        _, q, qd, qdd = traj.sample_at(t)
    else:
        q, qd, qdd = traj.evaluate(t, 0), traj.evaluate(t, 1), traj.evaluate(t, 2)
    return t, q, qd, qdd


def peak_ratio(qd, qdd, vmax, amax):
    """Largest |qd|/vmax or |qdd|/amax over samples (N, n): 1 = at a limit."""
    return max(float((np.abs(qd) / vmax).max()), float((np.abs(qdd) / amax).max()))
