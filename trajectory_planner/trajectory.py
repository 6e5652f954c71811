"""Joint trajectories as piecewise functions of time.

A :class:`Trajectory` wraps a *curve*: any object with a sorted breakpoint array ``x`` and a
``__call__(t, nu)`` that returns the ``nu``-th time derivative at the times ``t`` as an array of
shape ``(len(t), n_joints)``. ``scipy.interpolate.PPoly``, ``BPoly`` and ``CubicSpline`` are such
curves; :class:`CosineCurve` covers the lecture's sinusoidal law and :class:`ConcatCurve` joins
curves of different kinds. Units: seconds and the joints' units (rad or m).

Outside ``[t0, tf]`` a trajectory holds its end state: the position is the start/end position and
all derivatives are zero.
"""

import functools
import math
from collections import namedtuple

import numpy as np
from scipy.interpolate import PPoly

from .errors import PlanningError

Samples = namedtuple('Samples', 't q qd qdd')
Samples.__doc__ = 'Sampled trajectory: times (N,) and q, qd, qdd of shape (N, n_joints).'


class CosineCurve:
    """q(t) = q0 + (qf - q0)/2 (1 - cos(pi (t - t0)/T)), T = tf - t0 (the lecture's sinusoid)."""

    def __init__(self, t0, tf, q0, qf):
        if not tf > t0:
            raise PlanningError(f'sinusoidal: tf ({tf}) must be greater than t0 ({t0})')
        self.x = np.array([t0, tf], dtype=float)
        self.q0 = np.atleast_1d(np.asarray(q0, dtype=float))
        self.amp = np.atleast_1d(np.asarray(qf, dtype=float)) - self.q0

    def __call__(self, t, nu=0):
        """Return the nu-th derivative at times t, shape (len(t), n)."""
        t = np.asarray(t, dtype=float).reshape(-1, 1)
        w = np.pi / (self.x[1] - self.x[0])
        ph = w * (t - self.x[0])
        if nu == 0:
            return self.q0 + 0.5 * self.amp * (1.0 - np.cos(ph))
        # d^k/dt^k of -cos(ph) is -w^k cos(ph + k pi/2)
        return -0.5 * self.amp * w ** nu * np.cos(ph + nu * np.pi / 2)


class ConcatCurve:
    """Curves laid end to end in time; ``x`` joins their breakpoints."""

    def __init__(self, curves):
        self.curves = list(curves)
        self.x = np.concatenate([self.curves[0].x] + [c.x[1:] for c in self.curves[1:]])
        self._starts = np.array([c.x[0] for c in self.curves[1:]])

    def __call__(self, t, nu=0):
        """Return the nu-th derivative at times t, shape (len(t), n)."""
        t = np.asarray(t, dtype=float).ravel()
        idx = np.searchsorted(self._starts, t, side='right')
        out = None
        for i, c in enumerate(self.curves):
            m = idx == i
            if not m.any():
                continue
            v = c(t[m], nu)
            if out is None:
                out = np.empty((t.size, v.shape[1]))
            out[m] = v
        return out


@functools.lru_cache(maxsize=64)
def _default_names(n):
    return tuple(f'joint{i + 1}' for i in range(n))


_BREAKPOINTS = 'trajectory breakpoints must be finite and strictly increasing'


def _names(joint_names, n):
    """``joint_names`` as a list of n names (default ``joint1 .. jointn``)."""
    names = list(_default_names(n) if joint_names is None else joint_names)
    if len(names) != n:
        raise PlanningError(f'joint_names: expected {n} names, got {len(names)}')
    return names


