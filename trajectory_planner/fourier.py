"""Fourier-fitted periodic motion (the lecture's motion-capture example).

A sampled joint trajectory q(t) (from a CSV file or a bag's ``joint_states``) is fitted, per
joint and by linear least squares, with a truncated Fourier series of H harmonics

    q_j(t) = a0_j + sum_{k=1..H} [ a_kj cos(k w (t - t0)) + b_kj sin(k w (t - t0)) ],
    w = 2 pi / T,

with the period T given or found: a first estimate from the autocorrelation of the mean-removed
signals (first peak after the first zero crossing), refined by minimizing the fit residual over
T. The fit reports its RMS and maximum error per joint.

Regeneration changes speed and amplitude: ``speed`` c divides the period (T/c), ``amplitude`` A
scales the oscillation about the mean a0. Peak joint velocity scales by A c and peak acceleration
by A c^2, the position excursion by A; a request that breaks a limit is refused with the factor
that would fit (``on_limit='refuse'``) or rescaled to it with a note (``'rescale'``).
"""

import csv
from dataclasses import dataclass, field

import numpy as np

from .cdr import decode_joint_state
from .errors import LimitError, PlanningError, SpecError
from .trajectory import Trajectory

__all__ = ['FourierFit', 'FourierCurve', 'RampedCurve', 'ramp_acceleration_factor',
           'fit_fourier', 'find_period', 'read_joint_csv',
           'read_joint_states_bag', 'load_joint_samples']


# ---------------------------------------------------------------------------------------------
# the series
# ---------------------------------------------------------------------------------------------
def _design(t, period, H, t0):
    """Design matrix (N, 2H+1): [1, cos(k w tau), sin(k w tau)] with tau = t - t0."""
    w = 2.0 * np.pi / period
    ph = np.outer(np.asarray(t, dtype=float) - t0, w * np.arange(1, H + 1))
    return np.hstack([np.ones((ph.shape[0], 1)), np.cos(ph), np.sin(ph)])


class FourierCurve:
    """Curve (PPoly-like: ``x`` and ``__call__(t, nu)``) of a Fourier series on [t_start, t_end].

    q(t) = a0 + A sum_k [a_k cos(k w (t - tau0)) + b_k sin(k w (t - tau0))], w = 2 pi c / T.
    """

    def __init__(self, a0, a, b, period, t_start, t_end, tau0=None, amplitude=1.0):
        self.a0 = np.asarray(a0, dtype=float)
        self.a = np.asarray(a, dtype=float)
        self.b = np.asarray(b, dtype=float)
        self.period = float(period)
        self.x = np.array([t_start, t_end], dtype=float)
        self.tau0 = float(t_start if tau0 is None else tau0)
        self.amplitude = float(amplitude)

    def __call__(self, t, nu=0):
        """nu-th time derivative at t, shape (len(t), n)."""
        t = np.asarray(t, dtype=float).ravel()
        H = self.a.shape[0]
        k = np.arange(1, H + 1)
        w = 2.0 * np.pi / self.period * k                  # (H,)
        ph = np.outer(t - self.tau0, w) + nu * np.pi / 2   # d^nu cos(x) = cos(x + nu pi/2)
        scale = w ** nu
        out = self.amplitude * (np.cos(ph) * scale) @ self.a + \
            self.amplitude * (np.sin(ph) * scale) @ self.b
        if nu == 0:
            out = out + self.a0
        return out


def _smoothstep(x, nu=0):
    """sigma(x) = 3x^2 - 2x^3 on [0, 1] (0 below, 1 above) and its derivatives in x."""
    x = np.clip(x, 0.0, 1.0)
    if nu == 0:
        return x * x * (3.0 - 2.0 * x)
    if nu == 1:
        return 6.0 * x * (1.0 - x)
    return 6.0 - 12.0 * x


