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

import functools
import math

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector, check_limits
from ..timing import check_duration
from ..trajectory import Trajectory
from .common import duration, points, rest_duration

__all__ = ['TrapezoidBatch', 'trapezoid_batch', 'trapezoid_min_times', 'trapezoid_from_state',
           'trapezoidal', 'lspb', 'brake', 'brake_time']


# -- the per-joint closed forms (arrays of any common shape) -----------------------------------

_TINY = 1e-300      # guards divisions whose numerator is then zero too (no motion, no phase)
# constants as 0-d arrays: a ufunc converts a Python float operand on every call
_ZERO, _HALF, _ONE, _TWO, _FOUR, _TINY_A = (np.array(v) for v in (0.0, 0.5, 1.0, 2.0, 4.0, _TINY))


def _any(mask):
    """mask.any(), without the cost of a reduction for a few joints."""
    return True in mask.tolist() if mask.ndim == 1 else bool(mask.any())


def _min_times(D, v0, vmax, amax, inv=None):
    """Shortest time Tj to move D from velocity v0 and stop, per joint, and the mirrored frame.

    The joint moves in direction s = sign(D - d_stop) after a possible stop, d_stop =
    v0 |v0| / (2 amax). Mirrored by s (Dm = s D >= the mirrored stopping distance, vm = s v0) it
    reaches vpeak = min(vmax, sqrt(amax Dm + vm^2 / 2)) >= vm when vm <= vmax, then cruises and
    stops. Returns (Tj, frame) with frame = (s, Dm, vm, vm^2/2, 1/amax, vpeak, amax Dm + vm^2/2)
    for :func:`_cruise` (``inv``: (1/amax, 1/(2 amax) or None) when the caller has them). ``v0``
    None is rest: the terms in v0 vanish exactly (vm, vm^2/2 are None), the results are bit for
    bit those of v0 = 0. In-place ufuncs on the arrays just made: a 6-joint plan costs the calls.
    """
    ia, hia = (_ONE / amax, None) if inv is None else inv
    if v0 is None:
        s = np.copysign(_ONE, D)
        Dm = s * D
        vm = hv2 = None
        c = amax * Dm                    # >= 0
        vpeak = np.sqrt(c)
        np.minimum(vmax, vpeak, out=vpeak)
        t1 = t3 = vpeak * ia
        t2 = vpeak * t3                  # ((vm + vpeak) t1 + vpeak t3) / 2 at vm = 0
        t2 += t2
        t2 *= _HALF
    else:
        w = (_HALF * ia if hia is None else hia) * v0
        w *= np.abs(v0)
        s = D - w
        np.copysign(_ONE, s, out=s)
        Dm = s * D
        vm = s * v0
        hv2 = _HALF * vm
        hv2 *= vm
        c = amax * Dm
        c += hv2
        vpeak = np.maximum(c, _ZERO)
        np.sqrt(vpeak, out=vpeak)
        np.minimum(vmax, vpeak, out=vpeak)
        t1 = vpeak - vm
        np.abs(t1, out=t1)
        t1 *= ia
        t3 = vpeak * ia
        t2 = vm + vpeak
        t2 *= t1
        t2 += vpeak * t3
        t2 *= _HALF
    np.subtract(Dm, t2, out=t2)          # t2 = max(Dm - ((vm + vpeak) t1 + vpeak t3)/2, 0)/vpeak
    np.maximum(t2, _ZERO, out=t2)
    t2 /= np.maximum(vpeak, _TINY_A)
    Tj = t1 + t2
    Tj += t3
    return Tj, (s, Dm, vm, hv2, ia, vpeak, c)


