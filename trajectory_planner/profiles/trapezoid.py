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
from typing import NamedTuple

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector, check_limits
from ..timing import check_duration
from ..trajectory import Trajectory
from .common import duration, points, rest_duration

__all__ = ['TrapezoidBatch', 'trapezoid_batch', 'trapezoid_min_times', 'trapezoid_from_state',
           'trapezoidal', 'lspb', 'brake', 'brake_time']


# -- the per-joint closed forms, written once for floats and for arrays -------------------------
#
# One plan has a few joints: numpy costs about a microsecond per call whatever the size, and a
# plan is ~50 such calls, so one plan runs the closed forms on the floats of each joint. Batches
# (N plans) run the same functions on arrays. The two agree bit for bit: the same operations in
# the same order, through the element-wise functions of `_FLOATS` or `_ARRAYS`.

_TINY = 1e-300      # guards divisions whose numerator is then zero too (no motion, no phase)


class _Elementwise(NamedTuple):
    copysign: object
    sqrt: object
    maximum: object
    minimum: object
    where: object


# on floats: conditional expressions (the builtins max and min take ~4 times as long); a NaN in
# the first argument is kept, as numpy keeps it (the closed forms pass the computed value first)
_FLOATS = _Elementwise(math.copysign, math.sqrt, lambda x, y: y if y > x else x,
                       lambda x, y: y if y < x else x, lambda c, a, b: a if c else b)
_ARRAYS = _Elementwise(np.copysign, np.sqrt, np.maximum, np.minimum, np.where)


def _min_time(D, v0, vmax, amax, ia, hia, f):
    """Shortest time Tj to move D from velocity v0 and stop, and the mirrored frame.

    The joint moves in direction s = sign(D - d_stop) after a possible stop, d_stop =
    v0 |v0| / (2 amax). Mirrored by s (Dm = s D >= the mirrored stopping distance, vm = s v0) it
    reaches vpeak = min(vmax, sqrt(amax Dm + vm^2 / 2)) >= vm when vm <= vmax, then cruises and
    stops. ``ia``, ``hia``: 1/amax, 1/(2 amax). Returns (Tj, frame), frame = (s, Dm, vm, vm^2/2,
    1/amax, vpeak, amax Dm + vm^2/2, t1, t3) for :func:`_cruise` (t1, t3: the accelerating and
    stopping phases of this profile). Element-wise (``f``: `_FLOATS` or `_ARRAYS`). ``v0`` None
    is rest: the terms in v0 are left out, the results are bit for bit those of v0 = 0 (vm and
    vm^2/2 are None).
    """
    copysign, sqrt, maximum, minimum, _ = f
    if v0 is None:
        s = copysign(1.0, D)
        Dm = s * D
        vm = hv2 = None
        c = amax * Dm                                   # >= 0
        vpeak = minimum(sqrt(c), vmax)
        t1 = t3 = vpeak * ia
        t2 = Dm - vpeak * t3                            # the general form's terms at vm = 0
    else:
        s = copysign(1.0, D - hia * v0 * abs(v0))
        Dm = s * D
        vm = s * v0
        hv2 = 0.5 * vm * vm
        c = amax * Dm + hv2
        vpeak = minimum(sqrt(maximum(c, 0.0)), vmax)
        t1 = abs(vpeak - vm) * ia
        t3 = vpeak * ia
        # the cruise: what is left of Dm after accelerating (vm -> vpeak) and stopping
        t2 = Dm - 0.5 * ((vm + vpeak) * t1 + vpeak * t3)
    t2 = maximum(t2, 0.0) / maximum(vpeak, _TINY)
    return t1 + t2 + t3, (s, Dm, vm, hv2, ia, vpeak, c, t1, t3)