class RampedCurve:
    """A curve F run on the phase tau(t): speed ramps from rest over ``ramp`` s, steady for
    ``steady`` s, and back to rest over ``ramp`` s (PPoly-like: ``x`` and ``__call__(t, nu)``).

    dtau/dt = sigma((t - t0)/Tr) on the ramp-in, 1 in between, sigma(1 - (t - t1)/Tr) on the
    ramp-out (sigma = 3x^2 - 2x^3, so dtau/dt and its derivative are continuous and vanish at
    both ends); q(t) = F(t0 + tau), derivatives by the chain rule (up to the third). The phase
    advances by steady + Tr in the total time steady + 2 Tr.
    """

    def __init__(self, curve, t_start, ramp, steady):
        self.curve = curve
        self.t_start, self.ramp, self.steady = float(t_start), float(ramp), float(steady)
        self.x = np.array([self.t_start, self.t_start + self.steady + 2.0 * self.ramp])

    def phase(self, t):
        """tau and its first three time derivatives at times t (s)."""
        u = np.asarray(t, dtype=float).ravel() - self.t_start
        R, D = self.ramp, self.steady
        x_in = u / R
        y = (u - R - D) / R
        tau = np.where(u < R, R * (x_in ** 3 - 0.5 * x_in ** 4), 0.5 * R + (u - R))
        tau = np.where(u > R + D, 0.5 * R + D + R * (y - (y ** 3 - 0.5 * y ** 4)), tau)
        d1 = np.where(u < R, _smoothstep(x_in), np.where(u > R + D, _smoothstep(1.0 - y), 1.0))
        d2 = np.where(u < R, _smoothstep(x_in, 1) / R,
                      np.where(u > R + D, -_smoothstep(1.0 - y, 1) / R, 0.0))
        d3 = np.where(u < R, _smoothstep(x_in, 2) / R ** 2,
                      np.where(u > R + D, _smoothstep(1.0 - y, 2) / R ** 2, 0.0))
        return tau, d1, d2, d3

    def __call__(self, t, nu=0):
        """nu-th time derivative (nu <= 3) at t, shape (len(t), n)."""
        tau, d1, d2, d3 = (v[:, None] for v in self.phase(t))
        tt = self.t_start + tau[:, 0]
        if nu == 0:
            return self.curve(tt, 0)
        f1 = self.curve(tt, 1)
        if nu == 1:
            return f1 * d1
        f2 = self.curve(tt, 2)
        if nu == 2:
            return f2 * d1 ** 2 + f1 * d2
        if nu == 3:
            return self.curve(tt, 3) * d1 ** 3 + 3.0 * f2 * d1 * d2 + f1 * d3
        raise ValueError(f'RampedCurve: derivative order {nu} > 3')


def ramp_acceleration_factor(pv, pa, ramp_time, samples=2001):
    """Bound of the peak acceleration over a speed ramp of ``ramp_time`` s for a curve whose
    velocity and acceleration peaks are pv and pa (per joint): max over x in [0, 1] of
    pa sigma(x)^2 + pv sigma'(x) / Tr."""
    x = np.linspace(0.0, 1.0, samples)[:, None]
    return (np.asarray(pa) * _smoothstep(x) ** 2 +
            np.asarray(pv) * _smoothstep(x, 1) / ramp_time).max(axis=0)


