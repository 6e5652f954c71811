"""The time-optimal trapezoid (bang-coast-bang velocity), from any start velocity to rest.

One calculator serves every trapezoid of the package: rest to rest (``trapezoidal``, v0 = 0),
from a moving state (``trapezoid_from_state``, the planner's goals), N moves at once
(``trapezoid_batch``) and the lecture's LSPB with a given cruise velocity (``lspb``).

Per joint: accelerate at +-amax from v0 to the cruise velocity vc (|vc| <= vmax), cruise, and
decelerate at amax to rest at qf. The shortest duration of each joint is in closed form; all
joints of a move finish together at the slowest joint's time T, the others keep amax and cruise
slower (vc from a quadratic or linear equation in closed form, no iteration). Phases are never
merged: every switch time is a breakpoint of the resulting PPoly, so velocity is continuous.
"""

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector, check_limits
from ..timing import check_duration
from ..trajectory import Trajectory
from .common import as_time, duration, points

__all__ = ['TrapezoidBatch', 'trapezoid_batch', 'trapezoid_min_times', 'trapezoid_from_state',
           'trapezoidal', 'lspb', 'brake', 'brake_time']


# -- the per-joint closed forms (arrays of any common shape) -----------------------------------

def _min_times(D, v0, vmax, amax):
    """Shortest time to move D from velocity v0 and stop, and that profile's (vc, t1, t3).

    The joint moves in direction s = sign(D - d_stop) after a possible stop, d_stop =
    v0 |v0| / (2 amax); mirrored by s it reaches vpeak = min(vmax, sqrt(amax Dm + vm^2 / 2)),
    which is >= vm whenever vm <= vmax (Dm >= the mirrored stopping distance).
    """
    d_stop = v0 * np.abs(v0) / (2.0 * amax)
    s = np.where(D < d_stop, -1.0, 1.0)
    Dm, vm = s * D, s * v0
    vpeak = np.minimum(vmax, np.sqrt(np.maximum(amax * Dm + 0.5 * vm * vm, 0.0)))
    t1 = np.abs(vpeak - vm) / amax
    t3 = vpeak / amax
    area = 0.5 * (vm + vpeak) * t1 + 0.5 * vpeak * t3
    with np.errstate(divide='ignore', invalid='ignore'):
        t2 = np.where(vpeak > 0.0, np.maximum(Dm - area, 0.0) / vpeak, 0.0)
    return t1 + t2 + t3, s * vpeak, t1, t3


def _stable_root(b, c):
    """Smaller root of u^2 - b u + c = 0 (b > 0, c >= 0), 2c / (b + sqrt(b^2 - 4c))."""
    den = b + np.sqrt(np.maximum(b * b - 4.0 * c, 0.0))
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(den > 0.0, 2.0 * c / np.where(den > 0.0, den, 1.0), 0.0)


def _displacement(vc, T, v0, amax):
    """Distance of accelerate (v0 -> vc) / cruise vc / decelerate (vc -> 0) lasting T."""
    d1 = vc - v0
    return vc * T - np.sign(d1) * d1 * d1 / (2.0 * amax) - np.sign(vc) * vc * vc / (2.0 * amax)


def _cruise(D, T, v0, vmax, amax):
    """Cruise velocity vc so that the profile from v0 covers D in exactly T (T >= minimum).

    displacement(vc) is continuous and nondecreasing on the feasible interval [lo, hi]
    (|vc| <= vmax, t1 + t3 <= T) and a quadratic or linear function between the kinks at
    vc = 0 and vc = v0; the piece holding D is solved in closed form (cancellation-free roots).
    The result is kept inside [lo, hi]: near a double root rounding could otherwise put it a few
    parts in 1e9 over vmax, while displacement is flat there (the cruise lasts ~0 s).
    """
    aT = amax * T
    lo = np.maximum(-vmax, 0.5 * (v0 - aT))
    hi = np.minimum(vmax, 0.5 * (v0 + aT))
    p1 = np.clip(np.minimum(v0, 0.0), lo, hi)
    p2 = np.clip(np.maximum(v0, 0.0), lo, hi)
    neg = D <= _displacement(p1, T, v0, amax)
    pos = D >= _displacement(p2, T, v0, amax)
    c = 0.5 * v0 * v0
    up = _stable_root(aT + v0, c + amax * D)            # vc >= max(v0, 0)
    down = -_stable_root(aT - v0, c - amax * D)         # vc <= min(v0, 0)
    den = T - np.abs(v0) / amax                          # vc between 0 and v0: linear
    with np.errstate(divide='ignore', invalid='ignore'):
        mid = np.where(den > 0.0, (D - v0 * np.abs(v0) / (2.0 * amax)) / np.where(
            den > 0.0, den, 1.0), p1)
    vc = np.where(pos, np.maximum(up, p2), np.where(neg, np.minimum(down, p1),
                                                    np.clip(mid, p1, p2)))
    return np.clip(vc, lo, hi)