def _cruise(T, frame, vmax, amax, own, f):
    """Cruise velocity vc (mirrored: >= 0) and phase lengths t1, t3 that cover D in exactly T.

    In the mirrored frame vc >= 0 and the displacement of accelerate (vm -> vc) / cruise /
    decelerate (vc -> 0) is linear in vc for 0 <= vc <= vm (Dm = vc (T - vm/a) + vm^2/(2a)) and
    quadratic above (vc^2 - (aT + vm) vc + vm^2/2 + a Dm = 0, smaller root in the
    cancellation-free form 2c / (b + sqrt(b^2 - 4c))). vc is kept within [0, min(vmax,
    (vm + aT)/2)]: near the double root rounding could otherwise put it a few parts in 1e9 over
    vmax, where the displacement is flat (the cruise lasts ~0 s). A joint that sets T (``own``
    true) keeps its own profile's vpeak, and so its t1 and t3: at T = Tj the quadratic has a
    double root, whose square root would cost half the digits of vc.
    """
    s, Dm, vm, hv2, ia, vpeak, c, _, _ = frame
    _, sqrt, maximum, minimum, where = f
    b = amax * T if vm is None else amax * T + vm
    vc = 2.0 * c / maximum(b + sqrt(maximum(b * b - 4.0 * c, 0.0)), _TINY)
    if vm is not None:                                  # (at rest c >= 0: so is vc)
        stop = hv2 * ia
        # below cruising at vm (only when vm > 0): the linear case
        vc = maximum(where(Dm < vm * T - stop, (Dm - stop) / maximum(T - vm * ia, _TINY), vc),
                     0.0)
    vc = where(own, vpeak, minimum(minimum(vc, vmax), 0.5 * b))
    t3 = vc * ia
    return vc, (t3 if vm is None else abs(vc - vm) * ia), t3


def _joint_min_times(D, v0, lim):
    """:func:`_min_time` of each joint of one move: [(Tj, frame)] (D and v0 lists of floats, v0
    None for rest; ``lim`` a :class:`_Limits`)."""
    if v0 is None:
        return [_min_time(d, None, v, a, ia, None, _FLOATS)
                for d, v, a, ia in zip(D, lim.v, lim.a, lim.ia)]
    return [_min_time(*args, _FLOATS) for args in zip(D, v0, lim.v, lim.a, lim.ia, lim.hia)]


def _slowest(own):
    """The largest minimum time of :func:`_joint_min_times` (0.0 for no joint), NaN if any is."""
    Tj = [o[0] for o in own]
    if math.isnan(sum(Tj)):                         # max() may pass over a NaN, sum() not
        return math.nan
    return max(Tj, default=0.0)


def _joint_phases(T, own, lim):
    """Lists (vc mirrored >= 0, s, t1, t3) of one move's joints finishing together at T. A joint
    whose minimum time is T keeps its own profile (:func:`_cruise`: vpeak, t1, t3 as they are)."""
    phases = [_cruise(T, frame, v, a, False, _FLOATS) if tj != T else
              (frame[5], frame[7], frame[8]) for (tj, frame), v, a in zip(own, lim.v, lim.a)]
    if not phases:
        return [], [], [], []
    vc, t1, t3 = (list(p) for p in zip(*phases))
    return vc, [frame[0] for _, frame in own], t1, t3


_BLOCK = 8192       # elements per block of a batch (64 KiB arrays: its temporaries stay in cache)


