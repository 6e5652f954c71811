"""Time-optimal law s(t) along a path under Cartesian (and optionally joint) velocity and
acceleration limits: the phase-plane method on a grid of the path parameter (forward/backward
integration of sd^2), returned as a piecewise-quadratic one-joint trajectory.
"""

import math

import numpy as np

from ..errors import InfeasibleError, SpecError
from ..trajectory import Trajectory
from .values import _positive

__all__ = ['time_optimal_law']


def _u_bounds(x, lin, norms):
    """Bounds on sdd (u) at squared speeds x (G,) under box and norm constraints.

    ``lin``: list of (a (G, m), b (G, m), c (m,)) meaning |a u + b x| <= c per component;
    ``norms``: list of (a (G, 3), b (G, 3), c) meaning ||a u + b x|| <= c. Returns (lo, hi, ok).
    """
    lo = np.full(x.shape, -np.inf)
    hi = np.full(x.shape, np.inf)
    ok = np.ones(x.shape, dtype=bool)
    for a, b, c in lin:
        bx = b * x[:, None]
        big = np.abs(a) > 1e-12
        with np.errstate(divide='ignore', invalid='ignore'):
            l1 = (-c - bx) / a
            h1 = (c - bx) / a
        lo_i = np.where(big, np.minimum(l1, h1), -np.inf)
        hi_i = np.where(big, np.maximum(l1, h1), np.inf)
        ok &= np.all(big | (np.abs(bx) <= c), axis=1)
        lo = np.maximum(lo, lo_i.max(axis=1))
        hi = np.minimum(hi, hi_i.min(axis=1))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a)
        ab = np.einsum('gi,gi->g', a, b) * x
        bb = np.einsum('gi,gi->g', b, b) * x * x
        big = aa > 1e-24
        disc = ab * ab - aa * (bb - c * c)
        ok &= np.where(big, disc >= 0, bb <= c * c)
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide='ignore', invalid='ignore'):
            lo = np.maximum(lo, np.where(big, (-ab - sq) / aa, -np.inf))
            hi = np.minimum(hi, np.where(big, (-ab + sq) / aa, np.inf))
    return lo, hi, ok & (lo <= hi)


def _max_velocity_curve(xcap, lin, norms):
    """Largest feasible x = sd^2 per grid point (<= xcap), by bisection (vectorized)."""
    lo = np.zeros_like(xcap)
    hi = xcap.copy()
    inf = ~np.isfinite(hi)
    if inf.any():
        # expand until infeasible (or a very large number)
        h = np.ones(int(inf.sum()))
        for _ in range(200):
            sub = [(a[inf], b[inf], c) for a, b, c in lin]
            subn = [(a[inf], b[inf], c) for a, b, c in norms]
            feas = _u_bounds(h, sub, subn)[2]
            if not feas.any() or h.max() > 1e30:
                break
            h = np.where(feas, h * 4.0, h)
        hi[inf] = h
    feas = _u_bounds(hi, lin, norms)[2]
    lo = np.where(feas, hi, lo)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f = _u_bounds(mid, lin, norms)[2]
        lo = np.where(f, mid, lo)
        hi = np.where(f, hi, mid)
        if np.all(hi - lo <= 1e-13 * np.maximum(hi, 1e-300)):
            break
    return lo


