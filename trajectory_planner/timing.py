"""Limit-driven timing, synchronization and limit checks.

Limits are per joint, positive and finite: ``vmax`` (units/s), ``amax`` (units/s^2), optionally
``jmax`` (units/s^3). Peaks of polynomial trajectories are computed exactly (extrema at the roots of
the next derivative, found for all segments and joints at once); other curves are sampled densely.
"""

from collections import namedtuple

import numpy as np

from .errors import LimitError, PlanningError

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
    return best


def bernstein_matrix(d):
    """(d+1) x (d+1) matrix taking ascending power coefficients on [0, 1] to Bernstein ones."""
    from math import comb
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


# -- minimum times ----------------------------------------------------------------------------

#: Longest duration (s, about 32 years) that limit-driven timing may choose. A longer one means
#: the limits are far too small for the move (e.g. velocity 1e-300): the planners refuse it with
#: a :class:`LimitError` instead of building coefficients that overflow or underflow.
MAX_DURATION = 1e9


def check_duration(T, what):
    """Refuse a limit-driven duration ``T`` (s) that is not finite or exceeds MAX_DURATION."""
    T = float(np.max(T, initial=0.0))
    if not (np.isfinite(T) and T <= MAX_DURATION):
        raise LimitError(f'{what}: the limits are too small for this move: the shortest duration '
                         f'they allow is {T:.3g} s, longer than any plan may last '
                         f'(MAX_DURATION = {MAX_DURATION:.0e} s)')
    return T


# Rest-to-rest shapes q = q0 + dq s(tau), tau = (t - t0)/T: peak |qd| = CV |dq| / T and
# peak |qdd| = CA |dq| / T**2. Cubic s = 3tau^2 - 2tau^3: s' peaks at tau = 1/2 (1.5), s'' at the
# ends (6). Quintic s = 10tau^3 - 15tau^4 + 6tau^5: s'(1/2) = 15/8, s'' peaks at
# tau = 1/2 - sqrt(3)/6 with 10/sqrt(3). Sinusoid s = (1 - cos(pi tau))/2: pi/2 and pi^2/2.
REST_TO_REST_PEAKS = {
    'cubic': (1.5, 6.0),
    'quintic': (15.0 / 8.0, 10.0 / np.sqrt(3.0)),
    'sinusoidal': (np.pi / 2.0, np.pi ** 2 / 2.0),
}


def _delta(q0, qf):
    q0 = np.atleast_1d(np.asarray(q0, dtype=float))
    qf = np.atleast_1d(np.asarray(qf, dtype=float))
    if q0.ndim != 1 or q0.shape != qf.shape:
        raise PlanningError(f'q0 and qf: expected two vectors of equal length, got shapes '
                            f'{q0.shape} and {qf.shape}')
    for name, arr in (('q0', q0), ('qf', qf)):
        if not np.all(np.isfinite(arr)):
            j = int(np.argmax(~np.isfinite(arr)))
            raise PlanningError(f'{name}[{j}]: must be finite, got {arr[j]}')
    return qf - q0


def min_times_rest_to_rest(q0, qf, vmax, amax, profile='cubic'):
    """Per-joint shortest durations (s) of a rest-to-rest ``profile`` within vmax and amax.

    ``profile`` is 'cubic', 'quintic' or 'sinusoidal'; a joint needs
    T >= CV |dq| / vmax and T >= sqrt(CA |dq| / amax) with the constants of
    :data:`REST_TO_REST_PEAKS`. One of vmax/amax may be None (that bound is then not applied).
    """
    if profile not in REST_TO_REST_PEAKS:
        raise PlanningError(f'profile: unknown rest-to-rest profile {profile!r} '
                            f'(use one of {", ".join(REST_TO_REST_PEAKS)})')
    if vmax is None and amax is None:
        raise LimitError(f'{profile}: the minimum time needs vmax and/or amax')
    d = np.abs(_delta(q0, qf))
    cv, ca = REST_TO_REST_PEAKS[profile]
    T = np.zeros(d.size)
    with np.errstate(over='ignore'):
        if vmax is not None:
            T = np.maximum(T, cv * d / as_limit(vmax, d.size, 'vmax'))
        if amax is not None:
            T = np.maximum(T, np.sqrt(ca * d / as_limit(amax, d.size, 'amax')))
    return T


