"""Plans from a state (ROS-free): goals, via points and braking from (q0, qd0, qdd0).

These are the functions the planner node calls for every request; ``plan`` specs use the same
laws. Inputs are numpy vectors in robot joint order; results are
:class:`~trajectory_planner.trajectory.Trajectory` objects starting at ``t0``.
"""

import numpy as np

from .errors import LimitError, PlanningError
from .limits import check_limits
from .limits import check_position_limits as check_plan_positions  # noqa: F401 (merge shim)
from .multipoint import limit_ratio_function, plan_via
from .profiles import brake, trapezoid_from_state, trapezoid_min_times
from .trajectory import Trajectory

PROFILES = ('trapezoidal', 'quintic', 'cubic')
A0_METHODS = ('quintic', 'polynomial')   # via methods that impose the start acceleration a0
MIN_DURATION = 1e-3          # s; a plan to where the arm already rests still lasts this long


def _poly_coeffs(kind, T, q0, v0, a0, D):
    """Ascending coefficients (K, k+1, n) of the cubic/quintic from (q0, v0[, a0]) to rest at D."""
    T = T[:, None]
    if kind == 'cubic':
        c2 = (3.0 * D - 2.0 * v0 * T) / T ** 2
        c3 = (-2.0 * D + v0 * T) / T ** 3
        cs = [np.broadcast_to(q0, c2.shape), np.broadcast_to(v0, c2.shape), c2, c3]
    else:
        c3 = (20.0 * D - 12.0 * v0 * T - 3.0 * a0 * T ** 2) / (2.0 * T ** 3)
        c4 = (-30.0 * D + 16.0 * v0 * T + 3.0 * a0 * T ** 2) / (2.0 * T ** 4)
        c5 = (12.0 * D - 6.0 * v0 * T - a0 * T ** 2) / (2.0 * T ** 5)
        cs = [np.broadcast_to(q0, c3.shape), np.broadcast_to(v0, c3.shape),
              np.broadcast_to(0.5 * a0, c3.shape), c3, c4, c5]
    return np.stack(cs, axis=1)


def _sampled_peaks(c, T, n_samples=129):
    """Peak |qd|, |qdd| (K, n) of polynomials c (K, k+1, n) on [0, T_k], densely sampled."""
    k1 = c.shape[1]
    t = np.linspace(0.0, 1.0, n_samples)[None, :] * T[:, None]           # (K, S)
    p = np.arange(k1)
    dc = c[:, 1:] * p[1:, None]                                           # qd coefficients
    ddc = dc[:, 1:] * p[1:-1, None]                                       # qdd coefficients
    tp = t[:, :, None] ** p[None, None, :k1 - 1]                          # (K, S, k)
    v = np.einsum('ksp,kpn->ksn', tp, dc)
    a = np.einsum('ksp,kpn->ksn', tp[:, :, :k1 - 2], ddc)
    return np.abs(v).max(axis=1), np.abs(a).max(axis=1)


def poly_from_state(kind, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None):
    """Limit-timed cubic or quintic from (q0, v0[, a0]) to qf at rest, or None if none fits.

    The duration is the shortest one (searched from the time-optimal trapezoid's duration, a lower
    bound, up to 20 times it, then refined by bisection) for which every joint stays within vmax
    and amax; the result is verified with the exact peaks of
    :func:`~trajectory_planner.timing.check_limits`. Returns None when no duration works (a
    nonzero start acceleration at the velocity limit cannot be kept C2 within the limits).
    """
    q0, v0, a0, qf = (np.asarray(a, dtype=float) for a in (q0, v0, a0, qf))
    vmax, amax = np.asarray(vmax, dtype=float), np.asarray(amax, dtype=float)
    D = qf - q0
    if kind == 'cubic':
        a0 = np.zeros_like(q0)
    T_lo = float(trapezoid_min_times(q0, qf, vmax, amax, v0).max())
    if T_lo < MIN_DURATION:
        if not (np.any(v0) or np.any(a0)):
            return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION)
        T_lo = MIN_DURATION
    margin = 1.0 - 1e-3

    def ok(T):
        c = _poly_coeffs(kind, T, q0, v0, a0, D)
        pv, pa = _sampled_peaks(c, T)
        return np.all(pv <= vmax * margin, axis=1) & np.all(pa <= amax * margin, axis=1)

    Ts = T_lo * np.geomspace(1.0, 20.0, 96)
    feas = ok(Ts)
    if not feas.any():
        return None
    k = int(np.argmax(feas))
    hi = Ts[k]
    if k > 0:
        lo = Ts[k - 1]
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            if ok(np.array([mid]))[0]:
                hi = mid
            else:
                lo = mid
    for _ in range(20):
        c = _poly_coeffs(kind, np.array([hi]), q0, v0, a0, D)[0]
        traj = Trajectory.from_power_coeffs([t0, t0 + hi], c, joint_names)
        if check_limits(traj, vmax, amax, tol=1e-6).ok:
            return traj
        hi *= 1.01
    return None