def _cruise(T, frame, vmax, amax, own_time=None):
    """Cruise velocity vc (mirrored: >= 0) and phase lengths t1, t3 that cover D in exactly T.

    In the mirrored frame vc >= 0 and the displacement of accelerate (vm -> vc) / cruise /
    decelerate (vc -> 0) is linear in vc for 0 <= vc <= vm (Dm = vc (T - vm/a) + vm^2/(2a)) and
    quadratic above (vc^2 - (aT + vm) vc + vm^2/2 + a Dm = 0, smaller root in the
    cancellation-free form 2c / (b + sqrt(b^2 - 4c))). vc is kept within [0, min(vmax,
    (vm + aT)/2)]: near the double root rounding could otherwise put it a few parts in 1e9 over
    vmax, where the displacement is flat (the cruise lasts ~0 s). The joints of ``own_time`` (a
    mask: those that set T) keep their own profile's vpeak, and so its t1 and t3: at T = Tj the
    quadratic has a double root, whose square root would cost half the digits of vc. At rest
    (vm None) t1 is t3.
    """
    s, Dm, vm, hv2, ia, vpeak, c = frame
    b = amax * T if vm is None else amax * T + vm
    vc = b * b - _FOUR * c                       # vc = 2c / max(b + sqrt(max(b^2 - 4c, 0)))
    np.maximum(vc, _ZERO, out=vc)
    np.sqrt(vc, out=vc)
    vc += b
    np.maximum(vc, _TINY_A, out=vc)
    np.divide(_TWO * c, vc, out=vc)
    if vm is not None:                               # (at rest c >= 0: so is vc)
        stop = hv2 * ia
        linear = Dm < vm * T - stop                  # only when vm > 0: below cruising at vm
        if _any(linear):
            np.divide(Dm - stop, np.maximum(T - vm * ia, _TINY_A), out=vc, where=linear)
        np.maximum(vc, _ZERO, out=vc)
    np.minimum(vc, np.minimum(vmax, _HALF * b), out=vc)
    if own_time is not None:
        np.copyto(vc, vpeak, where=own_time)
    t3 = vc * ia
    if vm is None:
        return vc, t3, t3
    t1 = vc - vm
    np.abs(t1, out=t1)
    t1 *= ia
    return vc, t1, t3


def _phases(D, v0, vmax, amax, T=None, min_duration=0.0, own=None):
    """Synchronized phases of moves D ((n,) or (N, n)) from v0 (None: rest): T, Tmin, vc, s, t1,
    t3, with vc mirrored (>= 0; the signed cruise velocity is s vc).

    T (scalar or (N,)) is the slowest joint's minimum time (at least ``min_duration``) unless
    given; ``own``: the :func:`_min_times` result when the caller has it already.
    """
    Tj, frame = _min_times(D, v0, vmax, amax) if own is None else own
    if Tj.ndim == 1:
        vals = Tj.tolist()
        Tmin = max(vals) if vals else 0.0
        if T is None:                                   # max(Tmin, min_duration), NaN kept
            T = min_duration if min_duration > Tmin else Tmin
        Tc = np.array(T)                                # 0-d: cheaper ufunc operand
        own_time = Tj == Tc if T == Tmin else None      # T > Tmin: no joint sets it
    else:
        Tmin = Tj.max(axis=-1, initial=0.0)
        if T is None:
            T = np.maximum(Tmin, min_duration)
        Tc = T[:, None]
        own_time = Tj == Tc
        if not own_time.any():
            own_time = None
    vc, t1, t3 = _cruise(Tc, frame, vmax, amax, own_time)     # a joint that sets T: its own
    return T, Tmin, vc, frame[0], t1, t3


def _ppoly(t0, T, q0, v0, qf, vc, t1, t3, amax):
    """Exact piecewise-quadratic PPoly of one synchronized move (vectors of n joints).

    Each joint has three pieces: accelerate from (q0, v0) on [t0, b1], cruise at vc, decelerate
    to (qf, 0) on [b2, tf], written from qf backwards so that it ends at qf with zero velocity to
    the last bit. The switch times are rounded outwards (the represented first and last phases
    are at least as long as the exact ones) and the accelerations follow from the represented
    lengths, so |qdd| <= amax and qd is continuous. Breakpoints: the union of all switch times
    (only exact duplicates dropped: no phase is merged away).
    """
    xe = t0 + T
    b1 = t0 + t1
    if t0 != 0.0:
        b1 = np.where(b1 - t0 < t1, np.nextafter(b1, np.inf), b1)
    b1 = np.minimum(b1, xe)                          # so that x[-1] is tf = t0 + T
    b2 = xe - t3
    b2 = np.maximum(np.where(xe - b2 < t3, np.nextafter(b2, -np.inf), b2), b1)
    h1 = b1 - t0
    a1 = np.minimum(np.maximum((vc - v0) / np.maximum(h1, _TINY), -amax), amax)
    a3 = np.minimum(np.maximum(-vc / np.maximum(xe - b2, _TINY), -amax), amax)
    q1 = q0 + (v0 + 0.5 * a1 * h1) * h1
    x = np.concatenate(((t0, xe), b1, b2))
    x.sort()
    keep = np.empty(x.size, dtype=bool)
    keep[0] = True
    np.greater(x[1:], x[:-1], out=keep[1:])
    x = x[keep]
    xk = x[:-1, None]
    # piece of every joint on every segment: 0 accelerate, 1 cruise, 2 decelerate; each piece is
    # the Taylor expansion about its reference time (t0, b1, tf) of (position, velocity, accel)
    n = q0.size
    z = np.zeros(n)
    table = np.array([a1, z, a3, v0, vc, z, q0, q1, qf, z + t0, b1, z + xe]).reshape(4, 3, n)
    A, V, Q, R = table[:, (xk >= b1) + (xk >= b2).view(np.int8), np.arange(n)]
    d = xk - R
    c = np.empty((3,) + d.shape)
    np.multiply(0.5, A, out=c[0])
    np.add(V, A * d, out=c[1])
    np.add(Q, (V + c[0] * d) * d, out=c[2])
    return PPoly.construct_fast(c, x)


