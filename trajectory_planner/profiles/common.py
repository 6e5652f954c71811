"""Input checks shared by the point-to-point laws."""

import numpy as np

from ..errors import PlanningError
from ..limits import as_endpoints as points
from ..limits import as_limit, as_time

__all__ = ['points', 'as_time', 'duration', 'optional_limits']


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


def optional_limits(vmax, amax, n, required=False, what=''):
    """(vmax, amax) as (n,) arrays or None; ``required`` refuses a missing one."""
    if required and (vmax is None or amax is None):
        raise PlanningError(f'{what}: needs both vmax and amax')
    v = None if vmax is None else as_limit(vmax, n, 'vmax')
    a = None if amax is None else as_limit(amax, n, 'amax')
    return v, a