@dataclass
class FourierFit:
    """A fitted series: ``period`` T (s), mean ``a0`` (n,), ``a``/``b`` (H, n) cosine/sine
    coefficients referred to time ``t0`` (s, the data's first time), and the fit's ``rms_error``
    and ``max_error`` per joint (joint units) with the period ``period_source`` ('given' or
    'found')."""

    period: float
    a0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    t0: float
    joint_names: list
    rms_error: np.ndarray = None
    max_error: np.ndarray = None
    period_source: str = 'given'
    notes: list = field(default_factory=list)

    @property
    def harmonics(self):
        """Number of harmonics H."""
        return self.a.shape[0]

    def evaluate(self, t, order=0):
        """The fitted q(t) (order 0) or its derivatives, (N, n)."""
        c = FourierCurve(self.a0, self.a, self.b, self.period, self.t0, self.t0 + self.period)
        return c(np.atleast_1d(t), order)

    def peaks(self):
        """Per joint: (max |qd|, max |qdd|, min q, max q) of the fit over one period (refined
        dense sampling: local extrema of the sampled curve polished by Newton steps)."""
        curve = FourierCurve(self.a0, self.a, self.b, self.period, self.t0,
                             self.t0 + self.period)
        return (_extreme_abs(curve, 1, self), _extreme_abs(curve, 2, self),
                -_extreme_abs(curve, 0, self, sign=-1), _extreme_abs(curve, 0, self, sign=1))

    def regenerate(self, speed=1.0, amplitude=1.0, cycles=1.0, duration=None, vmax=None,
                   amax=None, position_limits=None, on_limit='refuse', t_start=0.0,
                   ramp_cycles=1.0):
        """The motion with ``speed`` (period T/speed) and ``amplitude`` factors as a Trajectory.

        Runs ``cycles`` periods of phase (or lasts ``duration`` s) from ``t_start``, starting at
        the phase of the data's first sample. It starts and ends at rest: the speed ramps up
        over ``ramp_cycles`` regenerated periods and down again at the end (the phase is
        warped, the path in joint space is the fitted one; the ramps add ``ramp_cycles``
        periods to the duration). ``ramp_cycles=0`` starts and ends at full speed: a velocity
        step from rest, reported in the notes. Limits: ``vmax``/``amax`` (n,) and
        ``position_limits`` (n, 2); the ramps never exceed the steady peak velocity, and their
        acceleration bound (see :func:`ramp_acceleration_factor`) enters the speed check. A
        factor that would break a limit raises :class:`LimitError` naming joint, limit and the
        largest factor that fits (``on_limit='refuse'``), or is lowered to that factor
        (``'rescale'``; the change is in ``self.notes``, and returned). Returns (Trajectory,
        notes).
        """
        speed, amplitude = float(speed), float(amplitude)
        if not (np.isfinite(speed) and speed > 0):
            raise SpecError('speed', f'must be positive, got {speed!r}')
        if not (np.isfinite(amplitude) and amplitude >= 0):
            raise SpecError('amplitude', f'must be >= 0, got {amplitude!r}')
        if on_limit not in ('refuse', 'rescale'):
            raise SpecError('on_limit', f"expected 'refuse' or 'rescale', got {on_limit!r}")
        ramp_cycles = float(ramp_cycles)
        if not (np.isfinite(ramp_cycles) and ramp_cycles >= 0):
            raise SpecError('ramp_cycles', f'must be >= 0, got {ramp_cycles!r}')
        notes = []
        pv, pa, qmin, qmax = self.peaks()
        if ramp_cycles > 0:
            # the ramp time scales with the period, so its acceleration bound scales with
            # speed^2 like the steady peak: use the larger of the two in the speed check
            pa = np.maximum(pa, ramp_acceleration_factor(pv, pa, ramp_cycles * self.period))
        names = self.joint_names
        # position: the oscillation about a0 scales with the amplitude factor
        if position_limits is not None:
            P = np.asarray(position_limits, dtype=float)
            up, down = qmax - self.a0, self.a0 - qmin
            with np.errstate(divide='ignore', invalid='ignore'):
                a_up = np.where(up > 0, (P[:, 1] - self.a0) / up, np.inf)
                a_dn = np.where(down > 0, (self.a0 - P[:, 0]) / down, np.inf)
            a_max = np.minimum(a_up, a_dn)
            if np.any(a_max < 0):
                j = int(np.argmax(a_max < 0))
                raise LimitError(f'fourier: the mean of {names[j]} ({self.a0[j]:.6g}) is outside '
                                 f'its position limits {P[j].tolist()}')
            j = int(np.argmin(a_max))
            if amplitude > a_max[j] * (1 + 1e-12):
                msg = (f'amplitude {amplitude:g} takes {names[j]} outside its position limits '
                       f'[{P[j, 0]:g}, {P[j, 1]:g}]; the largest amplitude that fits is '
                       f'{a_max[j]:.6g}')
                if on_limit == 'refuse':
                    raise LimitError(f'fourier: {msg}')
                notes.append(f'{msg}: rescaled to it')
                amplitude = float(a_max[j]) * (1 - 1e-12)
        # velocity / acceleration: A c and A c^2
        c_max = np.inf
        which = None
        for lim, peak, power, key in ((vmax, pv, 1, 'velocity'), (amax, pa, 2, 'acceleration')):
            if lim is None or amplitude == 0:
                continue
            lim = np.broadcast_to(np.asarray(lim, dtype=float), peak.shape)
            with np.errstate(divide='ignore'):
                c = np.where(peak > 0, (lim / (amplitude * peak)) ** (1.0 / power), np.inf)
            j = int(np.argmin(c))
            if c[j] < c_max:
                c_max, which = float(c[j]), (key, j, float(lim[j]))
        if speed > c_max * (1 + 1e-12):
            key, j, lim = which
            msg = (f'speed {speed:g} with amplitude {amplitude:g} drives {names[j]} {key} over '
                   f'its limit {lim:g}; the largest speed that fits is {c_max:.6g}')
            if on_limit == 'refuse':
                raise LimitError(f'fourier: {msg}')
            notes.append(f'{msg}: rescaled to it')
            speed = c_max * (1 - 1e-12)
        T = self.period / speed
        ramp = ramp_cycles * T
        dur = T * float(cycles) + ramp if duration is None else float(duration)
        if not (np.isfinite(dur) and dur > 0):
            raise SpecError('cycles', f'the motion must last a positive time, got {dur!r}')
        if dur < 2.0 * ramp:
            raise SpecError('duration' if duration is not None else 'cycles',
                            f'the motion ({dur:.6g} s) is shorter than its two speed ramps '
                            f'({ramp_cycles:g} period(s) of {T:.6g} s each); lower ramp_cycles')
        curve = FourierCurve(self.a0, self.a, self.b, T, t_start, t_start + dur, tau0=t_start,
                             amplitude=amplitude)
        if ramp > 0:
            curve = RampedCurve(curve, t_start, ramp, dur - 2.0 * ramp)
        else:
            step = float(np.abs(curve(np.array([t_start, t_start + dur]), 1)).max())
            if amplitude > 0 and step > 0:
                notes.append(f'no speed ramp (ramp_cycles 0): the motion starts and ends at '
                             f'full speed, a velocity step of up to {step:.6g} from and to rest')
        self.notes.extend(notes)
        return Trajectory(curve, self.joint_names), notes


