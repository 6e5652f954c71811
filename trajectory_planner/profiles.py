"""Point-to-point time laws of the lecture, for all joints at once.

Every function takes the start and goal configurations ``q0``/``qf`` (n joints; a scalar is one
joint), a start time ``t0`` (any value, not only 0) and either a final time ``tf`` or per-joint
limits ``vmax``/``amax`` (scalar or n values) from which the shortest synchronized duration is
chosen. They return a :class:`~trajectory_planner.trajectory.Trajectory`; polynomial laws are
scipy ``PPoly`` curves in local time (t - t_segment_start), so that
:func:`~trajectory_planner.timing.peak_abs` is exact and a large t0 costs no accuracy.

Whenever limits are given, the returned trajectory passes
:func:`~trajectory_planner.timing.check_limits`: durations computed from the limits are verified on
the built trajectory and stretched by a few ulps if rounding put a peak over (time-optimal
results), and a requested tf that the limits do not allow is refused with the minimum tf.
"""

import numpy as np
from scipy.interpolate import PPoly

from . import timing
from .errors import InfeasibleError, PlanningError
from .trajectory import CosineCurve, Trajectory, concatenate

__all__ = ['cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'guarded',
           'trapezoid_from_params']


# -- input checks ---------------------------------------------------------------------------