class Trajectory:
    """A joint trajectory q(t) on [t0, tf] for n joints.

    Parameters
    ----------
    curve : PPoly-like
        See the module docstring. Its ``x[0]``/``x[-1]`` are t0/tf.
    joint_names : sequence of str, optional
        Defaults to ``joint1 .. jointn``.
    """

    #: (vmax, amax) the trajectory keeps by construction (set by the laws that guarantee them,
    #: e.g. the rest-to-rest trapezoid), or None; see ``limits.within_by_construction``
    within_limits = None

    def __init__(self, curve, joint_names=None):
        x = curve.x
        if not (len(x) >= 2 and math.isfinite(x[0]) and math.isfinite(x[-1])
                and (x[1:] > x[:-1]).all()):
            raise PlanningError(_BREAKPOINTS)
        c = getattr(curve, 'c', None)
        if isinstance(curve, PPoly) and c.ndim == 3:
            n = c.shape[2]
        else:
            n = np.asarray(curve(np.asarray(x)[[0, -1]], 0)).shape[1]
        self.joint_names = _names(joint_names, n)
        self._curve = curve
        self._span = (float(x[0]), float(x[-1]))

    @classmethod
    def deferred(cls, build, t0, tf, n, joint_names=None):
        """A trajectory of n joints on [t0, tf] (s) whose curve ``build()`` makes on first use.

        For plans cheap to describe and dearer to turn into a PPoly (a trapezoid's phases): the
        plan costs its closed form, the PPoly is built once when something evaluates it. ``build``
        takes no arguments and returns a curve with ``x[0] == t0`` and ``x[-1] == tf``.
        """
        if not (math.isfinite(t0) and math.isfinite(tf) and tf > t0):
            raise PlanningError(_BREAKPOINTS)
        self = cls.__new__(cls)
        self.joint_names = _names(joint_names, n)
        self._curve, self._build, self._span = None, build, (t0, tf)
        return self

    @property
    def curve(self):
        """The curve (see the module docstring); a deferred trajectory builds it here, once."""
        curve = self._curve
        if curve is None:
            curve = self._curve = self._build()
        return curve

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_power_coeffs(cls, breakpoints, coeffs, joint_names=None):
        """Build from polynomial segments in local time.

        ``coeffs[s, k, j]`` is the coefficient of (t - breakpoints[s])**k for segment s and joint j
        (ascending powers, shape ``(m, k+1, n)``; a 2-D ``(k+1, n)`` array is one segment).
        """
        x = np.asarray(breakpoints, dtype=float)
        c = np.asarray(coeffs, dtype=float)
        if c.ndim == 2:
            c = c[None]
        if c.shape[0] != x.size - 1:
            raise PlanningError(f'{c.shape[0]} segments need {c.shape[0] + 1} breakpoints, '
                                f'got {x.size}')
        # PPoly wants descending powers, shape (k+1, m, n)
        return cls(PPoly(np.ascontiguousarray(c[:, ::-1, :].transpose(1, 0, 2)), x),
                   joint_names)

    # -- properties -------------------------------------------------------------------------
    @property
    def t0(self):
        """Start time (s)."""
        return self._span[0]

    @property
    def tf(self):
        """End time (s)."""
        return self._span[1]

    @property
    def duration(self):
        """tf - t0 (s)."""
        return self._span[1] - self._span[0]

    @property
    def breakpoints(self):
        """Segment boundaries (s), including t0 and tf."""
        return np.asarray(self.curve.x, dtype=float)

    @property
    def n_joints(self):
        """Number of joints."""
        return len(self.joint_names)

    @property
    def is_polynomial(self):
        """True when the curve is a scipy PPoly (exact extrema by root finding are possible)."""
        return isinstance(self.curve, PPoly)

    # -- evaluation -------------------------------------------------------------------------
    def evaluate(self, t, order=0):
        """The ``order``-th time derivative at t: shape (n,) for scalar t, (N, n) for arrays."""
        scalar = np.ndim(t) == 0
        t = np.asarray(t, dtype=float).ravel()
        t0, tf = self.curve.x[0], self.curve.x[-1]
        tc = np.clip(t, t0, tf)
        out = np.asarray(self.curve(tc, order), dtype=float).reshape(t.size, -1)
        if order > 0:
            out[(t < t0) | (t > tf)] = 0.0
        return out[0] if scalar else out

    def position(self, t):
        """q(t)."""
        return self.evaluate(t, 0)

    def velocity(self, t):
        """qd(t)."""
        return self.evaluate(t, 1)

    def acceleration(self, t):
        """qdd(t)."""
        return self.evaluate(t, 2)

    def jerk(self, t):
        """Third derivative of q(t)."""
        return self.evaluate(t, 3)

    def state(self, t):
        """(q, qd, qdd), each (n,), at one time t (s): the same values as position/velocity/
        acceleration(t) (up to rounding) in one pass. The planner's setpoint stream calls this
        at every command, so a PPoly curve takes a short path: the segment's q, qd and qdd
        coefficients side by side in one (k+1, 3n) matrix, multiplied by the powers of the
        local time."""
        pp = self.curve
        t = float(t)
        if not (isinstance(pp, PPoly) and pp.c.ndim == 3) or t != t:       # t != t: NaN
            return self.evaluate(t, 0), self.evaluate(t, 1), self.evaluate(t, 2)
        cached = self.__dict__.get('_state_cache')
        if cached is None:
            c = pp.c
            k1, m, n = c.shape
            pw = np.arange(k1 - 1, -1, -1, dtype=float)
            C = np.zeros((m, k1, 3 * n))
            C[:, :, :n] = c.transpose(1, 0, 2)
            C[:, 1:, n:2 * n] = (c[:-1] * pw[:-1, None, None]).transpose(1, 0, 2)
            C[:, 2:, 2 * n:] = (c[:-2] * (pw[:-2] * pw[1:-1])[:, None, None]).transpose(1, 0, 2)
            cached = self._state_cache = (C, pw)       # one attribute: set atomically
        C, pw = cached
        x = pp.x
        inside = x[0] <= t <= x[-1]
        tc = min(max(t, x[0]), x[-1])
        i = min(int(np.searchsorted(x, tc, side='right')) - 1, x.size - 2)
        out = (tc - x[i]) ** pw @ C[i]
        n = out.size // 3
        if not inside:
            out[n:] = 0.0
        return out[:n], out[n:2 * n], out[2 * n:]

    def sample_at(self, t):
        """Samples (t, q, qd, qdd) at the given times.

        Dense sorted times on a PPoly curve (uniform sampling) take a faster path: per segment
        block, small matrix products of the powers of the local time with the coefficients of
        q, qd and qdd (the same values as three PPoly evaluations up to rounding, ~1e-15).
        """
        t = np.asarray(t, dtype=float).ravel()
        pp = self.curve
        if isinstance(pp, PPoly) and pp.c.ndim == 3:
            out = _ppoly_q_qd_qdd(pp, t)
            if out is not None:
                return Samples(t, *out)
        return Samples(t, self.evaluate(t, 0), self.evaluate(t, 1), self.evaluate(t, 2))

    #: Uniform sampling merges its last sample into tf when they are closer than this fraction
    #: of the sample period (see :meth:`times`).
    MERGE_FRACTION = 1e-6

    def times(self, rate=100.0):
        """Uniform times t0 + k/rate at ``rate`` Hz, always including t0 and tf (the last time).

        When the last uniform time lies within ``MERGE_FRACTION`` (1e-6) of a period of tf, on
        either side (or within a few ulps of tf at large times), it *is* tf: so tf = 1.0000000001
        at 100 Hz ends ..., 0.99, 1.0000000001 rather than adding a sample 1e-10 s after 1.0.
        Otherwise tf is appended after the last uniform time: the last interval is then shorter
        than a period but not shorter than ``MERGE_FRACTION`` of one (unless the whole duration
        is: t0 and tf are always both there).
        """
        if not (np.isfinite(rate) and rate > 0):
            raise PlanningError(f'rate: must be a positive number of Hz, got {rate}')
        t0, tf = self.t0, self.tf
        n = int(np.floor(self.duration * rate + self.MERGE_FRACTION))
        t = t0 + np.arange(n + 1) / rate
        close = max(self.MERGE_FRACTION / rate, 8 * np.spacing(abs(tf)))
        if n >= 1 and abs(tf - t[-1]) <= close:
            t[-1] = tf
        else:
            t = np.append(t, tf)
        return t

    def sample(self, rate=100.0):
        """Sample uniformly at ``rate`` Hz including both ends; returns :data:`Samples`."""
        return self.sample_at(self.times(rate))

    # -- transformation ---------------------------------------------------------------------
    def shifted(self, dt):
        """The same motion started ``dt`` seconds later."""
        return Trajectory(_ShiftedCurve(self.curve, dt) if not isinstance(self.curve, PPoly)
                          else PPoly(self.curve.c, self.curve.x + dt), self.joint_names)

    def scaled(self, s):
        """The same path traversed ``s`` times slower, starting at the same t0.

        q_new(t) = q(t0 + (t - t0)/s): the duration is multiplied by s, velocities divided by s,
        accelerations by s**2 and jerk by s**3. ``s`` must be positive and finite.
        """
        s = float(s)
        if not (np.isfinite(s) and s > 0):
            raise PlanningError(f'time scale: must be a positive finite factor, got {s}')
        t0 = self.t0
        if isinstance(self.curve, PPoly):
            c = self.curve.c
            powers = np.arange(c.shape[0] - 1, -1, -1, dtype=float)
            c = c / s ** powers.reshape((-1,) + (1,) * (c.ndim - 1))
            return Trajectory(PPoly(c, t0 + (self.curve.x - t0) * s), self.joint_names)
        return Trajectory(_ScaledCurve(self.curve, t0, s), self.joint_names)

    def __repr__(self):
        return (f'Trajectory({self.n_joints} joints, t0={self.t0:g}, tf={self.tf:g}, '
                f'{self.breakpoints.size - 1} segments)')