def min_time_cubic(q0, qf, vmax, amax):
    """Shortest synchronized duration (s) of the rest-to-rest cubic: the lab's rule.

    T = max over joints of max(3|qf - q0| / (2 vmax), sqrt(6 |qf - q0| / amax)): the cubic's
    velocity peaks at mid-time with 3 dq / (2T), its acceleration at the ends with 6 dq / T^2.
    """
    return float(np.max(min_times_rest_to_rest(q0, qf, vmax, amax, 'cubic'), initial=0.0))


def trapezoid_min_times(q0, qf, vmax, amax):
    """Per-joint durations (s) of the time-optimal rest-to-rest trapezoid (LSPB).

    T = |dq|/vmax + vmax/amax when the joint reaches vmax (|dq| >= vmax^2/amax), otherwise the
    triangular profile's T = 2 sqrt(|dq|/amax).
    """
    d = np.abs(_delta(q0, qf))
    vmax = as_limit(vmax, d.size, 'vmax')
    amax = as_limit(amax, d.size, 'amax')
    return _trap_times(d, vmax, amax)


def _trap_times(d, vmax, amax):
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        reach = d * amax >= vmax * vmax
        return np.where(reach, d / vmax + vmax / amax, 2.0 * np.sqrt(d / amax))


def _sync_cruise(d, T, amax):
    """Cruise speed v <= vmax so that a trapezoid with acceleration amax covers d in T.

    Solves v (T - v/amax) = d for its smaller root in the cancellation-free form
    v = 2d / (T + sqrt(T^2 - 4 d/amax)); the discriminant is clipped at 0 (triangular binding
    joint, where it vanishes up to rounding).
    """
    disc = np.maximum(T * T - 4.0 * d / amax, 0.0)
    den = T + np.sqrt(disc)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(d > 0, 2.0 * d / np.where(den > 0, den, 1.0), 0.0)


# -- time scaling -----------------------------------------------------------------------------

def time_scale(traj, s):
    """The same path ``s`` times slower (s > 1) or faster (s < 1), starting at the same t0.

    Velocities scale by 1/s, accelerations by 1/s^2, jerk by 1/s^3; see
    :meth:`Trajectory.scaled`.
    """
    return traj.scaled(s)


def stretch_to_limits(traj, vmax=None, amax=None, jmax=None):
    """Uniformly slow ``traj`` down by the smallest factor s >= 1 that keeps it within the limits.

    Peaks are the exact ones of :func:`peak_abs`; the result satisfies peak <= limit without
    tolerance (the factor carries a few ulps of margin for the rounding of the rescaled
    coefficients). A trajectory already within its limits is returned unchanged.
    """
    n = traj.n_joints
    lims = [(as_limit(lim, n, name), order) for lim, name, order in
            ((vmax, 'vmax', 1), (amax, 'amax', 2), (jmax, 'jmax', 3)) if lim is not None]
    # The margin grows when rounding defeats it: rescaled breakpoints far from zero (large t0)
    # carry absolute errors of ulp(t0), which short segments turn into larger relative errors.
    margin = 8 * np.finfo(float).eps
    for _ in range(10):
        s = 1.0
        for lim, order in lims:
            r = float(np.max(peak_abs(traj, order) / lim))
            if r > 1.0:
                s = max(s, r ** (1.0 / order))
        if s == 1.0:
            return traj
        traj = traj.scaled(s * (1.0 + margin))
        margin *= 16.0
    raise LimitError('stretch_to_limits: could not bring the trajectory within its limits')


# -- batched time-optimal synchronized trapezoids ----------------------------------------------