def _vec(value, n, name):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise PlanningError(f'{name}: expected {n} values, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        j = int(np.argmax(~np.isfinite(arr)))
        raise PlanningError(f'{name}[{j}]: must be finite, got {arr[j]}')
    return arr


def _points(q0, qf):
    q0 = np.atleast_1d(np.asarray(q0, dtype=float))
    if q0.ndim != 1 or q0.size == 0:
        raise PlanningError(f'q0: expected a vector of joint positions, got shape {q0.shape}')
    return _vec(q0, q0.size, 'q0'), _vec(qf, q0.size, 'qf')


def _time(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlanningError(f'{name}: expected a number of seconds, got {value!r}') from None
    if not np.isfinite(value):
        raise PlanningError(f'{name}: must be finite, got {value}')
    return value


def _duration(t0, tf, what, degree=2):
    t0 = _time(t0, 't0')
    tf = _time(tf, 'tf')
    if not tf > t0:
        raise PlanningError(f'{what}: tf ({tf:g}) must be greater than t0 ({t0:g})')
    T = tf - t0
    # the coefficients carry 1/T**degree: refuse durations for which that over- or underflows
    if not (np.isfinite(T) and abs(degree * np.log10(T)) < 300):
        raise PlanningError(f'{what}: tf - t0 = {T:.3g} s is too long (or too short) to represent '
                            f'the polynomial coefficients')
    return t0, tf, T


def _limits(vmax, amax, n, required=False, what=''):
    if required and (vmax is None or amax is None):
        raise PlanningError(f'{what}: needs both vmax and amax')
    v = None if vmax is None else timing.as_limit(vmax, n, 'vmax')
    a = None if amax is None else timing.as_limit(amax, n, 'amax')
    return v, a


def _verify(traj, vmax, amax, what, hint=''):
    """Refuse a trajectory with a requested tf that breaks the given limits."""
    if vmax is None and amax is None:
        return traj
    rep = timing.check_limits(traj, vmax, amax)
    if not rep.ok:
        raise InfeasibleError(f'{what}: tf={traj.tf:g} is too short for the limits '
                              f'({rep.worst}){hint}')
    return traj


def _rest_to_rest_tf(q0, qf, t0, vmax, amax, profile):
    T = timing.check_duration(timing.min_times_rest_to_rest(q0, qf, vmax, amax, profile),
                              profile)
    if T == 0.0:
        raise PlanningError(f'{profile}: q0 equals qf; give tf for a motion that stays put')
    return t0 + T


def _min_hint(q0, qf, t0, vmax, amax, profile, rest):
    if not rest or (vmax is None and amax is None):
        return ''
    T = float(np.max(timing.min_times_rest_to_rest(q0, qf, vmax, amax, profile)))
    return f'; the minimum is tf = t0 + {T:.12g}'


# -- polynomials ----------------------------------------------------------------------------

def _poly(t0, tf, coeffs, joint_names):
    """One-segment PPoly from ascending local coefficients (k+1, n)."""
    return Trajectory.from_power_coeffs([t0, tf], coeffs, joint_names)


def _end_time(kind, q0, qf, t0, tf, vmax, amax, rest, moving):
    """(tf, optimal) of a polynomial/sinusoidal law: the shortest rest-to-rest time for the
    limits given when ``tf`` is omitted, 1 s when neither tf nor a limit is given."""
    if tf is None and (vmax is not None or amax is not None):
        if not rest:
            raise PlanningError(f'{kind}: tf is needed when {moving} are not zero')
        return _rest_to_rest_tf(q0, qf, t0, vmax, amax, kind), True
    return (t0 + 1.0 if tf is None else tf), False


def _finish(traj, kind, q0, qf, t0, vmax, amax, optimal, rest):
    """A limit-timed law gets the final exact stretch; a given tf is checked (never clamped)."""
    if optimal:
        return timing.stretch_to_limits(traj, vmax, amax)
    return _verify(traj, vmax, amax, kind, _min_hint(q0, qf, t0, vmax, amax, kind, rest))


def cubic(q0, qf, t0=0.0, tf=None, v0=0.0, vf=0.0, vmax=None, amax=None, joint_names=None):
    """Cubic q(t) = a0 + a1 s + a2 s^2 + a3 s^3, s = t - t0, with q, qd given at t0 and tf.

    a0 = q0, a1 = v0, a2 = (3 dq - (2 v0 + vf) T) / T^2, a3 = (-2 dq + (v0 + vf) T) / T^3 with
    dq = qf - q0, T = tf - t0. With ``tf=None``: rest-to-rest (v0 = vf = 0) in the shortest
    synchronized time for ``vmax`` and/or ``amax`` (the lab's rule, :func:`timing.min_time_cubic`:
    max over joints of 3|dq|/(2 vmax) and sqrt(6|dq|/amax), each term only when its limit is
    given), or 1 s when no limits are given.
    """
    q0, qf = _points(q0, qf)
    n = q0.size
    v0, vf = _vec(v0, n, 'v0'), _vec(vf, n, 'vf')
    vmax, amax = _limits(vmax, amax, n)
    rest = not (v0.any() or vf.any())
    t0 = _time(t0, 't0')
    tf, optimal = _end_time('cubic', q0, qf, t0, tf, vmax, amax, rest, 'v0 or vf')
    t0, tf, T = _duration(t0, tf, 'cubic', 3)
    dq = qf - q0
    a2 = (3.0 * dq - (2.0 * v0 + vf) * T) / T ** 2
    a3 = (-2.0 * dq + (v0 + vf) * T) / T ** 3
    traj = _poly(t0, tf, np.stack([q0, v0, a2, a3]), joint_names)
    return _finish(traj, 'cubic', q0, qf, t0, vmax, amax, optimal, rest)


def quintic(q0, qf, t0=0.0, tf=None, v0=0.0, vf=0.0, a0=0.0, af=0.0, vmax=None, amax=None,
            joint_names=None):
    """Quintic with q, qd, qdd given at t0 and tf (the lecture's 6x6 system, in local time).

    With s = t - t0, T = tf - t0 and h = qf - q0:
    c0 = q0, c1 = v0, c2 = a0/2,
    c3 = (20 h - (8 vf + 12 v0) T - (3 a0 - af) T^2) / (2 T^3),
    c4 = (-30 h + (14 vf + 16 v0) T + (3 a0 - 2 af) T^2) / (2 T^4),
    c5 = (12 h - 6 (vf + v0) T + (af - a0) T^2) / (2 T^5).
    ``tf=None`` with limits (either or both): rest-to-rest in the shortest time for them (peaks
    15 h/(8T), 10 h/(sqrt3 T^2)); 1 s when no limits are given.
    """
    q0, qf = _points(q0, qf)
    n = q0.size
    v0, vf = _vec(v0, n, 'v0'), _vec(vf, n, 'vf')
    a0, af = _vec(a0, n, 'a0'), _vec(af, n, 'af')
    vmax, amax = _limits(vmax, amax, n)
    rest = not (v0.any() or vf.any() or a0.any() or af.any())
    t0 = _time(t0, 't0')
    tf, optimal = _end_time('quintic', q0, qf, t0, tf, vmax, amax, rest, 'v0, vf, a0 or af')
    t0, tf, T = _duration(t0, tf, 'quintic', 5)
    h = qf - q0
    c3 = (20 * h - (8 * vf + 12 * v0) * T - (3 * a0 - af) * T ** 2) / (2 * T ** 3)
    c4 = (-30 * h + (14 * vf + 16 * v0) * T + (3 * a0 - 2 * af) * T ** 2) / (2 * T ** 4)
    c5 = (12 * h - 6 * (vf + v0) * T + (af - a0) * T ** 2) / (2 * T ** 5)
    traj = _poly(t0, tf, np.stack([q0, v0, 0.5 * a0, c3, c4, c5]), joint_names)
    return _finish(traj, 'quintic', q0, qf, t0, vmax, amax, optimal, rest)


def sinusoidal(q0, qf, t0=0.0, tf=None, vmax=None, amax=None, joint_names=None):
    """The lecture's sinusoid q = q0 + (qf - q0)/2 (1 - cos(pi (t - t0)/T)), rest to rest.

    Peaks: |qd| = pi |dq| / (2T) at mid-time, |qdd| = pi^2 |dq| / (2 T^2) at the ends. ``tf=None``
    with limits (either or both) picks the shortest T for them (1 s without limits). Not a PPoly:
    peaks are checked by dense sampling, which hits the exact extrema (mid-time and the ends).
    """
    q0, qf = _points(q0, qf)
    vmax, amax = _limits(vmax, amax, q0.size)
    t0 = _time(t0, 't0')
    tf, optimal = _end_time('sinusoidal', q0, qf, t0, tf, vmax, amax, True, '')
    t0, tf, _ = _duration(t0, tf, 'sinusoidal')
    traj = Trajectory(CosineCurve(t0, tf, q0, qf), joint_names)
    return _finish(traj, 'sinusoidal', q0, qf, t0, vmax, amax, optimal, True)


# -- trapezoids (LSPB) -----------------------------------------------------------------------

def trapezoid_from_params(q0, qf, t0, T, t_accel, v, a, joint_names=None):
    """Build the rest-to-rest trapezoid (LSPB) of every joint as one exact PPoly.

    Joint j accelerates at ``a[j]`` for ``t_accel[j]`` s, cruises at ``v[j]`` (magnitudes; the
    direction is that of qf - q0) and decelerates symmetrically, all within [t0, t0 + T]. It needs
    v = a t_accel and |qf - q0| = v (T - t_accel); joints with qf == q0 stay put. The segments are
    the union of all joints' blend times; each joint's piece is chosen at the segment midpoint.
    """
    q0, qf = _points(q0, qf)
    ta = np.asarray(t_accel, dtype=float) * np.ones(q0.size)
    v = np.asarray(v, dtype=float) * np.ones(q0.size)
    a = np.asarray(a, dtype=float) * np.ones(q0.size)
    t0, T = float(t0), float(T)
    dq = qf - q0
    sgn = np.sign(dq)
    moving = dq != 0
    tf = t0 + T
    tol = 1e-12 * max(T, abs(t0), abs(tf), 1e-300)
    inner = np.sort(np.concatenate([t0 + ta[moving], tf - ta[moving]]))
    inner = inner[(inner > t0 + tol) & (inner < tf - tol)]
    if inner.size:
        inner = inner[np.concatenate([[True], np.diff(inner) > tol])]
    x = np.concatenate([[t0], inner, [tf]])
    tau_l = (x[:-1] - t0)[:, None]                        # (m, 1) local start of each segment
    tau_m = (0.5 * (x[:-1] + x[1:]) - t0)[:, None]
    acc = tau_m < ta
    dec = tau_m > T - ta
    r = T - tau_l
    c0 = np.where(acc, q0 + sgn * 0.5 * a * tau_l ** 2,
                  np.where(dec, qf - sgn * 0.5 * a * r ** 2, q0 + sgn * v * (tau_l - 0.5 * ta)))
    c1 = sgn * np.where(acc, a * tau_l, np.where(dec, a * r, v))
    c2 = sgn * np.where(acc, 0.5 * a, np.where(dec, -0.5 * a, 0.0))
    c0 = np.where(moving, c0, q0)
    c1 = np.where(moving, c1, 0.0)
    c2 = np.where(moving, c2, 0.0)
    return Trajectory(PPoly(np.stack([c2, c1, c0]), x), joint_names)


def trapezoidal(q0, qf, vmax, amax, t0=0.0, tf=None, joint_names=None):
    """Time-optimal synchronized trapezoidal velocity profile (LSPB) under per-joint limits.

    Each joint's minimum time is |dq|/vmax + vmax/amax (triangular 2 sqrt(|dq|/amax) when it
    cannot reach vmax); the motion lasts T = max over joints, or ``tf - t0`` when a ``tf`` at
    least that late is requested. Synchronization (our choice): every joint keeps its full
    acceleration amax and cruises at the lower speed v = 2d / (T + sqrt(T^2 - 4d/amax)), d = |dq|,
    so it arrives exactly at T (never clipped); v <= vmax because T is at least the joint's minimum.
    """
    q0, qf = _points(q0, qf)
    n = q0.size
    vmax, amax = _limits(vmax, amax, n, True, 'trapezoidal')
    t0 = _time(t0, 't0')
    d = np.abs(qf - q0)
    Tmin = timing.check_duration(timing._trap_times(d, vmax, amax), 'trapezoidal')
    if tf is None:
        if Tmin == 0.0:
            raise PlanningError('trapezoidal: q0 equals qf; give tf for a motion that stays put')
        T = Tmin
    else:
        t0, tf, T = _duration(t0, tf, 'trapezoidal')
        if T < Tmin * (1.0 - 1e-12):
            raise InfeasibleError(f'trapezoidal: tf - t0 = {T:.12g} s is shorter than the '
                                  f'minimum {Tmin:.12g} s for these limits (tf >= '
                                  f'{t0 + Tmin:.12g})')
        T = max(T, Tmin)
    v = timing._sync_cruise(d, T, amax)
    ta = np.where(d > 0, v / amax, 0.0)
    traj = trapezoid_from_params(q0, qf, t0, T, ta, v, amax, joint_names)
    return timing.stretch_to_limits(traj, vmax, amax)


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
    q0, qf = _points(q0, qf)
    n = q0.size
    V = _vec(V, n, 'V')
    vmax, amax = _limits(vmax, amax, n)
    if tf is None:
        raise PlanningError('lspb: a cruise velocity V needs tf')
    t0, tf, T = _duration(t0, tf, 'lspb')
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
    tb = np.minimum(tb, 0.5 * T)
    with np.errstate(divide='ignore', invalid='ignore'):
        acc = np.where(moving, speed / np.where(tb > 0, tb, 1.0), 0.0)
    traj = trapezoid_from_params(q0, qf, t0, T, tb, np.where(moving, speed, 0.0), acc,
                                 joint_names)
    if vmax is not None or amax is not None:
        rep = timing.check_limits(traj, vmax, amax)
        if not rep.ok:
            raise InfeasibleError(f'lspb: the cruise velocity V and tf break the limits '
                                  f'({rep.worst})')
    return traj


# -- guarded motion (lecture Fig. 5.11) --------------------------------------------------------

_GUARDED_PROFILES = ('trapezoidal', 'cubic', 'quintic', 'sinusoidal')


def _rest_to_rest(profile, qa, qb, t0, vmax, amax, joint_names):
    if profile == 'trapezoidal':
        return trapezoidal(qa, qb, vmax, amax, t0=t0, joint_names=joint_names)
    fn = {'cubic': cubic, 'quintic': quintic, 'sinusoidal': sinusoidal}[profile]
    return fn(qa, qb, t0=t0, vmax=vmax, amax=amax, joint_names=joint_names)


def guarded(q0, qf, vmax, amax, t0=0.0, lift_off=None, set_down=None, fraction=0.1,
            slow=0.25, profile='trapezoidal', joint_names=None):
    """Guarded motion: slow lift-off, fast free motion, slow set-down (lecture Fig. 5.11).

    Three rest-to-rest moves q0 -> q_lift -> q_approach -> qf, each time-optimal for its limits
    with the chosen point-to-point ``profile`` ('trapezoidal', 'cubic', 'quintic',
    'sinusoidal'). The joins are stops (velocity zero, so velocity is continuous), which is what
    a guarded move wants before and after contact.

    - ``lift_off``: joint offset from q0 to the lift-off point, q_lift = q0 + lift_off.
    - ``set_down``: joint offset from qf to the approach point, q_approach = qf + set_down
      (both offsets point away from the surface, e.g. "up").
    - When an offset is None, the point lies ``fraction`` (0 <= fraction < 0.5) of the way along
      the straight joint-space move: q_lift = q0 + f (qf - q0), q_approach = qf - f (qf - q0).
    - The guarded moves use the limits scaled by ``slow`` (0 < slow <= 1): vmax*slow and
      amax*slow; the free motion uses the full limits. A move of zero length is left out.

    The result passes :func:`timing.check_limits` with the full vmax and amax.
    """
    q0, qf = _points(q0, qf)
    n = q0.size
    vmax, amax = _limits(vmax, amax, n, True, 'guarded')
    t0 = _time(t0, 't0')
    if profile not in _GUARDED_PROFILES:
        raise PlanningError(f'guarded: unknown profile {profile!r} '
                            f'(use one of {", ".join(_GUARDED_PROFILES)})')
    slow = _time(slow, 'slow')
    if not 0.0 < slow <= 1.0:
        raise PlanningError(f'slow: must be in (0, 1], got {slow:g}')
    fraction = _time(fraction, 'fraction')
    if not 0.0 <= fraction < 0.5:
        raise PlanningError(f'fraction: must be in [0, 0.5), got {fraction:g}')
    dq = qf - q0
    q_lift = q0 + (fraction * dq if lift_off is None else _vec(lift_off, n, 'lift_off'))
    q_app = qf + (-fraction * dq if set_down is None else _vec(set_down, n, 'set_down'))
    legs = [(q0, q_lift, slow), (q_lift, q_app, 1.0), (q_app, qf, slow)]
    parts, t = [], t0
    for qa, qb, k in legs:
        if np.array_equal(qa, qb):
            continue
        part = _rest_to_rest(profile, qa, qb, t, vmax * k, amax * k, joint_names)
        parts.append(part)
        t = part.tf
    if not parts:
        raise PlanningError('guarded: q0 equals qf and there are no lift-off/set-down offsets')
    # segments start exactly where the previous one ends (t = part.tf), so no gaps
    return concatenate(parts)
