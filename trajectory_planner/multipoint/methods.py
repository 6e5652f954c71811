"""Via-point methods on given waypoint times: one polynomial, piecewise cubic, C2 cubic spline
and piecewise quintic, with the waypoint validation they share.

See :mod:`trajectory_planner.multipoint` for the conventions (times (N,), q (N, n), end
conditions, the returned Trajectory).
"""

import warnings

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly, make_interp_spline
from scipy.linalg.lapack import dgtsv

from ..errors import PlanningError
from ..limits import as_array, as_vector
from ..trajectory import Trajectory

#: Condition number (2-norm, of the row/column-equilibrated system in normalized time) above
#: which :func:`polynomial` warns.
POLY_COND_WARN = 1e8
#: Condition number above which :func:`polynomial` refuses (PlanningError).
POLY_COND_MAX = 1e12
#: Most waypoints :func:`polynomial` takes: beyond them its system is past POLY_COND_MAX for any
#: spacing (measured: 15 points are at 1e13-2e14 spaced evenly, at Chebyshev nodes and at
#: random times, 20 points at 2e17, the limit of double precision), so more are refused before
#: the O(N^3) condition estimate (3,000 points took 27 s to be refused).
POLY_MAX_POINTS = 20
#: Largest position error of :func:`polynomial` at its waypoints (rad or m); its end velocities
#: and accelerations may err by this times (2 deg^2 / T)^r (r = 1, 2: Markov's bound on the
#: derivatives of a degree-deg polynomial on [t0, t0 + T]). Above: refused.
POLY_TOL = 1e-9


def _traj(curve, joint_names, times):
    """Trajectory with the waypoint times attached as ``waypoint_times``."""
    tr = Trajectory(curve, joint_names)
    tr.waypoint_times = np.array(times, dtype=float)
    return tr


