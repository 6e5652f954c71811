"""Trajectories through via points (multipoint interpolation) and limit-driven via timing.

All functions take waypoint times ``times`` (N,) in seconds, strictly increasing, and positions
``q`` (N, n) -- one row per waypoint, one column per joint (a 1-D ``q`` is one joint). End
conditions ``v0, vf`` (velocity) and ``a0, af`` (acceleration) are scalars (all joints) or (n,)
arrays and default to rest. Every function returns a :class:`~trajectory_planner.trajectory.
Trajectory` on a scipy ``PPoly`` whose breakpoints are the waypoint times (``lspb_via``: the
blend boundaries; ``polynomial``: one piece), so peaks and continuity can be checked exactly; the
waypoint times (given or
chosen by :func:`plan_via`) are attached to it as ``traj.waypoint_times`` (N,).

Methods (the lecture's "via points" part and the lab report's Task B):

- :func:`polynomial` -- one polynomial of degree N+3 through all points (lecture: 3 points and
  4 end conditions give the 6th-order example). Ill-conditioned for many points: warns, then
  refuses (see :data:`POLY_COND_WARN`, :data:`POLY_COND_MAX`).
- :func:`piecewise_cubic` -- cubic segments with via velocities ('heuristic', 'zero' or given); C1.
- :func:`cubic_spline` -- C2 cubic spline with clamped end velocities.
- :func:`piecewise_quintic` -- quintic segments, continuous velocity and acceleration (C2) or the
  C4 quintic interpolating spline.
- :func:`lspb_via` -- linear segments with parabolic blends (Craig); passes *near* the via points
  (``through=True``: through them, by shifted pseudo via points).
- :func:`plan_via` -- any of the above; without times it picks the shortest times that keep every
  joint within its velocity/acceleration limits, all joints synchronized.
"""

import warnings

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly, make_interp_spline
from scipy.linalg.lapack import dgtsv

from .errors import InfeasibleError, LimitError, PlanningError
from .timing import as_limit, check_duration, check_limits
from .trajectory import Trajectory

#: Condition number (2-norm, of the row/column-equilibrated system in normalized time) above
#: which :func:`polynomial` warns.
POLY_COND_WARN = 1e8
#: Condition number above which :func:`polynomial` refuses (PlanningError). With equally spaced
#: points it is passed at about 14 points (degree 17).
POLY_COND_MAX = 1e12

METHODS = ('polynomial', 'cubic', 'spline', 'quintic', 'lspb')


def _traj(curve, joint_names, times):
    """Trajectory with the waypoint times attached as ``waypoint_times``."""
    tr = Trajectory(curve, joint_names)
    tr.waypoint_times = np.array(times, dtype=float)
    return tr


# -- input validation ------------------------------------------------------------------------
def _as_waypoints(times, q, min_points=2, who='via'):
    """Validate times (N,) and q (N, n); returns float arrays (times, q2d)."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    if q.ndim != 2:
        raise PlanningError(f'{who}: q must have shape (N, n_joints), got {q.shape}')
    if q.shape[0] < min_points:
        raise PlanningError(f'{who}: need at least {min_points} waypoints, got {q.shape[0]}')
    bad = ~np.isfinite(q)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise PlanningError(f'{who}: q[{i}][{j}] (waypoint {i}, joint {j}) is not finite: '
                            f'{q[i, j]}')
    if times is None:
        return None, q
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size != q.shape[0]:
        raise PlanningError(f'{who}: times must have {q.shape[0]} values (one per waypoint), '
                            f'got shape {t.shape}')
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise PlanningError(f'{who}: times[{i}] is not finite: {t[i]}')
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise PlanningError(f'{who}: times must be strictly increasing: times[{i}] = {t[i]:g} '
                            f'is not after times[{i - 1}] = {t[i - 1]:g}')
    return t, q


def _as_vector(value, n, name, who='via'):
    """A finite end condition: scalar for all joints or (n,) values."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise PlanningError(f'{who}: {name} must be a scalar or {n} values, got shape {arr.shape}')
    bad = ~np.isfinite(arr)
    if bad.any():
        j = int(np.argmax(bad))
        raise PlanningError(f'{who}: {name}[{j}] is not finite: {arr[j]}')
    return arr