def _extreme_abs(curve, order, fit, sign=0, samples_per_harmonic=32):
    """max |f^(order)| (sign 0), max f (sign 1) or max -f (sign -1) over one period."""
    H = fit.harmonics
    M = samples_per_harmonic * H + 64
    t = fit.t0 + np.arange(M) * fit.period / M
    f = curve(t, order)
    g = np.abs(f) if sign == 0 else sign * f
    # local maxima on the periodic grid, refined by Newton on the derivative
    left, right = np.roll(g, 1, axis=0), np.roll(g, -1, axis=0)
    mask = (g >= left) & (g >= right)
    idx, jdx = np.nonzero(mask)
    tt = t[idx]
    for _ in range(6):
        d1 = curve(tt, order + 1)[np.arange(tt.size), jdx]
        d2 = curve(tt, order + 2)[np.arange(tt.size), jdx]
        step = np.where(np.abs(d2) > 1e-300, d1 / np.where(d2 == 0, 1.0, d2), 0.0)
        step = np.clip(step, -fit.period / M, fit.period / M)
        tt = tt - step
    vals = curve(tt, order)[np.arange(tt.size), jdx]
    gv = np.abs(vals) if sign == 0 else sign * vals
    best = g.max(axis=0)
    np.maximum.at(best, jdx, gv)
    return best