def _ppoly_q_qd_qdd(pp, t):
    """q, qd, qdd (N, n) of a PPoly (k+1, m, n) at sorted times t, or None to use PPoly itself.

    Sorted times fall into contiguous blocks, one per segment: one searchsorted of the m + 1
    breakpoints (not of the N times) finds the blocks, the powers of the local time
    s = t - x_j form one (k+1, N) Vandermonde array, and each block is three small matrix
    products with the segment's coefficients and their derivatives (BLAS). It pays off when
    the segments are few compared with the samples (m <= N/64, dense sampling); otherwise, or
    for unsorted or NaN times, None is returned. Outside [x0, xm] q holds and qd, qdd are zero.
    """
    x, c = pp.x, pp.c
    k1, m, n = c.shape
    N = t.size
    if m > N // 64 or not (t[1:] >= t[:-1]).all():
        return None
    tc = np.clip(t, x[0], x[-1])
    bounds = np.searchsorted(tc, x, side='left')
    bounds[0], bounds[-1] = 0, N
    counts = np.diff(bounds)
    s = tc - np.repeat(x[:-1], counts)
    VT = np.empty((k1, N))                         # rows s^k, ..., s, 1 (PPoly order)
    VT[-1] = 1.0
    if k1 > 1:
        VT[-2] = s
    for p in range(k1 - 3, -1, -1):
        np.multiply(VT[p + 1], s, out=VT[p])
    pw = np.arange(k1 - 1, 0, -1, dtype=float)
    dc = c[:-1] * pw[:, None, None]                # coefficients of qd, then of qdd
    ddc = dc[:-1] * pw[1:, None, None]
    q, qd, qdd = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
    for j in np.flatnonzero(counts):
        a, b = bounds[j], bounds[j + 1]
        V = VT[:, a:b].T
        np.dot(V, c[:, j], out=q[a:b])
        np.dot(V[:, 1:], dc[:, j], out=qd[a:b])
        np.dot(V[:, 2:], ddc[:, j], out=qdd[a:b])
    if t[0] < x[0] or t[-1] > x[-1]:
        outside = (t < x[0]) | (t > x[-1])
        qd[outside] = 0.0
        qdd[outside] = 0.0
    return q, qd, qdd


