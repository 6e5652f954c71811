"""Plans from a state (ROS-free): goals, via points and braking from (q0, qd0, qdd0).

These are the functions the planner node calls for every request; ``plan`` specs use the same
laws. Inputs are numpy vectors in robot joint order; results are
:class:`~trajectory_planner.trajectory.Trajectory` objects starting at ``t0``.
"""

import numpy as np

from . import task_space
from .errors import InfeasibleError, LimitError, PlanningError
from .execution import points_for
from .limits import as_limit, check_limits, check_point_limits, check_position_limits
from .multipoint import limit_ratio_function, plan_via, segment_peaks
from .profiles import brake, scurve_from_state, trapezoid_from_state, trapezoid_min_times
from .trajectory import Trajectory, concatenate

#: goal laws; 'auto' is 'scurve' when there are jerk limits, else 'trapezoidal' (goal_profile)
PROFILES = ('auto', 'scurve', 'trapezoidal', 'quintic', 'cubic')
A0_METHODS = ('quintic', 'polynomial', 'scurve')  # via methods that impose the start qdd a0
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


def goal_profile(profile, jmax):
    """The goal law ``profile`` stands for: 'auto' is the jerk-limited 'scurve' when there are
    jerk limits (``jmax`` not None), else the time-optimal 'trapezoidal'."""
    if profile == 'auto':
        return 'scurve' if jmax is not None else 'trapezoidal'
    return profile