def brake_from_state(q0, v0, amax, t0=0.0, joint_names=None):
    """The planner's stop: :func:`profiles.brake` lasting at least MIN_DURATION."""
    return brake(q0, v0, amax, t0, joint_names, MIN_DURATION)


def plan_goal(profile, q0, v0, a0, qf, vmax, amax, t0=0.0, joint_names=None):
    """Plan a goal with ``profile`` (see :data:`PROFILES`) from (q0, v0, a0); returns (traj, note).

    ``note`` is '' or says why another law was used (quintic/cubic infeasible from this state:
    the time-optimal trapezoid is used instead).
    """
    if profile not in PROFILES:
        raise PlanningError(f'profile: unknown {profile!r}; expected one of {", ".join(PROFILES)}')
    if profile != 'trapezoidal':
        traj = poly_from_state(profile, q0, v0, a0, qf, vmax, amax, t0, joint_names)
        if traj is not None:
            return traj, ''
        note = (f'{profile}: no duration keeps the limits from this state; used the time-optimal '
                f'trapezoid')
        return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION), note
    return trapezoid_from_state(q0, v0, qf, vmax, amax, t0, joint_names, MIN_DURATION), ''


def via_from_state(Q, method, vmax, amax, v0, a0, t0=0.0, joint_names=None, tries=12,
                   **method_kwargs):
    """Untimed via points Q (m, n) from the state (Q[0], v0, a0), timed from the limits.

    At rest (v0 = a0 = 0, no given via velocities) this is ``multipoint.plan_via`` with
    ``times=None`` (the shortest limit-respecting times). From a moving state the rest-to-rest
    times are the start, with the first segment at least the time-optimal trapezoid's from
    (Q[0], v0) to Q[1] (a lower bound: the arm must first brake or turn); then the first segment
    is stretched by 1.2 and the others by 1.05 until the plan with the actual v0/a0 keeps the
    limits (at most ``tries`` times; then plan_via's own search). This is much cheaper than
    plan_via's search from a moving state. Given via velocities (``velocities=...``) are kept;
    the times then come from the cubic method.
    """
    n = Q.shape[1]
    zeros = np.zeros(n)
    if method not in A0_METHODS:              # cubic/spline/lspb cannot impose a0
        a0 = zeros
    moving = bool(np.any(v0) or np.any(a0))
    if not moving and not method_kwargs:
        return plan_via(Q, None, method, vmax, amax, t0=t0, joint_names=joint_names)
    ref = plan_via(Q, None, 'cubic' if method_kwargs else method, vmax, amax, t0=t0,
                   joint_names=joint_names)
    times = ref.breakpoints - t0
    if times.size != len(Q):                 # blends add breakpoints (lspb): no per-point times
        if method_kwargs:
            times = np.linspace(0.0, ref.duration, len(Q))
        else:
            return plan_via(Q, None, method, vmax, amax, v0=v0, vf=zeros, a0=a0, t0=t0,
                            joint_names=joint_names)
    h = np.diff(times)
    h[0] = max(h[0], float(trapezoid_min_times(Q[0], Q[1], vmax, amax, v0).max()))
    # closed-form peaks (cubic methods) screen out the candidates that are clearly over the
    # limits without building them; plan_via still verifies the one it builds
    screen = limit_ratio_function(Q, method, vmax, amax, v0, zeros, **method_kwargs)
    error = None
    for _ in range(tries):
        tk = t0 + np.concatenate([[0.0], np.cumsum(h)])
        if screen is None or screen(tk).max() <= 1.0 + 1e-6:
            try:
                return plan_via(Q, tk, method, vmax, amax, v0=v0, vf=zeros, a0=a0,
                                joint_names=joint_names, **method_kwargs)
            except LimitError as exc:
                error = exc
        h[0] *= 1.2
        h[1:] *= 1.05
    if method_kwargs:
        if error is None:          # every candidate was screened out: the last one says why
            return plan_via(Q, tk, method, vmax, amax, v0=v0, vf=zeros, a0=a0,
                            joint_names=joint_names, **method_kwargs)
        raise error
    return plan_via(Q, None, method, vmax, amax, v0=v0, vf=zeros, a0=a0, t0=t0,
                    joint_names=joint_names)