def _profiles(D, v0, vmax, amax, T=None, min_duration=0.0, own_times=None):
    """Synchronized phases of moves D (N, n) from v0: T (N,), vc, t1, t3, a1, a3 (N, n).

    ``own_times``: the joints' :func:`_min_times`, when the caller has them already.
    """
    Tj, vcj, t1j, t3j = _min_times(D, v0, vmax, amax) if own_times is None else own_times
    Tmin = Tj.max(axis=-1, initial=0.0)
    if T is None:
        T = np.maximum(Tmin, min_duration)
    vc = _cruise(D, T[..., None], v0, vmax, amax)
    # the joints that set T keep their own optimal profile (no equation to solve)
    own = Tj >= T[..., None]
    vc = np.where(own, vcj, vc)
    t1 = np.where(own, t1j, np.abs(vc - v0) / amax)
    t3 = np.where(own, t3j, np.abs(vc) / amax)
    a1 = np.sign(vc - v0) * amax
    a3 = -np.sign(vc) * amax
    return T, Tmin, vc, t1, t3, a1, a3


def _ppoly(t0, T, q0, v0, qf, vc, t1, t3, amax=None):
    """Exact piecewise-quadratic PPoly of one synchronized move (vectors of n joints).

    Breakpoints: t0, every joint's t0 + t1 and t0 + T - t3, and t0 + T (only exact duplicates
    are dropped). The deceleration pieces are written from qf backwards, so each joint ends at qf
    with zero velocity to the last bit; the first pieces start at v0 exactly.
    """
    xe = t0 + T
    # switch times rounded outwards, so that the represented first and last phases are at least
    # as long as the exact ones; their accelerations are then set from the represented lengths,
    # which keeps |qdd| <= amax, v continuous at the switches and the cruise at vc exactly
    b1 = t0 + t1
    b1 = np.where(b1 - t0 < t1, np.nextafter(b1, np.inf), b1)
    b2 = xe - t3
    b2 = np.maximum(np.where(xe - b2 < t3, np.nextafter(b2, -np.inf), b2), b1)
    with np.errstate(divide='ignore', invalid='ignore'):
        h1, h3 = b1 - t0, xe - b2
        a1 = np.where(h1 > 0.0, (vc - v0) / np.where(h1 > 0.0, h1, 1.0), 0.0)
        a3 = np.where(h3 > 0.0, -vc / np.where(h3 > 0.0, h3, 1.0), 0.0)
    if amax is not None:                    # the last ulp of the divisions, never over amax
        a1 = np.clip(a1, -amax, amax)
        a3 = np.clip(a3, -amax, amax)
    x = np.sort(np.concatenate(((t0, xe), b1, b2)))
    x = x[(x[1:] > x[:-1]).nonzero()[0] + 1]            # drop exact duplicates only
    x = np.concatenate(((t0,), x[x <= xe]))
    xk = x[:-1, None]
    acc = xk < b1               # b1, b2 are breakpoints: a piece lies before, between or after
    dec = xk >= b2
    tau = xk - t0
    r = xe - xk
    t1e = b1 - t0
    q1 = q0 + (v0 + 0.5 * a1 * t1e) * t1e
    c2 = np.where(acc, 0.5 * a1, np.where(dec, 0.5 * a3, 0.0))
    c1 = np.where(acc, v0 + a1 * tau, np.where(dec, -a3 * r, vc))
    c0 = np.where(acc, q0 + (v0 + 0.5 * a1 * tau) * tau,
                  np.where(dec, qf + 0.5 * a3 * r * r, q1 + vc * (xk - b1)))
    return PPoly.construct_fast(np.stack([c2, c1, c0]), x)