def _topp(s, xcap, lin, norms, free_ends=(False, False)):
    """Time-optimal x = sd^2 on the grid s (rest to rest) by forward/backward integration.

    ``free_ends``: at an end where the path is stationary (dp/ds = 0 and q' = 0: the end
    effector and the joints are at rest whatever sd is) x starts/ends on the maximum velocity
    curve instead of 0 (e.g. sinusoid_path: there sd is only bounded by |p''| sd^2 <= a_max).
    """
    G = s.size
    ds = np.diff(s)
    mvc = _max_velocity_curve(xcap, lin, norms)
    x = mvc.copy()
    x0_end = float(mvc[0]) if free_ends[0] else 0.0
    x[0] = x0_end
    x[-1] = float(mvc[-1]) if free_ends[1] else 0.0

    # per grid point, plain floats: the passes are sequential, numpy per point is overhead
    rows = [[] for _ in range(G)]
    for a, b, c in lin:
        cc = np.broadcast_to(np.asarray(c, dtype=float), a.shape[1:]).tolist()
        for k, (ak, bk) in enumerate(zip(a.tolist(), b.tolist())):
            rows[k].extend((0, ai, bi, ci) for ai, bi, ci in zip(ak, bk, cc))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a).tolist()
        ab = np.einsum('gi,gi->g', a, b).tolist()
        bb = np.einsum('gi,gi->g', b, b).tolist()
        for k in range(G):
            rows[k].append((1, aa[k], ab[k], bb[k], float(c)))
    inf = float('inf')
    sqrt = math.sqrt

    def bounds(k, x0, g=0.0):
        """[lo, hi] of u = sdd over an interval whose end k has x_k = x0 + g u (g = 0: x_k = x0
        fixed; g = +-2 ds: the other end's x is x0, the interval's x is linear in s).
        An empty norm constraint contributes its least-violating u (lo = hi) and clears ok."""
        lo, hi, ok = -inf, inf, True
        for r in rows[k]:
            if r[0] == 0:
                _, ai, bi, ci = r
                a_ = ai + g * bi                   # |a_ u + bi x0| <= ci
                if abs(a_) > 1e-12:
                    l1, h1 = (-ci - bi * x0) / a_, (ci - bi * x0) / a_
                    if a_ < 0:
                        l1, h1 = h1, l1
                    lo, hi = max(lo, l1), min(hi, h1)
            else:
                _, aa_, ab_, bb_, ci = r
                aa2 = aa_ + g * (2.0 * ab_ + g * bb_)  # ||(a + g b) u + b x0|| <= c
                if aa2 > 1e-24 * max(aa_, bb_, 1e-300):
                    abx = (ab_ + g * bb_) * x0
                    disc = abx * abx - aa2 * (bb_ * x0 * x0 - ci * ci)
                    ok = ok and disc >= 0
                    sq = sqrt(disc) if disc > 0 else 0.0
                    lo, hi = max(lo, (-abx - sq) / aa2), min(hi, (-abx + sq) / aa2)
        return lo, hi, ok

    # The acceleration u is constant on each grid interval (x = sd^2 linear in s) and must be
    # admissible at both of its ends: with x_{k+1} = x_k + 2 ds u that is a bound on u at k
    # (x_k known) and at k+1 (x_{k+1} depending on u). Both sides matter where one end is
    # degenerate (p'(s) = 0 at the ends of sinusoid_path: any u is admissible there).
    # backward: the largest x from which the arm can still brake to rest at the end
    # (where no u is admissible at k for the given x_{k+1}, or every admissible u accelerates,
    # the interval is left to the forward pass)
    for k in range(G - 2, -1, -1):
        g = 2.0 * ds[k]
        lo1 = bounds(k + 1, x[k + 1])[0]
        lo0, _, ok0 = bounds(k, x[k + 1], -g)
        lo = max(lo0, lo1) if ok0 else lo1
        if lo < 0:                  # a braking bound (lo > 0: no braking, forward pass's case)
            x[k] = min(x[k], x[k + 1] - g * lo)
    x[0] = x0_end
    # forward: accelerate as hard as allowed, never above the backward curve
    for k in range(G - 1):
        g = 2.0 * ds[k]
        hi0 = bounds(k, x[k])[1]
        hi1 = bounds(k + 1, x[k], g)[1]
        x[k + 1] = min(x[k + 1], max(x[k] + g * min(hi0, hi1), 0.0))
    if not np.all(x[1:-1] > 0):
        k = int(np.argmax(~(x[1:-1] > 0))) + 1
        raise InfeasibleError(f'time_optimal: the path cannot be traversed at s = {s[k]:.6g} '
                              f'(zero admissible speed under the limits)')
    return x


def _law_from_grid(s, x, t0=0.0):
    """Piecewise-quadratic s(t) (one-joint Trajectory) from sd^2 = x on the grid s."""
    v = np.sqrt(x)
    ds = np.diff(s)
    dt = 2.0 * ds / (v[:-1] + v[1:])
    u = (x[1:] - x[:-1]) / (2.0 * ds)
    tb = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    coeffs = np.stack([s[:-1], v[:-1], 0.5 * u], axis=1)[:, :, None]
    return Trajectory.from_power_coeffs(tb, coeffs, ['s'])


