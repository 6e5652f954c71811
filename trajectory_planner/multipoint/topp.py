"""Time-optimal motion along the geometric path through via points (TOPP), exactly within limits.

The path q(s) is the C2 cubic spline through the waypoints with chord-length knots (s is close to
the arc length in joint space, so the same smooth curve sampled at 50 or 5000 points is nearly
the same path) and end tangents along the first and last chords (or along the start velocity).
The time law is the phase-plane optimum (:mod:`trajectory_planner.phase_plane`) on a grid whose
nodes include every knot. Two laws:

- second order (rest to rest, the default): the two-point rule (the sdd at each end of an
  interval admissible at its node) and s(t) cubic in t on every interval, so q(t) is a
  polynomial of degree 9. Its peaks are bounded per interval by Bernstein coefficients in t
  (:func:`_bound`); intervals over a limit by more than FLAG are split and the law computed
  again on windows around them (:func:`_refined_law`), and the last excess (at most FLAG) is
  absorbed by a uniform slow-down. A path that turns sharply between the grid's nodes
  (:func:`_cornered`) takes the first-order law at once.
- first order (from a moving start, and the fallback): sdd constant on each interval and the
  limits imposed on whole intervals through Bernstein bounds in s (:func:`_interval_rows`), so
  q(t) is of degree 6; the bounds are evaluated again at the law found (a certificate), and
  where rounding put one over, that interval's bounds are tightened and the law recomputed.

Either way the result is an exact piecewise polynomial whose peaks ``check_limits`` finds
exactly, within the limits up to 1 + 1e-10 (the bounds are above the exact peaks).
"""

from collections import namedtuple
from math import comb

import numpy as np

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector
from ..peaks import bernstein_matrix
from ..phase_plane import (
    box_max_velocity,
    box_rows,
    integrate_box,
    integrate_two_point,
    interval_durations,
    node_rows,
    step_rows,
)
from ..trajectory import Trajectory
from .methods import _as_waypoints, cubic_spline

__all__ = ['path_spline', 'time_optimal_via']

TOL = 1e-10           # what the refinement aims at (check_limits accepts 1 + 1e-9)
MAX_SPLIT = 64        # most grid intervals per spline piece from its turning
GRID1 = (1e-3, 0.08)  # default (resolution, turn) of the first-order law
GRID2 = (2e-3, 0.15)  # default (resolution, turn) of the second-order law
GROWTH = 4            # the refined grid's most nodes, times the first grid's
CORNER = 0.3          # median turn per interval over the grid's turn: corners, first order
CROWDED = 0.25        # share of intervals over FLAG beyond which the first-order law is used
SPLIT = 64            # most parts of an interval over FLAG per refinement
WINDOW = (16, 64)     # old intervals each side of a split one solved again (tried in turn)
PIN = 1e-6            # how near a window's end must come to the old x there (relative)
FLAG = 1 + 1e-4       # excess of the second-order law that a uniform slow-down absorbs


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


def _bend(pp, s):
    """About how far (rad) the tangent q'/|q'| turns along every spline piece (N-1,):
    max |q''| at its ends times its length over the mean |q'| there."""
    d1 = np.linalg.norm(pp.evaluate(s, 1), axis=1)
    d2 = np.linalg.norm(pp.evaluate(s, 2), axis=1)
    return np.maximum(d2[:-1], d2[1:]) * np.diff(s) / np.maximum(0.5 * (d1[:-1] + d1[1:]), 1e-12)


def _cornered(pp, s, piece, turn):
    """Whether the path turns too sharply for the second-order law's grid: the median grid
    interval (``piece``: its spline piece) turns by more than :data:`CORNER` x ``turn`` rad.
    Then the grid is turn-limited almost everywhere (a random walk's corners), the law would
    be over its limits on most intervals, and the first-order law is the one to use."""
    m = np.bincount(piece, minlength=s.size - 1)
    return float(np.median(_bend(pp, s)[piece] / m[piece])) > CORNER * turn