def plan_goal(profile, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None, jmax=None):
    """Plan a goal with ``profile`` (see :data:`PROFILES`) from (q0, v0, a0); returns (traj, note).

    'scurve' (and 'auto' with ``jmax``) is the time-optimal jerk-limited motion from the whole
    state (q0, v0, a0) to rest at qf (``profiles.scurve_from_state``): a replan from a running
    plan's setpoint keeps q, qd and qdd continuous. 'trapezoidal' ('auto' without ``jmax``) is
    the time-optimal synchronized trapezoid from (q0, v0): the slowest joint reaches its velocity
    or acceleration limit, the others are stretched to arrive with it; what a user of an
    industrial controller expects from "go there as fast as the limits allow" (qdd steps at its
    switches). 'quintic' (C2) and 'cubic' start from (q0, v0, a0) and (q0, v0), with the shortest
    duration that keeps the limits (:func:`poly_from_state`). ``note`` is '' or says why another
    law was used (quintic/cubic infeasible from this state: the time-optimal trapezoid is used
    instead) or that the start state was outside the limits and brought back inside first
    (scurve).
    """
    if profile not in PROFILES:
        raise PlanningError(f'profile: unknown {profile!r}; expected one of {", ".join(PROFILES)}')
    profile = goal_profile(profile, jmax)
    if profile == 'scurve':
        if jmax is None:
            raise PlanningError('profile scurve: no jerk limits (the robot file gives none; set '
                                'max_jerk)')
        if not (np.any(v0) or np.any(a0) or np.any(qf != q0)):
            # at rest on the goal: hold it (the S-curve has no motion to plan)
            return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION), ''
        traj = scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, t0=t0,
                                 joint_names=joint_names)
        return traj, traj.note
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
    (``velocities=...``) are kept; the times then come from the cubic method. 'time_optimal'
    leaves along v0; where the path cannot bring v0 to rest (too short, or it turns too soon)
    the arm first stops with :func:`brake_from_state` and the path starts at the stop.
    """
    n = Q.shape[1]
    zeros = np.zeros(n)
    if method == 'time_optimal':              # starts along v0; its start acceleration is free
        try:
            return plan_via(Q, None, method, vmax, amax, v0=v0, t0=t0, joint_names=joint_names)
        except InfeasibleError:
            if not np.any(v0):
                raise
        # the path through the waypoints is too short or turns too soon to absorb v0: stop
        # first (the synchronized brake, on the line the arm is moving along), then the
        # fastest motion along the path from the stop (q and qd continuous at both joins)
        stop = brake_from_state(Q[0], v0, amax, t0, joint_names)
        rest = plan_via(np.vstack([stop.position(stop.tf), Q[1:]]), None, method, vmax, amax,
                        t0=stop.tf, joint_names=joint_names)
        return concatenate([stop, rest])
    if method == 'scurve':                    # from the whole state (q, qd, qdd) by itself
        return plan_via(Q, None, method, vmax, amax, method_kwargs.get('jmax'), v0=v0, a0=a0,
                        t0=t0, joint_names=joint_names)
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


def planning_jerk(robot_j, max_jerk, jerk_scale=1.0):
    """The jerk limits (n,) to plan with, or None (no jerk limit): ``max_jerk`` (or the robot's
    where None) times ``jerk_scale``."""
    jm = robot_j if max_jerk is None else max_jerk
    return None if jm is None else np.asarray(jm, dtype=float) * jerk_scale


def check_limit_override(name, value, robot_limit, joint_names):
    """The per-joint limits ``value`` of parameter ``name`` as an array: one value per joint
    (robot order), each finite, > 0 and at most the robot's (``robot_limit`` None: the robot has
    none, any such value is accepted); raises LimitError."""
    arr = as_limit(value, len(joint_names), name)
    if robot_limit is None:
        return arr
    over = arr > robot_limit
    if over.any():
        j = int(np.argmax(over))
        raise LimitError(f'{name}[{j}] ({joint_names[j]}) = {arr[j]:g}: must be at most the '
                         f'robot\'s limit {robot_limit[j]:g}')
    return arr


class MeasuredState:
    """The arm's measured state (joint_states), validated sample by sample before it is planned
    from.

    A sample (stamp t in s, q, qd) is refused, with the reason, when a position leaves the
    position limits by more than ``position_margin``, when |qd| exceeds ``vmax`` by more than
    the fraction ``velocity_margin``, and when it jumps: it is stamped before the last accepted
    one, or q is further from that than the velocity limits allow in the time between their
    stamps plus ``jump_tolerance``. A jump is remembered: ``confirm`` further samples that
    continue it consistently (a restarted or reset arm, a clock set back) make it the new state,
    reported as a restart; a sample that fits the old state again leaves it a single bad sample.
    A valid sample more than ``timeout`` s (stamps) after the last one is taken as it is and
    reported as 'resumed': the arm was silent, so what came before says nothing about it (a
    restart, or a stall: the caller decides what that means for a running plan).
    """

    def __init__(self, joint_names, position_limits, vmax, position_margin=0.05,
                 velocity_margin=0.1, jump_tolerance=0.05, confirm=2, timeout=None):
        self.joint_names = list(joint_names)
        self.position_limits = position_limits
        self.vmax = np.asarray(vmax, dtype=float)
        self.position_margin = float(position_margin)
        self.velocity_margin = float(velocity_margin)
        self.jump_tolerance = float(jump_tolerance)
        self.confirm = int(confirm)
        self.timeout = timeout
        self.last = None           # (t, q, qd) of the last accepted sample
        self._jump = []            # samples after a jump, consistent among themselves

    def _gap(self, a, b):
        """(joint, distance, allowed) of the worst step from sample a to b, or None if b may
        follow a under the velocity limits."""
        dt = max(b[0] - a[0], 0.0)
        d = np.abs(b[1] - a[1])
        excess = d - (self.vmax * (1.0 + self.velocity_margin) * dt + self.jump_tolerance)
        j = int(np.argmax(excess))
        return None if excess[j] <= 0 else (j, float(d[j]), float(d[j] - excess[j]))

    def update(self, t, q, qd):
        """Validate one sample; returns (status, text): 'ok' (accepted), 'restart' (accepted:
        the jump was confirmed, text says from where to where), 'resumed' (accepted after a
        silence) or 'refused' (text says why)."""
        names = self.joint_names
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        for field, v in (('position', q), ('velocity', qd)):
            if not np.all(np.isfinite(v)):
                j = int(np.argmin(np.isfinite(v)))
                return 'refused', f'joint_states.{field}: {names[j]} = {v[j]} is not finite'
        try:
            check_point_limits(q, names, self.position_limits, 'joint_states.position',
                               tol=self.position_margin)
        except PlanningError as exc:
            return 'refused', f'{exc} (margin {self.position_margin:g})'
        over = np.abs(qd) > self.vmax * (1.0 + self.velocity_margin)
        if over.any():
            j = int(np.argmax(over))
            return 'refused', (f'joint_states.velocity: {names[j]} = {qd[j]:g} exceeds its '
                               f'velocity limit {self.vmax[j]:g} by more than '
                               f'{100 * self.velocity_margin:g}%')
        sample = (float(t), q, qd)
        if self.last is None:
            self.last = sample
            return 'ok', ''
        silent = sample[0] - self.last[0]
        if self.timeout is not None and silent > self.timeout:
            self.last, self._jump = sample, []
            return 'resumed', (f'joint_states resumed after {silent:.3f} s without a sample (the '
                               f'arm was restarted or reset, or stalled)')
        if sample[0] >= self.last[0]:
            gap = self._gap(self.last, sample)
            if gap is None:
                self._jump = []
                self.last = sample
                return 'ok', ''
            j, dist, allowed = gap
            why = (f'{names[j]} jumped {dist:.4g} from the previous sample, more than the '
                   f'velocity limit allows ({allowed:.4g})')
        else:
            j = int(np.argmax(np.abs(q - self.last[1])))
            why = f'stamped {self.last[0] - sample[0]:.6f} s before the previous sample'
        if self._jump and sample[0] >= self._jump[-1][0] and \
                self._gap(self._jump[-1], sample) is None:
            self._jump.append(sample)
        else:
            self._jump = [sample]
        if len(self._jump) <= self.confirm:
            return 'refused', f'joint_states: {why}; ignored unless the next samples confirm it'
        first = self._jump[0]
        text = (f'joint_states jumped and stayed: {names[j]} {self.last[1][j]:.4g} -> '
                f'{first[1][j]:.4g} (the arm was restarted or reset)')
        self.last, self._jump = sample, []
        return 'restart', text


def measured_start(q, qd, rest_velocity):
    """(q0, v0, a0) to plan from a measured state: qd counts as zero when every joint is within
    ``rest_velocity`` (an arm at rest settles to numerical noise, not to exactly zero)."""
    v = np.array(qd, dtype=float)
    if np.abs(v).max() <= rest_velocity:
        v[:] = 0.0
    return np.array(q, dtype=float), v, np.zeros(len(q))


def plan_waypoints(wp, q0, v0, a0, src, method, vmax, amax, t0, joint_names, start_tolerance,
                   jmax=None):
    """The plan through the waypoints ``wp`` (q, times, qd, qdd, qd_given, qdd_given as read by
    ``ros.convert.msg_to_waypoints``) from the start state (q0, v0, a0), ``src`` naming it.
    Method 'scurve' is jerk-limited within ``jmax`` (required) and starts from the whole state.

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
    # only 'quintic', 'polynomial' and 'scurve' impose a start acceleration; the cubic ones cannot,
    # so they get a0 = 0 (q and qd stay continuous at a replan, qdd may jump)
    a0 = a0 if method in A0_METHODS else np.zeros(n)
    if method == 'scurve':
        if jmax is None:
            raise PlanningError('via method scurve: no jerk limits (the robot file gives none; '
                                'set max_jerk)')
        kw['jmax'] = jmax
    if times is None:
        return via_from_state(Q, method, vmax, amax, v0, a0, t0, joint_names, **kw)
    return plan_via(Q, times + t0, method, vmax, amax, v0=v0, vf=np.zeros(n), a0=a0,
                    joint_names=joint_names, **kw)


