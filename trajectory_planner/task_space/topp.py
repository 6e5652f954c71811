"""Time-optimal law s(t) along a path under Cartesian (and optionally joint) velocity and
acceleration limits: the phase-plane method on a grid of the path parameter (forward/backward
integration of sd^2, :mod:`trajectory_planner.phase_plane`), returned as a piecewise-quadratic
one-joint trajectory.
"""

import numpy as np

from ..errors import InfeasibleError, SpecError
from ..phase_plane import law_from_grid, time_optimal_grid
from .values import _positive

__all__ = ['time_optimal_law']


def time_optimal_law(path, cartesian_velocity=None, cartesian_acceleration=None, grid=2000,
                     joint_constraints=None, path_velocity=None, path_acceleration=None):
    """Shortest rest-to-rest law s(t) along ``path`` under Cartesian limits.

    |p'(s) sd| <= ``cartesian_velocity`` (m/s) and ||p''(s) sd^2 + p'(s) sdd|| <=
    ``cartesian_acceleration`` (m/s^2), plus optional ``joint_constraints`` = (s_grid, q' (G, n),
    q'' (G, n), vmax (n,), amax (n,)) for joint velocity/acceleration limits along the path,
    and optional bounds |sd| <= ``path_velocity``, |sdd| <= ``path_acceleration`` on the path
    parameter itself.
    Solved on a grid of ``grid`` intervals by forward/backward integration of sd^2 (the
    phase-plane method, the constant sdd of each interval admissible at both of its ends); the
    result is piecewise quadratic in time and, after a final uniform slow-down that absorbs the
    discretization, respects the Cartesian limits at the grid points and at 3 points inside
    every interval (the joint limits at the grid points). At an end where the path is
    stationary (p'(s) = 0, e.g. sinusoid_path) the EE is at rest for any sd, so sd starts (ends)
    at the largest value the acceleration limit allows there instead of 0.
    """
    vc = _positive(cartesian_velocity, 'cartesian_velocity')
    ac = _positive(cartesian_acceleration, 'cartesian_acceleration')
    Vs = _positive(path_velocity, 'path_velocity')
    As = _positive(path_acceleration, 'path_acceleration')
    if joint_constraints is None and (vc is None and Vs is None or ac is None and As is None):
        raise SpecError('cartesian_velocity', 'time_optimal: give cartesian_velocity and '
                                              'cartesian_acceleration (or path_velocity and '
                                              'path_acceleration)')
    if joint_constraints is not None:
        s = np.asarray(joint_constraints[0], dtype=float)
    else:
        s = np.linspace(0.0, path.length, int(grid) + 1)
    _, dp, ddp = path.evaluate(s)
    xcap = np.full(s.size, np.inf)
    lin, norms = [], []
    sp2 = np.einsum('gi,gi->g', dp, dp)
    if vc is not None:
        with np.errstate(divide='ignore'):
            xcap = np.minimum(xcap, np.where(sp2 > 1e-24, vc * vc / sp2, np.inf))
    if ac is not None:
        norms.append((dp, ddp, ac))
    if joint_constraints is not None:
        _, q1, q2, vmax, amax = joint_constraints
        with np.errstate(divide='ignore', over='ignore'):
            r = np.where(np.abs(q1) > 1e-12, (vmax / np.maximum(np.abs(q1), 1e-300)) ** 2,
                         np.inf)
        xcap = np.minimum(xcap, r.min(axis=1))
        lin.append((q1, q2, np.asarray(amax, dtype=float)))
    if Vs is not None:
        xcap = np.minimum(xcap, Vs * Vs)
    if As is not None:
        lin.append((np.ones((s.size, 1)), np.zeros((s.size, 1)), np.array([As])))
    # stationary ends: the EE (and the joints) are at rest there for any sd
    still = sp2[[0, -1]] <= 1e-20 * max(1.0, float(sp2.max()))
    if joint_constraints is not None:
        still &= np.abs(q1[[0, -1]]).max(axis=1) <= 1e-10 * max(1.0, float(np.abs(q1).max()))
    x = time_optimal_grid(s, xcap, lin, norms, tuple(bool(v) for v in still))
    if not np.all(np.isfinite(x)):
        raise InfeasibleError('time_optimal: unbounded path speed at a stationary end of the '
                              'path (no acceleration limit bounds it); give '
                              'cartesian_acceleration')
    law = law_from_grid(s, x)
    # verify at the grid points (both one-sided accelerations) and absorb the discretization
    u = np.diff(x) / (2.0 * np.diff(s))
    ratio = 1.0
    for uu, sl in ((np.append(u, u[-1]), slice(None)), (np.insert(u, 0, u[0]), slice(None))):
        if ac is not None:
            acc = np.linalg.norm(ddp[sl] * x[:, None] + dp[sl] * uu[:, None], axis=1)
            ratio = max(ratio, np.sqrt(acc.max() / ac))
        if joint_constraints is not None:
            qa = np.abs(q2 * x[:, None] + q1 * uu[:, None]) / amax
            ratio = max(ratio, np.sqrt(qa.max()))
    if vc is not None:
        ratio = max(ratio, float(np.max(np.sqrt(sp2 * x)) / vc))
    if As is not None:
        ratio = max(ratio, float(np.sqrt(np.abs(u).max() / As)))
    if Vs is not None:
        ratio = max(ratio, float(np.sqrt(x.max())) / Vs)
    if vc is not None or ac is not None:
        # and inside the intervals (x linear in s there, u constant): 3 points each
        w = np.array([0.25, 0.5, 0.75])
        sm = (s[:-1, None] + np.diff(s)[:, None] * w).ravel()
        xm = (x[:-1, None] + np.diff(x)[:, None] * w).ravel()
        _, dpm, ddpm = path.evaluate(sm)
        if vc is not None:
            ratio = max(ratio, float(np.sqrt(np.max(np.einsum('gi,gi->g', dpm, dpm) * xm))) / vc)
        if ac is not None:
            um = np.repeat(u, w.size)
            acc = np.linalg.norm(ddpm * xm[:, None] + dpm * um[:, None], axis=1)
            ratio = max(ratio, float(np.sqrt(acc.max() / ac)))
    if ratio > 1.0:
        law = law.scaled(ratio * (1 + 1e-12))
    return law
