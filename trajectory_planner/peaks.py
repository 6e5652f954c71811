"""Exact extremes of piecewise-polynomial trajectories.

Peaks of a derivative are found at segment ends and at the real roots of the next derivative,
for all segments and joints at once; curves that are not PPolys are sampled densely.
"""

from math import comb

import numpy as np


def _quadratic_roots(a, b, c):
    """Both roots of a u^2 + b u + c (a != 0), cancellation-free; complex pairs give the vertex."""
    disc = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
    qq = -0.5 * (b + np.where(b >= 0, disc, -disc))
    safe = np.where(qq != 0, qq, 1.0)
    return np.stack([qq / a, np.where(qq != 0, c / safe, -b / (2.0 * a))], axis=1)


def _cubic_roots(a, b, c, d):
    """Candidate real roots of a u^3 + b u^2 + c u + d (a != 0), polished by Newton steps.

    Both the trigonometric (three real roots) and Cardano (one real root) forms are evaluated
    with clipped arguments, so every candidate is a real number; a candidate that is not a root
    only adds an evaluation point, which can never overstate a peak.
    """
    B, C, D = b / a, c / a, d / a
    p = C - B * B / 3.0
    q = 2.0 * B ** 3 / 27.0 - B * C / 3.0 + D
    m = 2.0 * np.sqrt(np.maximum(-p / 3.0, 0.0))
    with np.errstate(invalid='ignore', divide='ignore'):
        arg = np.where(m > 0, 3.0 * q / np.where(m > 0, p * m, 1.0), 0.0)
    phi = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
    k = np.arange(3) * (2.0 * np.pi / 3.0)
    trig = m[:, None] * np.cos(phi[:, None] - k)
    s = np.sqrt(np.maximum(q * q / 4.0 + p ** 3 / 27.0, 0.0))
    card = np.cbrt(-q / 2.0 + s) + np.cbrt(-q / 2.0 - s)
    u = np.concatenate([trig, card[:, None]], axis=1) - (B / 3.0)[:, None]
    for _ in range(2):
        f = ((u + B[:, None]) * u + C[:, None]) * u + D[:, None]
        df = (3.0 * u + 2.0 * B[:, None]) * u + C[:, None]
        with np.errstate(invalid='ignore', divide='ignore'):
            step = np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0)
        u = u - np.where(np.abs(step) < 0.5, step, 0.0)
    return u


def _unit_roots_batch(c):
    """Real roots in (0, 1) of many polynomials at once (candidates, see below).

    ``c`` has shape (d+1, P): descending coefficients of P polynomials in a variable u scaled so
    that the interval of interest is [0, 1] (this makes "negligible coefficient" meaningful).
    Returns (u, owner). Degrees up to 3 use closed forms; higher degrees companion eigenvalues.
    Extra candidates are harmless: callers only evaluate at them.
    """
    d = c.shape[0] - 1
    scale = np.abs(c).max(axis=0)
    scale[scale == 0] = 1.0
    cn = c / scale
    nz = np.abs(cn) > 1e-13
    # effective degree: index of the first non-negligible coefficient from the top
    first = np.where(nz.any(axis=0), nz.argmax(axis=0), d + 1)
    deg = d - first
    roots, owner = [], []
    for k in range(1, d + 1):
        idx = np.nonzero(deg == k)[0]
        if idx.size == 0:
            continue
        cc = cn[:, idx][d - k:]                    # (k+1, p) with cc[0] != 0
        if k == 1:
            r = (-cc[1] / cc[0])[:, None]
        elif k == 2:
            r = _quadratic_roots(cc[0], cc[1], cc[2])
        elif k == 3:
            r = _cubic_roots(cc[0], cc[1], cc[2], cc[3])
        else:
            comp = np.zeros((idx.size, k, k))
            comp[:, 0, :] = -(cc[1:] / cc[0]).T
            comp[:, np.arange(1, k), np.arange(k - 1)] = 1.0
            e = np.linalg.eigvals(comp)
            r = np.where(np.abs(e.imag) <= 1e-9 * np.maximum(1.0, np.abs(e.real)), e.real, -1.0)
        keep = (r > 0) & (r < 1)
        roots.append(r[keep])
        owner.append(np.broadcast_to(idx[:, None], r.shape)[keep])
    if not roots:
        return np.empty(0), np.empty(0, dtype=int)
    return np.concatenate(roots), np.concatenate(owner)


def peak_abs(traj, order, dense=20001, steps=True):
    """Largest |d^order q / dt^order| over [t0, tf], per joint (array of n).

    Exact for polynomial trajectories (segment ends plus the real roots of the next derivative
    inside each segment). A step of derivative ``order - 1`` at an interior breakpoint (more than
    JUMP_RTOL of its size) is an impulse: that joint's peak is inf (a trapezoid's jerk), unless
    ``steps`` is False, which gives the largest value the pieces take. Other curves are sampled
    at ``dense`` uniform times plus breakpoints.
    """
    if not traj.is_polynomial:
        t = np.union1d(np.linspace(traj.t0, traj.tf, dense), traj.breakpoints)
        return np.abs(traj.evaluate(t, order)).max(axis=0)
    pp = traj.curve
    d = pp.derivative(order) if order else pp
    x = pp.x
    h = np.diff(x)
    c = d.c                                        # (k+1, m, n), local coordinates
    k1, m, n = c.shape
    # ends of every segment, evaluated inside their own segment (one-sided values)
    powers_h = h[None, :] ** np.arange(k1 - 1, -1, -1)[:, None]          # (k+1, m)
    right = np.einsum('kmn,km->mn', c, powers_h)
    best = np.maximum(np.abs(c[-1]).max(axis=0), np.abs(right).max(axis=0))
    if k1 >= 3:
        dc = c[:-1] * np.arange(k1 - 1, 0, -1)[:, None, None]           # derivative coeffs
        # in u = tau / h: coefficient of u^j is dc_j h^j
        dcu = dc * (h[None, :] ** np.arange(k1 - 2, -1, -1)[:, None])[:, :, None]
        u, own = _unit_roots_batch(dcu.reshape(k1 - 1, m * n))
        if u.size:
            seg = own // n
            r = u * h[seg]
            cc = c.reshape(k1, m * n)[:, own]
            val = cc[0].copy()
            for i in range(1, k1):
                val = val * r + cc[i]
            np.maximum.at(best, own % n, np.abs(val))
    if steps and order >= 1 and m > 1:
        # a step of the lower derivative is an impulse of this one: infinite, not the largest
        # polynomial value (a trapezoid's corners have infinite jerk)
        jump, _, scale = _jumps(pp, order - 1)
        best[jump > JUMP_RTOL * np.maximum(scale, 1.0)] = np.inf
    return best


