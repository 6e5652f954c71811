"""Trajectories through via points (multipoint interpolation) and limit-driven via timing.

All functions take waypoint times ``times`` (N,) in seconds, strictly increasing, and positions
``q`` (N, n) -- one row per waypoint, one column per joint (a 1-D ``q`` is one joint). End
conditions ``v0, vf`` (velocity) and ``a0, af`` (acceleration) are scalars (all joints) or (n,)
arrays and default to rest. Every function returns a :class:`~trajectory_planner.trajectory.
Trajectory` on a scipy ``PPoly`` whose breakpoints are the waypoint times (``lspb_via``: the
blend boundaries; ``polynomial``: one piece), so peaks and continuity can be checked exactly; the
waypoint times (given or chosen by :func:`plan_via`) are attached to it as
``traj.waypoint_times`` (N,).

Methods (the lecture's "via points" part and the lab report's Task B):

- :func:`polynomial` -- one polynomial of degree N+3 through all points (lecture: 3 points and
  4 end conditions give the 6th-order example). Ill-conditioned for many points: warns, then
  refuses (see :data:`POLY_COND_WARN`, :data:`POLY_COND_MAX`, :data:`POLY_MAX_POINTS`).
- :func:`piecewise_cubic` -- cubic segments with via velocities ('heuristic', 'zero' or given); C1.
- :func:`cubic_spline` -- C2 cubic spline with clamped end velocities.
- :func:`piecewise_quintic` -- quintic segments, continuous velocity and acceleration (C2) or the
  C4 quintic interpolating spline.
- :func:`lspb_via` -- linear segments with parabolic blends (Craig); passes *near* the via points
  (``through=True``: through them, by shifted pseudo via points).
- :func:`plan_via` -- any of the above; without times it picks the shortest times that keep every
  joint within its velocity/acceleration limits, all joints synchronized.

Modules: ``methods`` (polynomial, cubic, spline, quintic), ``lspb`` (lspb_via), ``peaks``
(exact per-segment peaks), ``timing`` (plan_via and the limit-driven timing search).
"""

from .lspb import lspb_via
from .methods import (
    POLY_COND_MAX,
    POLY_COND_WARN,
    POLY_MAX_POINTS,
    cubic_spline,
    heuristic_velocities,
    piecewise_cubic,
    piecewise_quintic,
    polynomial,
    quintic_hermite_coeffs,
)
from .peaks import segment_peaks
from .timing import METHODS, limit_ratio_function, plan_via, repeated_waypoint

__all__ = ['METHODS', 'POLY_COND_MAX', 'POLY_COND_WARN', 'POLY_MAX_POINTS', 'cubic_spline',
           'heuristic_velocities',
           'limit_ratio_function', 'lspb_via', 'piecewise_cubic', 'piecewise_quintic',
           'plan_via', 'polynomial', 'quintic_hermite_coeffs', 'repeated_waypoint',
           'segment_peaks']