class TrapezoidBatch:
    """N synchronized n-joint trapezoids from (q0, v0) to qf at rest (see :func:`trapezoid_batch`).

    Arrays (N plans x n joints): ``q0``, ``v0``, ``qf``; ``duration`` (N,) common to the joints of
    a plan; ``v_cruise`` signed cruise velocity; ``t_accel`` and ``t_decel`` the lengths of the
    first and last phase; ``accel`` and ``decel`` their signed accelerations; ``amax`` the
    limits; ``t0`` start time.
    """

    def __init__(self, q0, v0, qf, duration, v_cruise, t_accel, t_decel, accel, decel, t0=0.0,
                 amax=None):
        self.q0, self.v0, self.qf, self.duration = q0, v0, qf, duration
        self.amax = np.abs(accel) if amax is None else amax
        self.v_cruise, self.t_accel, self.t_decel = v_cruise, t_accel, t_decel
        self.accel, self.decel, self.t0 = accel, decel, float(t0)

    def __len__(self):
        return self.duration.shape[0]

    def evaluate(self, t, order=0):
        """Derivative ``order`` (0..2) at times t: (M,) common to all plans or (N, M) per plan.

        Returns (N, M, n). Times are absolute (plans start at ``t0``); outside a plan's
        [t0, t0 + duration] it holds its end state (before t0: the start position).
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
        t1, t3 = self.t_accel[:, None, :], self.t_decel[:, None, :]
        v0, vc = self.v0[:, None, :], self.v_cruise[:, None, :]
        a1, a3 = self.accel[:, None, :], self.decel[:, None, :]
        tc = np.clip(tau, 0.0, T)
        r = T - tc
        acc, dec = tc < t1, tc > T - t3
        if order == 0:
            q0, qf = self.q0[:, None, :], self.qf[:, None, :]
            q1 = q0 + (v0 + 0.5 * a1 * t1) * t1
            return np.where(acc, q0 + (v0 + 0.5 * a1 * tc) * tc,
                            np.where(dec, qf + 0.5 * a3 * r * r, q1 + vc * (tc - t1)))
        inside = (tau >= 0.0) & (tau <= T)
        if order == 1:
            out = np.where(acc, v0 + a1 * tc, np.where(dec, -a3 * r, vc))
        else:
            out = np.where(acc, a1, np.where(dec, a3, 0.0))
        return np.where(inside, out, 0.0)

    def trajectory(self, i, joint_names=None):
        """Plan ``i`` as a :class:`~trajectory_planner.trajectory.Trajectory` (exact PPoly)."""
        if not self.duration[i] > 0:
            raise PlanningError(f'plan {i}: q0 equals qf at rest, there is no motion to build')
        return Trajectory(_ppoly(self.t0, float(self.duration[i]), self.q0[i], self.v0[i],
                                 self.qf[i], self.v_cruise[i], self.t_accel[i], self.t_decel[i],
                                 self.amax[i]),
                          joint_names)


def _batch_limits(value, shape, name):
    arr = np.broadcast_to(np.asarray(value, dtype=float), shape)
    ok = np.isfinite(arr) & (arr > 0)
    if not ok.all():
        i, j = np.argwhere(~ok)[0]
        raise LimitError(f'{name}: limits must be positive and finite, got {arr[i, j]} '
                         f'(plan {i}, joint {j})')
    return arr


def trapezoid_batch(q0, qf, vmax, amax, v0=None, t0=0.0):
    """Plan N time-optimal synchronized trapezoids at once (no loop over N).

    q0, qf (and v0, default rest): (N, n); vmax, amax: (n,) or (N, n) positive limits. Each plan
    lasts its slowest joint's minimum time; the other joints keep amax and cruise slower so that
    they finish together. Returns a :class:`TrapezoidBatch`.
    """
    q0 = np.asarray(q0, dtype=float)
    qf = np.asarray(qf, dtype=float)
    v0 = np.zeros_like(q0) if v0 is None else np.asarray(v0, dtype=float)
    if q0.ndim != 2 or q0.shape != qf.shape or v0.shape != q0.shape:
        raise PlanningError(f'q0, qf, v0: expected (N, n) arrays of one shape, got {q0.shape}, '
                            f'{qf.shape} and {v0.shape}')
    fin = np.isfinite(q0) & np.isfinite(qf) & np.isfinite(v0)
    if not fin.all():
        i, j = np.argwhere(~fin)[0]
        raise PlanningError(f'plan {i}, joint {j}: q0/qf/v0 must be finite')
    vmax = _batch_limits(vmax, q0.shape, 'vmax')
    amax = _batch_limits(amax, q0.shape, 'amax')
    T, Tmin, vc, t1, t3, a1, a3 = _profiles(qf - q0, v0, vmax, amax)
    check_duration(Tmin, 'trapezoid_batch')
    return TrapezoidBatch(q0, v0, qf, T, vc, t1, t3, a1, a3, t0, amax)


def trapezoid_min_times(q0, qf, vmax, amax, v0=0.0):
    """Per-joint shortest durations (s) from (q0, v0) to qf at rest under vmax/amax.

    Rest to rest this is |dq|/vmax + vmax/amax when the joint reaches vmax
    (|dq| >= vmax^2/amax), otherwise the triangle's 2 sqrt(|dq|/amax).
    """
    q0, qf = points(q0, qf)
    n = q0.size
    v0 = as_vector(v0, n, 'v0')
    return _min_times(qf - q0, v0, as_limit(vmax, n, 'vmax'), as_limit(amax, n, 'amax'))[0]


def trapezoid_from_state(q0, v0, qf, vmax, amax, t0=0.0, joint_names=None, min_duration=0.0):
    """Time-optimal synchronized trapezoid from (q0, v0) to qf at rest, starting at t0.

    The duration is the slowest joint's minimum time (at least ``min_duration``); within the
    limits by construction (a start velocity over vmax is first brought down to vmax at amax).
    Inputs are trusted (n-vectors, positive limits): this is the planner's hot path; the public
    entry points validate. Returns a piecewise-quadratic Trajectory on [t0, t0 + T].
    """
    q0, v0, qf = (np.asarray(a, dtype=float) for a in (q0, v0, qf))
    vmax, amax = np.asarray(vmax, dtype=float), np.asarray(amax, dtype=float)
    T, _, vc, t1, t3, a1, a3 = _profiles(qf - q0, v0, vmax, amax, min_duration=min_duration)
    T = float(T)
    return Trajectory(_ppoly(float(t0), T, q0, v0, qf, vc, t1, t3, amax), joint_names)


def trapezoidal(q0, qf, vmax, amax, t0=0.0, tf=None, joint_names=None):
    """Time-optimal synchronized trapezoidal velocity profile (LSPB), rest to rest.

    Each joint's minimum time is |dq|/vmax + vmax/amax (triangular 2 sqrt(|dq|/amax) when it
    cannot reach vmax); the motion lasts T = max over joints, or ``tf - t0`` when a ``tf`` at
    least that late is requested. Every joint keeps its full acceleration amax and cruises at the
    lower speed v = 2d / (T + sqrt(T^2 - 4d/amax)), d = |dq|, so that it arrives exactly at T
    (stretched, never clipped). Within vmax/amax by construction.
    """
    q0, qf = points(q0, qf)
    n = q0.size
    vmax, amax = as_limit(vmax, n, 'vmax'), as_limit(amax, n, 'amax')
    t0 = as_time(t0, 't0')
    zero = np.zeros(n)
    D = qf - q0
    own = _min_times(D, zero, vmax, amax)
    Tmin = check_duration(own[0], 'trapezoidal')
    if tf is None:
        if Tmin == 0.0:
            raise PlanningError('trapezoidal: q0 equals qf; give tf for a motion that stays put')
        T = None
    else:
        t0, tf, T = duration(t0, tf, 'trapezoidal')
        if T < Tmin * (1.0 - 1e-12):
            raise InfeasibleError(f'trapezoidal: tf - t0 = {T:.12g} s is shorter than the '
                                  f'minimum {Tmin:.12g} s for these limits (tf >= '
                                  f'{t0 + Tmin:.12g})')
        T = np.array(max(T, Tmin))
    T, _, vc, t1, t3, a1, a3 = _profiles(D, zero, vmax, amax, T, own_times=own)
    return Trajectory(_ppoly(t0, float(T), q0, zero, qf, vc, t1, t3, amax), joint_names)


def lspb(q0, qf, t0=0.0, tf=None, V=None, vmax=None, amax=None, joint_names=None):
    """Linear segment with parabolic blends.

    With a cruise velocity ``V`` (scalar or per joint; a positive value is a speed in the
    direction of qf - q0, a negative one must point that way) and ``tf``: the lecture's LSPB with
    blend time tb = (q0 - qf + V T) / V, T = tf - t0, and blend acceleration V / tb. It needs
    |qf - q0| / T < |V| <= 2 |qf - q0| / T per joint (0 < tb <= T/2); otherwise
    :class:`InfeasibleError` gives that range for every joint. Joints with qf == q0 stay put.
    If limits are given too, the result must respect them.

    Without ``V``: :func:`trapezoidal` with ``vmax``/``amax`` (time-optimal, or to a given tf).
    """
    if V is None:
        if vmax is None or amax is None:
            raise PlanningError('lspb: give a cruise velocity V (with tf) or vmax and amax')
        return trapezoidal(q0, qf, vmax, amax, t0=t0, tf=tf, joint_names=joint_names)
    q0, qf = points(q0, qf)
    n = q0.size
    V = as_vector(V, n, 'V')
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    amax = None if amax is None else as_limit(amax, n, 'amax')
    if tf is None:
        raise PlanningError('lspb: a cruise velocity V needs tf')
    t0, tf, T = duration(t0, tf, 'lspb')
    dq = qf - q0
    moving = dq != 0
    wrong = moving & (V < 0) & (dq > 0)
    if wrong.any():
        j = int(np.argmax(wrong))
        raise InfeasibleError(f'lspb: V[{j}] = {V[j]:g} points away from qf - q0 = {dq[j]:g}')
    d = np.abs(dq)
    speed = np.abs(V)
    lo, hi = d / T, 2.0 * d / T
    with np.errstate(divide='ignore', invalid='ignore'):
        tb = np.where(moving, T - d / np.where(speed > 0, speed, 1.0), 0.0)
    ok = ~moving | ((speed > lo) & (speed <= hi * (1.0 + 1e-12)))
    if not ok.all():
        names = joint_names or [f'joint{i + 1}' for i in range(n)]
        bad = ', '.join(f'{names[j]} |V| = {speed[j]:.6g}' for j in np.nonzero(~ok)[0])
        ranges = '; '.join(f'{names[j]}: ({lo[j]:.6g}, {hi[j]:.6g}]' if moving[j]
                           else f'{names[j]}: any (does not move)' for j in range(n))
        raise InfeasibleError(f'lspb: cruise velocity outside the feasible range '
                              f'|qf - q0|/T < |V| <= 2|qf - q0|/T (T = {T:g} s) for {bad}; '
                              f'feasible |V| per joint: {ranges}')
    tb = np.where(moving, np.minimum(tb, 0.5 * T), 0.0)
    sgn = np.sign(dq)
    vc = sgn * speed
    traj = Trajectory(_ppoly(t0, T, q0, np.zeros(n), qf, np.where(moving, vc, 0.0), tb, tb),
                      joint_names)
    if vmax is not None or amax is not None:
        rep = check_limits(traj, vmax, amax)
        if not rep.ok:
            raise InfeasibleError(f'lspb: the cruise velocity V and tf break the limits '
                                  f'({rep.worst})')
    return traj


# -- braking -----------------------------------------------------------------------------------

def brake_time(v0, amax):
    """Shortest synchronized stop (s): max_j |v0_j| / amax_j (the slowest joint's braking)."""
    return float(np.max(np.abs(v0) / amax, initial=0.0))


def brake(q0, v0, amax, t0=0.0, joint_names=None, min_duration=0.0):
    """Synchronized stop: every joint decelerates uniformly, all reach rest together at T.

    T = :func:`brake_time` (at least ``min_duration``), qdd_j = -v0_j / T: within amax, the
    direction of motion is kept and the arm stops on the straight joint-space line it was on.
    """
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    T = max(brake_time(v0, np.asarray(amax, dtype=float)), min_duration)
    acc = -v0 / T
    return Trajectory.from_power_coeffs([t0, t0 + T], np.stack([q0, v0, 0.5 * acc]), joint_names)