def _grid(pp, s, resolution, turn):
    """Grid nodes (G,) on the path: every knot, each piece split into equal parts so that no
    interval is longer than ``resolution`` times the path length, nor turns the tangent by more
    than about ``turn`` rad (|q''| ds / |q'|, at most :data:`MAX_SPLIT` parts). Returns (grid,
    piece index of every interval)."""
    ds = np.diff(s)
    bend = _bend(pp, s)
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


def _taylor(pp, start, piece):
    """Taylor coefficients (4, M, n) of q(s) at ``start`` (M,) from the spline pieces
    ``piece`` (M,) (an interval's own piece: q''' jumps at the knots)."""
    c = pp.curve.c[:, piece, :]                     # descending, local to the piece
    x = (start - pp.curve.x[piece])[:, None]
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
                     resolution=None, turn=None, max_refine=12, order=2):
    """The fastest motion along the path through the waypoints ``q`` (N, n) within the limits.

    Per-joint ``vmax`` (units/s, optional) and ``amax`` (units/s^2, required) hold everywhere,
    not only at grid points: every exact peak is within 1 + 1e-9 of its limit (certified by
    upper bounds within 1 + 1e-10, see the module docstring). The motion starts
    at ``t0`` from rest or with velocity ``v0`` (n,) (continuous in q and qd: the path leaves
    along v0) and ends at rest on the last waypoint; it passes through every waypoint. ``v0``
    that the path cannot bring to rest is refused (:class:`InfeasibleError`). ``order`` 2
    (default; from rest) is the second-order law, 1 the first-order one (see the module
    docstring; a moving start always takes it). ``resolution`` (fraction of the path length)
    and ``turn`` (rad) bound the first grid's intervals (see :func:`_grid`; defaults
    :data:`GRID2` and :data:`GRID1`); ``max_refine`` bounds the refinement rounds.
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
    traj = None
    if order == 2 and not np.any(v0):
        traj = _second_order(pp, s, vmax, amax, v0, t0, joint_names,
                             GRID2[0] if resolution is None else resolution,
                             GRID2[1] if turn is None else turn, max_refine)
    if traj is None:
        traj = _first_order(pp, s, vmax, amax, v0, t0, joint_names,
                            GRID1[0] if resolution is None else resolution,
                            GRID1[1] if turn is None else turn, max_refine)
    traj.path_parameter = s
    return traj


def _first_order(pp, s, vmax, amax, v0, t0, joint_names, resolution, turn, max_refine):
    """The law with sdd constant on every grid interval and the limits imposed on whole
    intervals (Bernstein rows in s): exact by construction, first order in the grid step."""
    who = 'time_optimal_via'
    n = amax.size
    grid, piece = _grid(pp, s, resolution, turn)
    ds = np.diff(grid)
    g = 2.0 * ds[:, None]
    tay = _taylor(pp, grid[:-1], piece)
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
    traj.waypoint_times = traj.breakpoints[np.searchsorted(grid, s)]
    return traj


def _split(grid, piece, m):
    """The grid with interval k split into m_k equal parts (and the piece of every part)."""
    ds = np.diff(grid)
    first = np.concatenate([[0], np.cumsum(m)[:-1]])
    idx = np.repeat(np.arange(ds.size), m)
    frac = (np.arange(m.sum()) - np.repeat(first, m)) / np.repeat(m, m)
    return np.append(grid[idx] + frac * ds[idx], grid[-1]), piece[idx]


def _second_order(pp, s, vmax, amax, v0, t0, joint_names, resolution, turn, max_refine):
    """The law with s(t) cubic in t on every grid interval, from the two-point rule
    (:func:`~trajectory_planner.phase_plane.integrate_two_point`): second order in the grid
    step (constant sdd is first order). Rest to rest only.

    The sdd at both ends of an interval is admissible at its node (:func:`_end_sdd`); the
    law's peaks are bounded per interval (:func:`_piece_bounds`). An interval over a limit by
    more than :data:`FLAG` (near a contact with the maximum velocity curve, where the optimal
    sdd turns fast) is split, with its neighbours, in proportion to its excess, and the law is
    computed again around the split intervals only (:func:`_refined_law`). What is left (at
    most FLAG) is absorbed by slowing the whole law down uniformly, which keeps both ends at
    rest. None, before any solve, when the path turns sharply between grid nodes
    (:func:`_cornered`: the corners of a random walk), when more than :data:`CROWDED` of the
    intervals are over, or when that does not settle within ``max_refine`` grids or
    :data:`GROWTH` times the first grid's nodes (the caller falls back to
    :func:`_first_order`).
    """
    grid, piece = _grid(pp, s, resolution, turn)
    if _cornered(pp, s, piece, turn):
        return None
    budget = GROWTH * grid.size
    law = _two_point_law(pp, grid, piece, vmax, amax)
    for _ in range(max_refine):
        if law is None:
            return None
        rr = np.maximum(law.ra, law.rv)
        if rr.max() <= FLAG:
            break
        if np.mean(rr > FLAG) > CROWDED:
            return None       # the grid is far too coarse for this path: the first-order law
        # the excess shrinks about linearly with the interval there: parts in proportion
        m = np.where(rr > FLAG, np.clip(np.ceil((rr - 1) / (FLAG - 1)), 2, SPLIT), 1)
        m[1:] = np.maximum(m[1:], np.minimum(m[:-1], 2))
        m[:-1] = np.maximum(m[:-1], np.minimum(m[1:], 2))
        m = m.astype(int)
        grid, piece = _split(grid, piece, m)
        if grid.size > budget:
            return None
        law = _refined_law(pp, grid, piece, law, m, vmax, amax)
    else:
        return None
    tb = t0 + np.concatenate([[0.0], np.cumsum(law.tau)])
    traj = Trajectory.from_power_coeffs(tb, law.coef, joint_names)
    if rr.max() > 1 + TOL:
        # from rest: a uniform slow-down keeps the start at rest (and the path)
        traj = traj.scaled(max(np.sqrt(float(law.ra.max())), float(law.rv.max())) * (1 + 1e-12))
    traj.waypoint_times = traj.breakpoints[np.searchsorted(grid, s)]
    return traj


def _end_sdd(x, ds, lo, hi):
    """sdd at the start and the end of every interval (M,) each: they sum to the step
    (x_{k+1} - x_k)/ds and lie within their nodes' bounds [lo, hi] (G,); within those, the
    change across the interval follows the slope of the neighbouring intervals' mean sdd
    (limited: :func:`_minmod`)."""
    sig = np.diff(x) / ds
    ub = 0.5 * sig
    slope = np.zeros(ds.size)
    if ds.size > 1:
        du = np.diff(ub) / (0.5 * (ds[:-1] + ds[1:]))
        slope = _minmod(np.concatenate([du[:1], du]), np.concatenate([du, du[-1:]]))
    up = np.clip(ub - 0.5 * slope * ds, lo[:-1], hi[:-1])
    um = np.clip(sig - up, lo[1:], hi[1:])
    return sig - um, um


# x (G,) on the grid; per interval: duration tau, coefficients (M, 10, n), bounds ra, rv
_Law = namedtuple('_Law', 'x tau coef ra rv')


def _nodes(pp, grid, piece, vmax, amax, nodes=None):
    """Node rows (w, r) (G, n) and the node maximum velocity curve (G,) of the grid, at the
    nodes ``nodes`` only when given (elsewhere no bound: w and cap infinite, r 0)."""
    G = grid.size
    nodes = np.arange(G) if nodes is None else nodes
    tay = _taylor(pp, grid[nodes], piece[np.minimum(nodes, G - 2)])
    q1n, q2n = tay[1], 2.0 * tay[2]
    vcap = np.full(nodes.size, np.inf)
    if vmax is not None:
        with np.errstate(divide='ignore'):
            vcap = np.min((vmax / np.abs(q1n)) ** 2, axis=1)
    c = np.broadcast_to(amax, q1n.shape)
    w, r, cap = np.full((G, amax.size), np.inf), np.zeros((G, amax.size)), np.full(G, np.inf)
    w[nodes], r[nodes] = node_rows(q1n, q2n, c)
    cap[nodes] = box_max_velocity(q1n, q2n, c, vcap)
    return w, r, cap


def _solve(cap, w, r, ds, x_start, x_end, restart=None, pin=None, rounds=4):
    """x (G,) of the two-point passes (``restart``/``pin``: several chains, see
    :func:`~trajectory_planner.phase_plane.integrate_two_point`), or None where the path
    cannot be traversed from ``x_start``."""
    cap = cap.copy()
    cap[0] = max(cap[0], x_start)
    x, x0_max = integrate_two_point(cap, w, r, ds, x_start, x_end, restart, pin)
    if x_start > x0_max * (1 + 1e-12) or not np.all(x[1:-1] > 0):
        return None
    real = np.ones(ds.size, bool) if restart is None else ~restart
    for _ in range(rounds):
        hi = np.min(w - r * x[:, None], axis=1)
        lo = np.max(-w - r * x[:, None], axis=1)
        # a step the ends' bounds cannot make (where a joint reverses near its maximum
        # velocity curve the passes' steps are not monotone): the higher node is capped so
        # that it can, and the passes run again
        sig = np.diff(x) / ds
        ls, hs = lo[:-1] + lo[1:], hi[:-1] + hi[1:]
        tight = np.nonzero(real & (sig < ls - 1e-9 * (1.0 + np.abs(ls))))[0]
        loose = np.nonzero(real & (sig > hs + 1e-9 * (1.0 + np.abs(hs))))[0]
        if tight.size + loose.size == 0:
            break
        k = tight
        aa, bb = step_rows(ds[k], w[k], -r[k])
        cap[k] = np.minimum(cap[k], np.min(aa + bb * (x[k + 1] - ds[k] * lo[k + 1])[:, None],
                                           axis=1))
        k = loose
        aa, bb = step_rows(ds[k], w[k + 1], r[k + 1])
        cap[k + 1] = np.minimum(cap[k + 1], np.min(aa + bb * (x[k] + ds[k] * hi[k])[:, None],
                                                   axis=1))
        x, x0_max = integrate_two_point(cap, w, r, ds, x_start, x_end, restart, pin)
        if x_start > x0_max * (1 + 1e-12) or not np.all(x[1:-1] > 0):
            return None
    return x


def _resolve(cap, w, r, ds, x, inside, restart=None):
    """x (G,) solved again on the intervals ``inside`` (bool, M) only, pinned to the given x
    at the ends of their runs (all runs in one pass, as chains); None where a run cannot
    meet its ends within :data:`PIN` or cannot be traversed."""
    k = np.nonzero(inside)[0]
    nodes = np.union1d(k, k + 1)
    cut = ~inside[nodes[:-1]] | (np.diff(nodes) != 1)
    if restart is not None:
        cut |= restart[nodes[:-1]]
    pin = x[nodes]
    xs = _solve(cap[nodes], w[nodes], r[nodes], np.where(cut, 1.0, ds[nodes[:-1]]), pin[0],
                pin[-1], cut, pin)
    ends = np.concatenate([[0, nodes.size - 1], np.nonzero(cut)[0], np.nonzero(cut)[0] + 1])
    if xs is None or np.any(np.abs(xs[ends] - pin[ends]) > PIN * pin[ends]):
        return None
    xs[ends] = pin[ends]
    out = x.copy()
    out[nodes] = xs
    return out


def _law(pp, grid, piece, w, r, x, amax, vmax, which=None, old=None, parent=None):
    """The cubic law and its bounds for x (G,): on the intervals ``which`` (bool, M) only when
    given, the others' taken from the ``old`` law (their ``parent`` interval there)."""
    ds = np.diff(grid)
    hi = np.min(w - r * x[:, None], axis=1)
    lo = np.max(-w - r * x[:, None], axis=1)
    up, um = _end_sdd(x, ds, lo, hi)
    k = slice(None) if which is None else which
    tay = _taylor(pp, grid[:-1][k], piece[k])
    new = _piece_bounds(tay, ds[k], x[:-1][k], x[1:][k], (um - up)[k], amax, vmax)
    if which is None:
        return _Law(x, *new)
    keep = parent[~which]
    out = []
    for fresh, before in zip(new, old[1:]):
        a = np.empty((ds.size,) + fresh.shape[1:])
        a[which], a[~which] = fresh, before[keep]
        out.append(a)
    return _Law(x, *out)


