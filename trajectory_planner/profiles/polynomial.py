"""Polynomial and sinusoidal point-to-point laws of the lecture: cubic, quintic, sinusoid.

Each plans all joints at once from any t0, with a given ``tf`` or the shortest synchronized time
for the limits ``vmax``/``amax``; a requested tf that the limits do not allow is refused with the
minimum. Polynomials are PPolys in local time, so peaks are exact and a large t0 costs nothing.
"""

import numpy as np

from ..errors import InfeasibleError, PlanningError
from ..limits import as_vector, check_limits
from ..timing import check_duration, min_times_rest_to_rest, stretch_to_limits
from ..trajectory import CosineCurve, Trajectory
from .common import as_time, duration, optional_limits, points

__all__ = ['cubic', 'quintic', 'sinusoidal']


def _verify(traj, vmax, amax, what, hint=''):
    """Refuse a trajectory with a requested tf that breaks the given limits."""
    if vmax is None and amax is None:
        return traj
    rep = check_limits(traj, vmax, amax)
    if not rep.ok:
        raise InfeasibleError(f'{what}: tf={traj.tf:g} is too short for the limits '
                              f'({rep.worst}){hint}')
    return traj


def _rest_to_rest_tf(q0, qf, t0, vmax, amax, profile):
    T = check_duration(min_times_rest_to_rest(q0, qf, vmax, amax, profile),
                              profile)
    if T == 0.0:
        raise PlanningError(f'{profile}: q0 equals qf; give tf for a motion that stays put')
    return t0 + T


def _min_hint(q0, qf, t0, vmax, amax, profile, rest):
    if not rest or (vmax is None and amax is None):
        return ''
    T = float(np.max(min_times_rest_to_rest(q0, qf, vmax, amax, profile)))
    return f'; the minimum is tf = t0 + {T:.12g}'



def _poly(t0, tf, coeffs, joint_names):
    """One-segment PPoly from ascending local coefficients (k+1, n)."""
    return Trajectory.from_power_coeffs([t0, tf], coeffs, joint_names)


def _endas_time(kind, q0, qf, t0, tf, vmax, amax, rest, moving):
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
        return stretch_to_limits(traj, vmax, amax)
    return _verify(traj, vmax, amax, kind, _min_hint(q0, qf, t0, vmax, amax, kind, rest))


def cubic(q0, qf, t0=0.0, tf=None, v0=0.0, vf=0.0, vmax=None, amax=None, joint_names=None):
    """Cubic q(t) = a0 + a1 s + a2 s^2 + a3 s^3, s = t - t0, with q, qd given at t0 and tf.

    a0 = q0, a1 = v0, a2 = (3 dq - (2 v0 + vf) T) / T^2, a3 = (-2 dq + (v0 + vf) T) / T^3 with
    dq = qf - q0, T = tf - t0. With ``tf=None``: rest-to-rest (v0 = vf = 0) in the shortest
    synchronized time for ``vmax`` and/or ``amax`` (the lab's rule, :func:`timing.min_time_cubic`:
    max over joints of 3|dq|/(2 vmax) and sqrt(6|dq|/amax), each term only when its limit is
    given), or 1 s when no limits are given.
    """
    q0, qf = points(q0, qf)
    n = q0.size
    v0, vf = as_vector(v0, n, 'v0'), as_vector(vf, n, 'vf')
    vmax, amax = optional_limits(vmax, amax, n)
    rest = not (v0.any() or vf.any())
    t0 = as_time(t0, 't0')
    tf, optimal = _endas_time('cubic', q0, qf, t0, tf, vmax, amax, rest, 'v0 or vf')
    t0, tf, T = duration(t0, tf, 'cubic', 3)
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
    q0, qf = points(q0, qf)
    n = q0.size
    v0, vf = as_vector(v0, n, 'v0'), as_vector(vf, n, 'vf')
    a0, af = as_vector(a0, n, 'a0'), as_vector(af, n, 'af')
    vmax, amax = optional_limits(vmax, amax, n)
    rest = not (v0.any() or vf.any() or a0.any() or af.any())
    t0 = as_time(t0, 't0')
    tf, optimal = _endas_time('quintic', q0, qf, t0, tf, vmax, amax, rest, 'v0, vf, a0 or af')
    t0, tf, T = duration(t0, tf, 'quintic', 5)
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
    q0, qf = points(q0, qf)
    vmax, amax = optional_limits(vmax, amax, q0.size)
    t0 = as_time(t0, 't0')
    tf, optimal = _endas_time('sinusoidal', q0, qf, t0, tf, vmax, amax, True, '')
    t0, tf, _ = duration(t0, tf, 'sinusoidal')
    traj = Trajectory(CosineCurve(t0, tf, q0, qf), joint_names)
    return _finish(traj, 'sinusoidal', q0, qf, t0, vmax, amax, optimal, True)
