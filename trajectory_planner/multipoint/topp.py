"""Time-optimal motion along the geometric path through via points (TOPP), exactly within limits.

The path q(s) is the C2 cubic spline through the waypoints with chord-length knots (s is close to
the arc length in joint space, so the same smooth curve sampled at 50 or 5000 points is nearly
the same path) and end tangents along the first and last chords (or along the start velocity).
The time law is the phase-plane optimum (:mod:`trajectory_planner.phase_plane`) on a grid whose
nodes include every knot, with sdd constant on each grid interval. On an interval q is a cubic in
s and s a quadratic in t, so q(t) is a polynomial of degree 6: the result is an exact piecewise
polynomial whose peaks ``check_limits`` finds exactly. The limits are imposed on whole intervals
through Bernstein bounds (:func:`_interval_rows`), which bound the exact peaks from above; they
are evaluated again at the law found (a certificate), and where rounding put one over, that
interval's bounds are tightened and the law recomputed.
"""

import numpy as np

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector
from ..phase_plane import box_max_velocity, box_rows, integrate_box, interval_durations
from ..trajectory import Trajectory
from .methods import _as_waypoints, cubic_spline

__all__ = ['path_spline', 'time_optimal_via']

TOL = 1e-10           # what the refinement aims at (check_limits accepts 1 + 1e-9)
MAX_SPLIT = 64        # most grid intervals per spline piece from its turning


def path_spline(q, v0=None):
    """(s knots (N,), q(s) as a Trajectory in s): the C2 chord-length spline through ``q`` (N, n).

    s_k is the cumulative Euclidean distance between waypoints (rad or m). The end tangents are
    the unit chords of the first and last segments; a non-zero start velocity ``v0`` (n,) sets
    the start tangent to v0/|v0| instead, so that the motion can start at sd = |v0|.
    """
    d = np.linalg.norm(np.diff(q, axis=0), axis=1)
    if np.any(d == 0):
        k = int(np.argmax(d == 0)) + 1
        raise PlanningError(f'time_optimal_via: waypoint {k} repeats waypoint {k - 1}: a path '
                            f'through the waypoints has no length there; remove the repeat')
    s = np.concatenate([[0.0], np.cumsum(d)])
    t_start = (q[1] - q[0]) / d[0]
    if v0 is not None and np.any(v0):
        t_start = v0 / np.linalg.norm(v0)
    t_end = (q[-1] - q[-2]) / d[-1]
    return s, cubic_spline(s, q, t_start, t_end)


def _grid(pp, s, resolution, turn):
    """Grid nodes (G,) on the path: every knot, each piece split into equal parts so that no
    interval is longer than ``resolution`` times the path length, nor turns the tangent by more
    than about ``turn`` rad (|q''| ds / |q'|, at most :data:`MAX_SPLIT` parts). Returns (grid,
    piece index of every interval)."""
    ds = np.diff(s)
    d1 = np.linalg.norm(pp.evaluate(s, 1), axis=1)
    d2 = np.linalg.norm(pp.evaluate(s, 2), axis=1)
    bend = np.maximum(d2[:-1], d2[1:]) * ds / np.maximum(0.5 * (d1[:-1] + d1[1:]), 1e-12)
    # a piece where q' nearly vanishes (the path turns back) is split at most MAX_SPLIT times
    m = np.maximum.reduce([np.ones(ds.size), np.ceil(ds / (resolution * s[-1])),
                           np.minimum(np.ceil(bend / turn), MAX_SPLIT)]).astype(int)
    if m.sum() < 2:
        m[:] = 2                          # rest to rest needs a node where the speed is not 0
    piece = np.repeat(np.arange(ds.size), m)
    first = np.concatenate([[0], np.cumsum(m)[:-1]])
    frac = (np.arange(m.sum()) - np.repeat(first, m)) / np.repeat(m, m)
    nodes = s[piece] + frac * ds[piece]
    return np.append(nodes, s[-1]), piece


def _taylor(pp, grid, piece):
    """Taylor coefficients (4, M, n) of q(s) at the start of every grid interval, from its own
    spline piece (q''' jumps at the knots)."""
    c = pp.curve.c[:, piece, :]                     # descending, local to the piece
    x = (grid[:-1] - pp.curve.x[piece])[:, None]
    a3, a2, a1, a0 = c
    return np.stack([((a3 * x + a2) * x + a1) * x + a0, (3 * a3 * x + 2 * a2) * x + a1,
                     3 * a3 * x + a2, a3])