def _two_point_law(pp, grid, piece, vmax, amax):
    """The two-point law on one grid, rest to rest (a :data:`_Law`), or None where the path
    cannot be traversed."""
    w, r, cap = _nodes(pp, grid, piece, vmax, amax)
    x = _solve(cap, w, r, np.diff(grid), 0.0, 0.0)
    return None if x is None else _law(pp, grid, piece, w, r, x, amax, vmax)


def _refined_law(pp, grid, piece, old, m, vmax, amax):
    """The two-point law on ``grid``, the ``old`` law's grid with interval k split into m_k
    parts: solved again only on windows of :data:`WINDOW` old intervals around the split ones,
    the old x pinned at the windows' ends (:func:`_resolve`); elsewhere the old law stands.
    Node data and bounds are computed on the windows and their neighbours only; the whole
    grid is solved where a window cannot meet its ends."""
    ds = np.diff(grid)
    nn = np.concatenate([[0], np.cumsum(m)])                 # old nodes in the new grid
    parent = np.repeat(np.arange(m.size), m)
    x = np.interp(grid, grid[nn], old.x)
    x[nn] = old.x
    for width in WINDOW:
        inside = (np.convolve(m > 1, np.ones(2 * width + 1), 'same') > 0)[parent]
        touched = inside.copy()
        touched[1:] |= inside[:-1]
        touched[:-1] |= inside[1:]
        k = np.nonzero(touched)[0]
        w, r, cap = _nodes(pp, grid, piece, vmax, amax, np.union1d(k, k + 1))
        xw = _resolve(cap, w, r, ds, x, inside)
        if xw is not None:
            return _law(pp, grid, piece, w, r, xw, amax, vmax, touched, old, parent)
    w, r, cap = _nodes(pp, grid, piece, vmax, amax)
    x = _solve(cap, w, r, ds, 0.0, 0.0)
    return None if x is None else _law(pp, grid, piece, w, r, x, amax, vmax)