class _ShiftedCurve:
    def __init__(self, curve, dt):
        self.curve, self.dt = curve, float(dt)
        self.x = np.asarray(curve.x, dtype=float) + self.dt

    def __call__(self, t, nu=0):
        return self.curve(np.asarray(t, dtype=float) - self.dt, nu)


class _ScaledCurve:
    def __init__(self, curve, t0, s):
        self.curve, self.t0, self.s = curve, float(t0), float(s)
        self.x = self.t0 + (np.asarray(curve.x, dtype=float) - self.t0) * self.s
        self.x[0] = self.t0

    def __call__(self, t, nu=0):
        tau = self.t0 + (np.asarray(t, dtype=float) - self.t0) / self.s
        return np.asarray(self.curve(tau, nu)) / self.s ** nu


def concatenate(trajectories):
    """Join trajectories that follow each other in time (each starts where the previous ends).

    Polynomial pieces are merged into one PPoly; mixed kinds use :class:`ConcatCurve`.
    """
    trajs = list(trajectories)
    if not trajs:
        raise PlanningError('concatenate: no trajectories given')
    names = trajs[0].joint_names
    for i, (a, b) in enumerate(zip(trajs, trajs[1:])):
        if b.joint_names != names:
            raise PlanningError(f'concatenate: trajectory {i + 1} has other joint names')
        if abs(b.t0 - a.tf) > 1e-9:
            raise PlanningError(f'concatenate: trajectory {i + 1} starts at {b.t0:g}, '
                                f'the previous one ends at {a.tf:g}')
    if all(t.is_polynomial for t in trajs):
        k = max(t.curve.c.shape[0] for t in trajs)
        cs = [np.concatenate([np.zeros((k - t.curve.c.shape[0],) + t.curve.c.shape[1:]),
                              t.curve.c]) for t in trajs]
        x = np.concatenate([trajs[0].curve.x] + [t.curve.x[1:] for t in trajs[1:]])
        return Trajectory(PPoly(np.concatenate(cs, axis=1), x), names)
    return Trajectory(ConcatCurve([t.curve for t in trajs]), names)