JUMP_RTOL = 1e-9    # steps below this (relative to the derivative's size, at least 1) are rounding


def _jumps(pp, order):
    """(largest step |f(x_i+) - f(x_i-)| at interior breakpoints, its time, max |f| at the
    breakpoints) per joint, f the ``order``-th derivative of the PPoly ``pp``."""
    d = pp.derivative(order) if order else pp
    c, x = d.c, d.x
    h = np.diff(x)
    left = np.einsum('kmn,km->mn', c[:, :-1], h[None, :-1] ** np.arange(c.shape[0] - 1, -1,
                                                                          -1)[:, None])
    step = np.abs(c[-1, 1:] - left)                                    # (m-1, n)
    i = step.argmax(axis=0)
    n = np.arange(step.shape[1])
    scale = np.maximum(np.abs(c[-1]).max(axis=0), np.abs(left).max(axis=0))
    return step[i, n], x[1:-1][i], scale


def derivative_jumps(traj, order):
    """Largest step of the ``order``-th derivative at an interior breakpoint, per joint.

    Returns (step (n,), t (n,) where it happens); zero steps where the derivative is continuous.
    Exact for polynomial trajectories (one-sided values of adjacent pieces); other curves are
    taken as smooth.
    """
    n = traj.n_joints
    if not traj.is_polynomial or traj.curve.x.size < 3:
        return np.zeros(n), np.full(n, traj.t0)
    step, t, _ = _jumps(traj.curve, order)
    return step, t


def bernstein_matrix(d):
    """(d+1) x (d+1) matrix taking ascending power coefficients on [0, 1] to Bernstein ones."""
    M = np.zeros((d + 1, d + 1))
    for i in range(d + 1):
        for k in range(i + 1):
            M[i, k] = comb(i, k) / comb(d, k)
    return M


def position_extremes(traj):
    """Exact (min, max) of every joint over every segment of a piecewise-polynomial trajectory.

    Returns (qmin, tmin, qmax, tmax), each (segments, n): the extreme values and the times where
    they are reached. A Bernstein-hull bound decides which segments need more; only those get the
    real roots of q', so the cost stays near one pass over the coefficients.
    Non-polynomial curves are sampled densely (20001 points plus breakpoints, one "segment").
    """
    if not traj.is_polynomial:
        t = np.union1d(np.linspace(traj.t0, traj.tf, 20001), traj.breakpoints)
        q = traj.position(t)
        i0, i1 = q.argmin(axis=0), q.argmax(axis=0)
        n = np.arange(q.shape[1])
        return q[i0, n][None], t[i0][None], q[i1, n][None], t[i1][None]
    pp = traj.curve
    c = pp.c                                          # (d+1, m, n), descending local powers
    d = c.shape[0] - 1
    x = pp.x
    h = np.diff(x)
    m, n = c.shape[1:]
    # segment ends (ca: coefficients of the powers of u = tau / h, ascending)
    ca = c[::-1] * (h[None, :] ** np.arange(d + 1)[:, None])[:, :, None]
    q0 = c[-1]
    q1 = ca.sum(axis=0)
    lo = np.minimum(q0, q1)
    hi = np.maximum(q0, q1)
    first = q0 <= q1
    tlo = np.where(first, x[:-1, None], x[1:, None])
    thi = np.where(first, x[1:, None], x[:-1, None])
    if d >= 2:
        # Bernstein coefficients in u = tau / h: the hull brackets the segment's range
        b = np.einsum('ik,kmn->imn', bernstein_matrix(d), ca)
        tol = 1e-13 * np.maximum(1.0, np.abs(b).max(axis=0))
        cand = np.argwhere((b.min(axis=0) < lo - tol) | (b.max(axis=0) > hi + tol))
        if cand.size:
            seg, jnt = cand[:, 0], cand[:, 1]
            cu = ca[:, seg, jnt]                          # ascending in u, (d+1, K)
            du = cu[1:] * np.arange(1, d + 1)[:, None]    # q' in u, ascending (d, K)
            u, own = _unit_roots_batch(du[::-1])
            if u.size:
                val = np.zeros(u.size)
                for row in cu[::-1]:
                    val = val * u + row[own]
                tt = x[seg[own]] + u * h[seg[own]]
                for sign, arr, tarr in ((1.0, lo, tlo), (-1.0, hi, thi)):
                    order = np.argsort(-sign * val)       # the most extreme written last
                    i, j = seg[own][order], jnt[own][order]
                    v, tv = val[order], tt[order]
                    keep = sign * v < sign * arr[i, j]
                    arr[i[keep], j[keep]] = v[keep]
                    tarr[i[keep], j[keep]] = tv[keep]
    return lo, tlo, hi, thi