# ---------------------------------------------------------------------------------------------
# fitting and the period
# ---------------------------------------------------------------------------------------------
def _check_samples(t, q):
    t = np.asarray(t, dtype=float).ravel()
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    if q.shape[0] != t.size:
        raise PlanningError(f'fourier: {t.size} times but {q.shape[0]} samples')
    if t.size < 4:
        raise PlanningError(f'fourier: need at least 4 samples, got {t.size}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise PlanningError('fourier: the samples contain NaN or inf')
    if not np.all(np.diff(t) > 0):
        i = int(np.argmax(~(np.diff(t) > 0))) + 1
        raise PlanningError(f'fourier: sample times must increase (sample {i}: {t[i]:g} after '
                            f'{t[i - 1]:g})')
    return t, q


def _fit_ls(t, q, period, H, t0):
    A = _design(t, period, H, t0)
    coef, *_ = np.linalg.lstsq(A, q, rcond=None)
    res = q - A @ coef
    return coef, res


def find_period(t, q, harmonics=3, min_period=None, max_period=None):
    """Fundamental period (s) of sampled data q (N, n): autocorrelation estimate, then the T
    minimizing the residual of an H-harmonic fit near it. Raises :class:`PlanningError` when
    the data do not show a repeating pattern (e.g. less than about 1.5 periods)."""
    from scipy.optimize import minimize_scalar
    t, q = _check_samples(t, q)
    N = t.size
    dt = (t[-1] - t[0]) / (N - 1)
    tu = t[0] + np.arange(N) * dt
    qu = np.column_stack([np.interp(tu, t, q[:, j]) for j in range(q.shape[1])])
    x = qu - qu.mean(axis=0)
    var = (x ** 2).sum(axis=0)
    x = x[:, var > 0]
    if x.shape[1] == 0:
        raise PlanningError('fourier: the data are constant; there is no period to find')
    nfft = 1 << int(np.ceil(np.log2(2 * N)))
    F = np.fft.rfft(x, nfft, axis=0)
    ac = np.fft.irfft(np.abs(F) ** 2, nfft, axis=0)[:N]
    ac = ac / ac[0]
    ac = ac * (N / (N - np.arange(N)))[:, None]       # unbiased (overlap-corrected)
    r = ac.mean(axis=1)
    lo = 1 if min_period is None else max(1, int(min_period / dt))
    hi = int(0.75 * N) if max_period is None else min(N - 1, int(max_period / dt) + 1)
    neg = np.flatnonzero(r[lo:hi] < 0)
    if neg.size == 0:
        raise PlanningError('fourier: no period found (the autocorrelation never turns '
                            'negative: less than about 1.5 periods of data?); give period')
    start = lo + int(neg[0])
    seg = r[start:hi]
    if seg.size < 3 or seg.max() < 0.3:
        raise PlanningError('fourier: no period found (no autocorrelation peak above 0.3 '
                            'after its first zero crossing); give period')
    # the first local peak close to the highest one (multiples of the period peak as high)
    inner = (seg[1:-1] >= seg[:-2]) & (seg[1:-1] >= seg[2:]) & (seg[1:-1] >= 0.9 * seg.max())
    k = start + (int(np.argmax(inner)) + 1 if inner.any() else int(np.argmax(seg)))
    # parabolic refinement of the peak lag
    if 0 < k < N - 1:
        y0, y1, y2 = r[k - 1], r[k], r[k + 1]
        den = y0 - 2 * y1 + y2
        k = k + (0.5 * (y0 - y2) / den if den < 0 else 0.0)
    T0 = k * dt

    def cost(T):
        return float((_fit_ls(t, q, T, harmonics, t[0])[1] ** 2).sum())

    grid = np.linspace(T0 * 0.97, T0 * 1.03, 25)
    c = [cost(T) for T in grid]
    i = int(np.argmin(c))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(cost, bounds=(a, b), method='bounded',
                          options={'xatol': 1e-10 * T0})
    return float(res.x)


def fit_fourier(t, q, harmonics, period=None, joint_names=None):
    """Least-squares fit of an H-harmonic series to samples t (N,), q (N, n) -> FourierFit.

    ``period`` in s (None: :func:`find_period`). The series is referred to t0 = t[0]. Errors of
    the fit (rms and max per joint) are in the result. The fit needs at least 2H+1 samples.
    """
    t, q = _check_samples(t, q)
    H = int(harmonics)
    if H < 1 or H != harmonics:
        raise SpecError('harmonics', f'must be a positive integer, got {harmonics!r}')
    if t.size < 2 * H + 1:
        raise PlanningError(f'fourier: {H} harmonics need at least {2 * H + 1} samples, got '
                            f'{t.size}')
    source = 'given'
    if period is None:
        period = find_period(t, q, H)
        source = 'found'
    period = float(period)
    if not (np.isfinite(period) and period > 0):
        raise SpecError('period', f'must be positive, got {period!r}')
    dt_max = float(np.max(np.diff(t)))
    if period / H < 2 * dt_max:
        raise PlanningError(f'fourier: harmonic {H} (period {period / H:.4g} s) is above the '
                            f'Nyquist rate of the samples (spacing up to {dt_max:.4g} s)')
    coef, res = _fit_ls(t, q, period, H, t[0])
    n = q.shape[1]
    names = list(joint_names) if joint_names is not None else [f'joint{i + 1}'
                                                               for i in range(n)]
    fit = FourierFit(period, coef[0], coef[1:H + 1], coef[H + 1:], float(t[0]), names,
                     np.sqrt(np.mean(res ** 2, axis=0)), np.abs(res).max(axis=0), source)
    return fit


# ---------------------------------------------------------------------------------------------
# data sources
# ---------------------------------------------------------------------------------------------
_TIME_NAMES = ('t', 'time', 'time_from_start', 'stamp', 'timestamp')


def read_joint_csv(path, joints=None):
    """Samples from a CSV file: a header row with a time column (t, time, time_from_start,
    stamp) and one column per joint (``joints`` selects/orders them; columns named ``<j>_q``
    as written by ``plan --format csv`` are accepted). Returns (t, q, names)."""
    try:
        with open(path, newline='') as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise SpecError('data', f'cannot read {path}: {exc}') from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith('#')]
    if len(rows) < 2:
        raise SpecError('data', f'{path}: expected a header row and samples')
    header = [h.strip() for h in rows[0]]
    low = [h.lower() for h in header]
    tcol = next((i for i, h in enumerate(low) if h in _TIME_NAMES), None)
    if tcol is None:
        raise SpecError('data', f'{path}: no time column (one of {", ".join(_TIME_NAMES)}) in '
                                f'the header {header}')
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]])
    except ValueError as exc:
        raise SpecError('data', f'{path}: not a number in the samples ({exc})') from None
    if data.shape[1] != len(header):
        raise SpecError('data', f'{path}: rows have {data.shape[1]} values, the header '
                                f'{len(header)}')
    cols = {h: i for i, h in enumerate(header) if i != tcol}
    if joints is None:
        qcols = [h for h in cols if h.endswith('_q')]
        names = [h[:-2] for h in qcols] if qcols else list(cols)
        idx = [cols[h] for h in (qcols or names)]
    else:
        names, idx = list(joints), []
        for j in joints:
            key = j if j in cols else f'{j}_q'
            if key not in cols:
                raise SpecError('joints', f'{path}: no column {j!r}; columns: {list(cols)}')
            idx.append(cols[key])
    return data[:, tcol], data[:, idx], names