def time_optimal_law(path, cartesian_velocity=None, cartesian_acceleration=None, grid=2000,
                     joint_constraints=None, path_velocity=None, path_acceleration=None):
    """Shortest rest-to-rest law s(t) along ``path`` under Cartesian limits.

    |p'(s) sd| <= ``cartesian_velocity`` (m/s) and ||p''(s) sd^2 + p'(s) sdd|| <=
    ``cartesian_acceleration`` (m/s^2), plus optional ``joint_constraints`` = (s_grid, q' (G, n),
    q'' (G, n), vmax (n,), amax (n,)) for joint velocity/acceleration limits along the path,
    and optional bounds |sd| <= ``path_velocity``, |sdd| <= ``path_acceleration`` on the path
    parameter itself.
    Solved on a grid of ``grid`` intervals by forward/backward integration of sd^2 (the
    phase-plane method, the constant sdd of each interval admissible at both of its ends); the
    result is piecewise quadratic in time and, after a final uniform slow-down that absorbs the
    discretization, respects the Cartesian limits at the grid points and at 3 points inside
    every interval (the joint limits at the grid points). At an end where the path is
    stationary (p'(s) = 0, e.g. sinusoid_path) the EE is at rest for any sd, so sd starts (ends)
    at the largest value the acceleration limit allows there instead of 0.
    """
    vc = _positive(cartesian_velocity, 'cartesian_velocity')
    ac = _positive(cartesian_acceleration, 'cartesian_acceleration')
    Vs = _positive(path_velocity, 'path_velocity')
    As = _positive(path_acceleration, 'path_acceleration')
    if joint_constraints is None and (vc is None and Vs is None or ac is None and As is None):
        raise SpecError('cartesian_velocity', 'time_optimal: give cartesian_velocity and '
                                              'cartesian_acceleration (or path_velocity and '
                                              'path_acceleration)')
    if joint_constraints is not None:
        s = np.asarray(joint_constraints[0], dtype=float)
    else:
        s = np.linspace(0.0, path.length, int(grid) + 1)
    _, dp, ddp = path.evaluate(s)
    xcap = np.full(s.size, np.inf)
    lin, norms = [], []
    sp2 = np.einsum('gi,gi->g', dp, dp)
    if vc is not None:
        with np.errstate(divide='ignore'):
            xcap = np.minimum(xcap, np.where(sp2 > 1e-24, vc * vc / sp2, np.inf))
    if ac is not None:
        norms.append((dp, ddp, ac))
    if joint_constraints is not None:
        _, q1, q2, vmax, amax = joint_constraints
        with np.errstate(divide='ignore', over='ignore'):
            r = np.where(np.abs(q1) > 1e-12, (vmax / np.maximum(np.abs(q1), 1e-300)) ** 2,
                         np.inf)
        xcap = np.minimum(xcap, r.min(axis=1))
        lin.append((q1, q2, np.asarray(amax, dtype=float)))
    if Vs is not None:
        xcap = np.minimum(xcap, Vs * Vs)
    if As is not None:
        lin.append((np.ones((s.size, 1)), np.zeros((s.size, 1)), np.array([As])))
    # stationary ends: the EE (and the joints) are at rest there for any sd
    still = sp2[[0, -1]] <= 1e-20 * max(1.0, float(sp2.max()))
    if joint_constraints is not None:
        still &= np.abs(q1[[0, -1]]).max(axis=1) <= 1e-10 * max(1.0, float(np.abs(q1).max()))
    x = _topp(s, xcap, lin, norms, tuple(bool(v) for v in still))
    if not np.all(np.isfinite(x)):
        raise InfeasibleError('time_optimal: unbounded path speed at a stationary end of the '
                              'path (no acceleration limit bounds it); give '
                              'cartesian_acceleration')
    law = _law_from_grid(s, x)
    # verify at the grid points (both one-sided accelerations) and absorb the discretization
    u = np.diff(x) / (2.0 * np.diff(s))
    ratio = 1.0
    for uu, sl in ((np.append(u, u[-1]), slice(None)), (np.insert(u, 0, u[0]), slice(None))):
        if ac is not None:
            acc = np.linalg.norm(ddp[sl] * x[:, None] + dp[sl] * uu[:, None], axis=1)
            ratio = max(ratio, np.sqrt(acc.max() / ac))
        if joint_constraints is not None:
            qa = np.abs(q2 * x[:, None] + q1 * uu[:, None]) / amax
            ratio = max(ratio, np.sqrt(qa.max()))
    if vc is not None:
        ratio = max(ratio, float(np.max(np.sqrt(sp2 * x)) / vc))
    if As is not None:
        ratio = max(ratio, float(np.sqrt(np.abs(u).max() / As)))
    if Vs is not None:
        ratio = max(ratio, float(np.sqrt(x.max())) / Vs)
    if vc is not None or ac is not None:
        # and inside the intervals (x linear in s there, u constant): 3 points each
        w = np.array([0.25, 0.5, 0.75])
        sm = (s[:-1, None] + np.diff(s)[:, None] * w).ravel()
        xm = (x[:-1, None] + np.diff(x)[:, None] * w).ravel()
        _, dpm, ddpm = path.evaluate(sm)
        if vc is not None:
            ratio = max(ratio, float(np.sqrt(np.max(np.einsum('gi,gi->g', dpm, dpm) * xm))) / vc)
        if ac is not None:
            um = np.repeat(u, w.size)
            acc = np.linalg.norm(ddpm * xm[:, None] + dpm * um[:, None], axis=1)
            ratio = max(ratio, float(np.sqrt(acc.max() / ac)))
    if ratio > 1.0:
        law = law.scaled(ratio * (1 + 1e-12))
    return law
