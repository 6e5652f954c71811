"""Guarded motion (lecture Fig. 5.11): slow lift-off, fast free motion, slow set-down."""

import numpy as np

from ..errors import PlanningError
from ..limits import as_vector
from ..trajectory import concatenate
from .common import as_time, optional_limits, points
from .polynomial import cubic, quintic, sinusoidal
from .trapezoid import trapezoidal

__all__ = ['guarded']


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
    q0, qf = points(q0, qf)
    n = q0.size
    vmax, amax = optional_limits(vmax, amax, n, True, 'guarded')
    t0 = as_time(t0, 't0')
    if profile not in _GUARDED_PROFILES:
        raise PlanningError(f'guarded: unknown profile {profile!r} '
                            f'(use one of {", ".join(_GUARDED_PROFILES)})')
    slow = as_time(slow, 'slow')
    if not 0.0 < slow <= 1.0:
        raise PlanningError(f'slow: must be in (0, 1], got {slow:g}')
    fraction = as_time(fraction, 'fraction')
    if not 0.0 <= fraction < 0.5:
        raise PlanningError(f'fraction: must be in [0, 0.5), got {fraction:g}')
    dq = qf - q0
    q_lift = q0 + (fraction * dq if lift_off is None else as_vector(lift_off, n, 'lift_off'))
    q_app = qf + (-fraction * dq if set_down is None else as_vector(set_down, n, 'set_down'))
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