def read_joint_states_bag(path, topic='joint_states', joints=None):
    """Samples from a bag's sensor_msgs/JointState topic (``topic`` with or without the leading
    slash): times from the header stamps (log time when stamps are zero). Returns
    (t, q, names)."""
    from .bag import read_messages
    want = {topic, '/' + topic.lstrip('/')}
    ts, qs, names = [], [], None
    try:
        for m in read_messages(path, want):
            if m.type_name != 'sensor_msgs/msg/JointState':
                raise SpecError('topic', f'{m.topic} is {m.type_name}, not sensor_msgs/msg/'
                                         f'JointState')
            js = decode_joint_state(m.data)
            stamp, nm, pos = js.stamp, js.name, js.position
            if names is None:
                names = list(joints) if joints is not None else nm
                missing = [j for j in names if j not in nm]
                if missing:
                    raise SpecError('joints', f'{path}: joint(s) {missing} not in {nm}')
            idx = [nm.index(j) for j in names]
            if len(pos) != len(nm):
                continue
            ts.append(stamp if stamp > 0 else m.log_time * 1e-9)
            qs.append(pos[idx])
    except (OSError, ValueError) as exc:
        if isinstance(exc, SpecError):
            raise
        raise SpecError('data', f'cannot read bag {path}: {exc}') from None
    if not ts:
        raise SpecError('topic', f'{path}: no {topic} messages')
    t = np.array(ts)
    order = np.argsort(t, kind='stable')
    t, q = t[order], np.array(qs)[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return t[keep] - t[0], q[keep], names


def load_joint_samples(path, topic='joint_states', joints=None):
    """(t, q, names) from a CSV file (``.csv``) or a bag (``.mcap`` or a rosbag2 directory)."""
    import os
    p = str(path)
    if p.lower().endswith('.csv'):
        return read_joint_csv(p, joints)
    if p.lower().endswith('.mcap') or os.path.isdir(p):
        return read_joint_states_bag(p, topic, joints)
    raise SpecError('data', f'{p}: expected a .csv file, an .mcap bag or a bag directory')