def _interval_rows(tay, ds):
    """Bounds that hold on a whole interval, linear in its constant u = sdd and start x_k.

    With sigma = s - s_k in [0, ds], x = x_k + 2 u sigma and the Taylor coefficients q1..q3:
    qdd = q' u + q'' x = P0 + P1 sigma + P2 sigma^2 with P0 = q1 u + 2 q2 x_k,
    P1 = 6 q2 u + 6 q3 x_k, P2 = 15 q3 u. A quadratic lies within the hull of its Bernstein
    coefficients P0, P0 + P1 ds/2, P0 + P1 ds + P2 ds^2, so |each| <= amax bounds |qdd| on the
    whole interval. Returns (a, b) (M, 3n) with row = a u + b x_k, and the Bernstein
    coefficients of q'(sigma) (3, M, n), which bound |q'| there.
    """
    _, q1, q2, q3 = tay
    a = np.concatenate([q1, q1 + 3 * q2 * ds, q1 + 6 * q2 * ds + 15 * q3 * ds * ds], axis=1)
    b = np.concatenate([2 * q2, 2 * q2 + 3 * q3 * ds, 2 * q2 + 6 * q3 * ds], axis=1)
    vb = np.stack([q1, q1 + q2 * ds, q1 + 2 * q2 * ds + 3 * q3 * ds * ds])
    return a, b, vb


def _interval_caps(a, b, c, g, cap):
    """``cap`` (G,) lowered where an interval's rows admit no u at its end's cap: the nodes' own
    maximum velocity curve misses the rows inside the interval. Only those intervals get the
    closed form over all their rows (start form, and end form x_k = x_{k+1} - g u)."""
    cap = cap.copy()
    for A, at in ((a, slice(None, -1)), (a - g * b, slice(1, None))):
        x = cap[at]
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            w = c / np.abs(A)
            r = b / A
            lo = np.max(-w - r * x[:, None], axis=1)
            hi = np.min(w - r * x[:, None], axis=1)
        bad = np.nonzero(lo > hi)[0]
        if bad.size:
            x[bad] = box_max_velocity(A[bad], b[bad], c[bad], x[bad])
            cap[at] = x
    return cap


def _compose(tay, grid, x, t0, names):
    """q(t) = q(s(t)) on every interval (s = s_k + v t + w t^2, v = sd_k, w = sdd/2): degree 6."""
    ds = np.diff(grid)
    v = np.sqrt(x[:-1])[:, None]
    w = ((x[1:] - x[:-1]) / (4.0 * ds))[:, None]
    q0, q1, q2, q3 = tay
    c = np.stack([q0, q1 * v, q1 * w + q2 * v * v, 2 * q2 * v * w + q3 * v ** 3,
                  q2 * w * w + 3 * q3 * v * v * w, 3 * q3 * v * w * w, q3 * w ** 3], axis=1)
    tb = t0 + np.concatenate([[0.0], np.cumsum(interval_durations(grid, x))])
    return Trajectory.from_power_coeffs(tb, c, names)