class TrapezoidBatch:
    """N rest-to-rest, time-optimal, synchronized n-joint trapezoids (see :func:`trapezoid_batch`).

    Attributes (arrays, N plans x n joints): ``q0``, ``qf``; ``duration`` (N,) common to all joints
    of a plan; ``t_accel`` (N, n) acceleration (= deceleration) phase length; ``v_cruise`` and
    ``accel`` (N, n) signed cruise velocity and acceleration of the first phase; ``t0`` start time.
    """

    def __init__(self, q0, qf, duration, t_accel, v_cruise, accel, t0=0.0):
        self.q0, self.qf, self.duration = q0, qf, duration
        self.t_accel, self.v_cruise, self.accel, self.t0 = t_accel, v_cruise, accel, float(t0)

    def __len__(self):
        return self.duration.shape[0]

    def evaluate(self, t, order=0):
        """Derivative ``order`` (0..2) at times t: (M,) common to all plans or (N, M) per plan.

        Returns (N, M, n). Times are absolute (plans start at ``t0``); outside a plan's
        [t0, t0 + duration] it holds its end state.
        """
        if order not in (0, 1, 2):
            raise PlanningError(f'order: expected 0, 1 or 2, got {order}')
        t = np.asarray(t, dtype=float)
        if t.ndim == 1:
            t = t[None, :]
        if t.ndim != 2 or t.shape[0] not in (1, len(self)):
            raise PlanningError(f't: expected (M,) or ({len(self)}, M) times, got {t.shape}')
        tau = (t - self.t0)[:, :, None]                        # (N|1, M, 1)
        T = self.duration[:, None, None]
        ta = self.t_accel[:, None, :]
        v = self.v_cruise[:, None, :]
        a = self.accel[:, None, :]
        tc = np.clip(tau, 0.0, T)
        r = T - tc
        acc, dec = tc < ta, tc > T - ta
        if order == 0:
            q0, qf = self.q0[:, None, :], self.qf[:, None, :]
            return np.where(acc, q0 + 0.5 * a * tc * tc,
                            np.where(dec, qf - 0.5 * a * r * r, q0 + v * (tc - 0.5 * ta)))
        inside = (tau >= 0.0) & (tau <= T)
        if order == 1:
            out = np.where(acc, a * tc, np.where(dec, a * r, v))
        else:
            out = np.where(acc, a, np.where(dec, -a, 0.0))
        return np.where(inside, out, 0.0)

    def trajectory(self, i, joint_names=None):
        """Plan ``i`` as a :class:`~trajectory_planner.trajectory.Trajectory` (exact PPoly)."""
        from .profiles import trapezoid_from_params
        if not self.duration[i] > 0:
            raise PlanningError(f'plan {i}: q0 equals qf, there is no motion to build')
        return trapezoid_from_params(self.q0[i], self.qf[i], self.t0, self.duration[i],
                                     self.t_accel[i], np.abs(self.v_cruise[i]),
                                     np.abs(self.accel[i]), joint_names)


def trapezoid_batch(q0, qf, vmax, amax, t0=0.0):
    """Plan N rest-to-rest time-optimal synchronized trapezoids at once (no loop over N).

    q0, qf: (N, n) start/goal configurations; vmax, amax: (n,) or (N, n) positive limits.
    Each plan lasts the longest per-joint minimum time (:func:`trapezoid_min_times`); the other
    joints keep the full acceleration amax and cruise slower, v = 2d / (T + sqrt(T^2 - 4d/amax)),
    so that they finish together. Returns a :class:`TrapezoidBatch`.
    """
    q0 = np.asarray(q0, dtype=float)
    qf = np.asarray(qf, dtype=float)
    if q0.ndim != 2 or q0.shape != qf.shape:
        raise PlanningError(f'q0, qf: expected two (N, n) arrays, got {q0.shape} and {qf.shape}')
    fin = np.isfinite(q0) & np.isfinite(qf)
    if not fin.all():
        i, j = np.argwhere(~fin)[0]
        raise PlanningError(f'plan {i}, joint {j}: q0/qf must be finite')
    lim = []
    for name, val in (('vmax', vmax), ('amax', amax)):
        arr = np.broadcast_to(np.asarray(val, dtype=float), q0.shape)
        bad = ~(np.isfinite(arr) & (arr > 0))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise LimitError(f'{name}: limits must be positive and finite, got {arr[i, j]} '
                             f'(plan {i}, joint {j})')
        lim.append(arr)
    vmax, amax = lim
    dq = qf - q0
    d = np.abs(dq)
    T = _trap_times(d, vmax, amax).max(axis=1, initial=0.0)
    v = _sync_cruise(d, T[:, None], amax)
    sgn = np.sign(dq)
    a = np.where(d > 0, amax, 0.0)
    with np.errstate(invalid='ignore', divide='ignore'):
        ta = np.where(d > 0, v / amax, 0.0)
    return TrapezoidBatch(q0, qf, T, ta, sgn * v, sgn * a, t0)
