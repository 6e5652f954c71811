"""Exact per-segment peaks of piecewise-polynomial trajectories, and the closed-form limit
ratios of cubic Hermite segments that the via timing search uses as its fast path.
"""

import numpy as np
from scipy.interpolate import PPoly

from ..errors import PlanningError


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