# -- the second-order law: midpoint collocation, s(t) cubic in t ------------------------------
def _minmod(left, right):
    """The smaller of two slopes, 0 where they disagree in sign."""
    return np.where(left * right > 0, np.sign(left) * np.minimum(np.abs(left), np.abs(right)),
                    0.0)


def _piece_bounds(tay, ds, x0, x1, d, amax, vmax):
    """The cubic law from x0 to x1 (M,) with the changes ``d`` and its per-interval bounds:
    (tau, coeffs, peak |qdd|/amax bound, peak |qd|/vmax bound), the bounds (M,)."""
    tau, a0, j = _cubic_law(ds, x0, x1, d)
    coef = _compose_cubic(tay, np.sqrt(x0), a0, j)
    k = np.arange(coef.shape[1])
    acc = _bound(coef[:, 2:] * (k[2:] * (k[2:] - 1))[None, :, None], tau, amax)  # (M, n)
    ra = (acc / amax).max(1)
    rv = np.zeros(ds.size)
    if vmax is not None:
        # |qd| <= (|qd(0)| + |qd(tau)| + tau max|qdd|) / 2 on an interval; the Bernstein
        # bound only where that one is not within the limit
        vel = coef[:, 1:] * k[1:, None]
        end = np.einsum('mkn,mk->mn', vel, tau[:, None] ** k[:-1])
        rv = ((np.abs(vel[:, 0]) + np.abs(end) + tau[:, None] * acc) / (2.0 * vmax)).max(1)
        near = rv > 1.0
        if near.any():
            rv[near] = (_bound(vel[near], tau[near], vmax) / vmax).max(1)
    return tau, coef, ra, rv