def _as_point_array(value, shape, name, who):
    """A given (N, n) array of per-waypoint values (velocities/accelerations)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise PlanningError(f'{who}: {name} must have shape {shape} (one row per waypoint), '
                            f'got {arr.shape}')
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise PlanningError(f'{who}: {name}[{i}][{j}] is not finite: {arr[i, j]}')
    return arr


# -- 1. one polynomial through all points ----------------------------------------------------
def polynomial(times, q, v0=0.0, vf=0.0, a0=0.0, af=0.0, joint_names=None):
    """One polynomial of degree N+3 through N points with end velocities and accelerations.

    Conditions: q(t_k) = q_k for all k, qd(t_0) = v0, qdd(t_0) = a0, qd(t_N-1) = vf,
    qdd(t_N-1) = af -- N + 4 equations for N + 4 coefficients (lecture: 3 points, degree 6). The
    system is solved in normalized time u = (t - t_0)/(t_N-1 - t_0) after row and column
    equilibration; its 2-norm condition number ``cond`` is reported: a ``UserWarning`` when
    ``cond > POLY_COND_WARN`` (1e8), a :class:`PlanningError` when ``cond > POLY_COND_MAX``
    (1e12). Returns a one-segment Trajectory (breakpoints t_0, t_N-1).
    """
    t, q = _as_waypoints(times, q, who='polynomial')
    N, n = q.shape
    v0, vf, a0, af = (_as_vector(v, n, name, 'polynomial')
                      for v, name in ((v0, 'v0'), (vf, 'vf'), (a0, 'a0'), (af, 'af')))
    T = t[-1] - t[0]
    u = (t - t[0]) / T
    deg = N + 3
    k = np.arange(deg + 1)
    A = np.zeros((N + 4, deg + 1))
    A[:N] = u[:, None] ** k
    # derivative rows in u: d/du u^k = k u^(k-1); d2/du2 = k (k-1) u^(k-2)
    A[N, 1] = 1.0                                      # qd(0)
    A[N + 1, 2] = 2.0                                  # qdd(0)
    A[N + 2, 1:] = k[1:]                               # qd(1)
    A[N + 3, 2:] = k[2:] * (k[2:] - 1)                 # qdd(1)
    # right-hand side in u: dq/du = T dq/dt, d2q/du2 = T^2 d2q/dt2
    B = np.vstack([q, T * v0, T ** 2 * a0, T * vf, T ** 2 * af])
    r = 1.0 / np.linalg.norm(A, axis=1)
    Ar = A * r[:, None]
    c = 1.0 / np.linalg.norm(Ar, axis=0)
    As = Ar * c[None, :]
    cond = np.linalg.cond(As)
    if not np.isfinite(cond) or cond > POLY_COND_MAX:
        raise PlanningError(f'polynomial: {N} points need a degree-{deg} polynomial whose system '
                            f'is too ill-conditioned (condition number {cond:.3g} > '
                            f'{POLY_COND_MAX:.0e}); use a piecewise method (spline, quintic)')
    if cond > POLY_COND_WARN:
        warnings.warn(f'polynomial: degree-{deg} system is ill-conditioned (condition number '
                      f'{cond:.3g} > {POLY_COND_WARN:.0e}); a piecewise method is more accurate',
                      stacklevel=2)
    coef_u = np.linalg.solve(As, B * r[:, None]) * c[:, None]     # (deg+1, n), powers of u
    coef_t = coef_u / T ** k[:, None]                              # powers of (t - t_0)
    return _traj(PPoly(coef_t[::-1, None, :].copy(), t[[0, -1]]), joint_names, t)


# -- 2. piecewise cubic with via velocities --------------------------------------------------
def heuristic_velocities(times, q, v0=0.0, vf=0.0):
    """Via velocities by the heuristic of the lab report (and Craig, sec. 7.3).

    At an interior point k with adjacent slopes s_k-1 = (q_k - q_k-1)/(t_k - t_k-1) and
    s_k = (q_k+1 - q_k)/(t_k+1 - t_k): v_k = (s_k-1 + s_k)/2 when both slopes have the same strict
    sign, else 0 -- a sign change (the point is a turning point) *or a zero slope* (the joint
    arrives at or leaves a plateau) gives v_k = 0, so no joint overshoots a via point it turns at.
    Ends take v0 and vf. Returns (N, n).
    """
    t, q = _as_waypoints(times, q, who='heuristic_velocities')
    n = q.shape[1]
    s = np.diff(q, axis=0) / np.diff(t)[:, None]
    v = np.zeros_like(q)
    v[1:-1] = np.where(s[:-1] * s[1:] > 0, 0.5 * (s[:-1] + s[1:]), 0.0)
    v[0] = _as_vector(v0, n, 'v0', 'heuristic_velocities')
    v[-1] = _as_vector(vf, n, 'vf', 'heuristic_velocities')
    return v


def _via_velocities(velocities, t, q, v0, vf, who):
    N, n = q.shape
    if isinstance(velocities, str):
        if velocities == 'heuristic':
            return heuristic_velocities(t, q, v0, vf)
        if velocities == 'zero':
            v = np.zeros_like(q)
            v[0], v[-1] = _as_vector(v0, n, 'v0', who), _as_vector(vf, n, 'vf', who)
            return v
        if velocities in ('spline', 'continuous'):
            sp = _clamped_spline(t, q, _as_vector(v0, n, 'v0', who), _as_vector(vf, n, 'vf', who))
            return sp(t, 1)
        raise PlanningError(f"{who}: velocities must be 'heuristic', 'zero', 'spline' or an "
                            f"({N}, {n}) array, got {velocities!r}")
    v = _as_point_array(velocities, (N, n), 'velocities', who)
    return v


def piecewise_cubic(times, q, velocities='heuristic', v0=0.0, vf=0.0, joint_names=None):
    """Cubic segments between waypoints with given via velocities (C1: q and qd continuous).

    Segment k on [t_k, t_k+1] is the cubic with q_k, v_k at its start and q_k+1, v_k+1 at its end
    (the lecture's and the lab's q_ab, q_bc). ``velocities``: 'heuristic' (see
    :func:`heuristic_velocities`), 'zero' (stop at every via point), 'spline' (the C2 spline's
    knot velocities, which makes the result the C2 spline) or an (N, n) array; with 'heuristic',
    'zero' and 'spline' the end velocities are v0/vf, a given array sets them itself.
    """
    t, q = _as_waypoints(times, q, who='piecewise_cubic')
    v = _via_velocities(velocities, t, q, v0, vf, 'piecewise_cubic')
    return _traj(CubicHermiteSpline(t, q, v, axis=0), joint_names, t)


# -- 3. C2 spline ----------------------------------------------------------------------------
def _clamped_spline(t, q, v0, vf):
    return CubicSpline(t, q, axis=0, bc_type=((1, v0), (1, vf)))


def cubic_spline(times, q, v0=0.0, vf=0.0, joint_names=None):
    """C2 cubic spline through all points (continuous acceleration), clamped end velocities."""
    t, q = _as_waypoints(times, q, who='cubic_spline')
    n = q.shape[1]
    return _traj(_clamped_spline(t, q, _as_vector(v0, n, 'v0', 'cubic_spline'),
                                 _as_vector(vf, n, 'vf', 'cubic_spline')), joint_names, t)


# -- 4. piecewise quintic --------------------------------------------------------------------
def quintic_hermite_coeffs(h, q0, v0, a0, q1, v1, a1):
    """Ascending coefficients (6, ...) of the quintic with (q, qd, qdd) given at 0 and h.

    All arguments broadcast (segments x joints); h > 0 is the segment duration.
    """
    dq = q1 - q0
    h2, h3 = h * h, h * h * h
    c3 = (20 * dq - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h2) / (2 * h3)
    c4 = (-30 * dq + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h2) / (2 * h3 * h)
    c5 = (12 * dq - 6 * (v1 + v0) * h + (a1 - a0) * h2) / (2 * h3 * h2)
    return np.stack(np.broadcast_arrays(q0, v0, 0.5 * a0, c3, c4, c5))


def piecewise_quintic(times, q, v0=0.0, vf=0.0, a0=0.0, af=0.0, velocities='spline',
                      accelerations=None, joint_names=None):
    """Quintic segments with continuous velocity and acceleration at the via points (C2).

    Each segment is the quintic with (q, qd, qdd) given at both of its ends; neighbours share the
    via values, so qd and qdd are continuous. The via values:

    - ``velocities='spline'`` (default): qd and qdd at the vias from the C2 clamped cubic spline
      through the same points (its smooth velocity/acceleration profile); ends take v0/vf, a0/af.
    - ``velocities='c4'``: the quintic interpolating spline with continuous derivatives up to the
      4th (jerk and snap continuous), end velocities and accelerations clamped; ``accelerations``
      must then be None.
    - ``velocities='heuristic'``, ``'zero'`` or an (N, n) array, with ``accelerations`` None
      (zero at the vias, a0/af at the ends) or an (N, n) array (all points, ends included).
    """
    who = 'piecewise_quintic'
    t, q = _as_waypoints(times, q, who=who)
    N, n = q.shape
    v0, vf, a0, af = (_as_vector(v, n, name, who)
                      for v, name in ((v0, 'v0'), (vf, 'vf'), (a0, 'a0'), (af, 'af')))
    if isinstance(velocities, str) and velocities == 'c4':
        if accelerations is not None:
            raise PlanningError(f"{who}: velocities='c4' chooses the accelerations itself; "
                                f"leave accelerations as None")
        if N == 2:
            v, a = np.vstack([v0, vf]), np.vstack([a0, af])
        else:
            bs = make_interp_spline(t, q, k=5, axis=0,
                                    bc_type=([(1, v0), (2, a0)], [(1, vf), (2, af)]))
            # Taylor coefficients at each waypoint (BSpline derivatives are right-continuous)
            fact = np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0])
            c = np.stack([bs(t[:-1], nu) for nu in range(5, -1, -1)]) / fact[::-1, None, None]
            return _traj(PPoly(c, t), joint_names, t)
    elif isinstance(velocities, str) and velocities in ('spline', 'continuous'):
        sp = _clamped_spline(t, q, v0, vf)
        v, a = sp(t, 1), sp(t, 2)
        a[0], a[-1] = a0, af
        if accelerations is not None:
            a = _as_point_array(accelerations, (N, n), 'accelerations', who)
    else:
        v = _via_velocities(velocities, t, q, v0, vf, who)
        if accelerations is None:
            a = np.zeros_like(q)
            a[0], a[-1] = a0, af
        else:
            a = _as_point_array(accelerations, (N, n), 'accelerations', who)
    h = np.diff(t)[:, None]
    c = quintic_hermite_coeffs(h, q[:-1], v[:-1], a[:-1], q[1:], v[1:], a[1:])  # (6, m, n)
    return _traj(PPoly(c[::-1].copy(), t), joint_names, t)


# -- 5. LSPB through via points --------------------------------------------------------------
def lspb_via(times, q, acceleration, joint_names=None, through=False):
    """Linear segments with parabolic blends through via points (Craig, sec. 7.3), rest to rest.

    The motion starts at q_0 at times[0] and stops at q_N-1 at times[-1], both at rest. Between
    waypoints each joint moves at constant velocity; at every waypoint it blends from one linear
    velocity to the next with a parabola of constant acceleration magnitude
    ``acceleration`` (scalar, (n,) per joint, or (N, n) per waypoint and joint, units/s^2). The
    blend at an interior via point is centred on its time, so **the trajectory passes near, not
    through, interior via points** (it cuts the corner; the closer the larger the acceleration).
    The first and last points are reached exactly.

    ``through=True`` makes it pass *through* every interior via point at its time: the straight
    lines are laid through pseudo via points p_k instead, shifted so that each blend, centred on
    t_k, reaches q_k (the blend's value at t_k is the lines' corner p_k plus dv |dv|/(8 a));
    found by fixed-point iteration p_k += q_k - q(t_k) to 1e-12. The blends then overshoot
    the corner the other way, and the linear velocities change accordingly.

    Raises :class:`InfeasibleError` naming joint and segment when an acceleration is too small:
    the first/last segment needs ``acc >= 2 |dq| / h^2`` (h its duration), and adjacent blends must
    not overlap (a linear part of negative duration).
    """
    if through:
        t, q = _as_waypoints(times, q, who='lspb_via')
        p = q.copy()
        tr = lspb_via(t, p, acceleration, joint_names)
        scale = max(1.0, np.abs(q).max())
        for _ in range(100):
            if q.shape[0] < 3:
                break
            err = q[1:-1] - tr.position(t[1:-1])
            if np.abs(err).max() <= 1e-12 * scale:
                break
            p[1:-1] += err
            tr = lspb_via(t, p, acceleration, joint_names)
        else:
            raise InfeasibleError('lspb_via: through=True did not converge (blends too long for '
                                  'their segments); raise the blend acceleration')
        tr.pseudo_via_points = p
        return tr
    who = 'lspb_via'
    t, q = _as_waypoints(times, q, who=who)
    N, n = q.shape
    acc = np.asarray(acceleration, dtype=float)
    if acc.ndim == 0 or acc.shape == (n,):
        acc = np.broadcast_to(acc, (N, n))
    if acc.shape != (N, n):
        raise PlanningError(f'{who}: acceleration must be a scalar, {n} values or ({N}, {n}), '
                            f'got shape {acc.shape}')
    bad = ~(np.isfinite(acc) & (acc > 0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise LimitError(f'{who}: acceleration[{i}][{j}] must be positive and finite, '
                         f'got {acc[i, j]}')
    td = np.diff(t)[:, None] * np.ones((1, n))        # (m, n) segment durations
    dq = np.diff(q, axis=0)                            # (m, n)
    m = N - 1
    names = list(joint_names) if joint_names is not None and len(joint_names) == n \
        else [f'joint{j + 1}' for j in range(n)]

    def fail(j, s, msg):
        raise InfeasibleError(f'{who}: {names[j]}, segment {s} [{t[s]:g}, {t[s + 1]:g}] s: {msg}')

    vel = np.empty((m, n))
    if m == 1:
        # one segment: v (h - v/(2 a_0) - v/(2 a_1)) = |dq| -> the smaller root of a quadratic
        k2 = 0.5 / acc[0] + 0.5 / acc[-1]
        disc = td[0] ** 2 - 4 * k2 * np.abs(dq[0])
        badj = disc < -1e-12 * td[0] ** 2
        if badj.any():
            j = int(np.argmax(badj))
            fail(j, 0, f'blend accelerations {acc[0, j]:.6g}, {acc[-1, j]:.6g} are too small for '
                       f'|dq| = {abs(dq[0, j]):.6g} in {td[0, j]:.6g} s (equal ones need '
                       f'>= 4|dq|/h^2 = {4 * abs(dq[0, j]) / td[0, j] ** 2:.6g})')
        speed = (td[0] - np.sqrt(np.maximum(disc, 0))) / (2 * k2)
        vel[0] = np.sign(dq[0]) * speed
        tb1, tbn = speed / acc[0], speed / acc[-1]
    else:
        # first and last blends reach the straight line to the neighbour (Craig 7.3)
        need_first = 2 * np.abs(dq[0]) / td[0] ** 2
        need_last = 2 * np.abs(dq[-1]) / td[-1] ** 2
        for need, a_k, s in ((need_first, acc[0], 0), (need_last, acc[-1], m - 1)):
            badj = need > a_k * (1 + 1e-12)
            if badj.any():
                j = int(np.argmax(badj))
                fail(j, s, f'blend acceleration {a_k[j]:.6g} is below the minimum {need[j]:.6g} '
                           f'(2|dq|/h^2) for this segment')
        with np.errstate(divide='ignore', invalid='ignore'):
            tb1 = np.where(dq[0] != 0, td[0] - np.sqrt(np.maximum(
                td[0] ** 2 - 2 * np.abs(dq[0]) / acc[0], 0)), 0.0)
            tbn = np.where(dq[-1] != 0, td[-1] - np.sqrt(np.maximum(
                td[-1] ** 2 - 2 * np.abs(dq[-1]) / acc[-1], 0)), 0.0)
            vel[0] = np.where(dq[0] != 0, dq[0] / (td[0] - 0.5 * tb1), 0.0)
            vel[-1] = np.where(dq[-1] != 0, dq[-1] / (td[-1] - 0.5 * tbn), 0.0)
        vel[1:-1] = dq[1:-1] / td[1:-1]
    # blends at every point: durations tb (N, n) and signed accelerations ab (N, n)
    tb = np.empty((N, n))
    ab = np.empty((N, n))
    tb[0], tb[-1] = tb1, tbn
    ab[0] = np.sign(vel[0]) * acc[0]
    ab[-1] = -np.sign(vel[-1]) * acc[-1]
    dv = vel[1:] - vel[:-1]                                      # (N-2, n)
    ab[1:-1] = np.sign(dv) * acc[1:-1]
    tb[1:-1] = np.abs(dv) / acc[1:-1]
    # linear durations: the first/last blends lie wholly inside their segment
    lin = td - 0.5 * tb[:-1] - 0.5 * tb[1:]
    lin[0] -= 0.5 * tb[0]
    lin[-1] -= 0.5 * tb[-1]
    if m == 1:
        lin[0] = td[0] - tb[0] - tb[-1]
    badl = lin < -1e-12 * td
    if badl.any():
        s, j = np.argwhere(badl)[0]
        fail(j, s, f'the blends at its ends overlap (linear part {lin[s, j]:.6g} s); raise the '
                   f'blend acceleration at waypoints {s} and {s + 1} or lengthen the segment')
    lin = np.maximum(lin, 0.0)
    # per joint piece boundaries: [blend 0, lin 0, blend 1, lin 1, ..., blend N-1]
    bstart = t[:, None] - 0.5 * tb
    bstart[0] = t[0]
    bstart[-1] = t[-1] - tb[-1]
    bend = bstart + tb
    # pieces per joint: start time, start velocity, constant acceleration and duration; the
    # positions follow by integrating from q_0 (exact: each piece is a parabola or a line)
    P = 2 * N - 1
    starts = np.empty((P, n))
    starts[0::2] = bstart
    starts[1::2] = bend[:-1]
    pacc = np.zeros((P, n))
    pacc[0::2] = ab
    pvel = np.zeros((P, n))
    pvel[1::2] = vel
    pvel[2::2] = vel                              # velocity at the start of blend k (k >= 1)
    pvel[0] = 0.0
    dur = np.empty((P, n))
    dur[0::2] = tb
    dur[1::2] = lin
    # positions at piece starts by accumulating q += v d + a d^2 / 2 (exact for each piece)
    inc = pvel * dur + 0.5 * pacc * dur ** 2
    ppos = q[0] + np.vstack([np.zeros((1, n)), np.cumsum(inc[:-1], axis=0)])
    # common breakpoints: union over joints, near-duplicates merged
    x = np.unique(np.concatenate([starts.ravel(), t[[0, -1]]]))
    tol = 1e-12 * max(1.0, abs(t[-1]))
    keep = np.concatenate([[True], np.diff(x) > tol])
    x = x[keep]
    x[-1] = t[-1]
    x = x[(x >= t[0]) & (x <= t[-1])]
    mids = 0.5 * (x[:-1] + x[1:])
    piece = _column_searchsorted(starts, mids)                  # (M, n) piece of each segment
    piece = np.clip(piece - 1, 0, P - 1)
    flat = piece * n + np.arange(n)                             # one gather index for all four
    d = x[:-1, None] - starts.ravel()[flat]
    a_ = pacc.ravel()[flat]
    v_ = pvel.ravel()[flat]
    c = np.empty((3, x.size - 1, n))
    c[0] = 0.5 * a_
    c[1] = v_ + a_ * d
    c[2] = ppos.ravel()[flat] + v_ * d + 0.5 * a_ * d ** 2
    return _traj(PPoly(c, x), joint_names, t)


def _column_searchsorted(a, v):
    """``searchsorted(a[:, j], v, side='right')`` for every column j of ``a`` (P, n) at once.

    Each column of ``a`` must be sorted. The values are replaced by their exact ranks in one
    joint sort, and column j's ranks are offset by j * (number of ranks), so one searchsorted
    over the flattened, still sorted, integer keys answers all columns. Returns (len(v), n).
    """
    P, n = a.shape
    _, rank = np.unique(np.concatenate([a.ravel(), v]), return_inverse=True)
    R = int(rank.max()) + 1
    off = np.arange(n, dtype=np.int64) * R
    keys = (rank[:a.size].reshape(P, n) + off).T.ravel()        # column blocks, each sorted
    q = rank[a.size:, None] + off                                # (len(v), n)
    return np.searchsorted(keys, q, side='right') - np.arange(n) * P


# -- per-segment exact peaks -----------------------------------------------------------------
def segment_peaks(traj, order, breaks=None):
    """Exact peaks |d^order q/dt^order| per segment and joint of a polynomial trajectory.

    Returns (m, n) for the m intervals between ``breaks`` (default: the trajectory's own
    breakpoints; pass the waypoint times to get peaks per via segment -- they must be a subset
    of the breakpoints or lie inside a single piece).
    """
    pp = traj.curve
    if not isinstance(pp, PPoly):
        raise PlanningError('segment_peaks: needs a piecewise polynomial trajectory')
    d = pp.derivative(order) if order else pp
    peaks = _piece_peaks(d.c, np.diff(d.x))                  # (pieces, n)
    if breaks is None:
        return peaks
    breaks = np.asarray(breaks, dtype=float)
    x = d.x
    if x.size == breaks.size and np.array_equal(x, breaks):
        return peaks
    if x.size == 2:
        # one polynomial: split it at the breaks (Taylor re-expansion at each break)
        k1 = d.c.shape[0]
        cs = np.stack([d(breaks[:-1], nu) for nu in range(k1)])      # (k1, m, n)
        fact = np.cumprod(np.concatenate([[1.0], np.arange(1, k1)]))
        cs = cs / fact[:, None, None]
        return _piece_peaks(cs[::-1], np.diff(breaks))
    owner = np.searchsorted(breaks, 0.5 * (x[:-1] + x[1:]), side='right') - 1
    out = np.zeros((breaks.size - 1, peaks.shape[1]))
    np.maximum.at(out, owner, peaks)
    return out


def _piece_peaks(c, h):
    """Max |p| over [0, h] for PPoly-style coefficients c (k+1, m, n) (descending powers)."""
    k1, m, n = c.shape
    hh = h[:, None]
    # values at both ends
    end = c[0] * np.ones((m, n))
    for i in range(1, k1):
        end = end * hh + c[i]
    best = np.maximum(np.abs(c[-1]), np.abs(end))
    if k1 == 3:
        # quadratic: vertex at -c1/(2 c0)
        with np.errstate(divide='ignore', invalid='ignore'):
            tv = -c[1] / (2 * c[0])
        ok = (c[0] != 0) & (tv > 0) & (tv < hh)
        val = np.where(ok, c[2] - c[1] ** 2 / (4 * np.where(c[0] != 0, c[0], 1.0)), 0.0)
        best = np.maximum(best, np.abs(val))
    elif k1 > 3:
        deg = k1 - 1
        dc = c[:-1] * np.arange(deg, 0, -1)[:, None, None]          # derivative (deg, m, n)
        flat = dc.reshape(deg, m * n)
        hf = np.broadcast_to(hh, (m, n)).ravel()
        # normalize the variable to [0, 1] (tau = s h) for the companion matrix
        scale = hf[None, :] ** np.arange(deg - 1, -1, -1)[:, None]
        cn = flat * scale
        lead = np.abs(cn).max(axis=0)
        lead[lead == 0] = 1.0
        cn = cn / lead
        for p in range(deg - 1, 0, -1):
            # polynomials of effective degree p: first nonzero coefficient at index deg-1-p
            big = np.abs(cn) > 1e-14
            first = np.where(big.any(axis=0), np.argmax(big, axis=0), deg)   # deg: constant 0
            sel = np.nonzero(first == deg - 1 - p)[0]
            if sel.size == 0:
                continue
            cc = cn[deg - 1 - p:, sel]
            if p == 1:
                r = (-cc[1] / cc[0])[:, None]
            else:
                comp = np.zeros((sel.size, p, p))
                comp[:, 0, :] = -(cc[1:] / cc[0]).T
                comp[:, np.arange(1, p), np.arange(p - 1)] = 1.0
                r = np.linalg.eigvals(comp)
            real = np.abs(r.imag) <= 1e-9
            s = np.where(real & (r.real > 0) & (r.real < 1), r.real, 0.0) * hf[sel, None]
            cs = c.reshape(k1, m * n)[:, sel]
            val = np.broadcast_to(cs[0][:, None], s.shape).copy()
            for i in range(1, k1):
                val = val * s + cs[i][:, None]
            flatbest = best.reshape(m * n)
            flatbest[sel] = np.maximum(flatbest[sel], np.abs(val).max(axis=1))
            best = flatbest.reshape(m, n)
    return best


# -- 6. plan_via: limit-driven timing --------------------------------------------------------
def _spline_velocities(h, q, v0, vf, dq=None):
    """Knot velocities (N, n) of the clamped C2 cubic spline for durations h (m,).

    Interior rows: h_k v_k-1 + 2 (h_k-1 + h_k) v_k + h_k-1 v_k+1 = 3 (h_k s_k-1 + h_k-1 s_k),
    a tridiagonal system solved by LAPACK gtsv for all joints at once.
    """
    N = q.shape[0]
    v = np.empty_like(q)
    v[0], v[-1] = v0, vf
    if N == 2:
        return v
    s = (np.diff(q, axis=0) if dq is None else dq) / h[:, None]
    rhs = 3 * (h[1:, None] * s[:-1] + h[:-1, None] * s[1:])
    rhs[0] -= h[1] * v0
    rhs[-1] -= h[-2] * vf
    diag = 2 * (h[:-1] + h[1:])
    if N == 3:
        v[1] = rhs[0] / diag[0]
        return v
    _, _, _, x, info = dgtsv(h[2:], diag, h[:-2], rhs)
    if info != 0:
        raise PlanningError('plan_via: singular spline system (segment durations too small)')
    v[1:-1] = x
    return v


def _hermite_ratios(h, q, v, vmax, amax, dq=None):
    """Per segment max over joints of max(peak|qd|/vmax, sqrt(peak|qdd|/amax)) for the cubic
    Hermite segments with knot velocities v (closed form: qd is quadratic, qdd linear)."""
    va = v[:-1]
    e = v[1:] - va
    # in u = tau/h: qd = va + b1 u + b2 u^2, qdd = (b1 + 2 b2 u)/h, with d = slope - va
    b1 = 6 * ((np.diff(q, axis=0) if dq is None else dq) / h[:, None] - va) - 2 * e
    b2 = e - b1
    f = np.zeros(h.size)
    if vmax is not None:
        av = np.abs(v)
        # vertex u* = -b1 / (2 b2) inside (0, 1)  <=>  b1 b2 < 0 and |b1| < 2 |b2|
        inside = (b1 * b2 < 0) & (np.abs(b1) < 2 * np.abs(b2))
        vert = np.abs(va - b1 * b1 / (4 * np.where(inside, b2, np.inf)))   # |va| if outside
        f = (np.maximum(np.maximum(av[:-1], av[1:]), vert) / vmax).max(axis=1)
    if amax is not None:
        pa = np.maximum(np.abs(b1), np.abs(b1 + 2 * b2))
        f = np.maximum(f, np.sqrt((pa / amax).max(axis=1) / h))
    return f


def _hermite_traj(t, q, v, names, dq):
    """Cubic Hermite segments through (t, q) with knot velocities v, as a PPoly Trajectory."""
    h = np.diff(t)[:, None]
    va, vb = v[:-1], v[1:]
    s = dq / h
    c = np.empty((4, h.size, q.shape[1]))
    c[0] = (va + vb - 2 * s) / (h * h)
    c[1] = (3 * s - 2 * va - vb) / h
    c[2] = va
    c[3] = q[:-1]
    return _traj(PPoly(c, t), names, t)


def _builder(method, q, v0, vf, a0, af, names, kwargs, amax):
    """(build(times) -> Trajectory, blend acceleration or None, fast ratios(times) or None).

    ``fast(times, vmax, amax)`` gives the per-segment limit ratios of ``build(times)`` in closed
    form; it takes the same times (not durations) so that both see the same rounded segment
    durations np.diff(times), which matters at large t0.
    """
    who = 'plan_via'
    if method == 'polynomial':
        def build(t):
            # the timing loop builds many candidates: one ill-conditioning warning is enough,
            # plan_via re-issues it for the returned trajectory
            with warnings.catch_warnings():
                warnings.simplefilter('ignore', UserWarning)
                return polynomial(t, q, v0, vf, a0, af, names)
        return build, None, None
    if method == 'cubic':
        vel = kwargs.pop('velocities', 'heuristic')
        fast = None
        if isinstance(vel, str) and vel in ('heuristic', 'zero'):
            # the timing loop's hot path (the planner's default): the knot velocities of
            # heuristic_velocities (same arithmetic, without re-validating q at every candidate)
            dq = np.diff(q, axis=0)
            heuristic = vel == 'heuristic'

            def knots(h):
                v = np.empty_like(q)
                v[0], v[-1] = v0, vf
                if heuristic:
                    s = dq / h[:, None]
                    v[1:-1] = np.where(s[:-1] * s[1:] > 0, 0.5 * (s[:-1] + s[1:]), 0.0)
                else:
                    v[1:-1] = 0.0
                return v

            def fast(tk, vmax, amax):
                h = np.diff(tk)
                return _hermite_ratios(h, q, knots(h), vmax, amax, dq)

            def build(t):
                t = np.asarray(t, dtype=float)
                return _hermite_traj(t, q, knots(np.diff(t)), names, dq)
            return build, None, fast
        if isinstance(vel, str) and vel in ('spline', 'continuous'):
            def fast(tk, vmax, amax):
                return _hermite_ratios(np.diff(tk), q, _via_velocities(vel, tk, q, v0, vf, who),
                                       vmax, amax)
        return (lambda t: piecewise_cubic(t, q, vel, v0, vf, names)), None, fast
    if method == 'spline':
        dq = np.diff(q, axis=0)

        def fast(tk, vmax, amax):
            h = np.diff(tk)
            return _hermite_ratios(h, q, _spline_velocities(h, q, v0, vf, dq), vmax, amax, dq)

        def build(t):
            # the clamped C2 spline from its knot velocities (same as cubic_spline, less overhead)
            return _hermite_traj(t, q, _spline_velocities(np.diff(t), q, v0, vf, dq), names, dq)
        return build, None, fast
    if method == 'quintic':
        vel = kwargs.pop('velocities', 'spline')
        accs = kwargs.pop('accelerations', None)
        return ((lambda t: piecewise_quintic(t, q, v0, vf, a0, af, vel, accs, names)), None,
                None)
    if method == 'lspb':
        acc = kwargs.pop('acceleration', amax)
        if acc is None:
            raise PlanningError(f"{who}: method 'lspb' needs a blend acceleration "
                                f"(acceleration=... or amax=...)")
        if v0.any() or vf.any() or a0.any() or af.any():
            raise PlanningError(f"{who}: method 'lspb' is rest to rest; v0, vf, a0, af must be 0")
        through = kwargs.pop('through', False)
        return (lambda t: lspb_via(t, q, acc, names, through)), acc, None
    raise PlanningError(f'{who}: unknown method {method!r}; expected one of {", ".join(METHODS)}')


def _ratios(traj, times, vmax, amax):
    """Per via segment max over joints of max(peak_v/vmax, sqrt(peak_a/amax)) -> (m,)."""
    f = np.zeros(times.size - 1)
    if vmax is not None:
        f = (segment_peaks(traj, 1, times) / vmax).max(axis=1)
    if amax is not None:
        f = np.maximum(f, np.sqrt((segment_peaks(traj, 2, times) / amax).max(axis=1)))
    return f


def _limit_violation(traj, times, vmax, amax, tol=1e-9):
    """LimitError text naming joint, segment, peak and limit for the worst violation, or None."""
    worst = (1.0 + tol, None)
    for name, lim, order in (('velocity', vmax, 1), ('acceleration', amax, 2)):
        if lim is None:
            continue
        r = segment_peaks(traj, order, times) / lim
        s, j = np.unravel_index(np.argmax(r), r.shape)
        if r[s, j] > worst[0]:
            worst = (r[s, j], (name, s, j, r[s, j] * lim[j], lim[j]))
    if worst[1] is None:
        return None
    name, s, j, peak, lim = worst[1]
    return (f'plan_via: {traj.joint_names[j]} {name} peak {peak:.9g} exceeds its limit {lim:.9g} '
            f'(ratio {peak / lim:.6g}) in segment {s} [{times[s]:g}, {times[s + 1]:g}] s')


def plan_via(q, times=None, method='spline', vmax=None, amax=None, v0=0.0, vf=0.0, a0=0.0,
             af=0.0, t0=0.0, joint_names=None, max_iter=30, rtol=1e-3, **method_kwargs):
    """Plan through waypoints ``q`` (N, n) with ``method``; choose the times from limits if omitted.

    ``method``: 'polynomial' (:func:`polynomial`), 'cubic' (:func:`piecewise_cubic`, kwarg
    ``velocities``), 'spline' (:func:`cubic_spline`), 'quintic' (:func:`piecewise_quintic`, kwargs
    ``velocities``, ``accelerations``), 'lspb' (:func:`lspb_via`, kwarg ``acceleration``,
    default ``amax``, and ``through``; rest to rest). ``a0``/``af`` are imposed by 'polynomial'
    and 'quintic' only; the cubic methods ('cubic', 'spline') cannot impose end accelerations, so
    a non-zero ``a0``/``af`` with them is refused rather than dropped.

    With ``times`` given, the trajectory is built on them; when limits are given too it is checked
    and a :class:`LimitError` names joint, segment, peak and limit of the worst violation (nothing
    is clamped). With ``times=None``, ``vmax`` (units/s) and/or ``amax`` (units/s^2) per joint are
    required, no waypoint may repeat its predecessor (see :func:`repeated_waypoint`), and the
    times start at ``t0``: the segment durations are found by iterated
    per-segment stretching from the exact peaks (all joints share the times, so they are
    synchronized), then scaled uniformly so the binding limit is met exactly (peak/limit = 1 for
    the binding joint, up to the resolution of the times at large t0; every peak/limit
    <= 1 + 1e-9, verified with :func:`~trajectory_planner.timing.check_limits` on the returned
    trajectory for every method, any t0). The stretching stops when
    an iteration shortens the total duration by less than ``rtol`` (relative) or after
    ``max_iter`` iterations; the result approximates a local optimum of the segment durations
    (with the default rtol=1e-3, C2 splines through 10 random points come out a median 0.14 %,
    at most 0.4 %, longer than the fully converged iteration; pass rtol=1e-6 to converge).
    """
    who = 'plan_via'
    given, qq = _as_waypoints(times, q, who=who)
    N, n = qq.shape
    v0, vf, a0, af = (_as_vector(v, n, name, who)
                      for v, name in ((v0, 'v0'), (vf, 'vf'), (a0, 'a0'), (af, 'af')))
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    amax = None if amax is None else as_limit(amax, n, 'amax')
    if method in ('cubic', 'spline') and (a0.any() or af.any()):
        raise PlanningError(f'{who}: method {method!r} cannot impose end accelerations '
                            f'(a0={a0.tolist()}, af={af.tolist()}); use quintic or polynomial')
    kwargs = dict(method_kwargs)
    build, blend_acc, fast = _builder(method, qq, v0, vf, a0, af, joint_names, kwargs, amax)
    if kwargs:
        raise PlanningError(f'{who}: unexpected arguments for method {method!r}: '
                            f'{", ".join(sorted(kwargs))}')
    if given is not None:
        traj = polynomial(given, qq, v0, vf, a0, af, joint_names) if method == 'polynomial' \
            else build(given)
        if vmax is not None or amax is not None:
            msg = _limit_violation(traj, given, vmax, amax)
            if msg:
                raise LimitError(msg + '; lengthen the times or omit them to have them chosen')
        return traj
    if vmax is None and amax is None:
        raise LimitError(f'{who}: times omitted: give vmax and/or amax to choose them')
    if not np.isfinite(t0):
        raise PlanningError(f'{who}: t0 is not finite: {t0}')
    k = repeated_waypoint(qq, v0, vf)
    if k is not None:
        raise PlanningError(f'{who}: waypoint {k} repeats waypoint {k - 1} (q[{k}] == q[{k - 1}]): '
                            f'with times omitted a segment with no motion has no duration for '
                            f'the limits to set; give the times (a dwell) or remove the repeat')
    # end conditions must themselves be within the limits
    uses_acc = method in ('polynomial', 'quintic')
    ends = [('v0', v0, vmax), ('vf', vf, vmax)]
    if uses_acc:
        ends += [('a0', a0, amax), ('af', af, amax)]
    for name, val, lim in ends:
        if lim is not None and (np.abs(val) > lim).any():
            j = int(np.argmax(np.abs(val) > lim))
            raise LimitError(f'{who}: {name}[{j}] = {val[j]:g} exceeds the limit {lim[j]:g}')
    # stretching all times by s maps the trajectory to q(t0 + (t - t0)/s) exactly when nothing
    # fixed in absolute units is imposed: rest ends and via values derived from the times
    fixed = [method_kwargs.get(k) for k in ('velocities', 'accelerations')]
    covariant = (method != 'lspb' and not (v0.any() or vf.any())
                 and not (uses_acc and (a0.any() or af.any()))
                 and not any(f is not None and not isinstance(f, str) for f in fixed))
    with np.errstate(over='ignore'):
        h = _initial_durations(qq, vmax, amax)
        if method == 'lspb':
            h = _initial_lspb(qq, vmax, blend_acc)
    check_duration(h.sum(), who)
    h_floor = 1e-6 * h.sum()
    best_h, best_total = None, np.inf

    # LSPB blends use the acceleration limit by construction: only the velocities shape its times
    amax_loop = None if method == 'lspb' else amax
    if method == 'lspb' and amax is not None:
        acc = np.broadcast_to(np.asarray(blend_acc, dtype=float), qq.shape)
        over = acc > amax * (1 + 1e-12)
        if over.any():
            i, j = np.argwhere(over)[0]
            raise LimitError(f'{who}: blend acceleration[{i}][{j}] = {acc[i, j]:g} exceeds amax '
                             f'{amax[j]:g}')

    def ratios(h):
        times_k = t0 + np.concatenate([[0.0], np.cumsum(h)])
        if fast is not None:
            return fast(times_k, vmax, amax)
        return _ratios(build(times_k), times_k, vmax, amax_loop)

    for _ in range(max_iter):
        try:
            f = ratios(h)
        except InfeasibleError:
            h = h * 1.5
            continue
        s = f.max()
        if s == 0:                                   # no joint moves at all
            best_h, best_total = h, h.sum()
            break
        # uniform scaling by s makes this candidate binding: exactly for scale-covariant
        # methods, approximately otherwise (_final_scale then bisects on the exact peaks)
        total = s * h.sum()
        if total >= best_total:
            break
        improved = total < best_total * (1 - rtol)
        best_h, best_total = h * s, total
        if not improved:
            break
        # equalize: segments with slack shrink, binding ones keep their (scaled) length (at most
        # 4x per step); for an isolated segment peak|qd| ~ 1/h and sqrt(peak|qdd|) ~ 1/h
        h = np.maximum(h * s * np.clip(f / s, 0.25, 1.0), h_floor)
    if best_h is None:
        best_h = h
    traj, rep = _final_scale(build, best_h, t0, vmax, amax, covariant, fast)
    if method == 'polynomial':
        polynomial(traj.waypoint_times, qq, v0, vf, a0, af, joint_names)     # warns if needed
    if rep is None:
        # cubic methods were scaled on their closed-form peaks: verify the trajectory itself
        traj, rep = _verify_scaled(build, traj, t0, vmax, amax)
    if not rep.ok:
        raise InfeasibleError(f'{who}: could not meet the limits: {rep.worst}')
    return traj


def limit_ratio_function(q, method, vmax=None, amax=None, v0=0.0, vf=0.0, **method_kwargs):
    """``f(times)``: per-segment limit ratios of ``plan_via(q, times, method, vmax, amax, v0,
    vf, **method_kwargs)`` in closed form, or None where the method has none.

    Ratio of segment k: max over joints of max(peak|qd|/vmax, sqrt(peak|qdd|/amax)); the plan
    keeps the limits when every ratio is at most 1. Closed forms exist for 'cubic' (heuristic,
    zero or spline via velocities) and 'spline' (rest or given end velocities); 'polynomial',
    'quintic', 'lspb' and given via velocities return None. A screen for candidate times that
    costs no trajectory; plan_via with the chosen times still verifies exactly.
    """
    qq = np.asarray(q, dtype=float)
    qq = qq[:, None] if qq.ndim == 1 else qq
    n = qq.shape[1]
    v0, vf = (_as_vector(v, n, name, 'limit_ratio_function')
              for v, name in ((v0, 'v0'), (vf, 'vf')))
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    amax = None if amax is None else as_limit(amax, n, 'amax')
    if method not in ('cubic', 'spline'):
        return None
    kwargs = dict(method_kwargs)
    zeros = np.zeros(n)
    _, _, fast = _builder(method, qq, v0, vf, zeros, zeros, None, kwargs, amax)
    if fast is None or kwargs:
        return None
    return lambda times: fast(np.asarray(times, dtype=float), vmax, amax)


def _verify_scaled(build, traj, t0, vmax, amax):
    """check_limits on ``traj``; if rounding put a peak over (ratio R > 1 + 1e-9), stretch the
    segment durations by R**(1/order) plus a margin that grows (ulp(t0) errors in the times
    at large t0) until it passes. Returns (trajectory, report)."""
    rep = check_limits(traj, vmax, amax)
    margin = 1e-12
    for _ in range(8):
        if rep.ok:
            break
        s = 1.0
        if vmax is not None:
            s = max(s, float(np.max(rep.peak_velocity / vmax)))
        if amax is not None:
            s = max(s, float(np.sqrt(np.max(rep.peak_acceleration / amax))))
        h = np.diff(traj.waypoint_times) * s * (1.0 + margin)
        traj = build(t0 + np.concatenate([[0.0], np.cumsum(h)]))
        rep = check_limits(traj, vmax, amax)
        margin *= 10.0
    return traj, rep


def repeated_waypoint(q, v0=0.0, vf=0.0):
    """Index k of the first waypoint equal to its predecessor (all joints), or None.

    The rule for untimed via points (:func:`plan_via` with ``times=None``): a segment between two
    identical waypoints has no motion and hence no duration the limits could choose, so it is
    refused -- whether it is the only segment, one of several, or all of them. The first (last)
    segment is exempt when v0 (vf) is not zero: the arm then has to come back to the point,
    which is a motion.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    same = np.all(q[1:] == q[:-1], axis=1)
    if same.size and np.any(v0):
        same[0] = False
    if same.size and np.any(vf):
        same[-1] = False
    return int(np.argmax(same)) + 1 if same.any() else None