#: largest position deviation (rad or m) of the planner's plan through send's points from the
#: spec's plan (dense sampling) that still counts as the same motion
REPRODUCE_TOL = 1e-6
#: relative tolerance of the rebuilt plan's peaks over the limits: the points' times are whole
#: nanoseconds (as a message carries them), which moves a breakpoint by up to 0.5 ns and bends
#: a piece a few microseconds long by ~1e-6 of its acceleration
REBUILD_RTOL = 1e-5
#: s; the rebuilt plan's jerk is checked as finite differences of its acceleration at this
#: step, the control period of sim_arm (a piece of a few microseconds, as an S-curve's via
#: states give, rebuilt from rounded numbers has a jerk far off that no controller sees)
JERK_STEP = 1e-3


def _max_degree_above(traj, degree):
    """Largest contribution (units of q) of the powers above ``degree`` to any piece."""
    c = traj.curve.c                            # (k+1, m, n), descending powers
    k = c.shape[0] - 1
    if k <= degree:
        return 0.0
    h = np.diff(traj.breakpoints)[None, :, None]
    powers = np.arange(k, degree, -1)[:, None, None]
    return float((np.abs(c[:k - degree]) * h ** powers).sum(axis=0).max())


def waypoints_reproducing(traj, rate, max_points, vmax=None, amax=None, jmax=None):
    """Timed points (t from ``traj.t0`` s, q, qd, qdd or None) from which the planner's waypoints
    path (:func:`plan_waypoints`: cubic Hermite pieces through given velocities, quintic with
    accelerations) rebuilds ``traj``, a plan that starts and ends at rest.

    Pieces of degree <= 3 are rebuilt from the breakpoints alone (q, qd, and qdd where the
    plan's acceleration is continuous and zero at both ends, so that it stays so), and so are
    pieces of degree <= 5 of such a C2 plan; others from
    ``execution.points_for`` at ``rate`` Hz, doubled until the rebuilt plan is within
    REPRODUCE_TOL of ``traj`` (dense sampling) and within the limits given (exact peaks, to
    REBUILD_RTOL; the jerk as finite differences at JERK_STEP), with at most ``max_points``
    points. Raises PlanningError (start or end not
    at rest) or LimitError (no rate does it) naming what fails.
    """
    v0, a0 = traj.evaluate(traj.t0, 1), traj.evaluate(traj.t0, 2)
    vf, af = traj.evaluate(traj.tf, 1), traj.evaluate(traj.tf, 2)
    scale = max(float(np.abs(traj.evaluate(traj.breakpoints, 1)).max()), 1.0)
    for what, v, k in (('starts', v0, 0), ('ends', vf, -1)):
        if np.abs(v).max() > 1e-9 * scale:
            j = int(np.argmax(np.abs(v)))
            raise PlanningError(f'waypoints[{k}].velocities: the plan {what} moving '
                                f'({traj.joint_names[j]} {v[j]:.6g}); the planner executes '
                                f'waypoints from and to rest')
    at_rest = max(np.abs(a0).max(), np.abs(af).max()) <= 1e-9 * scale
    exact = traj.is_polynomial and _max_degree_above(traj, 3) <= 1e-12 * scale
    if not exact and at_rest and traj.is_polynomial and \
            _max_degree_above(traj, 5) <= 1e-12 * scale:
        exact = points_for(traj, 0.5 / traj.duration)[3] is not None    # C2: quintic pieces
    n, names = traj.n_joints, list(traj.joint_names)
    dense = np.linspace(traj.t0, traj.tf, 20_001)
    q_ref = traj.position(dense)
    worst = 'off the plan or over the limits'
    while True:
        t, q, qd, qdd = points_for(traj, 0.5 / traj.duration if exact else rate)
        if len(t) > max_points:
            raise LimitError(f'profile: the plan needs {len(t)} points (its breakpoints), more '
                             f'than the {max_points} allowed' if exact else
                             f'profile: the planner rebuilds this plan only from more than '
                             f'{max_points} points ({len(t)} at {rate:g} Hz: {worst})')
        if qdd is not None and not at_rest:
            qdd = None          # plan_waypoints starts a quintic at a0 = 0: cubic Hermite pieces
        qd = qd.copy()
        qd[0], qd[-1] = 0.0, 0.0
        if qdd is not None:
            qdd = qdd.copy()
            qdd[0], qdd[-1] = 0.0, 0.0
        try:
            rebuilt = plan_waypoints(_Points(t, q, qd, qdd), q[0], np.zeros(n), np.zeros(n),
                                     'plan', 'cubic', None, None, traj.t0, names, 0.0)
            report = check_limits(rebuilt, vmax, amax, tol=REBUILD_RTOL)
            if not report.ok:
                raise LimitError(f'rebuilt from {len(t)} points: {report.worst}')
            if jmax is not None:
                tj = traj.t0 + np.arange(int(traj.duration / JERK_STEP) + 1) * JERK_STEP
                jerk = np.abs(np.diff(rebuilt.acceleration(tj), axis=0)).max(axis=0) / JERK_STEP
                j = int(np.argmax(jerk / jmax))
                if jerk[j] > jmax[j] * (1 + REBUILD_RTOL):
                    raise LimitError(f'rebuilt from {len(t)} points: {names[j]} jerk '
                                     f'{jerk[j]:.6g} vs limit {jmax[j]:.6g}')
            dev = float(np.abs(rebuilt.position(dense) - q_ref).max())
            if dev <= REPRODUCE_TOL:
                return t, q, qd, qdd
            raise LimitError(f'rebuilt from {len(t)} points {dev:.3g} off the plan (more '
                             f'than {REPRODUCE_TOL:g})')
        except LimitError as exc:
            if exact:
                raise
            worst = str(exc)
        rate *= 2.0


class _Points:
    """Waypoints as :func:`plan_waypoints` reads them (given velocities, accelerations)."""

    def __init__(self, times, q, qd, qdd):
        self.times, self.q, self.qd, self.qdd = times, q, qd, qdd
        self.qd_given = np.ones(len(q), dtype=bool)
        self.qdd_given = None if qdd is None else np.ones(len(q), dtype=bool)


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