def _cubic_law(ds, x0, x1, d):
    """Per interval: duration tau (M,), start sdd a0 (M,) and jerk j (M,) of s(t) cubic in t,
    with sd = sqrt(x0), sqrt(x1) at its ends, s covering ds and sdd changing by ``d`` over it.

    sdd is linear in t with mean (sd_1 - sd_0)/tau; covering ds fixes tau:
    ds = tau (sd_0 + sd_1)/2 - d tau^2/12. d = 0 is the constant-sdd piece; where sd would go
    negative inside, the piece is that one.
    """
    v0, v1 = np.sqrt(x0), np.sqrt(x1)
    S = 0.5 * (v0 + v1)
    d = np.minimum(d, 3.0 * S * S / ds)                 # the quadratic in tau has a root
    tau = 2.0 * ds / (S + np.sqrt(np.maximum(S * S - d * ds / 3.0, 0.0)))
    a0 = (v1 - v0) / tau - 0.5 * d
    j = d / tau
    with np.errstate(divide='ignore', invalid='ignore'):
        tv = np.where(j != 0, -a0 / j, -1.0)
    vmin = np.where((tv > 0) & (tv < tau), v0 + 0.5 * a0 * tv, np.inf)
    flat = vmin < 0.0
    if flat.any():
        tau = np.where(flat, ds / S, tau)
        a0 = np.where(flat, (v1 - v0) / tau, a0)
        j = np.where(flat, 0.0, j)
    return tau, a0, j