def _signed_ppoly(t0, T, q0, v0, qf, vc, s, t1, t3, amax):
    """:func:`_ppoly` from the mirrored cruise velocity vc and the directions s."""
    return _ppoly(t0, T, q0, v0, qf, s * vc, t1, t3, amax)


def _trajectory(t0, T, q0, v0, qf, vc, s, t1, t3, amax, joint_names):
    """The Trajectory of one synchronized move on [t0, t0 + T] (vc mirrored, s its directions);
    its PPoly (:func:`_ppoly`) is built when first used (so q0, v0, qf and amax must be arrays
    the caller will not change: copies). Phases that are not all finite (trusted inputs that
    were not) build it at once, so that the breakpoints' check refuses it here as it always
    did."""
    args = (t0, T, q0, v0, qf, vc, s, t1, t3, amax)
    if math.isfinite(t1.dot(t3)):       # inf or NaN anywhere makes the sum inf or NaN
        return Trajectory.deferred(functools.partial(_signed_ppoly, *args), t0, t0 + T,
                                   q0.size, joint_names)
    return Trajectory(_signed_ppoly(*args), joint_names)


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
    """Positive finite limits that broadcast to ``shape`` (kept unbroadcast: cheaper ufuncs)."""
    arr = np.asarray(value, dtype=float)
    full = np.broadcast_to(arr, shape)
    ok = np.isfinite(full) & (full > 0)
    if not ok.all():
        i, j = np.argwhere(~ok)[0]
        raise LimitError(f'{name}: limits must be positive and finite, got {full[i, j]} '
                         f'(plan {i}, joint {j})')
    return arr


@functools.lru_cache(maxsize=32)
def _cached_limits(vraw, araw):
    """Validated read-only (vmax, amax, 1/amax) from their bytes (see :func:`_robot_limits`)."""
    n = len(vraw) // 8
    vmax = as_limit(np.frombuffer(vraw), n, 'vmax')
    return (vmax,) + _cached_amax(araw)[:2]


