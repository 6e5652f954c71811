"""Point-to-point laws for all joints at once: polynomials, trapezoids, braking, guarded moves.

Every law takes start and goal configurations ``q0``/``qf`` (n joints; a scalar is one joint),
a start time ``t0`` and either a final time ``tf`` or per-joint limits ``vmax``/``amax`` (and
``jmax`` for the jerk-limited S-curves of ``scurve``; scalar or n values), from which the
shortest synchronized duration is chosen, and returns a
:class:`~trajectory_planner.trajectory.Trajectory`. Whenever limits are given, the result passes
:func:`~trajectory_planner.limits.check_limits`; a requested tf the limits do not allow is refused.
"""

from .guarded import guarded
from .polynomial import cubic, quintic, sinusoidal
from .scurve import ScurveBatch, scurve, scurve_batch, scurve_from_state, scurve_min_times
from .trapezoid import (
    TrapezoidBatch,
    brake,
    brake_time,
    lspb,
    trapezoid_batch,
    trapezoid_from_state,
    trapezoid_min_times,
    trapezoidal,
)

__all__ = ['cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'trapezoid_from_state',
           'trapezoid_batch', 'TrapezoidBatch', 'trapezoid_min_times', 'brake', 'brake_time',
           'guarded', 'scurve', 'scurve_from_state', 'scurve_batch', 'ScurveBatch',
           'scurve_min_times']
