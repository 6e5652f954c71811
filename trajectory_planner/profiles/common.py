"""Input checks shared by the point-to-point laws."""

import numpy as np

from ..errors import InfeasibleError, PlanningError
from ..limits import as_endpoints as points
from ..limits import as_limit, as_time

__all__ = ['points', 'as_time', 'duration', 'rest_duration', 'optional_limits']


def duration(t0, tf, what, degree=2):
    """(t0, tf, T) checked: finite, tf > t0, and 1/T**degree representable."""
    t0 = as_time(t0, 't0')
    tf = as_time(tf, 'tf')
    if not tf > t0:
        raise PlanningError(f'{what}: tf ({tf:g}) must be greater than t0 ({t0:g})')
    T = tf - t0
    # the coefficients carry 1/T**degree: refuse durations for which that over- or underflows
    if not (np.isfinite(T) and abs(degree * np.log10(T)) < 300):
        raise PlanningError(f'{what}: tf - t0 = {T:.3g} s is too long (or too short) to represent '
                            f'the polynomial coefficients')
    return t0, tf, T


def rest_duration(t0, tf, Tmin, what, degree=2):
    """(t0, T) of a rest-to-rest law whose shortest duration is ``Tmin``: T None (the caller
    uses Tmin) without ``tf``, else tf - t0, refused when shorter than Tmin (InfeasibleError
    naming the earliest tf) and rounded up to Tmin within 1e-12. No motion (Tmin = 0) needs tf.
    """
    if tf is None:
        if Tmin == 0.0:
            raise PlanningError(f'{what}: q0 equals qf; give tf for a motion that stays put')
        return as_time(t0, 't0'), None
    t0, tf, T = duration(t0, tf, what, degree)
    if T < Tmin * (1.0 - 1e-12):
        raise InfeasibleError(f'{what}: tf - t0 = {T:.12g} s is shorter than the minimum '
                              f'{Tmin:.12g} s for these limits (tf >= {t0 + Tmin:.12g})')
    return t0, max(T, Tmin)


def optional_limits(vmax, amax, n, required=False, what=''):
    """(vmax, amax) as (n,) arrays or None; ``required`` refuses a missing one."""
    if required and (vmax is None or amax is None):
        raise PlanningError(f'{what}: needs both vmax and amax')
    v = None if vmax is None else as_limit(vmax, n, 'vmax')
    a = None if amax is None else as_limit(amax, n, 'amax')
    return v, a
