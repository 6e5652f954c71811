"""Limit-driven timing, synchronization and limit checks.

Limits are per joint, positive and finite: ``vmax`` (units/s), ``amax`` (units/s^2), optionally
``jmax`` (units/s^3). Peaks of polynomial trajectories are computed exactly (extrema at the roots of
the next derivative, found for all segments and joints at once); other curves are sampled densely.
"""

from collections import namedtuple

import numpy as np

from .errors import LimitError

LimitReport = namedtuple('LimitReport', 'ok peak_velocity peak_acceleration ratio worst')
LimitReport.__doc__ = ('Result of :func:`check_limits`: ok, per-joint peaks |qd| and |qdd|, the '
                       'largest peak/limit ratio, and a text naming the worst joint.')


def as_limit(value, n, name):
    """Validate a per-joint limit: a positive finite scalar (all joints) or n values."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise LimitError(f'{name}: expected {n} values, got {arr.size}')
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        j = int(np.argmax(bad))
        raise LimitError(f'{name}[{j}]: limits must be positive and finite, got {arr[j]}')
    return arr


def _poly_roots_batch(c):
    """Real roots of many polynomials at once.

    ``c`` has shape (d+1, P): descending coefficients of P polynomials. Returns (roots, owner):
    real parts of the (near-)real roots and the index of the polynomial each belongs to.
    Polynomials whose leading coefficients vanish are solved at their true degree.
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
        else:
            comp = np.zeros((idx.size, k, k))
            comp[:, 0, :] = -(cc[1:] / cc[0]).T
            comp[:, np.arange(1, k), np.arange(k - 1)] = 1.0
            r = np.linalg.eigvals(comp)
        real = np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r.real))
        roots.append(r.real[real])
        owner.append(np.broadcast_to(idx[:, None], r.shape)[real])
    if not roots:
        return np.empty(0), np.empty(0, dtype=int)
    return np.concatenate(roots), np.concatenate(owner)


def peak_abs(traj, order, dense=20001):
    """Largest |d^order q / dt^order| over [t0, tf], per joint (array of n).

    Exact for polynomial trajectories (segment ends plus the real roots of the next derivative
    inside each segment). Other curves are sampled at ``dense`` uniform times plus breakpoints.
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
        r, own = _poly_roots_batch(dc.reshape(k1 - 1, m * n))
        seg = own // n
        inside = (r > 0) & (r < h[seg])
        r, own, seg = r[inside], own[inside], seg[inside]
        if r.size:
            cc = c.reshape(k1, m * n)[:, own]
            val = cc[0].copy()
            for i in range(1, k1):
                val = val * r + cc[i]
            joint = own % n
            np.maximum.at(best, joint, np.abs(val))
    return best


def check_limits(traj, vmax=None, amax=None, jmax=None, tol=1e-9):
    """Check a trajectory against per-joint limits; returns a :data:`LimitReport`.

    ``ok`` is True when every peak/limit ratio is at most ``1 + tol``. Limits left as None are not
    checked.
    """
    n = traj.n_joints
    pv = peak_abs(traj, 1)
    pa = peak_abs(traj, 2)
    ratio, worst = 0.0, ''
    for name, lim, peak, order in (('velocity', vmax, pv, 1), ('acceleration', amax, pa, 2),
                                   ('jerk', jmax, None, 3)):
        if lim is None:
            continue
        lim = as_limit(lim, n, name)
        if peak is None:
            peak = peak_abs(traj, order)
        r = peak / lim
        j = int(np.argmax(r))
        if r[j] > ratio:
            ratio = float(r[j])
            worst = (f'{traj.joint_names[j]} {name} peak {peak[j]:.9g} vs limit {lim[j]:.9g}')
    return LimitReport(ratio <= 1.0 + tol, pv, pa, ratio, worst)