def _batch_phases(D, v0, vmax, amax):
    """The phases of N moves at once ((N, n) arrays, v0 None for rest; limits (n,) or (N, n)):
    T (N,), the slowest joint's minimum time of each move, and (N, n) arrays vc (mirrored), s,
    t1, t3. Computed in blocks of plans: a temporary of the whole batch would be a fresh
    allocation, and a pass over memory, for each of the ~50 operations."""
    N, n = D.shape
    vmax, amax = np.broadcast_to(vmax, D.shape), np.broadcast_to(amax, D.shape)
    ia = 1.0 / amax
    hia = None if v0 is None else 0.5 * ia
    T = np.empty(N)
    vc, s, t1, t3 = (np.empty(D.shape) for _ in range(4))
    step = max(1, _BLOCK // max(n, 1))
    for i in range(0, N, step):
        b = slice(i, i + step)
        Tj, frame = _min_time(D[b], None if v0 is None else v0[b], vmax[b], amax[b], ia[b],
                              None if hia is None else hia[b], _ARRAYS)
        T[b] = Tj.max(axis=-1, initial=0.0)
        Tb = T[b, None]
        vc[b], t1[b], t3[b] = _cruise(Tb, frame, vmax[b], amax[b], Tj == Tb, _ARRAYS)
        s[b] = frame[0]
    return T, vc, s, t1, t3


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
    """:func:`_ppoly` from the mirrored cruise velocities vc and the directions s (lists or
    arrays)."""
    return _ppoly(t0, T, q0, v0, qf, np.multiply(s, vc), np.asarray(t1), np.asarray(t3), amax)


def _trajectory(t0, T, q0, v0, qf, vc, s, t1, t3, amax, joint_names):
    """The Trajectory of one synchronized move on [t0, t0 + T] (vc mirrored, s its directions:
    lists of the joints' floats); its PPoly (:func:`_ppoly`) is built when first used (so q0,
    v0, qf and amax must be arrays the caller will not change: copies). Phases that are not all
    finite (trusted inputs that were not) build it at once, so that the breakpoints' check
    refuses it here as it always did."""
    args = (t0, T, q0, v0, qf, vc, s, t1, t3, amax)
    if math.isfinite(sum(t1) + sum(t3)):     # inf or NaN anywhere makes the sum inf or NaN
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


class _Limits(NamedTuple):
    """One move's limits: read-only (n,) arrays ``vmax``, ``amax`` and the lists of floats the
    closed forms run on (``v``, ``a``, ``ia`` = 1/amax, ``hia`` = 1/(2 amax))."""
    vmax: np.ndarray
    amax: np.ndarray
    v: list
    a: list
    ia: list
    hia: list


def _make_limits(vmax, amax):
    """:class:`_Limits` of (n,) float arrays the caller gives away (made read-only)."""
    vmax.flags.writeable = amax.flags.writeable = False
    ia = (1.0 / amax).tolist()
    return _Limits(vmax, amax, vmax.tolist(), amax.tolist(), ia, [0.5 * x for x in ia])


@functools.lru_cache(maxsize=32)
def _cached_limits(vraw, araw):
    """Validated :class:`_Limits` from the bytes of (n,) float arrays: a robot's constants."""
    n = len(vraw) // 8
    return _make_limits(as_limit(np.frombuffer(vraw), n, 'vmax').copy(),
                        as_limit(np.frombuffer(araw), n, 'amax').copy())


def _limits(vmax, amax, n, validate=True):
    """:class:`_Limits` of n joints that nothing can change afterwards.

    A robot plans with the same limits every time: (n,) float arrays of valid limits are
    validated once and kept by value. Other values (numbers, lists) are validated and copied on
    every call; with ``validate`` false (the from-state path trusts its inputs) invalid ones are
    taken as they are.
    """
    if (type(vmax) is np.ndarray and type(amax) is np.ndarray and vmax.shape == amax.shape == (n,)
            and vmax.dtype == amax.dtype == np.float64):
        try:
            return _cached_limits(vmax.tobytes(), amax.tobytes())
        except LimitError:
            if validate:
                raise
    if validate:
        return _make_limits(as_limit(vmax, n, 'vmax').copy(), as_limit(amax, n, 'amax').copy())
    return _make_limits(*(np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()
                          for x in (vmax, amax)))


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
    T, vc, s, t1, t3 = _batch_phases(qf - q0, None if rest else v0, vmax, amax)
    vc *= s
    check_duration(T, 'trapezoid_batch')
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
    lim = _limits(vmax, amax, n)
    own = _joint_min_times((qf - q0).tolist(), as_vector(v0, n, 'v0').tolist(), lim)
    return np.array([tj for tj, _ in own])


def trapezoid_from_state(q0, v0, qf, vmax, amax, t0=0.0, joint_names=None, min_duration=0.0):
    """Time-optimal synchronized trapezoid from (q0, v0) to qf at rest, starting at t0.

    The duration is the slowest joint's minimum time (at least ``min_duration``); within the
    limits by construction (a start velocity over vmax is first brought down to vmax at amax).
    Inputs are trusted (n-vectors, positive limits): this is the planner's hot path; the public
    entry points validate. Returns a piecewise-quadratic Trajectory on [t0, t0 + T].
    """
    q0, v0 = np.array(q0, dtype=float), np.array(v0, dtype=float)         # copies: see _trajectory
    qf = np.array(qf, dtype=float)
    lim = _limits(vmax, amax, q0.size, validate=False)
    own = _joint_min_times((qf - q0).tolist(), v0.tolist(), lim)
    T = _slowest(own)
    if min_duration > T:                            # max(T, min_duration), NaN kept
        T = min_duration
    if not T > 0:
        raise PlanningError('trapezoid_from_state: q0 equals qf at rest, there is no motion '
                            '(give min_duration > 0 to hold the position that long)')
    return _trajectory(float(t0), T, q0, v0, qf, *_joint_phases(T, own, lim), lim.amax,
                       joint_names)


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
    lim = _limits(vmax, amax, n)
    own = _joint_min_times((qf - q0).tolist(), None, lim)
    Tmin = check_duration(_slowest(own), 'trapezoidal')
    t0, T = rest_duration(t0, tf, Tmin, 'trapezoidal')
    T = Tmin if T is None else T
    traj = _trajectory(t0, T, q0.copy(), np.zeros(n), qf.copy(), *_joint_phases(T, own, lim),
                       lim.amax, joint_names)
    traj.within_limits = (lim.vmax, lim.amax)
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