@functools.lru_cache(maxsize=32)
def _cached_amax(araw):
    """Read-only (amax, 1/amax, 1/(2 amax)) from amax's bytes, validated: a robot's constants."""
    amax = as_limit(np.frombuffer(araw), len(araw) // 8, 'amax')
    ia = _ONE / amax
    hia = _HALF * ia
    ia.flags.writeable = hia.flags.writeable = False
    return amax, ia, hia


def _amax_constants(amax):
    """(amax, 1/amax, 1/(2 amax)) that nothing can change afterwards, not validated (the
    from-state path trusts its inputs): (n,) float arrays of valid limits are kept by value
    (read-only, :func:`_cached_amax`), anything else is copied and computed per call."""
    if type(amax) is np.ndarray and amax.dtype == np.float64 and amax.ndim == 1:
        try:
            return _cached_amax(amax.tobytes())
        except LimitError:
            pass
    amax = np.array(amax, dtype=float)
    ia = _ONE / amax
    return amax, ia, _HALF * ia


def _robot_limits(vmax, amax, n):
    """(vmax, amax, 1/amax): validated (n,) limits that nothing can change afterwards.

    A robot plans with the same limits every time: (n,) float arrays are validated once and
    kept by value (read-only, so a plan may keep them without a copy); other values (numbers,
    lists) are validated and copied on every call.
    """
    if (type(vmax) is np.ndarray and type(amax) is np.ndarray and vmax.shape == amax.shape == (n,)
            and vmax.dtype == amax.dtype == np.float64):
        return _cached_limits(vmax.tobytes(), amax.tobytes())
    vmax, amax = as_limit(vmax, n, 'vmax').copy(), as_limit(amax, n, 'amax').copy()
    return vmax, amax, _ONE / amax


def trapezoid_batch(q0, qf, vmax, amax, v0=None, t0=0.0):
    """Plan N time-optimal synchronized trapezoids at once (no loop over N).

    q0, qf (and v0, default rest): (N, n); vmax, amax: (n,) or (N, n) positive limits. Each plan
    lasts its slowest joint's minimum time; the other joints keep amax and cruise slower so that
    they finish together. Returns a :class:`TrapezoidBatch`.
    """
    q0 = np.asarray(q0, dtype=float)
    qf = np.asarray(qf, dtype=float)
    rest = v0 is None
    v0 = np.zeros_like(q0) if rest else np.asarray(v0, dtype=float)
    if q0.ndim != 2 or q0.shape != qf.shape or v0.shape != q0.shape:
        raise PlanningError(f'q0, qf, v0: expected (N, n) arrays of one shape, got {q0.shape}, '
                            f'{qf.shape} and {v0.shape}')
    fin = np.isfinite(q0) & np.isfinite(qf) & np.isfinite(v0)
    if not fin.all():
        i, j = np.argwhere(~fin)[0]
        raise PlanningError(f'plan {i}, joint {j}: q0/qf/v0 must be finite')
    vmax = _batch_limits(vmax, q0.shape, 'vmax')
    amax = _batch_limits(amax, q0.shape, 'amax')
    T, Tmin, vc, s, t1, t3 = _phases(qf - q0, None if rest else v0, vmax, amax)
    vc *= s
    check_duration(Tmin, 'trapezoid_batch')
    if t1 is t3:
        t1 = t3.copy()
    a1 = np.copysign(amax, vc - v0) * (t1 > 0.0)
    a3 = np.copysign(amax, -vc) * (t3 > 0.0)
    return TrapezoidBatch(q0, v0, qf, T, vc, t1, t3, a1, a3, t0,
                          np.broadcast_to(amax, q0.shape))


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
    q0, v0 = np.array(q0, dtype=float), np.array(v0, dtype=float)         # copies: see _trajectory
    qf = np.array(qf, dtype=float)
    amax, ia, hia = _amax_constants(amax)
    vmax = np.asarray(vmax, dtype=float)
    own = _min_times(qf - q0, v0, vmax, amax, (ia, hia))
    T, _, vc, s, t1, t3 = _phases(None, v0, vmax, amax, min_duration=min_duration, own=own)
    if not T > 0:
        raise PlanningError('trapezoid_from_state: q0 equals qf at rest, there is no motion '
                            '(give min_duration > 0 to hold the position that long)')
    return _trajectory(float(t0), T, q0, v0, qf, vc, s, t1, t3, amax, joint_names)


def trapezoidal(q0, qf, vmax, amax, t0=0.0, tf=None, joint_names=None):
    """Time-optimal synchronized trapezoidal velocity profile (LSPB), rest to rest.

    Each joint's minimum time is |dq|/vmax + vmax/amax (triangular 2 sqrt(|dq|/amax) when it
    cannot reach vmax); the motion lasts T = max over joints, or ``tf - t0`` when a ``tf`` at
    least that late is requested. Every joint keeps its full acceleration amax and cruises at the
    lower speed v = 2d / (T + sqrt(T^2 - 4d/amax)), d = |dq|, so that it arrives exactly at T
    (stretched, never clipped). Within vmax/amax by construction: ``traj.within_limits``.
    """
    q0, qf = points(q0, qf)
    n = q0.size
    vmax, amax, ia = _robot_limits(vmax, amax, n)
    D = qf - q0
    own = _min_times(D, None, vmax, amax, (ia, None))
    t0, T = rest_duration(t0, tf, check_duration(own[0], 'trapezoidal'), 'trapezoidal')
    T, _, vc, s, t1, t3 = _phases(D, None, vmax, amax, T, own=own)
    traj = _trajectory(t0, T, q0.copy(), np.zeros(n), qf.copy(), vc, s, t1, t3, amax,
                       joint_names)
    traj.within_limits = (vmax, amax)
    return traj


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
    traj = Trajectory(_ppoly(t0, T, q0, np.zeros(n), qf, np.where(moving, vc, 0.0), tb, tb,
                             np.inf),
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
