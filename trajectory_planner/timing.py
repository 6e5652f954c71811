"""Limit-driven timing: minimum durations of the rest-to-rest laws, and time scaling.

Limits are per joint, positive and finite: ``vmax`` (units/s), ``amax`` (units/s^2), optionally
``jmax`` (units/s^3); they are validated and checked in :mod:`trajectory_planner.limits`.
"""

import math

import numpy as np

from .errors import LimitError, PlanningError
from .limits import LimitReport, as_endpoints, as_limit, check_limits
from .peaks import bernstein_matrix, peak_abs, position_extremes

# check_limits, peak_abs and friends live in limits/peaks; importable from here for callers that
# time and check in one breath
__all__ = ['LimitReport', 'MAX_DURATION', 'REST_TO_REST_PEAKS', 'as_limit', 'bernstein_matrix',
           'check_duration', 'check_limits', 'min_time_cubic', 'min_times_rest_to_rest',
           'peak_abs', 'position_extremes', 'stretch_to_limits', 'time_scale']

# -- minimum times ----------------------------------------------------------------------------

#: Longest duration (s, about 32 years) that limit-driven timing may choose. A longer one means
#: the limits are far too small for the move (e.g. velocity 1e-300): the planners refuse it with
#: a :class:`LimitError` instead of building coefficients that overflow or underflow.
MAX_DURATION = 1e9


def check_duration(T, what):
    """Refuse a limit-driven duration ``T`` (s) that is not finite or exceeds MAX_DURATION.

    ``T``: a number or an array of durations; returns the largest (at least 0) as a float.
    """
    if isinstance(T, float):
        T = T if T > 0.0 or T != T else 0.0            # NaN kept
    elif isinstance(T, np.ndarray) and T.size <= 64:    # a few joints: no numpy reduction
        vals = T.ravel().tolist()
        vals.append(0.0)
        T = max(vals)
        if math.isnan(sum(vals)):                       # max() may pass over a NaN, sum() not
            T = math.nan
    else:
        T = float(np.max(T, initial=0.0))
    if not (math.isfinite(T) and T <= MAX_DURATION):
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
    q0, qf = as_endpoints(q0, qf)
    d = np.abs(qf - q0)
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
            peak = peak_abs(traj, order)
            if np.isinf(peak).any():
                rep = check_limits(traj, **{('vmax', 'amax', 'jmax')[order - 1]: lim})
                raise LimitError(f'stretch_to_limits: no slow-down brings this trajectory within '
                                 f'its limits: {rep.worst}')
            r = float(np.max(peak / lim))
            if r > 1.0:
                s = max(s, r ** (1.0 / order))
        if s == 1.0:
            return traj
        traj = traj.scaled(s * (1.0 + margin))
        margin *= 16.0
    raise LimitError('stretch_to_limits: could not bring the trajectory within its limits')