def _compose_cubic(tay, v0, a0, j):
    """Ascending coefficients (M, 10, n) in local time of q(s(t)), s - s_k = v0 t + a0 t^2/2
    + j t^3/6 and q a cubic in s - s_k (Taylor coefficients ``tay``): degree 9."""
    M = v0.size
    p1 = np.zeros((M, 4))
    p1[:, 1], p1[:, 2], p1[:, 3] = v0, 0.5 * a0, j / 6.0
    p2 = np.zeros((M, 7))
    p3 = np.zeros((M, 10))
    for i in range(1, 4):                               # fixed small loops: powers of s(t)
        p2[:, i + 1:i + 4] += p1[:, i:i + 1] * p1[:, 1:4]
    for i in range(2, 7):
        p3[:, i + 1:i + 4] += p2[:, i:i + 1] * p1[:, 1:4]
    q0, q1, q2, q3 = tay
    c = (q1[:, None, :] * np.pad(p1, ((0, 0), (0, 6)))[:, :, None]
         + q2[:, None, :] * np.pad(p2, ((0, 0), (0, 3)))[:, :, None]
         + q3[:, None, :] * p3[:, :, None])
    c[:, 0, :] += q0
    return c


_PARTS = {}


def _parts_matrix(d, parts):
    """((parts (d+1)) x (d+1)): ascending power coefficients on [0, 1] to the Bernstein
    coefficients of each of ``parts`` equal sub-intervals, stacked."""
    key = (d, parts)
    if key not in _PARTS:
        B = bernstein_matrix(d)
        k = np.arange(d + 1)
        rows = []
        for i in range(parts):
            # p(w) on [i, i+1]/parts: coefficients of p((i + v)/parts) in v
            o = i / parts
            S = np.array([[comb(n_, m) * o ** (n_ - m) if n_ >= m else 0.0
                           for n_ in range(d + 1)] for m in range(d + 1)])
            rows.append(B @ (S / parts ** k[:, None]))
        _PARTS[key] = np.concatenate(rows)
    return _PARTS[key]


def _bound(c, tau, limit, parts=2):
    """Upper bound (M, n) of |p| over [0, tau] for ascending coefficients ``c`` (M, d+1, n):
    sum_k |c_k| tau^k where that is within ``limit`` (n,), else the largest |Bernstein
    coefficient| over ``parts`` equal sub-intervals (a polynomial lies in the hull of its
    Bernstein coefficients; halving the interval shrinks the excess fourfold)."""
    d = c.shape[1] - 1
    cw = c * (tau[:, None] ** np.arange(d + 1))[:, :, None]
    out = np.abs(cw).sum(axis=1)
    m, j = np.nonzero(out > limit)
    if m.size:
        out[m, j] = np.abs(cw[m, :, j] @ _parts_matrix(d, parts).T).max(axis=1)
    return out