def _initial_durations(q, vmax, amax):
    """Per segment: the synchronized rest-to-rest cubic minimum time (lab: max of 3|dq|/(2 vmax)
    and sqrt(6|dq|/amax) over joints)."""
    dq = np.abs(np.diff(q, axis=0))
    h = np.zeros(dq.shape[0])
    if vmax is not None:
        h = np.maximum(h, (1.5 * dq / vmax).max(axis=1))
    if amax is not None:
        h = np.maximum(h, np.sqrt(6 * dq / amax).max(axis=1))
    # segments with (almost) no motion get a small share of the longest one, so that no
    # duration falls below the resolution of the times
    return np.maximum(h, 1e-3 * h.max()) if h.max() > 0 else np.full(h.size, 0.1)


def _initial_lspb(q, vmax, acc):
    dq = np.abs(np.diff(q, axis=0))
    acc = np.broadcast_to(np.asarray(acc, dtype=float), q.shape)
    a_min = np.minimum(acc[:-1], acc[1:])
    h = 2 * np.sqrt(dq / a_min) * 2
    if vmax is not None:
        h = np.maximum(h, dq / vmax + 2 * vmax / a_min)
    h = h.max(axis=1)
    return np.maximum(h, 1e-3 * h.max()) if h.max() > 0 else np.full(h.size, 0.1)