def time_optimal_via(q, vmax=None, amax=None, v0=0.0, t0=0.0, joint_names=None,
                     resolution=1e-3, turn=0.08, max_refine=12):
    """The fastest motion along the path through the waypoints ``q`` (N, n) within the limits.

    Per-joint ``vmax`` (units/s, optional) and ``amax`` (units/s^2, required) hold everywhere,
    not only at grid points: every exact peak is within 1 + 1e-9 of its limit (certified by
    upper bounds within 1 + 1e-10, see the module docstring). The motion starts
    at ``t0`` from rest or with velocity ``v0`` (n,) (continuous in q and qd: the path leaves
    along v0) and ends at rest on the last waypoint; it passes through every waypoint. ``v0``
    that the path cannot bring to rest is refused (:class:`InfeasibleError`). ``resolution``
    (fraction of the path length) and ``turn`` (rad) bound the grid intervals (see
    :func:`_grid`); ``max_refine`` bounds the tighten-and-recompute rounds.
    Returns a Trajectory with ``waypoint_times`` (N,) and ``path_parameter`` (the knots s, N).
    """
    who = 'time_optimal_via'
    _, qq = _as_waypoints(None, q, who=who)
    n = qq.shape[1]
    if amax is None:
        raise LimitError(f'{who}: needs amax (and optionally vmax) to time the path')
    amax = as_limit(amax, n, 'amax')
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    v0 = as_vector(v0, n, 'v0', who=who)
    if vmax is not None and np.any(np.abs(v0) > vmax):
        j = int(np.argmax(np.abs(v0) > vmax))
        raise LimitError(f'{who}: v0[{j}] = {v0[j]:g} exceeds the limit {vmax[j]:g}')
    if not np.isfinite(t0):
        raise PlanningError(f'{who}: t0 is not finite: {t0}')
    s, pp = path_spline(qq, v0)
    grid, piece = _grid(pp, s, resolution, turn)
    ds = np.diff(grid)
    g = 2.0 * ds[:, None]
    tay = _taylor(pp, grid, piece)
    a, b, vb = _interval_rows(tay, ds[:, None])
    vcap = np.full(grid.size, np.inf)
    xv = np.full(ds.size, np.inf)
    if vmax is not None:
        # x is linear on an interval: its largest value is at an end
        with np.errstate(divide='ignore'):
            xv = np.min((vmax / np.max(np.abs(vb), axis=0)) ** 2, axis=1)
        vcap = np.minimum(np.append(xv, np.inf), np.insert(xv, 0, np.inf))
    x_start = float(v0 @ v0)
    # the maximum velocity curve: at every node, some sdd must keep each joint's acceleration
    # q' sdd + q'' sd^2 within amax (the rows' bounds inside the intervals come from the passes)
    q1n = np.concatenate([tay[1], pp.evaluate(grid[-1:], 1)])
    q2n = np.concatenate([2.0 * tay[2], pp.evaluate(grid[-1:], 2)])
    amax_rows = np.tile(amax, 3)[None, :]
    fa = np.ones(a.shape)                  # per-row tightening, only if rounding needs it
    fv = np.ones(grid.size)
    for _ in range(max_refine):
        c = amax_rows * fa
        rows = box_rows(ds, a, b, c)
        cn = np.minimum(np.append(c[:, :n], c[-1:, 2 * n:], axis=0),
                        np.insert(c[:, 2 * n:], 0, c[0, :n], axis=0))
        cap = _interval_caps(a, b, c, g, box_max_velocity(q1n, q2n, cn, vcap * fv))
        cap[0] = max(cap[0], x_start)
        x, x0_max = integrate_box(cap, rows, x_start, 0.0)
        if x_start > x0_max * (1 + 1e-12):
            raise InfeasibleError(f'{who}: the start velocity v0 = {v0.tolist()} cannot be '
                                  f'brought to rest along the path within amax (the path '
                                  f'allows a start speed of at most {np.sqrt(x0_max):.6g} '
                                  f'along it, v0 has {np.sqrt(x_start):.6g})')
        if not np.all(x[1:-1] > 0):
            k = int(np.argmax(~(x[1:-1] > 0))) + 1
            raise InfeasibleError(f'{who}: the path cannot be traversed at s = {grid[k]:.6g} '
                                  f'(zero admissible speed under the limits)')
        # certificate: the Bernstein bounds of every interval at the chosen (u, x_k), and the
        # velocity bound at its larger end; both bound the exact peaks from above
        u = np.diff(x) / g[:, 0]
        ra = (np.abs(a * u[:, None] + b * x[:-1, None]) / amax_rows).max(axis=1)
        rv = np.zeros(ds.size)
        if vmax is not None:
            rv = np.sqrt(np.maximum(x[:-1], x[1:]) / xv)
        if ra.max() <= 1 + TOL and rv.max() <= 1 + TOL:
            break
        over = ra > 1 + TOL
        fa[over] /= 1.0 + 2.0 * (ra[over, None] - 1.0) + 1e-12
        over = np.nonzero(rv > 1 + TOL)[0]
        f = 1.0 / (1.0 + 2.0 * (rv[over] ** 2 - 1.0) + 1e-12)
        fv[over] *= f
        fv[over + 1] *= f
    else:
        worst = max(float(ra.max()), float(rv.max()))
        raise InfeasibleError(f'{who}: the limits could not be met exactly after {max_refine} '
                              f'refinements (worst peak/limit bound {worst:.12g})')
    traj = _compose(tay, grid, x, t0, joint_names)
    knot_nodes = np.searchsorted(grid, s)
    traj.waypoint_times = traj.breakpoints[knot_nodes]
    traj.path_parameter = s
    return traj