# -- input validation ------------------------------------------------------------------------
def _as_waypoints(times, q, min_points=2, who='via'):
    """Waypoints as float arrays (times, q2d): q (N, n) finite (a 1-D q is one joint) with
    N >= min_points, times (N,) finite and strictly increasing (or None, returned as None)."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    q = as_array(q, ('N', 'n_joints'), 'q', who=who)
    if q.shape[0] < min_points:
        raise PlanningError(f'{who}: need at least {min_points} waypoints, got {q.shape[0]}')
    if times is None:
        return None, q
    t = as_array(times, (q.shape[0],), 'times', who=who)
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise PlanningError(f'{who}: times must be strictly increasing: times[{i}] = {t[i]:g} '
                            f'is not after times[{i - 1}] = {t[i - 1]:g}')
    return t, q


# -- 1. one polynomial through all points ----------------------------------------------------
def polynomial(times, q, v0=0.0, vf=0.0, a0=0.0, af=0.0, joint_names=None):
    """One polynomial of degree N+3 through N points with end velocities and accelerations.

    Conditions: q(t_k) = q_k for all k, qd(t_0) = v0, qdd(t_0) = a0, qd(t_N-1) = vf,
    qdd(t_N-1) = af -- N + 4 equations for N + 4 coefficients (lecture: 3 points, degree 6). The
    system is solved in normalized time u = (t - t_0)/(t_N-1 - t_0) after row and column
    equilibration; its 2-norm condition number ``cond`` is reported: a ``UserWarning`` when
    ``cond > POLY_COND_WARN`` (1e8), a :class:`PlanningError` when ``cond > POLY_COND_MAX``
    (1e12). Exact or refuse: the built trajectory must pass through every waypoint to
    :data:`POLY_TOL` (1e-9 rad or m; the end velocities and accelerations to the matching Markov
    bound), else a :class:`PlanningError` names the
    condition and the error. Returns a one-segment Trajectory
    (breakpoints t_0, t_N-1).
    """
    t, q = _as_waypoints(times, q, who='polynomial')
    N, n = q.shape
    if N > POLY_MAX_POINTS:
        raise PlanningError(f'polynomial: {N} points need a degree-{N + 3} polynomial, whose '
                            f'system is too ill-conditioned beyond {POLY_MAX_POINTS} points '
                            f'(condition number over {POLY_COND_MAX:.0e}); use a piecewise '
                            'method (spline, quintic)')
    v0, vf, a0, af = (as_vector(v, n, name, who='polynomial')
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
    traj = _traj(PPoly(coef_t[::-1, None, :].copy(), t[[0, -1]]), joint_names, t)
    # exact or refuse: every condition is checked on the trajectory as it evaluates
    ends = t[[0, -1]]
    errors = (('position at waypoint', np.abs(traj.position(t) - q)),
              ('velocity at the ends', np.abs(traj.velocity(ends) - np.vstack([v0, vf]))),
              ('acceleration at the ends',
               np.abs(traj.acceleration(ends) - np.vstack([a0, af]))))
    # a position error e allows derivative errors up to e (2 deg^2 / T)^r (Markov's inequality)
    markov = 2.0 * deg ** 2 / T
    for order, (what, err) in enumerate(errors):
        bound = POLY_TOL * markov ** order
        if err.max() > bound:
            i, j = np.unravel_index(np.argmax(err), err.shape)
            i = i if what.startswith('position') else (0 if i == 0 else N - 1)
            raise PlanningError(
                f'polynomial: the degree-{deg} polynomial misses its {what} {i} by '
                f'{err.max():.3g} ({traj.joint_names[j]}; tolerance {bound:.1e}; condition '
                f'number {cond:.3g}): too many points for one polynomial; use a piecewise '
                f'method (spline, quintic)')
    return traj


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
    v = np.zeros_like(q)
    v[1:-1] = _heuristic_interior(np.diff(q, axis=0) / np.diff(t)[:, None])
    v[0] = as_vector(v0, n, 'v0', who='heuristic_velocities')
    v[-1] = as_vector(vf, n, 'vf', who='heuristic_velocities')
    return v


def _heuristic_interior(s):
    """Interior via velocities (N-2, n) of :func:`heuristic_velocities` from the slopes s."""
    return np.where(s[:-1] * s[1:] > 0, 0.5 * (s[:-1] + s[1:]), 0.0)


def _via_velocities(velocities, t, q, v0, vf, who):
    N, n = q.shape
    if isinstance(velocities, str):
        if velocities == 'heuristic':
            return heuristic_velocities(t, q, v0, vf)
        if velocities == 'zero':
            v = np.zeros_like(q)
            v[0], v[-1] = as_vector(v0, n, 'v0', who=who), as_vector(vf, n, 'vf', who=who)
            return v
        if velocities in ('spline', 'continuous'):
            sp = _clamped_spline(t, q, as_vector(v0, n, 'v0', who=who),
                                 as_vector(vf, n, 'vf', who=who))
            return sp(t, 1)
        raise PlanningError(f"{who}: velocities must be 'heuristic', 'zero', 'spline' or an "
                            f"({N}, {n}) array, got {velocities!r}")
    v = as_array(velocities, (N, n), 'velocities', who=who)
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
    return _traj(_clamped_spline(t, q, as_vector(v0, n, 'v0', who='cubic_spline'),
                                 as_vector(vf, n, 'vf', who='cubic_spline')), joint_names, t)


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
    v0, vf, a0, af = (as_vector(v, n, name, who=who)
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
            a = as_array(accelerations, (N, n), 'accelerations', who=who)
    else:
        v = _via_velocities(velocities, t, q, v0, vf, who)
        if accelerations is None:
            a = np.zeros_like(q)
            a[0], a[-1] = a0, af
        else:
            a = as_array(accelerations, (N, n), 'accelerations', who=who)
    h = np.diff(t)[:, None]
    c = quintic_hermite_coeffs(h, q[:-1], v[:-1], a[:-1], q[1:], v[1:], a[1:])  # (6, m, n)
    return _traj(PPoly(c[::-1].copy(), t), joint_names, t)


# -- knot velocities and Hermite segments (the timing search's fast builders) -----------------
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