def _final_scale(build, h, t0, vmax, amax, covariant, fast=None):
    """Smallest uniform scale s of the durations h with every limit ratio <= 1.

    R(s) = max(peak|qd|/vmax, sqrt(peak|qdd|/amax)) from exact peaks: the closed form of the
    cubic methods (``fast``) or :func:`timing.check_limits`. Scale-covariant methods (rest ends)
    divide qd by s and qdd by s^2 when the times are stretched by s, so s = R is exact; the
    others bisect. Returns (trajectory, check_limits report or None when ``fast`` verified it).
    """
    cache = {}

    def times(s):
        return t0 + np.concatenate([[0.0], np.cumsum(h * s)])

    def evaluate(s):
        if fast is not None:
            return fast(times(s), vmax, amax).max()
        try:
            tr = build(times(s))
        except InfeasibleError:
            return np.inf
        rep = check_limits(tr, vmax, amax)
        R = 0.0
        if vmax is not None:
            R = (rep.peak_velocity / vmax).max()
        if amax is not None:
            R = max(R, np.sqrt((rep.peak_acceleration / amax).max()))
        cache[s] = (tr, rep)
        return R

    def result(s):
        if s in cache:
            return cache[s]
        return build(times(s)), None

    s = 1.0
    R = evaluate(s)
    if R == 0:
        return result(s)
    if covariant:
        for _ in range(4):
            if 1.0 - 1e-10 <= R <= 1.0:
                return result(s)
            s = s * R * (1 + 1e-15)
            R = evaluate(s)
        if R <= 1.0:
            return result(s)
    # not scale-covariant (end velocities/accelerations, LSPB blends): bracket and bisect
    if R <= 1:
        hi = s
        lo = s * 0.5
        while lo > 1e-9:
            if evaluate(lo) > 1:
                break
            hi = lo
            lo *= 0.5
    else:
        lo = s
        hi = s * (R if np.isfinite(R) else 2.0)
        for _ in range(60):
            if evaluate(hi) <= 1:
                break
            lo, hi = hi, hi * 2
        else:
            raise InfeasibleError('plan_via: no uniform time scaling meets the limits '
                                  '(end conditions too close to the limits?)')
    while hi - lo > 1e-10 * hi:
        mid = 0.5 * (lo + hi)
        if evaluate(mid) <= 1:
            hi = mid
        else:
            lo = mid
    return result(hi)
